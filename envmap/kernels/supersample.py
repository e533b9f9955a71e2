"""Supersampled conversions in stages, through plan entries: the kernels.

The one-pass resampler (:func:`envmap.kernels.resample.resample`) takes each
sample from its destination point to a direction, to a source point, to a
blend, one after another: about 100 ns a sample, most of it the latency of
the divisions, square roots and arc tangents in that chain.  Here the same
samples go through the stages of a sampling plan instead, a batch of texels
at a time (``envmap.sampling.supersample`` drives them):

1. :func:`sample_counts_of_points`: each texel's k (``supersample``, or the
   rule of :func:`envmap.kernels.footprint.adaptive_count`, from the source
   point of the texel's centre);
2. :func:`subsample_directions`: the source-frame directions of the k x k
   samples of a batch of texels that share k, at the very points the
   one-pass kernel uses (``c + (sx + 0.5) / k``), with the disk rim rule;
3. plan entries of those directions (``envmap.sampling.plan.plan_entries``, NumPy's
   vectorised arc tangents for lat-long sources);
4. :func:`average_subsamples`: each texel's mean of its samples,
   read straight from the source where the four taps lie inside it, through
   the seamless filters elsewhere.

Only bilinear samples without mip levels take this path, with equal weights
or with the solid-angle weights of ``metric``; the result equals the one-pass
kernel's to the plan's 2^-16 texel quantisation of sample positions (tested).
"""

from __future__ import annotations

import math

from .codes import ANGULAR, BILINEAR, CUBE, LATLONG, MIRRORBALL, NO_CELL
from .filters import add_four_taps, finish_texel, sample_bilinear_metric, sample_weighted
from .footprint import (
    cube_texel_solid_angle,
    latlong_texel_solid_angle,
    samples_per_axis,
    texel_solid_angle,
)
from .geometry import (
    PI,
    cube_face_direction,
    disk_rim_point,
    image_point,
    latlong_uv_of_angles,
    texel_direction,
)
from .jit import jit
from .plan import FRACTION_SCALE, NO_DIRECTION, decode_general
from .taps import texel_cell


@jit
def sample_counts_of_points(source, target, xyz, lon, lat, texels, density, fewest, most,
                            counts):
    """Adaptive samples per axis of listed texels, from their centres' source directions.

    The rule of :func:`envmap.kernels.footprint.adaptive_count`, in stages.

    Parameters
    ----------
    source, target : Layout
        The source's and the destination's :class:`~envmap.kernels.layout.Layout`.
    xyz : (n, 3) float64
        The centres' source-frame directions (NaN: none, which gets
        ``fewest``), from :func:`subsample_directions` with k = 1 and no rim
        rule.
    lon, lat : (n,) float64
        Their arc tangents on a lat-long source (unused otherwise).
    texels : (n,) int64
        Flat destination texel indices ``r * Wd + c``.
    density, fewest, most : float, int, int
        As for :func:`envmap.kernels.footprint.samples_per_axis`.
    counts : (n,) uint16
        Gets the counts.
    """
    # the layouts' fields, passed on one by one (see kernels.taps)
    src_kind = source.kind
    src_height = source.height
    src_width = source.width
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_face = source.face_size
    dst_kind = target.kind
    height = target.height
    width = target.width
    dst_grid = target.grid
    dst_origin = target.origin
    dst_face = target.face_size
    for i in range(texels.shape[0]):
        if math.isnan(xyz[i, 0]):
            counts[i] = fewest
            continue
        r = texels[i] // width
        c = texels[i] % width
        if src_kind == LATLONG:
            u, v = latlong_uv_of_angles(lon[i], lat[i])
            scol = u * src_width
            srow = v * src_height
            cell = NO_CELL
        else:
            scol, srow, cell = image_point(src_kind, xyz[i, 0], xyz[i, 1], xyz[i, 2], src_height,
                                           src_width, src_basis, src_origin, src_axis_cell,
                                           src_face)
        kd = 0
        if dst_kind == CUBE:
            kd = dst_grid[r // dst_face, c // dst_face]
        counts[i] = samples_per_axis(
            texel_solid_angle(dst_kind, c + 0.5, r + 0.5, height, width, dst_face, dst_origin,
                              kd),
            texel_solid_angle(src_kind, scol, srow, src_height, src_width, src_face, src_origin,
                              cell),
            density, fewest, most)


@jit
def latlong_subsample_terms(height, width, count, columns, rows):
    """Sine and cosine of the longitude of each lat-long sub-column and latitude of each sub-row.

    Parameters
    ----------
    height, width : int
        The lat-long destination's size Hd x Wd.
    count : int
        Samples per axis k.
    columns : (Wd * k, 2) float64
        Gets (sin, cos) of the longitude at column ``c + (sx + 0.5) / k`` in
        row ``c * k + sx``.
    rows : (Hd * k, 2) float64
        Gets those of the latitude at row ``r + (sy + 0.5) / k``.

    Notes
    -----
    These are the factors :func:`envmap.kernels.geometry.latlong_direction`
    multiplies, taken once per sub-column and sub-row.
    """
    inv = 1.0 / count
    for c in range(width):
        for sx in range(count):
            lon = PI * (1.0 - 2.0 * ((c + (sx + 0.5) * inv) / width))
            columns[c * count + sx, 0] = math.sin(lon)
            columns[c * count + sx, 1] = math.cos(lon)
    for r in range(height):
        for sy in range(count):
            lat = PI * (0.5 - (r + (sy + 0.5) * inv) / height)
            rows[r * count + sy, 0] = math.sin(lat)
            rows[r * count + sy, 1] = math.cos(lat)


@jit
def subsample_directions(target, src_from_dst, texels, count, rim, latlong_columns,
                         latlong_rows, xyz):
    """Source-frame directions of the count x count samples of each listed texel.

    Parameters
    ----------
    target : Layout
        The destination's :class:`~envmap.kernels.layout.Layout`.
    src_from_dst : (3, 3) float64
    texels : (n,) int64
        Flat destination texel indices ``r * Wd + c``.
    count : int
        Samples per axis k.
    rim : bool
        Apply the disk rim rule (below).
    latlong_columns, latlong_rows : (Wd * k, 2), (Hd * k, 2) float64
        :func:`latlong_subsample_terms` of a lat-long destination (unused
        otherwise).
    xyz : (>= n * k * k, 3) float64
        Sample ``sy * k + sx`` of texel i goes to row ``i * k * k + sy * k + sx``;
        NaN where it sees no direction.  With ``rim``, a disk texel none of
        whose samples sees one but which overlaps the disk gets the rim point
        nearest its centre as its first sample (as in the one-pass kernel).
    """
    # the layout's fields, passed on one by one (see kernels.taps)
    dst_kind = target.kind
    dst_face = target.face_size
    dst_basis = target.basis
    dst_grid = target.grid
    height = target.height
    width = target.width
    inv = 1.0 / count
    per_texel = count * count
    for i in range(texels.shape[0]):
        r = texels[i] // width
        c = texels[i] % width
        base = i * per_texel
        cell = 0
        cell_row = 0
        cell_column = 0
        if dst_kind == CUBE:
            cell, cell_row, cell_column = texel_cell(dst_grid, dst_face, r, c)
        seen = False
        for sy in range(count):
            row = r + (sy + 0.5) * inv
            for sx in range(count):
                col = c + (sx + 0.5) * inv
                if dst_kind == CUBE:
                    ok = cell != NO_CELL
                    x = y = z = 0.0
                    if ok:
                        x, y, z, ok = cube_face_direction(
                            cell, (col - cell_column * dst_face) / dst_face,
                            (row - cell_row * dst_face) / dst_face, dst_basis)
                elif dst_kind == LATLONG:
                    cos_lat = latlong_rows[r * count + sy, 1]
                    x = latlong_columns[c * count + sx, 0] * cos_lat
                    y = latlong_rows[r * count + sy, 0]
                    z = latlong_columns[c * count + sx, 1] * cos_lat
                    ok = True
                else:
                    x, y, z, ok = texel_direction(dst_kind, col, row, height, width, dst_basis,
                                                  dst_grid, dst_face)
                n = base + sy * count + sx
                if ok:
                    seen = True
                    store_rotated(src_from_dst, x, y, z, xyz, n)
                else:
                    xyz[n, 0] = math.nan
                    xyz[n, 1] = math.nan
                    xyz[n, 2] = math.nan
        if rim and not seen and (dst_kind == MIRRORBALL or dst_kind == ANGULAR):
            col, row, touches = disk_rim_point(c + 0.5, r + 0.5, height, width)
            if touches:
                x, y, z, ok = texel_direction(dst_kind, col, row, height, width, dst_basis,
                                              dst_grid, dst_face)
                if ok:
                    store_rotated(src_from_dst, x, y, z, xyz, base)


@jit
def store_rotated(rotation, x, y, z, xyz, n):
    """xyz[n] = rotation @ (x, y, z)."""
    xyz[n, 0] = rotation[0, 0] * x + rotation[0, 1] * y + rotation[0, 2] * z
    xyz[n, 1] = rotation[1, 0] * x + rotation[1, 1] * y + rotation[1, 2] * z
    xyz[n, 2] = rotation[2, 0] * x + rotation[2, 1] * y + rotation[2, 2] * z


@jit
def average_subsamples(src, source, taps, fractions, count, texels, alpha_channel, fill, out,
                       metric, tap_roots, target, dst_latlong_rows):
    """Each listed texel's mean of its count x count planned samples.

    Parameters
    ----------
    src : (Hs, Ws, C) float32
        The source image.
    source : Layout
        Its :class:`~envmap.kernels.layout.Layout`.
    taps, fractions : (n * k * k,) int32, (n * k * k, 2) uint16
        Plan entries of the samples, in :func:`subsample_directions`' order.
    count : int
        Samples per axis k.
    texels : (n,) int64
        Flat destination texel indices ``r * Wd + c``.
    alpha_channel, fill
        As for :func:`envmap.kernels.resample.resample`: a texel with no
        sample gets ``fill``, and 0 in alpha.
    out : (Hd, Wd, C) float32
        Zero at the listed texels on entry.
    metric : bool
        Weigh each sample by the destination's solid angle at it and its taps
        by tent x sqrt(solid angle ratio)
        (:func:`envmap.kernels.filters.sample_bilinear_metric`), as the
        one-pass kernel's ``metric``; off: equal weights.
    tap_roots : (Hs, 1) or (N, N) float64
        With ``metric``: :func:`solid_angle_roots` of the source.
    target : Layout
        The destination's :class:`~envmap.kernels.layout.Layout` (used with
        ``metric``).
    dst_latlong_rows : (Hd * k, 2) float64
        :func:`latlong_subsample_terms` rows of a lat-long destination (used
        with ``metric``; empty otherwise).

    Notes
    -----
    A sample whose four taps lie inside the image (or cube cell) adds its
    bilinear blend with weight 1, the others go through
    :func:`envmap.kernels.filters.sample_weighted` (seams, cube edges,
    disks), which returns the weight it added: the sums and weights of the
    one-pass kernel.  With ``metric`` the same holds for
    :func:`~envmap.kernels.filters.sample_bilinear_metric`, whose tap
    weights an inside sample takes from ``tap_roots``.
    """
    # the layouts' fields, passed on one by one (see kernels.taps)
    src_kind = source.kind
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_grid = source.grid
    src_face = source.face_size
    dst_kind = target.kind
    dst_origin = target.origin
    dst_grid = target.grid
    dst_face = target.face_size
    width = src.shape[1]
    out_width = out.shape[1]
    per_texel = count * count
    step = 1.0 / FRACTION_SCALE
    out_height = out.shape[0]
    inv = 1.0 / count
    # the lat-long terms of texel_solid_angle, once
    src_height = src.shape[0]
    src_scale = (2.0 * math.pi / width) * (math.pi / src_height)
    src_floor = math.sin(0.5 * math.pi / src_height)
    dst_scale = (2.0 * math.pi / out_width) * (math.pi / out_height)
    dst_floor = math.sin(0.5 * math.pi / out_height)
    for i in range(texels.shape[0]):
        r = texels[i] // out_width
        c = texels[i] % out_width
        dst_cell = 0
        if metric and dst_kind == CUBE:
            dst_cell = texel_cell(dst_grid, dst_face, r, c)[0]
        weight = 0.0
        for s in range(i * per_texel, (i + 1) * per_texel):
            tap = taps[s]
            if tap == NO_DIRECTION:
                continue
            tx = fractions[s, 0] * step
            ty = fractions[s, 1] * step
            share = 1.0
            if metric:
                # the sample's share of the destination (a disk texel's rim
                # sample is its only one: the share cancels)
                q = s - i * per_texel
                if dst_kind == LATLONG:
                    # texel_solid_angle of a lat-long, from the sub-row's cosine
                    share = dst_scale * max(dst_latlong_rows[r * count + q // count, 1],
                                            dst_floor)
                else:
                    share = texel_solid_angle(dst_kind, c + (q % count + 0.5) * inv,
                                              r + (q // count + 0.5) * inv, out_height,
                                              out_width, dst_face, dst_origin, dst_cell)
            if tap < 0:
                # seams, cube edges, disks: through the seamless samplers
                i0, j0 = decode_general(tap, width)
                col = i0 + 0.5 + tx
                row = j0 + 0.5 + ty
                cell = 0
                if src_kind == CUBE:
                    cell = src_grid[int(row // src_face), int(col // src_face)]
                if metric:
                    weight += sample_bilinear_metric(src, src_kind, col, row, cell, src_basis,
                                                     src_origin, src_axis_cell, src_face, share,
                                                     out, r, c)
                else:
                    weight += sample_weighted(src, src_kind, col, row, cell, BILINEAR, src_basis,
                                              src_origin, src_axis_cell, src_face, 1.0, out,
                                              r, c)
                continue
            # four taps inside the image or cell: blended here
            i0 = tap % width
            j0 = tap // width
            w00 = (1.0 - tx) * (1.0 - ty)
            w01 = tx * (1.0 - ty)
            w10 = (1.0 - tx) * ty
            w11 = tx * ty
            if metric:
                # sample_bilinear_metric's weights, the taps' roots from the table
                col = i0 + 0.5 + tx
                row = j0 + 0.5 + ty
                if src_kind == CUBE:
                    cell = src_grid[j0 // src_face, i0 // src_face]
                    li = i0 - src_origin[cell, 1]
                    lj = j0 - src_origin[cell, 0]
                    q00 = tap_roots[lj, li]
                    q01 = tap_roots[lj, li + 1]
                    q10 = tap_roots[lj + 1, li]
                    q11 = tap_roots[lj + 1, li + 1]
                    # share / sqrt(texel_solid_angle of the source at the sample)
                    a = 2.0 * (col - src_origin[cell, 1]) / src_face - 1.0
                    b = 2.0 * (row - src_origin[cell, 0]) / src_face - 1.0
                    t = 1.0 + a * a + b * b
                    root = share * (0.5 * src_face) * math.sqrt(t * math.sqrt(t))
                else:
                    q00 = q01 = tap_roots[j0, 0]
                    q10 = q11 = tap_roots[j0 + 1, 0]
                    lat = math.pi * (0.5 - row / src_height)
                    root = share / math.sqrt(src_scale * max(math.cos(lat), src_floor))
                w00 *= q00 * root
                w01 *= q01 * root
                w10 *= q10 * root
                w11 *= q11 * root
                weight += w00 + w01 + w10 + w11
            else:
                weight += 1.0
            add_four_taps(src, i0, j0, w00, w01, w10, w11, out, r, c)
        finish_texel(out, r, c, weight, alpha_channel, fill)


@jit
def solid_angle_roots(source, roots):
    """Square roots of the solid angle at the texel centres a metric bilinear tap reads.

    Parameters
    ----------
    source : Layout
        A lat-long's or a cube layout's :class:`~envmap.kernels.layout.Layout`.
    roots : (H, 1) or (N, N) float64
        (H, 1) for a lat-long (row j: the root of
        :func:`~envmap.kernels.footprint.latlong_texel_solid_angle` at row
        j + 0.5), (N, N) for a cube (texel (j, i) of any face, which all have
        the same solid angles): the tap weights of
        :func:`envmap.kernels.filters.sample_bilinear_metric`.
    """
    if source.kind == LATLONG:
        for j in range(roots.shape[0]):
            roots[j, 0] = math.sqrt(latlong_texel_solid_angle(j + 0.5, source.height,
                                                              source.width))
        return
    for j in range(roots.shape[0]):
        for i in range(roots.shape[1]):
            roots[j, i] = math.sqrt(cube_texel_solid_angle(i + 0.5, j + 0.5, source.face_size))

"""The one-pass conversion kernel: destination texel -> direction -> source sample.

One generic loop serves every pair of layouts (DESIGN.md, "One conversion step"): for every
destination texel and supersample, the destination projection gives a
direction (:mod:`envmap.kernels.geometry`), the rotation takes it to the
source's frame, the source projection gives a point, and a filter
(:mod:`envmap.kernels.filters`, seamless through
:mod:`envmap.kernels.taps`) samples it, from a mip level
(:mod:`envmap.kernels.footprint`, :mod:`envmap.kernels.pyramid`) when the
output minifies.  :func:`sample_directions` looks the source up along given
directions instead.
"""

from __future__ import annotations

import math

import numpy as np

from .codes import ANGULAR, BILINEAR, CUBE, LATLONG, MIRRORBALL, NO_CELL
from .filters import (
    add_interior_bilinear,
    finish_texel,
    sample_bilinear_metric,
    sample_mip,
    sample_point,
    sample_weighted,
)
from .footprint import adaptive_count, texel_solid_angle
from .geometry import (
    FACE_EDGE_INSIDE,
    PI,
    TWO_PI,
    cube_face_direction,
    cube_face_uv,
    disk_rim_point,
    image_point,
    latlong_uv,
    texel_direction,
)
from .geometry import normalize as normalize_direction
from .jit import jit, jit_parallel, prange
from .taps import texel_cell


@jit_parallel
def resample(levels, offsets, dims, origins, source, out, target, src_from_dst, filter_code,
             supersample, adaptive, use_mip, lod_bias, alpha_channel, fill, row_start, row_stop,
             metric=False):
    """Fill ``out`` by sampling the source along every destination texel's direction.

    Parameters
    ----------
    levels : (M,) float32
        The source's pyramid levels, flattened and concatenated (just level 0,
        the source image of shape (Hs, Ws, C), when ``use_mip`` is False).
    offsets, dims, origins : (L,) int64, (L, 3) int64, (L, 6, 2) int64
        Start of each level in ``levels``; its (height, width, face size);
        its cube cell origins (zeros for other projections).
    source : Layout
        The source's :class:`~envmap.kernels.layout.Layout` (its projection
        code and cube tables; sizes and origins are taken from the pyramid).
    out : (Hd, Wd, C) float32
        Destination, zero-filled on entry.
    target : Layout
        The destination's :class:`~envmap.kernels.layout.Layout` (of Hd x Wd).
    src_from_dst : (3, 3) float64
        Rotation taking a destination direction to the source direction.
    filter_code : int
        :data:`~envmap.kernels.codes.NEAREST`, ``BILINEAR`` or ``BICUBIC``.
    supersample : int
        k: each destination texel averages a k x k grid of stratified samples;
        0 chooses k per texel from its footprint
        (:func:`~envmap.kernels.footprint.adaptive_count`).
    adaptive : (3,) float64
        (density, fewest, most) of adaptive supersampling.
    use_mip : bool
        Choose a pyramid level per sample from the ratio of the solid angle
        of the destination sample to that of the source texel (trilinear).
    lod_bias : float
        Added to the level of detail of minified samples (positive blurs,
        negative sharpens); it fades in over the first level, so samples that
        are not minified are unaffected.
    alpha_channel : int
        Index of the alpha channel, or ``NO_CHANNEL``.  Texels that see no
        direction get ``fill`` in every other channel and 0 in alpha.
    fill : float
        Value of texels wholly outside a disk and of empty cells of a cross.
    row_start, row_stop : int
        The band of destination rows to fill (the whole image: 0, Hd).
    metric : bool
        Weight by solid angle: each sample by the destination's solid angle
        at it (the texel mean is then an integral over the sphere, not over
        the image), and each bilinear tap by tent x the square root of its
        solid angle over the sample's
        (:func:`~envmap.kernels.filters.sample_bilinear_metric`).  Off: the
        samples are averaged with equal weights.

    Notes
    -----
    Disk texels whose centre is off the disk but which overlap it take the
    value at the rim point nearest their centre, so their share of the
    sphere keeps its energy.
    """
    height, width, channels = out.shape
    # the layouts' fields, passed on one by one: the helpers run once or more
    # per sample, and a call updates the reference count of every array it is
    # passed (kernels.taps)
    src_kind = source.kind
    src_basis = source.basis
    src_axis_cell = source.axis_cell
    dst_kind = target.kind
    dst_basis = target.basis
    dst_grid = target.grid
    dst_origin = target.origin
    dst_face = target.face_size
    # the pixel-centre rules: texel centres by default, which take the calls without them
    # (their constants fold away: the same values bit for bit, and no time)
    src_rule = (source.offset_x, source.shrink_x, source.offset_y, source.shrink_y)
    dst_rule = (target.offset_x, target.shrink_x, target.offset_y, target.shrink_y)
    src_ruled = src_rule != (0.5, 0.0, 0.5, 0.0)
    dst_ruled = dst_rule != (0.5, 0.0, 0.5, 0.0)
    dst_shift_x = 0.5 - target.offset_x
    dst_shift_y = 0.5 - target.offset_y
    dst_span_x = dst_face - target.shrink_x
    dst_span_y = dst_face - target.shrink_y
    src_height = dims[0, 0]
    src_width = dims[0, 1]
    src_face = dims[0, 2]
    level0 = levels[0:src_height * src_width * channels].reshape((src_height, src_width,
                                                                  channels))
    src_origin = origins[0]
    for r in prange(row_start, row_stop):
        for c in range(width):
            count = supersample
            if supersample == 0 and (src_ruled or dst_ruled):
                count = adaptive_count(src_kind, dst_kind, c + 0.5, r + 0.5, height, width,
                                       dst_basis, dst_grid, dst_origin, dst_face, src_from_dst,
                                       src_height, src_width, src_basis, src_origin,
                                       src_axis_cell, src_face, adaptive[0], int(adaptive[1]),
                                       int(adaptive[2]), dst_rule, src_rule)
            elif supersample == 0:
                count = adaptive_count(src_kind, dst_kind, c + 0.5, r + 0.5, height, width,
                                       dst_basis, dst_grid, dst_origin, dst_face, src_from_dst,
                                       src_height, src_width, src_basis, src_origin,
                                       src_axis_cell, src_face, adaptive[0], int(adaptive[1]),
                                       int(adaptive[2]))
            inv = 1.0 / count
            weight = 0.0
            # every sample of a texel lies in the texel's own cube cell: look it
            # up once (texel_direction would per sample)
            cell = 0
            cell_row = 0
            cell_column = 0
            if dst_kind == CUBE:
                cell, cell_row, cell_column = texel_cell(dst_grid, dst_face, r, c)
                if cell == NO_CELL:
                    for ch in range(channels):
                        out[r, c, ch] = 0.0 if ch == alpha_channel else fill
                    continue
            for sy in range(count + 1):
                if sy == count:
                    # no sample saw a direction: a disk texel overlapping the rim
                    # takes the rim value, anything else keeps weight 0
                    if weight > 0.0 or not (dst_kind == MIRRORBALL or dst_kind == ANGULAR):
                        break
                    col, row, touches = disk_rim_point(c + 0.5, r + 0.5, height, width)
                    if not touches:
                        break
                    count_x = 1
                else:
                    row = r + (sy + 0.5) * inv
                    count_x = count
                for sx in range(count_x):
                    if sy < count:
                        col = c + (sx + 0.5) * inv
                    if dst_kind == CUBE and dst_ruled:
                        x, y, z, ok = cube_face_direction(
                            cell, (col - cell_column * dst_face - dst_shift_x) / dst_span_x,
                            (row - cell_row * dst_face - dst_shift_y) / dst_span_y, dst_basis)
                    elif dst_kind == CUBE:
                        x, y, z, ok = cube_face_direction(
                            cell, (col - cell_column * dst_face) / dst_face,
                            (row - cell_row * dst_face) / dst_face, dst_basis)
                    else:
                        if dst_ruled:
                            x, y, z, ok = texel_direction(dst_kind, col, row, height, width,
                                                          dst_basis, dst_grid, dst_face,
                                                          dst_rule[0], dst_rule[1],
                                                          dst_rule[2], dst_rule[3])
                        else:
                            x, y, z, ok = texel_direction(dst_kind, col, row, height, width,
                                                          dst_basis, dst_grid, dst_face)
                        if not ok:
                            continue
                    tx = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
                    ty = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
                    tz = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
                    if src_ruled:
                        scol, srow, k = image_point(src_kind, tx, ty, tz, src_height,
                                                    src_width, src_basis, src_origin,
                                                    src_axis_cell, src_face, src_rule[0],
                                                    src_rule[1], src_rule[2], src_rule[3])
                    else:
                        scol, srow, k = image_point(src_kind, tx, ty, tz, src_height,
                                                    src_width, src_basis, src_origin,
                                                    src_axis_cell, src_face)
                    share = 1.0
                    dst_omega = 0.0
                    if metric or use_mip:
                        dst_omega = texel_solid_angle(dst_kind, col, row, height, width,
                                                      dst_face, dst_origin, cell)
                    if metric:
                        share = dst_omega
                    lod = 0.0
                    if use_mip:
                        reach = dst_omega * inv * inv
                        grain = texel_solid_angle(src_kind, scol, srow, src_height, src_width,
                                                  src_face, src_origin, k)
                        if src_kind == LATLONG and dst_kind != LATLONG:
                            # the level follows the rows' height, not the texels'
                            # area: near a pole a texel is 1 / cos(lat) times
                            # narrower than tall, and a level picked by area
                            # blurred latitudes and moved them to the equator
                            # (the pyramid's rows integrate longitude alike:
                            # envmap.sampling.mipmap.latlong_isotropic); a
                            # lat-long target's texels are as narrow as the
                            # source's, and keep the level picked by area
                            grain = (TWO_PI / src_width) * (PI / src_height)
                        lod = 0.5 * math.log2(max(reach / grain, 1e-30))
                        # the bias fades in over the first level of minification,
                        # so magnification and 1:1 conversions stay sharp
                        lod += lod_bias * min(max(lod, 0.0), 1.0)
                    if (lod <= 0.0 and filter_code == BILINEAR and not metric
                            and add_interior_bilinear(level0, src_kind, scol, srow, k,
                                                      src_origin, src_face, share, out, r, c)):
                        # the common case without the dispatch: four taps inside the
                        # image or the cube cell, blended as sample_mip / sample_bilinear
                        # would at level 0 (measured: a balanced lat-long 2048 -> 512²
                        # faces went from 1066 to 790 ns a texel on one thread)
                        weight += share
                    elif use_mip and not (metric and filter_code == BILINEAR and lod <= 0.0):
                        weight += sample_mip(levels, offsets, dims, origins, src_kind, scol,
                                             srow, k, lod, filter_code, src_basis,
                                             src_axis_cell, out, r, c, share, metric)
                    elif metric and filter_code == BILINEAR:
                        weight += sample_bilinear_metric(level0, src_kind, scol, srow, k,
                                                         src_basis, src_origin, src_axis_cell,
                                                         src_face, share, out, r, c)
                    else:
                        weight += sample_weighted(level0, src_kind, scol, srow, k, filter_code,
                                                  src_basis, src_origin, src_axis_cell,
                                                  src_face, share, out, r, c)
            finish_texel(out, r, c, weight, alpha_channel, fill)


@jit
def sample_direction(src, kind, basis, origin, axis_cell, face_size, x, y, z, filter_code,
                     out, r, c):
    """Add the filtered value seen along the unit direction (x, y, z) to out[r, c].

    For use inside other kernels (the renderer): the caller zero-fills
    out[r, c] and divides by the returned weight.

    Parameters
    ----------
    src : (H, W, C) float32
        The environment image.
    kind, basis, origin, axis_cell, face_size
        Its projection code and cube tables (a
        :class:`~envmap.kernels.layout.Layout`'s fields: this runs per sample).
    x, y, z : float
        A unit direction.
    filter_code : int
    out : (N, M, C) float32
        Accumulator; ``out[r, c]`` is added to.
    r, c : int
    """
    col, row, k = image_point(kind, x, y, z, src.shape[0], src.shape[1], basis, origin,
                              axis_cell, face_size)
    return sample_point(src, kind, col, row, k, filter_code, basis, origin, axis_cell,
                        face_size, out, r, c)


@jit
def interior_bilinear(kind, height, width, basis, origin, axis_cell, face_size, x, y, z):
    """Where a bilinear lookup along the unit direction (x, y, z) reads, if its taps are plain.

    For a lat-long or a cube layout: ``(True, i, j, tx, ty)`` when the four
    taps (i, j) .. (i + 1, j + 1) with weights from (tx, ty) lie inside the
    image or one cube cell, so that no seamless rule applies; ``(False, ...)``
    elsewhere (seams, poles, cube edges, disk layouts).
    """
    if kind == LATLONG:
        u, v = latlong_uv(x, y, z)
        fx = u * width - 0.5
        fy = v * height - 0.5
        low_col, high_col, low_row, high_row = 0, width - 1, 0, height - 1
    elif kind == CUBE:
        k, u, v = cube_face_uv(x, y, z, basis, axis_cell)
        low_col = origin[k, 1]
        low_row = origin[k, 0]
        fx = low_col + min(u, FACE_EDGE_INSIDE) * face_size - 0.5
        fy = low_row + min(v, FACE_EDGE_INSIDE) * face_size - 0.5
        high_col = low_col + face_size - 1
        high_row = low_row + face_size - 1
    else:
        return False, 0, 0, 0.0, 0.0
    ti = int(math.floor(fx))
    tj = int(math.floor(fy))
    inside = low_col <= ti < high_col and low_row <= tj < high_row
    return inside, ti, tj, fx - ti, fy - tj


@jit_parallel
def sample_directions(src, layout, dirs, filter_code, out):
    """Fill ``out`` with the environment seen along each of ``dirs``.

    Parameters
    ----------
    src : (H, W, C) float32
        The environment image.
    layout : Layout
        Its :class:`~envmap.kernels.layout.Layout`.
    dirs : (N, 3) float64
        Directions; they are normalised, and zero or non-finite ones give 0.
    filter_code : int
    out : (N, 1, C) float32
        Zero-filled on entry.
    """
    kind = layout.kind
    basis = layout.basis
    origin = layout.origin
    axis_cell = layout.axis_cell
    face_size = layout.face_size
    height = src.shape[0]
    width = src.shape[1]
    channels = src.shape[2]
    direct = filter_code == BILINEAR and (kind == LATLONG or kind == CUBE)
    for n in prange(dirs.shape[0]):
        x, y, z, ok = normalize_direction(dirs[n, 0], dirs[n, 1], dirs[n, 2])
        if not ok:
            continue
        if direct:
            # the commonest lookups, bilinear in a lat-long or a cube, read their four taps
            # here when none needs the seamless rules (seam, poles, cube edges): the generic
            # chain of helpers passes arrays down four levels, which costs more than the
            # lookup itself
            inside, ti, tj, tx, ty = interior_bilinear(kind, height, width, basis, origin,
                                                       axis_cell, face_size, x, y, z)
            if inside:
                w00 = (1.0 - tx) * (1.0 - ty)
                w01 = tx * (1.0 - ty)
                w10 = (1.0 - tx) * ty
                w11 = tx * ty
                for ch in range(channels):
                    out[n, 0, ch] = (w00 * src[tj, ti, ch] + w01 * src[tj, ti + 1, ch]
                                     + w10 * src[tj + 1, ti, ch] + w11 * src[tj + 1, ti + 1, ch])
                continue
        # indices as np.int64: numba would compile the helper chain again for the loop's
        # uint64 index and for a literal 0
        weight = sample_direction(src, kind, basis, origin, axis_cell, face_size, x, y, z,
                                  filter_code, out, np.int64(n), np.int64(0))
        for ch in range(out.shape[2]):
            out[n, 0, ch] /= weight

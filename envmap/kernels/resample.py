"""The conversion kernel: destination texel -> direction -> source sample.

One generic loop serves every pair of layouts (SPEC §3).  Pixels are filtered
linearly in every channel, so colour must be stored with associated
(premultiplied) alpha, which is how envmap holds images in memory.

Source taps outside the image or outside the source's cell are made seamless:

* lat-long: columns wrap; a row past a pole continues on the opposite
  meridian (row -1 is row 0 shifted by half the width);
* cube cells: a tap past a face edge is the texel of the neighbouring face
  that the tap's direction (on the extended face plane) lands in;
* mirror ball and angular map: taps whose centre lies off the disk are
  dropped and the remaining weights renormalised.
"""

from __future__ import annotations

import math

from .footprint import texel_solid_angle
from .geometry import cube_face_direction, cube_face_uv, image_point, texel_direction
from .geometry import normalize as normalize_direction
from .jit import jit, jit_parallel, prange


@jit
def resolve_tap(kind, i, j, height, width, k, cell_basis, cell_origin, axis_cell, face_size):
    """Stored texel (row, column, valid) for the integer tap (i, j).

    ``k`` is the cube cell the sample point lies in (ignored for other kinds).
    """
    if kind == 0:
        if j < 0:
            j = -1 - j
            i += width // 2
        elif j >= height:
            j = 2 * height - 1 - j
            i += width // 2
        j = min(max(j, 0), height - 1)
        return j, i % width, True
    if kind == 1 or kind == 2:
        if i < 0 or j < 0 or i >= width or j >= height:
            return 0, 0, False
        p = 2.0 * (i + 0.5) / width - 1.0
        q = 1.0 - 2.0 * (j + 0.5) / height
        return j, i, p * p + q * q <= 1.0
    li = i - cell_origin[k, 1]
    lj = j - cell_origin[k, 0]
    if 0 <= li < face_size and 0 <= lj < face_size:
        return j, i, True
    x, y, z, _ = cube_face_direction(k, (li + 0.5) / face_size, (lj + 0.5) / face_size, cell_basis)
    k2, u2, v2 = cube_face_uv(x, y, z, cell_basis, axis_cell)
    ii = min(max(int(math.floor(u2 * face_size)), 0), face_size - 1)
    jj = min(max(int(math.floor(v2 * face_size)), 0), face_size - 1)
    return cell_origin[k2, 0] + jj, cell_origin[k2, 1] + ii, True


@jit
def past_cube_corner(kind, i, j, k, cell_origin, face_size):
    """True for a tap of cube cell k that lies past both of its edges at a corner.

    Three faces meet at a cube corner, so a bilinear footprint there has three
    texels, not four: the fourth tap would read a texel that one of the other
    two already covers (whichever face wins the tie of the extended plane's
    direction): corner texels of 64-texel faces passed on between -1.3 and
    +1.8 % of their flux.  The bilinear samplers skip it and renormalise over
    the three.
    """
    if kind != 3:
        return False
    li = i - cell_origin[k, 1]
    lj = j - cell_origin[k, 0]
    return (li < 0 or li >= face_size) and (lj < 0 or lj >= face_size)


@jit
def texel_cell(grid, face_size, r, c):
    """(cell, grid row, grid column) of cube-layout texel (r, c); cell -1 where empty.

    Every point of the texel, supersamples included, lies in that cell.
    """
    cell_row = r // face_size
    cell_column = c // face_size
    return grid[cell_row, cell_column], cell_row, cell_column


@jit
def finish_texel(out, r, c, weight, alpha_channel, fill):
    """Divide out[r, c] by the weight it gathered, or fill it if it gathered none."""
    if weight > 0.0:
        scale = 1.0 / weight
        for ch in range(out.shape[2]):
            out[r, c, ch] *= scale
    else:
        for ch in range(out.shape[2]):
            out[r, c, ch] = 0.0 if ch == alpha_channel else fill


@jit
def add_tap(src, row, col, weight, out, r, c):
    """out[r, c, :] += weight * src[row, col, :]."""
    for ch in range(src.shape[2]):
        out[r, c, ch] += weight * src[row, col, ch]


@jit
def disk_fallback(col, row, height, width):
    """Nearest texel whose centre is inside the disk, for a point near the rim."""
    p = 2.0 * col / width - 1.0
    q = 1.0 - 2.0 * row / height
    radius = math.hypot(p, q)
    limit = 1.0 - 1.5 / min(height, width)
    if radius > limit:
        p *= limit / radius
        q *= limit / radius
    i = min(max(int(math.floor(0.5 * (p + 1.0) * width)), 0), width - 1)
    j = min(max(int(math.floor(0.5 * (1.0 - q) * height)), 0), height - 1)
    return j, i


@jit
def sample_cell(col, row):
    """(i0, j0, tx, ty): the top-left tap of a sample at texel coordinates (col, row)
    (texel centres at +0.5) and the sample's fraction past it, in [0, 1)."""
    fx = col - 0.5
    fy = row - 0.5
    i0 = int(math.floor(fx))
    j0 = int(math.floor(fy))
    return i0, j0, fx - i0, fy - j0


@jit
def catmull_rom(t):
    """Catmull-Rom weights of the taps at -1, 0, 1, 2 for a fraction t in [0, 1)."""
    t2 = t * t
    t3 = t2 * t
    return (0.5 * (-t3 + 2.0 * t2 - t), 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t), 0.5 * (t3 - t2))


@jit
def inside_image_or_cell(kind, i0, j0, height, width, k, cell_origin, face_size):
    """Whether the 2 x 2 taps from (i0, j0) lie inside a lat-long image or cube cell ``k``.

    Such taps need none of the seamless tap rules (False for disks).
    """
    if kind == 0:
        return 0 <= i0 and i0 < width - 1 and 0 <= j0 and j0 < height - 1
    if kind == 3:
        low_i = cell_origin[k, 1]
        low_j = cell_origin[k, 0]
        return (low_i <= i0 and i0 < low_i + face_size - 1
                and low_j <= j0 and j0 < low_j + face_size - 1)
    return False


@jit
def add_four_taps(src, i0, j0, w00, w01, w10, w11, out, r, c):
    """out[r, c, :] += the 2 x 2 taps from (i0, j0) with weights w00 (top left) to w11."""
    for ch in range(src.shape[2]):
        out[r, c, ch] += (w00 * src[j0, i0, ch] + w01 * src[j0, i0 + 1, ch]
                          + w10 * src[j0 + 1, i0, ch] + w11 * src[j0 + 1, i0 + 1, ch])


@jit
def add_interior_bilinear(src, kind, col, row, k, cell_origin, face_size, scale, out, r, c):
    """Add scale x the bilinear sample at (col, row) to out[r, c] if its taps need no rules.

    True when all four taps lie inside the lat-long image or inside cube
    cell ``k`` (then read directly; :func:`sample_bilinear` starts with it);
    False, leaving ``out`` alone, anywhere else (seams, poles, cube edges,
    disks), where the seamless tap rules apply.
    """
    i0, j0, tx, ty = sample_cell(col, row)
    if not inside_image_or_cell(kind, i0, j0, src.shape[0], src.shape[1], k, cell_origin,
                                face_size):
        return False
    add_four_taps(src, i0, j0, scale * (1.0 - tx) * (1.0 - ty), scale * tx * (1.0 - ty),
                  scale * (1.0 - tx) * ty, scale * tx * ty, out, r, c)
    return True


@jit
def sample_bilinear(src, kind, col, row, k, cell_basis, cell_origin, axis_cell, face_size,
                    scale, out, r, c):
    """Add scale x the bilinear sample at (col, row) to out[r, c]; return the weight added."""
    height = src.shape[0]
    width = src.shape[1]
    # all four taps inside the image (lat-long) or the cell (cube): read them
    # directly, without the seamless tap rules
    if add_interior_bilinear(src, kind, col, row, k, cell_origin, face_size, scale, out, r, c):
        return scale
    i0, j0, tx, ty = sample_cell(col, row)
    total = 0.0
    for dj in range(2):
        wy = ty if dj == 1 else 1.0 - ty
        for di in range(2):
            wx = tx if di == 1 else 1.0 - tx
            w = wx * wy
            if w == 0.0 or past_cube_corner(kind, i0 + di, j0 + dj, k, cell_origin, face_size):
                continue
            tr, tc, ok = resolve_tap(kind, i0 + di, j0 + dj, height, width, k, cell_basis,
                                     cell_origin, axis_cell, face_size)
            if ok:
                add_tap(src, tr, tc, scale * w, out, r, c)
                total += w
    if total == 0.0:
        tr, tc = disk_fallback(col, row, height, width)
        add_tap(src, tr, tc, scale, out, r, c)
        total = 1.0
    return scale * total


@jit
def sample_bicubic(src, kind, col, row, k, cell_basis, cell_origin, axis_cell, face_size,
                   scale, out, r, c):
    """Add scale x the clamped Catmull-Rom sample at (col, row) to out[r, c].

    The result of each channel is clamped to the range of the 2 x 2 nearest
    taps, so it never rings or turns negative around HDR highlights (a
    non-finite result, from a NaN or Inf tap, is left as it is).  Where a tap
    falls off a disk, the sample is bilinear instead.  Returns the weight.
    """
    height = src.shape[0]
    width = src.shape[1]
    i0, j0, tx, ty = sample_cell(col, row)
    wx0, wx1, wx2, wx3 = catmull_rom(tx)
    wy0, wy1, wy2, wy3 = catmull_rom(ty)
    if kind == 1 or kind == 2:
        for dj in range(-1, 3):
            for di in range(-1, 3):
                _, _, ok = resolve_tap(kind, i0 + di, j0 + dj, height, width, k, cell_basis,
                                       cell_origin, axis_cell, face_size)
                if not ok:
                    return sample_bilinear(src, kind, col, row, k, cell_basis, cell_origin,
                                           axis_cell, face_size, scale, out, r, c)
    for ch in range(src.shape[2]):
        value = 0.0
        low = math.inf
        high = -math.inf
        for dj in range(-1, 3):
            wy = wy0 if dj == -1 else (wy1 if dj == 0 else (wy2 if dj == 1 else wy3))
            for di in range(-1, 3):
                wx = wx0 if di == -1 else (wx1 if di == 0 else (wx2 if di == 1 else wx3))
                tr, tc, _ = resolve_tap(kind, i0 + di, j0 + dj, height, width, k, cell_basis,
                                        cell_origin, axis_cell, face_size)
                tap = src[tr, tc, ch]
                value += wx * wy * tap
                if (di == 0 or di == 1) and (dj == 0 or dj == 1):
                    low = min(low, tap)
                    high = max(high, tap)
        # a NaN or Inf among the taps is passed on, not clamped away: the NaN
        # policy sees what a conversion read in its output
        clamped = min(max(value, low), high) if math.isfinite(value) else value
        out[r, c, ch] += scale * clamped
    return scale


@jit
def sample_bilinear_metric(src, kind, col, row, k, cell_basis, cell_origin, axis_cell, face_size,
                           scale, out, r, c):
    """Add a bilinear sample at (col, row) whose taps are weighted by tent x sqrt(solid angle).

    Tap (i, j) gets ``scale x tent x sqrt(Omega(i, j) / Omega(col, row))``,
    with Omega the solid angle of a texel-sized patch
    (:func:`envmap.kernels.footprint.texel_solid_angle`) at the tap's centre
    (its position past an edge on the sampled face's extended plane, or past a
    lat-long pole, which has the solid angle of the row it resolves to) and
    at the sample.  The weights are not renormalised here: the caller divides
    by the total weight of the texel.  A plain tent passes a source texel's
    flux on centred ``(1/6) grad ln Omega`` texel away from the texel's centre,
    towards its larger neighbours, and the full ratio ``Omega(i, j) /
    Omega(col, row)`` centres it on the texel; the square root takes half the
    shift away, as much as keeps both the drift of round trips and the flux
    near cube edges, where the solid angle has a kink, within their bounds
    (docs/accuracy.md, "Drift over round trips").  Returns the weight added.
    """
    height = src.shape[0]
    width = src.shape[1]
    i0, j0, tx, ty = sample_cell(col, row)
    root = scale / math.sqrt(max(texel_solid_angle(kind, col, row, height, width, face_size,
                                                   cell_origin, k), 1e-300))
    if inside_image_or_cell(kind, i0, j0, height, width, k, cell_origin, face_size):
        # the common case, without the tap rules: the same weights, blended at once
        if kind == 0:
            q00 = q01 = math.sqrt(texel_solid_angle(0, col, j0 + 0.5, height, width, face_size,
                                                    cell_origin, k))
            q10 = q11 = math.sqrt(texel_solid_angle(0, col, j0 + 1.5, height, width, face_size,
                                                    cell_origin, k))
        else:
            q00 = math.sqrt(texel_solid_angle(3, i0 + 0.5, j0 + 0.5, height, width, face_size,
                                              cell_origin, k))
            q01 = math.sqrt(texel_solid_angle(3, i0 + 1.5, j0 + 0.5, height, width, face_size,
                                              cell_origin, k))
            q10 = math.sqrt(texel_solid_angle(3, i0 + 0.5, j0 + 1.5, height, width, face_size,
                                              cell_origin, k))
            q11 = math.sqrt(texel_solid_angle(3, i0 + 1.5, j0 + 1.5, height, width, face_size,
                                              cell_origin, k))
        w00 = (1.0 - tx) * (1.0 - ty) * q00 * root
        w01 = tx * (1.0 - ty) * q01 * root
        w10 = (1.0 - tx) * ty * q10 * root
        w11 = tx * ty * q11 * root
        add_four_taps(src, i0, j0, w00, w01, w10, w11, out, r, c)
        return w00 + w01 + w10 + w11
    total = 0.0
    for dj in range(2):
        wy = ty if dj == 1 else 1.0 - ty
        # on a lat-long the solid angle depends on the row alone
        row_root = 0.0
        if kind == 0:
            row_root = math.sqrt(texel_solid_angle(0, col, j0 + dj + 0.5, height, width,
                                                   face_size, cell_origin, k))
        for di in range(2):
            wx = tx if di == 1 else 1.0 - tx
            w = wx * wy
            if w == 0.0 or past_cube_corner(kind, i0 + di, j0 + dj, k, cell_origin, face_size):
                continue
            tr, tc, ok = resolve_tap(kind, i0 + di, j0 + dj, height, width, k, cell_basis,
                                     cell_origin, axis_cell, face_size)
            if not ok:
                continue
            tap_root = row_root
            if kind != 0:
                tap_root = math.sqrt(texel_solid_angle(kind, i0 + di + 0.5, j0 + dj + 0.5,
                                                       height, width, face_size, cell_origin, k))
            w *= tap_root * root
            add_tap(src, tr, tc, w, out, r, c)
            total += w
    if total == 0.0:
        tr, tc = disk_fallback(col, row, height, width)
        add_tap(src, tr, tc, scale, out, r, c)
        total = scale
    return total


@jit
def sample_weighted(src, kind, col, row, k, filter_code, cell_basis, cell_origin, axis_cell,
                    face_size, scale, out, r, c):
    """Add scale x one filtered sample at continuous source texel coordinates to out[r, c].

    ``filter_code``: 0 nearest, 1 bilinear, 2 bicubic.  Returns the weight
    added (scale, or less where disk taps were dropped).
    """
    if filter_code == 1:
        return sample_bilinear(src, kind, col, row, k, cell_basis, cell_origin, axis_cell,
                               face_size, scale, out, r, c)
    if filter_code == 2:
        return sample_bicubic(src, kind, col, row, k, cell_basis, cell_origin, axis_cell,
                              face_size, scale, out, r, c)
    i = int(math.floor(col))
    j = int(math.floor(row))
    if kind == 3:
        i = min(max(i, cell_origin[k, 1]), cell_origin[k, 1] + face_size - 1)
        j = min(max(j, cell_origin[k, 0]), cell_origin[k, 0] + face_size - 1)
    tr, tc, ok = resolve_tap(kind, i, j, src.shape[0], src.shape[1], k, cell_basis,
                             cell_origin, axis_cell, face_size)
    if not ok:
        tr, tc = disk_fallback(col, row, src.shape[0], src.shape[1])
    add_tap(src, tr, tc, scale, out, r, c)
    return scale


@jit
def sample_point(src, kind, col, row, k, filter_code, cell_basis, cell_origin, axis_cell,
                 face_size, out, r, c):
    """Add one filtered sample at continuous source texel coordinates to out[r, c].

    Returns the total weight added (1 unless disk taps were dropped).
    """
    return sample_weighted(src, kind, col, row, k, filter_code, cell_basis, cell_origin,
                           axis_cell, face_size, 1.0, out, r, c)


@jit
def sample_mip(levels, offsets, dims, origins, kind, col, row, k, lod, filter_code, cell_basis,
               axis_cell, out, r, c, scale=1.0, metric=False):
    """Add scale x a trilinear blend of two pyramid levels at level-0 coordinates to out[r, c].

    ``levels`` is every level's pixels, flattened one after another;
    ``offsets`` (L,), ``dims`` (L, 3) = (height, width, face size) and
    ``origins`` (L, 6, 2) describe each level.  ``lod`` is the fractional level.
    ``metric`` weights bilinear taps by the square root of their solid angle
    over the sample's (:func:`sample_bilinear_metric`).  Returns the weight
    added.
    """
    count = offsets.shape[0]
    channels = out.shape[2]
    lod = min(max(lod, 0.0), count - 1.0)
    base = int(math.floor(lod))
    frac = lod - base
    total = 0.0
    for step in range(2):
        level = base + step
        weight = frac if step == 1 else 1.0 - frac
        if weight <= 0.0 or level >= count:
            continue
        height = dims[level, 0]
        width = dims[level, 1]
        start = offsets[level]
        src = levels[start:start + height * width * channels].reshape((height, width, channels))
        ratio = width / dims[0, 1]
        if metric and filter_code == 1:
            total += sample_bilinear_metric(src, kind, col * ratio, row * ratio, k, cell_basis,
                                            origins[level], axis_cell, dims[level, 2],
                                            scale * weight, out, r, c)
        else:
            total += sample_weighted(src, kind, col * ratio, row * ratio, k, filter_code,
                                     cell_basis, origins[level], axis_cell, dims[level, 2],
                                     scale * weight, out, r, c)
    return total


@jit
def disk_rim_point(col, row, height, width):
    """For a disk texel whose centre is off the disk: the rim point nearest its centre.

    Returns (col, row, touches): ``touches`` is False when the texel lies
    wholly outside the disk.
    """
    p = 2.0 * col / width - 1.0
    q = 1.0 - 2.0 * row / height
    half_p = 1.0 / width
    half_q = 1.0 / height
    near_p = min(max(0.0, p - half_p), p + half_p)
    near_q = min(max(0.0, q - half_q), q + half_q)
    if near_p * near_p + near_q * near_q >= 1.0:
        return col, row, False
    radius = math.hypot(p, q)
    return 0.5 * (p / radius + 1.0) * width, 0.5 * (1.0 - q / radius) * height, True


@jit
def adaptive_count(src_kind, dst_kind, col, row, height, width, dst_basis, dst_grid,
                   dst_origin, dst_face, src_from_dst, src_height, src_width, src_basis,
                   src_origin, src_axis_cell, src_face, density, fewest, most):
    """Samples per axis for a destination texel, from its footprint on the source.

    ``k = ceil(density sqrt(Omega_dst / Omega_src))`` at the texel centre,
    within [fewest, most]: ``density`` samples per source texel and axis, so
    that every source texel under the footprint is sampled and the texel's
    mean (hence the flux) is integrated.  Where ``most`` is not enough, the
    mip level of each sample makes up the rest.
    """
    x, y, z, ok = texel_direction(dst_kind, col, row, height, width, dst_basis, dst_grid,
                                  dst_face)
    if not ok:
        return fewest
    tx = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
    ty = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
    tz = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
    scol, srow, k = image_point(src_kind, tx, ty, tz, src_height, src_width, src_basis,
                                src_origin, src_axis_cell, src_face)
    kd = 0
    if dst_kind == 3:
        kd = dst_grid[int(math.floor(row / dst_face)), int(math.floor(col / dst_face))]
    ratio = (texel_solid_angle(dst_kind, col, row, height, width, dst_face, dst_origin, kd)
             / texel_solid_angle(src_kind, scol, srow, src_height, src_width, src_face,
                                 src_origin, k))
    count = int(math.ceil(density * math.sqrt(ratio) - 1e-9))
    return min(max(count, fewest), most)


@jit_parallel
def resample(levels, offsets, dims, origins, src_kind, src_basis, src_axis_cell,
             out, dst_kind, dst_basis, dst_grid, dst_origin, dst_face,
             src_from_dst, filter_code, supersample, adaptive, use_mip, lod_bias,
             alpha_channel, fill, row_start, row_stop, metric=False):
    """Fill ``out`` by sampling the source along every destination texel's direction.

    Parameters
    ----------
    levels : (M,) float32
        The source's pyramid levels, flattened and concatenated (just level 0,
        the source image of shape (Hs, Ws, C), when ``use_mip`` is False).
    offsets, dims, origins : (L,) int64, (L, 3) int64, (L, 6, 2) int64
        Start of each level in ``levels``; its (height, width, face size);
        its cube cell origins (zeros for other projections).
    src_kind : int
        Projection code of the source (see ``envmap.conventions``).
    src_basis, src_axis_cell : (6, 3, 3) float64, (6,) int64
        The source's cube cell axes and the cell of each axis.
    out : (Hd, Wd, C) float32
        Destination, zero-filled on entry.
    dst_kind : int
        Projection code of the destination.
    dst_basis, dst_grid, dst_origin : (6, 3, 3) float64, (GR, GC) int64, (6, 2) int64
        The destination's cube cells, grid of cell indices (-1 = empty), origins.
    dst_face : int
        Destination face edge in texels (0 unless a cube layout).
    src_from_dst : (3, 3) float64
        Rotation taking a destination direction to the source direction.
    filter_code : int
        0 nearest, 1 bilinear, 2 bicubic.
    supersample : int
        k: each destination texel averages a k x k grid of stratified samples;
        0 chooses k per texel from its footprint (:func:`adaptive_count`).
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
        Index of the alpha channel, or -1.  Texels that see no direction get
        ``fill`` in every other channel and 0 in alpha.
    fill : float
        Value of texels wholly outside a disk and of empty cells of a cross.
    row_start, row_stop : int
        The band of destination rows to fill (the whole image: 0, Hd).
    metric : bool
        Weight by solid angle: each sample by the destination's solid angle
        at it (the texel mean is then an integral over the sphere, not over
        the image), and each bilinear tap by tent x the square root of its
        solid angle over the sample's (:func:`sample_bilinear_metric`).  Off:
        the samples are averaged with equal weights.

    Disk texels whose centre is off the disk but which overlap it take the
    value at the rim point nearest their centre, so their share of the
    sphere keeps its energy.
    """
    height, width, channels = out.shape
    src_height = dims[0, 0]
    src_width = dims[0, 1]
    src_face = dims[0, 2]
    level0 = levels[0:src_height * src_width * channels].reshape((src_height, src_width,
                                                                  channels))
    src_origin = origins[0]
    for r in prange(row_start, row_stop):
        for c in range(width):
            count = supersample
            if supersample == 0:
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
            if dst_kind == 3:
                cell, cell_row, cell_column = texel_cell(dst_grid, dst_face, r, c)
                if cell < 0:
                    for ch in range(channels):
                        out[r, c, ch] = 0.0 if ch == alpha_channel else fill
                    continue
            for sy in range(count + 1):
                if sy == count:
                    # no sample saw a direction: a disk texel overlapping the rim
                    # takes the rim value, anything else keeps weight 0
                    if weight > 0.0 or not (dst_kind == 1 or dst_kind == 2):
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
                    if dst_kind == 3:
                        x, y, z, ok = cube_face_direction(
                            cell, (col - cell_column * dst_face) / dst_face,
                            (row - cell_row * dst_face) / dst_face, dst_basis)
                    else:
                        x, y, z, ok = texel_direction(dst_kind, col, row, height, width,
                                                      dst_basis, dst_grid, dst_face)
                        if not ok:
                            continue
                    tx = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
                    ty = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
                    tz = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
                    scol, srow, k = image_point(src_kind, tx, ty, tz, src_height, src_width,
                                                src_basis, src_origin, src_axis_cell, src_face)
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
                        lod = 0.5 * math.log2(max(reach / grain, 1e-30))
                        # the bias fades in over the first level of minification,
                        # so magnification and 1:1 conversions stay sharp
                        lod += lod_bias * min(max(lod, 0.0), 1.0)
                    if (lod <= 0.0 and filter_code == 1 and not metric
                            and add_interior_bilinear(level0, src_kind, scol, srow, k,
                                                      src_origin, src_face, share, out, r, c)):
                        # the common case without the dispatch: four taps inside the
                        # image or the cube cell, blended as sample_mip / sample_bilinear
                        # would at level 0 (measured: a balanced lat-long 2048 -> 512²
                        # faces went from 1066 to 790 ns a texel on one thread)
                        weight += share
                    elif use_mip and not (metric and filter_code == 1 and lod <= 0.0):
                        weight += sample_mip(levels, offsets, dims, origins, src_kind, scol,
                                             srow, k, lod, filter_code, src_basis,
                                             src_axis_cell, out, r, c, share, metric)
                    elif metric and filter_code == 1:
                        weight += sample_bilinear_metric(level0, src_kind, scol, srow, k,
                                                         src_basis, src_origin, src_axis_cell,
                                                         src_face, share, out, r, c)
                    else:
                        weight += sample_weighted(level0, src_kind, scol, srow, k, filter_code,
                                                  src_basis, src_origin, src_axis_cell,
                                                  src_face, share, out, r, c)
            finish_texel(out, r, c, weight, alpha_channel, fill)


@jit_parallel
def downsample(src, weights, out, out_weights):
    """One pyramid step: each output texel is the weighted mean of a 2 x 2 block.

    Parameters
    ----------
    src : (H, W, C) float32
    weights : (H, W) float64
        Solid angle of each texel times its validity (0 off a disk or in an
        empty cross cell), so that flux is kept and invalid texels never leak.
    out : (H / 2, W / 2, C) float32
    out_weights : (H / 2, W / 2) float64
        Sum of the block's weights.
    """
    height, width, channels = out.shape
    for r in prange(height):
        for c in range(width):
            total = 0.0
            for dj in range(2):
                for di in range(2):
                    total += weights[2 * r + dj, 2 * c + di]
            out_weights[r, c] = total
            for ch in range(channels):
                value = 0.0
                if total > 0.0:
                    for dj in range(2):
                        for di in range(2):
                            w = weights[2 * r + dj, 2 * c + di]
                            if w > 0.0:
                                value += w * src[2 * r + dj, 2 * c + di, ch]
                    value /= total
                out[r, c, ch] = value


@jit_parallel
def directions_of_texels(kind, height, width, cell_basis, cell_grid, face_size, dirs, valid):
    """Fill dirs (H, W, 3) float32 and valid (H, W) bool with texel-centre directions."""
    for r in prange(height):
        for c in range(width):
            x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, cell_basis,
                                          cell_grid, face_size)
            dirs[r, c, 0] = x
            dirs[r, c, 1] = y
            dirs[r, c, 2] = z
            valid[r, c] = ok


@jit_parallel
def points_of_directions(kind, dirs, height, width, cell_basis, cell_origin, axis_cell,
                         face_size, points, valid):
    """Fill points (N, 2) float64 with (column, row) of each of dirs (N, 3).

    Directions are normalised first; zero or non-finite ones are invalid.
    """
    for n in prange(dirs.shape[0]):
        x, y, z, ok = normalize_direction(dirs[n, 0], dirs[n, 1], dirs[n, 2])
        if not ok:
            points[n, 0] = math.nan
            points[n, 1] = math.nan
            valid[n] = False
            continue
        col, row, _ = image_point(kind, x, y, z, height, width, cell_basis, cell_origin,
                                  axis_cell, face_size)
        points[n, 0] = col
        points[n, 1] = row
        valid[n] = True


@jit_parallel
def directions_of_points(kind, points, height, width, cell_basis, cell_grid, face_size,
                         dirs, valid):
    """Fill dirs (N, 3) float64 with the direction at each (column, row) of points (N, 2)."""
    for n in prange(points.shape[0]):
        x, y, z, ok = texel_direction(kind, points[n, 0], points[n, 1], height, width,
                                      cell_basis, cell_grid, face_size)
        dirs[n, 0] = x
        dirs[n, 1] = y
        dirs[n, 2] = z
        valid[n] = ok


@jit
def sample_direction(src, kind, basis, origin, axis_cell, face_size, x, y, z, filter_code,
                     out, r, c):
    """Add the filtered value seen along the unit direction (x, y, z) to out[r, c].

    For use inside other kernels (the renderer): the caller zero-fills
    out[r, c] and divides by the returned weight.
    """
    col, row, k = image_point(kind, x, y, z, src.shape[0], src.shape[1], basis, origin,
                              axis_cell, face_size)
    return sample_point(src, kind, col, row, k, filter_code, basis, origin, axis_cell,
                        face_size, out, r, c)


@jit_parallel
def sample_directions(src, kind, basis, origin, axis_cell, face_size, dirs, filter_code, out):
    """Fill out (N, 1, C) float32 with the environment seen along each of dirs (N, 3).

    Directions are normalised; zero or non-finite ones give 0.
    """
    for n in prange(dirs.shape[0]):
        x, y, z, ok = normalize_direction(dirs[n, 0], dirs[n, 1], dirs[n, 2])
        if not ok:
            continue
        weight = sample_direction(src, kind, basis, origin, axis_cell, face_size, x, y, z,
                                  filter_code, out, n, 0)
        for ch in range(out.shape[2]):
            out[n, 0, ch] /= weight


@jit_parallel
def count_non_finite(bits, counts):
    """Count NaN/Inf values per row of a float32 image seen as bits.

    Parameters
    ----------
    bits : (H, W * C) uint32
        The image's rows, viewed as their IEEE bit patterns
        (``image.reshape(H, -1).view(np.uint32)``): a value is NaN or Inf
        exactly when its exponent bits are all set, a test on integers that
        the compiler vectorises.
    counts : (H,) int64
        Filled with the count of each row; counting per row avoids a boolean
        mask the size of the image.
    """
    for r in prange(bits.shape[0]):
        found = 0
        for i in range(bits.shape[1]):
            found += (bits[r, i] & 0x7F800000) == 0x7F800000
        counts[r] = found

"""Filtered samples of a source image at continuous texel coordinates.

Every sampler adds ``scale`` x its sample to ``out[r, c]`` and returns the
weight it added, so that a caller summing several samples divides once
(:func:`finish_texel`).  Pixels are filtered linearly in every channel, so
colour must be stored with associated (premultiplied) alpha, which is how
envmap holds images in memory.  The taps go through
:func:`envmap.kernels.taps.resolve_tap` wherever they leave the image or the
sampled cube cell.

* :func:`sample_weighted`: nearest, bilinear or bicubic, by filter code;
* :func:`sample_bilinear_metric`: bilinear taps weighted by solid angle;
* :func:`sample_mip`: a trilinear blend of two pyramid levels.

The samplers share one parameter list: ``src`` (H, W, C) float32, the
source; ``kind``, its projection code; ``col``, ``row``, the sample point in
continuous texel coordinates and ``k`` its cube cell; ``cell_basis``
(6, 3, 3) float64, ``cell_origin`` (6, 2) int64, ``axis_cell`` (6,) int64
and ``face_size``, the source's cube tables (those of a
:class:`~envmap.kernels.layout.Layout`, passed one by one: they run once or
more per sample, and a call updates the reference count of every array it
is passed); ``scale``, the sample's weight; ``out`` (Hd, Wd, C) float32 and
``r``, ``c``, the accumulator and the texel added to.
"""

from __future__ import annotations

import math

from .codes import ANGULAR, BICUBIC, BILINEAR, CUBE, LATLONG, MIRRORBALL
from .footprint import texel_solid_angle
from .jit import jit
from .taps import disk_fallback, inside_image_or_cell, past_cube_corner, resolve_tap, sample_cell


@jit
def add_tap(src, row, col, weight, out, r, c):
    """out[r, c, :] += weight * src[row, col, :]."""
    for ch in range(src.shape[2]):
        out[r, c, ch] += weight * src[row, col, ch]


@jit
def add_four_taps(src, i0, j0, w00, w01, w10, w11, out, r, c):
    """out[r, c, :] += the 2 x 2 taps from (i0, j0) with weights w00 (top left) to w11."""
    for ch in range(src.shape[2]):
        out[r, c, ch] += (w00 * src[j0, i0, ch] + w01 * src[j0, i0 + 1, ch]
                          + w10 * src[j0 + 1, i0, ch] + w11 * src[j0 + 1, i0 + 1, ch])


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
        if kind == LATLONG:
            q00 = q01 = math.sqrt(texel_solid_angle(LATLONG, col, j0 + 0.5, height, width, face_size,
                                                    cell_origin, k))
            q10 = q11 = math.sqrt(texel_solid_angle(LATLONG, col, j0 + 1.5, height, width, face_size,
                                                    cell_origin, k))
        else:
            q00 = math.sqrt(texel_solid_angle(CUBE, i0 + 0.5, j0 + 0.5, height, width, face_size,
                                              cell_origin, k))
            q01 = math.sqrt(texel_solid_angle(CUBE, i0 + 1.5, j0 + 0.5, height, width, face_size,
                                              cell_origin, k))
            q10 = math.sqrt(texel_solid_angle(CUBE, i0 + 0.5, j0 + 1.5, height, width, face_size,
                                              cell_origin, k))
            q11 = math.sqrt(texel_solid_angle(CUBE, i0 + 1.5, j0 + 1.5, height, width, face_size,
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
        if kind == LATLONG:
            row_root = math.sqrt(texel_solid_angle(LATLONG, col, j0 + dj + 0.5, height, width,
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
            if kind != LATLONG:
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
def catmull_rom(t):
    """Catmull-Rom weights of the taps at -1, 0, 1, 2 for a fraction t in [0, 1)."""
    t2 = t * t
    t3 = t2 * t
    return (0.5 * (-t3 + 2.0 * t2 - t), 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t), 0.5 * (t3 - t2))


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
    if kind == MIRRORBALL or kind == ANGULAR:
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
def sample_weighted(src, kind, col, row, k, filter_code, cell_basis, cell_origin, axis_cell,
                    face_size, scale, out, r, c):
    """Add scale x one filtered sample at continuous source texel coordinates to out[r, c].

    ``filter_code``: 0 nearest, 1 bilinear, 2 bicubic.  Returns the weight
    added (scale, or less where disk taps were dropped).
    """
    if filter_code == BILINEAR:
        return sample_bilinear(src, kind, col, row, k, cell_basis, cell_origin, axis_cell,
                               face_size, scale, out, r, c)
    if filter_code == BICUBIC:
        return sample_bicubic(src, kind, col, row, k, cell_basis, cell_origin, axis_cell,
                              face_size, scale, out, r, c)
    i = int(math.floor(col))
    j = int(math.floor(row))
    if kind == CUBE:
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
        if metric and filter_code == BILINEAR:
            total += sample_bilinear_metric(src, kind, col * ratio, row * ratio, k, cell_basis,
                                            origins[level], axis_cell, dims[level, 2],
                                            scale * weight, out, r, c)
        else:
            total += sample_weighted(src, kind, col * ratio, row * ratio, k, filter_code,
                                     cell_basis, origins[level], axis_cell, dims[level, 2],
                                     scale * weight, out, r, c)
    return total

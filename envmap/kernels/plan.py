"""Two-stage conversion: compute where each destination texel samples, then gather.

Stage one (:func:`plan_coordinates`) does all the projection maths: for each
destination texel it stores the continuous source coordinates and the source
cube cell.  Stage two (:func:`gather`) only filters.  A plan depends on the
geometry alone (layouts, sizes, presets, rotation), so repeated conversions
with the same geometry reuse it and pay for the gather only.

Cell codes in a plan: 0..5 a cube cell, 6 a texel of a non-cube source, -1
a destination texel that sees no direction (it gets the fill value).
"""

from __future__ import annotations

import math

from .._jit import jit_parallel, prange
from .geometry import image_point, texel_direction
from .resample import disk_rim_point, sample_weighted

NO_DIRECTION = -1
"""Plan cell code of destination texels that see no direction."""
NOT_A_CUBE = 6
"""Plan cell code of texels whose source is not a cube layout."""


@jit_parallel
def plan_coordinates(src_kind, src_height, src_width, src_basis, src_origin, src_axis_cell,
                     src_face, dst_kind, dst_height, dst_width, dst_basis, dst_grid, dst_face,
                     src_from_dst, row_start, coords, cells):
    """Fill coords (B, Wd, 2) float32 and cells (B, Wd) int8 for rows row_start.. of a band.

    ``coords`` holds the (column, row) in the source sampled by each texel
    centre; disk texels whose centre is off the disk but which overlap it
    sample the rim point nearest their centre.
    """
    for b in prange(coords.shape[0]):
        r = row_start + b
        for c in range(dst_width):
            col = c + 0.5
            row = r + 0.5
            x, y, z, ok = texel_direction(dst_kind, col, row, dst_height, dst_width, dst_basis,
                                          dst_grid, dst_face)
            if not ok and (dst_kind == 1 or dst_kind == 2):
                col, row, touches = disk_rim_point(col, row, dst_height, dst_width)
                if touches:
                    x, y, z, ok = texel_direction(dst_kind, col, row, dst_height, dst_width,
                                                  dst_basis, dst_grid, dst_face)
            if not ok:
                cells[b, c] = NO_DIRECTION
                coords[b, c, 0] = 0.0
                coords[b, c, 1] = 0.0
                continue
            tx = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
            ty = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
            tz = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
            scol, srow, k = image_point(src_kind, tx, ty, tz, src_height, src_width, src_basis,
                                        src_origin, src_axis_cell, src_face)
            coords[b, c, 0] = scol
            coords[b, c, 1] = srow
            cells[b, c] = k if k >= 0 else NOT_A_CUBE


@jit_parallel
def gather(src, src_kind, src_basis, src_origin, src_axis_cell, src_face, coords, cells,
           filter_code, alpha_channel, fill, row_start, out):
    """Filter the source at a plan's coordinates into rows row_start.. of ``out``.

    Bilinear taps that fall inside the image (lat-long) or inside the sampled
    cell (cubes) are read directly; the others go through the seamless tap
    rules of :func:`envmap.kernels.resample.resolve_tap`.
    """
    height = src.shape[0]
    width = src.shape[1]
    channels = src.shape[2]
    for b in prange(coords.shape[0]):
        r = row_start + b
        for c in range(out.shape[1]):
            k = cells[b, c]
            if k == NO_DIRECTION:
                for ch in range(channels):
                    out[r, c, ch] = 0.0 if ch == alpha_channel else fill
                continue
            col = coords[b, c, 0]
            row = coords[b, c, 1]
            cell = k if k != NOT_A_CUBE else 0
            if filter_code == 1 and (src_kind == 0 or src_kind == 3):
                fx = col - 0.5
                fy = row - 0.5
                i0 = int(math.floor(fx))
                j0 = int(math.floor(fy))
                if src_kind == 0:
                    low_i, high_i, low_j, high_j = 0, width - 1, 0, height - 1
                else:
                    low_i = src_origin[cell, 1]
                    low_j = src_origin[cell, 0]
                    high_i = low_i + src_face - 1
                    high_j = low_j + src_face - 1
                if low_i <= i0 and i0 < high_i and low_j <= j0 and j0 < high_j:
                    tx = fx - i0
                    ty = fy - j0
                    w00 = (1.0 - tx) * (1.0 - ty)
                    w01 = tx * (1.0 - ty)
                    w10 = (1.0 - tx) * ty
                    w11 = tx * ty
                    if channels == 3:
                        # spelled out: a literal channel count lets the compiler
                        # keep the whole texel in registers
                        out[r, c, 0] = (w00 * src[j0, i0, 0] + w01 * src[j0, i0 + 1, 0]
                                        + w10 * src[j0 + 1, i0, 0] + w11 * src[j0 + 1, i0 + 1, 0])
                        out[r, c, 1] = (w00 * src[j0, i0, 1] + w01 * src[j0, i0 + 1, 1]
                                        + w10 * src[j0 + 1, i0, 1] + w11 * src[j0 + 1, i0 + 1, 1])
                        out[r, c, 2] = (w00 * src[j0, i0, 2] + w01 * src[j0, i0 + 1, 2]
                                        + w10 * src[j0 + 1, i0, 2] + w11 * src[j0 + 1, i0 + 1, 2])
                    else:
                        for ch in range(channels):
                            out[r, c, ch] = (w00 * src[j0, i0, ch] + w01 * src[j0, i0 + 1, ch]
                                             + w10 * src[j0 + 1, i0, ch]
                                             + w11 * src[j0 + 1, i0 + 1, ch])
                    continue
            for ch in range(channels):
                out[r, c, ch] = 0.0
            weight = sample_weighted(src, src_kind, col, row, cell, filter_code, src_basis,
                                     src_origin, src_axis_cell, src_face, 1.0, out, r, c)
            scale = 1.0 / weight
            for ch in range(channels):
                out[r, c, ch] *= scale



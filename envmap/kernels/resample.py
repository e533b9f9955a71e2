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

from .._jit import jit, jit_parallel, prange
from .geometry import cube_face_direction, cube_face_uv, image_point, normalize as normalize_direction, texel_direction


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
def sample_point(src, kind, col, row, k, filter_code, cell_basis, cell_origin, axis_cell,
                 face_size, out, r, c):
    """Add one filtered sample at continuous source texel coordinates to out[r, c].

    Returns the total weight added (1 unless disk taps were dropped).
    """
    height = src.shape[0]
    width = src.shape[1]
    if filter_code == 0:
        i = int(math.floor(col))
        j = int(math.floor(row))
        if kind == 3:
            i = min(max(i, cell_origin[k, 1]), cell_origin[k, 1] + face_size - 1)
            j = min(max(j, cell_origin[k, 0]), cell_origin[k, 0] + face_size - 1)
        tr, tc, ok = resolve_tap(kind, i, j, height, width, k, cell_basis, cell_origin,
                                 axis_cell, face_size)
        if not ok:
            tr, tc = disk_fallback(col, row, height, width)
        add_tap(src, tr, tc, 1.0, out, r, c)
        return 1.0
    fx = col - 0.5
    fy = row - 0.5
    i0 = int(math.floor(fx))
    j0 = int(math.floor(fy))
    tx = fx - i0
    ty = fy - j0
    total = 0.0
    for dj in range(2):
        wy = ty if dj == 1 else 1.0 - ty
        for di in range(2):
            wx = tx if di == 1 else 1.0 - tx
            w = wx * wy
            if w == 0.0:
                continue
            tr, tc, ok = resolve_tap(kind, i0 + di, j0 + dj, height, width, k, cell_basis,
                                     cell_origin, axis_cell, face_size)
            if ok:
                add_tap(src, tr, tc, w, out, r, c)
                total += w
    if total == 0.0:
        tr, tc = disk_fallback(col, row, height, width)
        add_tap(src, tr, tc, 1.0, out, r, c)
        total = 1.0
    return total


@jit_parallel
def resample(src, src_kind, src_basis, src_origin, src_axis_cell, src_face,
             out, dst_kind, dst_basis, dst_grid, dst_face,
             src_from_dst, filter_code, supersample, alpha_channel, fill):
    """Fill ``out`` by sampling ``src`` along every destination texel's direction.

    Parameters
    ----------
    src : (Hs, Ws, C) float32
        Source image (a cube layout is one image holding its cells).
    src_kind : int
        Projection code of the source (see ``envmap.conventions``).
    src_basis, src_origin, src_axis_cell : (6, 3, 3) float64, (6, 2) int64, (6,) int64
        The source's cube cell tables (dummies for other projections).
    src_face : int
        Source face edge in texels (0 unless a cube layout).
    out : (Hd, Wd, C) float32
        Destination, zero-filled on entry.
    dst_kind : int
        Projection code of the destination.
    dst_basis, dst_grid : (6, 3, 3) float64, (GR, GC) int64
        The destination's cube cells and the grid of cell indices (-1 = empty).
    dst_face : int
        Destination face edge in texels (0 unless a cube layout).
    src_from_dst : (3, 3) float64
        Rotation taking a destination direction to the source direction.
    filter_code : int
        0 nearest, 1 bilinear.
    supersample : int
        k: each destination texel averages a k x k grid of stratified samples.
    alpha_channel : int
        Index of the alpha channel, or -1.  Invalid destination texels get
        ``fill`` in every other channel and 0 in alpha.
    fill : float
        Value of destination texels that see no direction (off the disk, or
        empty cells of a cross).
    """
    height, width, channels = out.shape
    inv = 1.0 / supersample
    for r in prange(height):
        for c in range(width):
            weight = 0.0
            for sy in range(supersample):
                row = r + (sy + 0.5) * inv
                for sx in range(supersample):
                    col = c + (sx + 0.5) * inv
                    x, y, z, ok = texel_direction(dst_kind, col, row, height, width,
                                                  dst_basis, dst_grid, dst_face)
                    if not ok:
                        continue
                    sx_ = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
                    sy_ = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
                    sz_ = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
                    scol, srow, k = image_point(src_kind, sx_, sy_, sz_, src.shape[0],
                                                src.shape[1], src_basis, src_origin,
                                                src_axis_cell, src_face)
                    weight += sample_point(src, src_kind, scol, srow, k, filter_code, src_basis,
                                           src_origin, src_axis_cell, src_face, out, r, c)
            if weight > 0.0:
                scale = 1.0 / weight
                for ch in range(channels):
                    out[r, c, ch] *= scale
            else:
                for ch in range(channels):
                    out[r, c, ch] = 0.0 if ch == alpha_channel else fill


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

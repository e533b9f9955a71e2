"""Ray casting against a mesh through a uniform grid (any-hit queries).

Used to measure environment mapping's blind spot: reflected rays that would
hit the mesh again. The grid is built in NumPy
(:func:`envmap.render.analysis.build_grid`); the traversal is the classic
3D digital differential analyser of Amanatides and Woo, visiting the cells a
ray passes through in order and testing the triangles listed in each.
"""

from __future__ import annotations

import math

from ..kernels.jit import jit, jit_parallel, prange


@jit
def ray_triangle(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z):
    """Distance along the ray to the triangle (Moller-Trumbore), or inf for a miss.

    Edges and corners count as hits.
    """
    e1x = p1x - p0x
    e1y = p1y - p0y
    e1z = p1z - p0z
    e2x = p2x - p0x
    e2y = p2y - p0y
    e2z = p2z - p0z
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return math.inf
    inv = 1.0 / det
    tx = ox - p0x
    ty = oy - p0y
    tz = oz - p0z
    u = (tx * px + ty * py + tz * pz) * inv
    if u < 0.0 or u > 1.0:
        return math.inf
    qx = ty * e1z - tz * e1y
    qy = tz * e1x - tx * e1z
    qz = tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < 0.0 or u + v > 1.0:
        return math.inf
    return (e2x * qx + e2y * qy + e2z * qz) * inv


@jit
def dda_start(o, d, t_enter, low, size, count):
    """(cell, step, t of the next wall, t between walls) of a ray along one axis."""
    c = int(math.floor((o + t_enter * d - low) / size))
    c = min(max(c, 0), count - 1)
    if d > 0.0:
        return c, 1, (low + (c + 1) * size - o) / d, size / d
    if d < 0.0:
        return c, -1, (low + c * size - o) / d, -size / d
    return c, 0, math.inf, math.inf


@jit_parallel
def any_hit(origins, directions, skip, t_min, positions, faces, grid_low, cell_size, dims,
            cell_start, cell_items, hits):
    """Whether each ray meets a triangle at a distance in (t_min, inf).

    Parameters
    ----------
    origins, directions : (N, 3) float64
        Rays (directions need not be unit length; distances are in their units).
    skip : (N,) int64
        A triangle each ray ignores (the one it leaves from), or -1.
    t_min : float
        Hits nearer than this are ignored.
    positions : (V, 3) float64
    faces : (F, 3) int64
    grid_low : (3,) float64
        Lower corner of the grid.
    cell_size : (3,) float64
        Edge of a cell along each axis.
    dims : (3,) int64
        Cells along each axis.
    cell_start : (cells + 1,) int64
        Cell c lists ``cell_items[cell_start[c]:cell_start[c + 1]]``; cells are
        numbered ``(i * dims[1] + j) * dims[2] + k``.
    cell_items : (M,) int64
        Triangle indices.
    hits : (N,) bool
        Output.
    """
    for n in prange(origins.shape[0]):
        o0 = origins[n, 0]
        o1 = origins[n, 1]
        o2 = origins[n, 2]
        d0 = directions[n, 0]
        d1 = directions[n, 1]
        d2 = directions[n, 2]
        # clip the ray to the grid's box (slab test)
        t_enter = t_min
        t_exit = math.inf
        for axis in range(3):
            o = origins[n, axis]
            d = directions[n, axis]
            low = grid_low[axis]
            high = low + cell_size[axis] * dims[axis]
            if d == 0.0:
                if o < low or o > high:
                    t_enter = math.inf
            else:
                ta = (low - o) / d
                tb = (high - o) / d
                if ta > tb:
                    ta, tb = tb, ta
                t_enter = max(t_enter, ta)
                t_exit = min(t_exit, tb)
        hits[n] = False
        if not t_enter <= t_exit:
            continue
        # starting cell and the DDA increments, per axis
        c0, s0, n0, k0 = dda_start(o0, d0, t_enter, grid_low[0], cell_size[0], dims[0])
        c1, s1, n1, k1 = dda_start(o1, d1, t_enter, grid_low[1], cell_size[1], dims[1])
        c2, s2, n2, k2 = dda_start(o2, d2, t_enter, grid_low[2], cell_size[2], dims[2])
        found = False
        while True:
            index = (c0 * dims[1] + c1) * dims[2] + c2
            for m in range(cell_start[index], cell_start[index + 1]):
                f = cell_items[m]
                if f == skip[n]:
                    continue
                a = faces[f, 0]
                b = faces[f, 1]
                c = faces[f, 2]
                t = ray_triangle(o0, o1, o2, d0, d1, d2,
                                 positions[a, 0], positions[a, 1], positions[a, 2],
                                 positions[b, 0], positions[b, 1], positions[b, 2],
                                 positions[c, 0], positions[c, 1], positions[c, 2])
                if t > t_min and t < math.inf:
                    found = True
                    break
            if found:
                break
            # step into the neighbouring cell across the nearest wall
            if n0 <= n1 and n0 <= n2:
                if n0 > t_exit:
                    break
                c0 += s0
                n0 += k0
                if c0 < 0 or c0 >= dims[0]:
                    break
            elif n1 <= n2:
                if n1 > t_exit:
                    break
                c1 += s1
                n1 += k1
                if c1 < 0 or c1 >= dims[1]:
                    break
            else:
                if n2 > t_exit:
                    break
                c2 += s2
                n2 += k2
                if c2 < 0 or c2 >= dims[2]:
                    break
        hits[n] = found

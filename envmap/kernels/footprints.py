"""Supersampled conversions through texel footprints and stencils: the kernels.

The staged path (:mod:`envmap.kernels.supersample`) takes every one of a
texel's k x k samples from the destination to a direction, to a source point
(two arc tangents on a lat-long source), to a blend: about 140 ns a sample.
Here each destination texel is mapped once, by its four corners, which it
shares with its neighbours, so a texel costs one corner's projection maths.
Its samples lie on the bilinear patch through its corners' source points,
less the curvature the edges' second differences show (within 1e-3 texel of
the exact points for faces of 32 and more; tests/test_footprints.py).  Their
bilinear taps and solid-angle weights are summed into a *stencil*: a window
of source texels and uint16 weights summing to one, which a repeated
conversion of the same geometry only blends.

1. :func:`corner_directions`: the source-frame directions of the corners of
   a band of destination rows (lat-long or cube destination);
2. their source points: NumPy's vectorised arc tangents on a lat-long
   source (``envmap.sampling.plan.latlong_angles``), :func:`cube_corner_points`
   on a cube;
3. :func:`footprint_stencils`: each texel's k (as the staged path counts it,
   from the solid angles at its centre), its samples, and its stencil;
4. :func:`apply_stencils`: the blend; :func:`apply_sparse` that of the
   sparse stencils.

A texel whose window would read more than :data:`MAX_CELLS` texels of a
lat-long source (beside its poles a texel spans many columns, of which its
samples read few) or cross its seam lists its taps one by one instead, as a
*sparse* stencil (:data:`SPARSE_TEXEL`, columns wrapped).  On a cube source
(with the solid-angle weights of ``balanced`` and ``best``), a texel whose
corners lie on different faces, or whose window leaves its face, takes its
samples exactly, as the staged path does, and keeps their taps as a sparse
stencil (:func:`exact_cube_taps`).  Texels whose footprint comes within
:data:`POLE_FOOTPRINTS` footprints of a lat-long source's pole or spreads
wider than :data:`MAX_SPREAD` of it, and the rest of the cube's edge texels
without those weights, are marked :data:`STAGED_TEXEL` and left to the
staged path.

Corner (R, C) of a cube destination lives in an array of (N + 1) x (N + 1)
corners per cell: texel (r, c) of cell grid position (gr, gc) has corners
(r + gr + dy, c + gc + dx), dx, dy in {0, 1}, so corners on cell boundaries
belong to their own cell.  A lat-long destination has one block of
(Hd + 1) x (Wd + 1) corners.
"""

from __future__ import annotations

import math

import numpy as np

from .codes import CUBE, LATLONG, NO_CELL
from .footprint import cube_texel_solid_angle, samples_per_axis, texel_solid_angle
from .geometry import PI, TWO_PI, cube_face_direction, image_point, major_axis, texel_direction
from .jit import jit, jit_blend, jit_parallel_blend, prange
from .taps import inside_image_or_cell, past_cube_corner, resolve_tap, sample_cell

POLE_FOOTPRINTS = 16.0
"""A footprint nearer a lat-long pole than this many times its height in rows
(or one row) is left to the staged path: the patch's error grows as the square
of that ratio's inverse (4e-3 of a smooth map's value at 3, 6e-5 elsewhere)."""
MAX_SPREAD = 0.125
"""Widest footprint, as a fraction of a lat-long source's width, taken here."""
MAX_WINDOW = 16
"""Widest and tallest window of source texels a stencil holds."""
MAX_CELLS = 64
"""Most source texels a stencil holds; texels whose samples read more go to the staged path."""
WEIGHT_SCALE = 65535
"""Stencil weights are stored in steps of 1 / WEIGHT_SCALE (uint16), summing to 1."""
FILL_TEXEL = -1
"""Stencil base of a texel that sees no direction (an empty cell of a cross)."""
STAGED_TEXEL = -2
"""Stencil base of a texel left to the staged path."""
SPARSE_TEXEL = -3
"""Stencil base of a texel whose taps are listed one by one (a *sparse* stencil):
a window too wide for :data:`MAX_WINDOW` / :data:`MAX_CELLS` (beside a
lat-long pole, where a texel spans many columns but its samples read few of
them) or across a lat-long source's seam (its columns wrap)."""
MAX_SPARSE_TAPS = 255
"""Most taps of a sparse stencil (its count is stored in the texel's uint8 shape)."""
TILE_ROWS = 32
TILE_COLUMNS = 32
"""Output tile of :func:`apply_stencils`."""
TAYLOR_ROWS = 64
"""From this many rows on, sin(pi row / H) comes from a table and a Taylor step."""


@jit
def sin_pi_rows(row, height, table):
    """sin(pi row / height) for 0 <= row <= height.

    ``table`` (height + 1, 2) float64 holds sin and cos of pi j / height; the
    step from the table's row j = floor(row) takes a Taylor polynomial of the
    sine and cosine of pi (row - j) / height, whose error is below 1e-12 from
    :data:`TAYLOR_ROWS` rows on.  Smaller images take ``math.sin``.
    """
    if height < TAYLOR_ROWS:
        return math.sin(PI * row / height)
    j = min(max(int(row), 0), height - 1)
    x = PI * (row - j) / height
    x2 = x * x
    s = x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0)))
    c = 1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0))
    return table[j, 0] * c + table[j, 1] * s


@jit
def corner_directions(target, src_from_dst, first_row, columns, lon_table, lat_table, xyz):
    """Source-frame directions of destination texel corners, a band of corner rows.

    Parameters
    ----------
    target : Layout
        The destination's :class:`~envmap.kernels.layout.Layout` (lat-long or
        a cube layout).
    src_from_dst : (3, 3) float64
    first_row : int
        The band's first corner row (module docstring).
    columns : int
        Corners per row: Wd + 1 (lat-long) or Wd + GC (cube).
    lon_table, lat_table : (Wd + 1, 2), (Hd + 1, 2) float64
        For a lat-long destination, (sin, cos) of the longitude of corner
        column C and of the latitude of corner row R (unused otherwise).
    xyz : (n, 3) float64
        Gets corner ``i`` of the band, corner row ``first_row + i // columns``
        and column ``i % columns``; NaN in empty cells.
    """
    kind = target.kind
    basis = target.basis
    grid = target.grid
    face = target.face_size
    for i in range(xyz.shape[0]):
        row = first_row + i // columns
        col = i % columns
        if kind == LATLONG:
            cos_lat = lat_table[row, 1]
            x = lon_table[col, 0] * cos_lat
            y = lat_table[row, 0]
            z = lon_table[col, 1] * cos_lat
        else:
            cell = grid[row // (face + 1), col // (face + 1)]
            if cell == NO_CELL:
                xyz[i, 0] = math.nan
                xyz[i, 1] = math.nan
                xyz[i, 2] = math.nan
                continue
            x, y, z, _ = cube_face_direction(cell, (col % (face + 1)) / face,
                                             (row % (face + 1)) / face, basis)
        xyz[i, 0] = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
        xyz[i, 1] = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
        xyz[i, 2] = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z


@jit
def cube_corner_points(source, xyz, cols, rows, faces):
    """Each corner's point on the cube face its direction lies on.

    Parameters
    ----------
    source : Layout
        A cube layout.
    xyz : (n, 3) float64
        :func:`corner_directions` (NaN: none).
    cols, rows : (n,) float64
        Get the continuous texel coordinates of each corner on its face
        (as ``image_point``, without the clamp to the face's far edges).
    faces : (n,) int64
        Get each corner's cell, ``NO_CELL`` for none.
    """
    basis = source.basis
    origin = source.origin
    axis_cell = source.axis_cell
    face = source.face_size
    for i in range(xyz.shape[0]):
        x = xyz[i, 0]
        y = xyz[i, 1]
        z = xyz[i, 2]
        if math.isnan(x):
            faces[i] = NO_CELL
            continue
        k = axis_cell[major_axis(x, y, z)]
        w = x * basis[k, 0, 0] + y * basis[k, 0, 1] + z * basis[k, 0, 2]
        a = (x * basis[k, 1, 0] + y * basis[k, 1, 1] + z * basis[k, 1, 2]) / w
        b = -(x * basis[k, 2, 0] + y * basis[k, 2, 1] + z * basis[k, 2, 2]) / w
        cols[i] = origin[k, 1] + 0.5 * (a + 1.0) * face
        rows[i] = origin[k, 0] + 0.5 * (b + 1.0) * face
        faces[i] = k


@jit
def second_difference(cols, rows, faces, first, step, before, after, face, reference,
                      src_width):
    """Second difference of the corner points along one edge of a texel, per texel step^2.

    ``first`` is the index of the edge's first corner and ``first + step``
    its second; ``before`` / ``after`` say whether the corners one step
    before the first and after the second belong to the same destination
    cell.  Takes the centred four-point form, a one-sided three-point form
    where a neighbour is missing or on another source face than ``face``,
    else 0 (a single texel).  Columns of a lat-long source (``src_width``
    > 0) are unwrapped next to ``reference``.
    """
    left = before and faces[first - step] == face
    right = after and faces[first + 2 * step] == face
    c1 = unwrapped(cols[first], reference, src_width)
    c2 = unwrapped(cols[first + step], reference, src_width)
    r1 = rows[first]
    r2 = rows[first + step]
    if left and right:
        c0 = unwrapped(cols[first - step], reference, src_width)
        c3 = unwrapped(cols[first + 2 * step], reference, src_width)
        return (0.5 * (c3 - c2 - c1 + c0),
                0.5 * (rows[first + 2 * step] - r2 - r1 + rows[first - step]))
    if left:
        c0 = unwrapped(cols[first - step], reference, src_width)
        return c0 - 2.0 * c1 + c2, rows[first - step] - 2.0 * r1 + r2
    if right:
        c3 = unwrapped(cols[first + 2 * step], reference, src_width)
        return c1 - 2.0 * c2 + c3, r1 - 2.0 * r2 + rows[first + 2 * step]
    return 0.0, 0.0


@jit
def unwrapped(col, reference, src_width):
    """``col`` moved by the width of a lat-long source (> 0) to within half of it of ``reference``."""
    if src_width > 0:
        if col - reference > 0.5 * src_width:
            return col - src_width
        if reference - col > 0.5 * src_width:
            return col + src_width
    return col


@jit
def footprint_stencils(source, target, src_from_dst, cols, rows, faces, first_corner_row,
                       columns,
                       row_start, row_stop, supersample, density, fewest, most, metric,
                       tap_roots, src_sines, dst_sines, bases, shapes, weights, row_ends,
                       window, sparse_taps, sparse_weights, tap_ids, tap_sums):
    """Each texel's stencil: the source window its k x k samples read and their weights.

    Parameters
    ----------
    source, target : Layout
        The source's (lat-long or cube) and the destination's (lat-long or
        cube) layouts.
    src_from_dst : (3, 3) float64
        Rotation from destination to source frame (for :func:`exact_cube_taps`).
    cols, rows, faces : (n,) float64, (n,) float64, (n,) int64
        The source points of the destination texel corners from corner row
        ``first_corner_row`` on (the rows next to [row_start, row_stop)
        included where they exist), and their cube cells (0 on a lat-long
        source; ``NO_CELL`` where there is none).
    columns : int
        Corners per corner row.
    row_start, row_stop : int
        The destination rows to plan.
    supersample : int
        k for every texel, or 0 for the adaptive count (``density``,
        ``fewest``, ``most``: :func:`~envmap.kernels.footprint.samples_per_axis`
        of the destination texel's solid angle and the source's at its centre).
    metric : bool
        Solid-angle weights, as :func:`envmap.kernels.supersample.average_subsamples`
        takes them: each sample by the destination's solid angle at it, each
        tap by tent x sqrt(its solid angle / the sample's).
    tap_roots : (Hs, 1) or (N, N) float64
        With ``metric``: ``solid_angle_roots`` of the source.
    src_sines, dst_sines : (Hs + 1, 2), (Hd + 1, 2) float64
        (sin, cos) of pi j / H for the source's and a lat-long destination's
        rows (:func:`sin_pi_rows`).
    bases : (rows, Wd) int32
        Gets each texel's window origin (flat source texel ``j * Ws + i``),
        :data:`FILL_TEXEL` or :data:`STAGED_TEXEL`.
    shapes : (rows, Wd) uint8
        Gets each window's (height - 1) * 16 + (width - 1).
    weights : (>= rows * Wd * MAX_CELLS,) uint16
        Gets the windows' weights, row by row, texel by texel, window rows
        top to bottom, in steps of 1 / :data:`WEIGHT_SCALE` that sum to 1.
    row_ends : (rows,) int64
        Gets the end of each row's weights in ``weights``.
    window : (MAX_CELLS,) float64
        Work space.
    sparse_taps, sparse_weights : (m,) int32, (m,) uint16
        Get the taps (flat source texels) and weights of the sparse stencils
        (:data:`SPARSE_TEXEL`, their tap counts in ``shapes``), texel by
        texel; a texel that would overflow them is left to the staged path.
        On a cube source with ``metric``, the texels whose corners lie on
        different faces (or whose window leaves its face) get sparse
        stencils of their exact samples (:func:`exact_cube_taps`).
    tap_ids, tap_sums : (>= 4 k^2,) int64, float64
        Work space of a sparse stencil.

    Returns
    -------
    used, sparse_used : int
        The weights written to ``weights`` and to ``sparse_weights``.

    Notes
    -----
    A sample at (u, v) of its texel lies at the bilinear patch of the
    corners' points less the patch's curvature terms, (1/2) u (1 - u) D_uu
    + (1/2) v (1 - v) D_vv, with D the second differences of the corner
    points along the texel's edges (:func:`second_difference`): the
    patch's error falls from second to third order in the texel's size.
    """
    # the layouts' fields, taken apart once (see kernels.layout)
    src_kind = source.kind
    src_origin = source.origin
    src_face = source.face_size
    src_height = source.height
    src_width = source.width
    dst_kind = target.kind
    dst_grid = target.grid
    dst_face = target.face_size
    height = target.height
    width = target.width
    src_scale = (TWO_PI / src_width) * (PI / src_height)
    src_floor = math.sin(0.5 * PI / src_height)
    dst_scale = (TWO_PI / width) * (PI / height)
    dst_floor = math.sin(0.5 * PI / height)
    spread_limit = MAX_SPREAD * src_width
    wrap = src_width if src_kind == LATLONG else 0
    # texel edges: the cell's (a lat-long's: the image's) extent in texels
    cell_height = dst_face if dst_kind == CUBE else height
    cell_width = dst_face if dst_kind == CUBE else width
    # corner patch in source coordinates: columns px, rows py (00, 10, 01, 11)
    px = np.empty(4)
    py = np.empty(4)
    used = 0
    # constants go to helpers as np.int64: numba compiles a helper (and all it calls) once
    # more for every literal value it is called with
    sparse_used = np.int64(0)
    one = np.int64(1)
    sparse_room = sparse_taps.shape[0]
    for r in range(row_start, row_stop):
        b = r - row_start
        gr = r // dst_face if dst_kind == CUBE else 0
        local_row = r - gr * cell_height
        dst_row_omega = 0.0
        if dst_kind == LATLONG:
            dst_row_omega = dst_scale * max(math.sin(PI * (r + 0.5) / height), dst_floor)
        gc = 0
        next_cell = cell_width
        for c in range(width):
            shapes[b, c] = 0
            if c == next_cell:
                gc += 1
                next_cell += cell_width
            if dst_kind == CUBE and dst_grid[gr, gc] == NO_CELL:
                bases[b, c] = FILL_TEXEL
                continue
            local_column = c - gc * cell_width
            base = (r + gr - first_corner_row) * columns + c + gc
            ks = faces[base]
            ok = True
            for q in range(4):
                n = base + (columns if q >= 2 else 0) + (q & 1)
                px[q] = unwrapped(cols[n], cols[base], wrap)
                py[q] = rows[n]
                ok = ok and faces[n] == ks
            low = min(min(px[0], px[1]), min(px[2], px[3]))
            high = max(max(px[0], px[1]), max(px[2], px[3]))
            top = min(min(py[0], py[1]), min(py[2], py[3]))
            bottom = max(max(py[0], py[1]), max(py[2], py[3]))
            if src_kind == LATLONG:
                margin = POLE_FOOTPRINTS * max(bottom - top, 1.0)
                ok = (ok and high - low <= spread_limit and top >= margin
                      and bottom <= src_height - margin)
            else:
                ok = ok and ks != NO_CELL
            if not ok:
                sparse_used = leftover_texel(source, target, src_from_dst, r, c, gr, gc, metric,
                                             supersample, density, fewest, most, tap_roots,
                                             dst_sines, tap_ids, tap_sums, sparse_taps,
                                             sparse_weights, sparse_used, bases, shapes, b)
                continue
            # curvature along u (the top and bottom edges) and v (left and right)
            before_u = local_column > 0
            after_u = local_column + 2 <= cell_width
            before_v = local_row > 0
            after_v = local_row + 2 <= cell_height
            top_u, top_uv = second_difference(cols, rows, faces, base, one, before_u, after_u,
                                              ks, px[0], wrap)
            low_u, low_uv = second_difference(cols, rows, faces, base + columns, one, before_u,
                                              after_u, ks, px[0], wrap)
            left_v, left_vv = second_difference(cols, rows, faces, base, columns, before_v,
                                                after_v, ks, px[0], wrap)
            right_v, right_vv = second_difference(cols, rows, faces, base + 1, columns,
                                                  before_v, after_v, ks, px[0], wrap)
            k = supersample
            if k == 0:
                mid_x = 0.25 * (px[0] + px[1] + px[2] + px[3])
                mid_y = 0.25 * (py[0] + py[1] + py[2] + py[3])
                if src_kind == LATLONG:
                    src_omega = src_scale * max(sin_pi_rows(mid_y, src_height, src_sines),
                                                src_floor)
                else:
                    src_omega = cube_texel_solid_angle(mid_x - src_origin[ks, 1],
                                                       mid_y - src_origin[ks, 0], src_face)
                if dst_kind == LATLONG:
                    dst_omega = dst_row_omega
                else:
                    dst_omega = cube_texel_solid_angle(local_column + 0.5, local_row + 0.5,
                                                       dst_face)
                k = samples_per_axis(dst_omega, src_omega, density, fewest, most)
            inv = 1.0 / k
            # the patch as P00 + u (P10 - P00) + v (P01 - P00) + u v (P11 - P10 - P01 + P00)
            ax = px[1] - px[0]
            bx = px[2] - px[0]
            cx = px[3] - px[1] - px[2] + px[0]
            ay = py[1] - py[0]
            by = py[2] - py[0]
            cy = py[3] - py[1] - py[2] + py[0]
            # the window: a bilinear patch takes its extremes at its corners, so
            # the taps of the four outermost samples bound those of all of them
            # (the curvature terms, hundredths of a texel, are checked below)
            edge = 0.5 * inv
            low_i = low_j = 1 << 40
            high_i = high_j = -(1 << 40)
            for q in range(4):
                u = edge if q % 2 == 0 else 1.0 - edge
                v = edge if q < 2 else 1.0 - edge
                i0, j0, _, _ = sample_cell(px[0] + u * (ax + v * cx) + v * bx,
                                           py[0] + u * (ay + v * cy) + v * by)
                low_i = min(low_i, i0)
                high_i = max(high_i, i0)
                low_j = min(low_j, j0)
                high_j = max(high_j, j0)
            low_i -= 1
            low_j -= 1
            high_i += 1
            high_j += 1
            if src_kind == LATLONG:
                # unwrapped columns: the window where it lies inside [0, Ws)
                if low_i >= src_width:
                    shift = -src_width
                elif high_i + 1 < 0:
                    shift = src_width
                else:
                    shift = 0
                rows_inside = low_j >= 0 and high_j + 1 < src_height
                inside = (low_i + shift >= 0 and high_i + shift + 1 < src_width
                          and rows_inside)
            else:
                shift = 0
                rows_inside = False
                inside = (low_i >= src_origin[ks, 1]
                          and high_i + 1 < src_origin[ks, 1] + src_face
                          and low_j >= src_origin[ks, 0]
                          and high_j + 1 < src_origin[ks, 0] + src_face)
            window_width = high_i - low_i + 2
            window_height = high_j - low_j + 2
            cells = window_width * window_height
            dense = (inside and window_width <= MAX_WINDOW and window_height <= MAX_WINDOW
                     and cells <= MAX_CELLS)
            # a lat-long source's taps one by one (columns wrapped), where a window
            # does not fit: beside the poles, across the seam
            sparse = not dense and rows_inside
            if not dense and not sparse:
                sparse_used = leftover_texel(source, target, src_from_dst, r, c, gr, gc, metric,
                                             supersample, density, fewest, most, tap_roots,
                                             dst_sines, tap_ids, tap_sums, sparse_taps,
                                             sparse_weights, sparse_used, bases, shapes, b)
                continue
            if dense:
                for q in range(cells):
                    window[q] = 0.0
            listed = np.int64(0)
            # the taps actually read (the window was padded by one texel for the curvature)
            used_low_i = used_low_j = 1 << 40
            used_high_i = used_high_j = -(1 << 40)
            total = 0.0
            for sy in range(k):
                v = (sy + 0.5) * inv
                bend_v = 0.5 * v * (1.0 - v)
                share = 1.0
                if metric and dst_kind == LATLONG:
                    share = dst_scale * max(sin_pi_rows(r + v, height, dst_sines), dst_floor)
                for sx in range(k):
                    u = (sx + 0.5) * inv
                    bend_u = 0.5 * u * (1.0 - u)
                    col = (px[0] + u * (ax + v * cx) + v * bx
                           - bend_u * ((1.0 - v) * top_u + v * low_u)
                           - bend_v * ((1.0 - u) * left_v + u * right_v))
                    row = (py[0] + u * (ay + v * cy) + v * by
                           - bend_u * ((1.0 - v) * top_uv + v * low_uv)
                           - bend_v * ((1.0 - u) * left_vv + u * right_vv))
                    i0, j0, tx, ty = sample_cell(col, row)
                    if dense:
                        if i0 < low_i or i0 > high_i or j0 < low_j or j0 > high_j:
                            ok = False
                            break
                    elif j0 < 0 or j0 + 1 >= src_height:
                        ok = False
                        break
                    w00 = (1.0 - tx) * (1.0 - ty)
                    w01 = tx * (1.0 - ty)
                    w10 = (1.0 - tx) * ty
                    w11 = tx * ty
                    if metric:
                        if dst_kind == CUBE:
                            share = cube_texel_solid_angle(local_column + u, local_row + v,
                                                           dst_face)
                        if src_kind == LATLONG:
                            root = share / math.sqrt(
                                src_scale * max(sin_pi_rows(row, src_height, src_sines),
                                                src_floor))
                            w00 *= tap_roots[j0, 0] * root
                            w01 *= tap_roots[j0, 0] * root
                            w10 *= tap_roots[j0 + 1, 0] * root
                            w11 *= tap_roots[j0 + 1, 0] * root
                        else:
                            a = 2.0 * (col - src_origin[ks, 1]) / src_face - 1.0
                            b2 = 2.0 * (row - src_origin[ks, 0]) / src_face - 1.0
                            t = 1.0 + a * a + b2 * b2
                            root = share * (0.5 * src_face) * math.sqrt(t * math.sqrt(t))
                            li = i0 - src_origin[ks, 1]
                            lj = j0 - src_origin[ks, 0]
                            w00 *= tap_roots[lj, li] * root
                            w01 *= tap_roots[lj, li + 1] * root
                            w10 *= tap_roots[lj + 1, li] * root
                            w11 *= tap_roots[lj + 1, li + 1] * root
                    total += w00 + w01 + w10 + w11
                    if sparse:
                        left = (i0 % src_width) + j0 * src_width
                        right = ((i0 + 1) % src_width) + j0 * src_width
                        listed = listed_tap(tap_ids, tap_sums, listed, left, w00)
                        listed = listed_tap(tap_ids, tap_sums, listed, right, w01)
                        listed = listed_tap(tap_ids, tap_sums, listed, left + src_width, w10)
                        listed = listed_tap(tap_ids, tap_sums, listed, right + src_width, w11)
                        continue
                    n = (j0 - low_j) * window_width + (i0 - low_i)
                    window[n] += w00
                    window[n + 1] += w01
                    window[n + window_width] += w10
                    window[n + window_width + 1] += w11
                    used_low_i = min(used_low_i, i0)
                    used_high_i = max(used_high_i, i0)
                    used_low_j = min(used_low_j, j0)
                    used_high_j = max(used_high_j, j0)
                if not ok:
                    break
            if not ok:
                # a curvature beyond the padding, or a tap past a pole: exact samples
                sparse_used = leftover_texel(source, target, src_from_dst, r, c, gr, gc, metric,
                                             supersample, density, fewest, most, tap_roots,
                                             dst_sines, tap_ids, tap_sums, sparse_taps,
                                             sparse_weights, sparse_used, bases, shapes, b)
                continue
            scale = WEIGHT_SCALE / total
            if sparse:
                kept = sparse_stencil(tap_ids, tap_sums, listed, scale, sparse_taps,
                                      sparse_weights, sparse_used, sparse_room)
                if kept == 0:
                    bases[b, c] = STAGED_TEXEL
                    continue
                sparse_used += kept
                bases[b, c] = SPARSE_TEXEL
                shapes[b, c] = kept
                continue
            # trim the window to the taps read
            trim_width = used_high_i - used_low_i + 2
            trim_height = used_high_j - used_low_j + 2
            first = (used_low_j - low_j) * window_width + (used_low_i - low_i)
            # weights in steps of 1 / WEIGHT_SCALE, the rounding's residue on the largest
            largest = used
            given = 0
            n = used
            for dj in range(trim_height):
                for di in range(trim_width):
                    value = window[first + dj * window_width + di]
                    step = int(value * scale + 0.5)
                    weights[n] = step
                    given += step
                    if step > weights[largest]:
                        largest = n
                    n += 1
            weights[largest] += WEIGHT_SCALE - given
            used = n
            bases[b, c] = used_low_j * src_width + used_low_i + shift
            shapes[b, c] = (trim_height - 1) * 16 + (trim_width - 1)
        row_ends[b] = used
    return used, sparse_used


@jit
def leftover_texel(source, target, src_from_dst, r, c, gr, gc, metric, supersample, density,
                   fewest, most, tap_roots, dst_sines, tap_ids, tap_sums, sparse_taps,
                   sparse_weights, sparse_used, bases, shapes, b):
    """Mark texel (r, c) (row b of the band) that its footprint's patch cannot serve.

    On a cube source with ``metric``: a sparse stencil of its exact samples
    (:func:`exact_cube_taps`) where there is room; else :data:`STAGED_TEXEL`.
    Returns the sparse weights used.
    """
    bases[b, c] = STAGED_TEXEL
    if source.kind != CUBE or not metric:
        return sparse_used
    listed, total = exact_cube_taps(source, target, src_from_dst, r, c, gr, gc, supersample,
                                    density, fewest, most, tap_roots, dst_sines, tap_ids,
                                    tap_sums)
    if listed == 0 or total <= 0.0:
        return sparse_used
    kept = sparse_stencil(tap_ids, tap_sums, listed, WEIGHT_SCALE / total, sparse_taps,
                          sparse_weights, sparse_used, sparse_taps.shape[0])
    if kept == 0:
        return sparse_used
    bases[b, c] = SPARSE_TEXEL
    shapes[b, c] = kept
    return sparse_used + kept


@jit
def exact_cube_taps(source, target, src_from_dst, r, c, gr, gc, supersample, density, fewest,
                    most, tap_roots, dst_sines, tap_ids, tap_sums):
    """The taps and metric weights of destination texel (r, c)'s exact samples on a cube source.

    The staged path's samples (``envmap.kernels.supersample``): k as
    ``sample_counts_of_points`` counts it (``supersample`` > 0: that k), each
    sample's own direction and point, its taps' weights as
    ``average_subsamples`` takes them: inside a face from ``tap_roots``,
    past an edge by the seamless rules of
    :func:`envmap.kernels.filters.sample_bilinear_metric` (the neighbour
    face's texel, the fourth tap at a cube corner skipped).  ``(gr, gc)``
    is the texel's cell on a cube destination.

    Returns
    -------
    listed, total : int, float
        The distinct taps listed in ``tap_ids`` / ``tap_sums`` (flat source
        texels, their summed weights) and the weights' total; 0 taps for a
        texel that sees nothing or whose samples would list more than
        ``tap_ids`` holds.
    """
    cube = np.int64(CUBE)         # not a literal: the helpers keep one compiled signature
    src_height = source.height
    src_width = source.width
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_face = source.face_size
    dst_kind = target.kind
    dst_face = target.face_size
    dst_basis = target.basis
    dst_grid = target.grid
    dst_origin = target.origin
    height = target.height
    width = target.width
    cell = dst_grid[gr, gc] if dst_kind == CUBE else 0
    if dst_kind == CUBE and cell == NO_CELL:
        return 0, 0.0
    k = supersample
    if k == 0:
        x, y, z, seen = texel_direction(dst_kind, c + 0.5, r + 0.5, height, width, dst_basis,
                                        dst_grid, dst_face)
        if not seen:
            return 0, 0.0
        sx_, sy_, sz_ = rotated(src_from_dst, x, y, z)
        scol, srow, ks = image_point(cube, sx_, sy_, sz_, src_height, src_width, src_basis,
                                     src_origin, src_axis_cell, src_face)
        k = samples_per_axis(
            texel_solid_angle(dst_kind, c + 0.5, r + 0.5, height, width, dst_face, dst_origin,
                              cell),
            texel_solid_angle(cube, scol, srow, src_height, src_width, src_face, src_origin, ks),
            density, fewest, most)
    if 4 * k * k > tap_ids.shape[0]:
        return 0, 0.0
    inv = 1.0 / k
    dst_scale = (TWO_PI / width) * (PI / height)
    dst_floor = math.sin(0.5 * PI / height)
    listed = np.int64(0)
    total = 0.0
    for sy in range(k):
        row = r + (sy + 0.5) * inv
        share = 1.0
        if dst_kind == LATLONG:
            share = dst_scale * max(sin_pi_rows(row, height, dst_sines), dst_floor)
        for sx in range(k):
            col = c + (sx + 0.5) * inv
            if dst_kind == CUBE:
                x, y, z, seen = cube_face_direction(cell, (col - gc * dst_face) / dst_face,
                                                    (row - gr * dst_face) / dst_face, dst_basis)
                share = cube_texel_solid_angle(col - gc * dst_face, row - gr * dst_face,
                                               dst_face)
            else:
                x, y, z, seen = texel_direction(dst_kind, col, row, height, width, dst_basis,
                                                dst_grid, dst_face)
            if not seen:
                continue
            sx_, sy_, sz_ = rotated(src_from_dst, x, y, z)
            scol, srow, ks = image_point(cube, sx_, sy_, sz_, src_height, src_width, src_basis,
                                         src_origin, src_axis_cell, src_face)
            i0, j0, tx, ty = sample_cell(scol, srow)
            root = share / math.sqrt(max(texel_solid_angle(
                cube, scol, srow, src_height, src_width, src_face, src_origin, ks), 1e-300))
            inside = inside_image_or_cell(cube, i0, j0, src_height, src_width, ks, src_origin,
                                          src_face)
            for dj in range(2):
                wy = ty if dj == 1 else 1.0 - ty
                for di in range(2):
                    w = (tx if di == 1 else 1.0 - tx) * wy
                    if inside:
                        tap = (j0 + dj) * src_width + i0 + di
                        w *= tap_roots[j0 + dj - src_origin[ks, 0], i0 + di - src_origin[ks, 1]]
                    else:
                        if w == 0.0 or past_cube_corner(cube, i0 + di, j0 + dj, ks, src_origin,
                                                        src_face):
                            continue
                        tr, tc, _ = resolve_tap(cube, i0 + di, j0 + dj, src_height, src_width,
                                                ks, src_basis, src_origin, src_axis_cell,
                                                src_face)
                        tap = tr * src_width + tc
                        w *= math.sqrt(texel_solid_angle(cube, i0 + di + 0.5, j0 + dj + 0.5,
                                                         src_height, src_width, src_face,
                                                         src_origin, ks))
                    w *= root
                    total += w
                    listed = listed_tap(tap_ids, tap_sums, listed, tap, w)
    return listed, total


@jit
def rotated(rotation, x, y, z):
    """rotation @ (x, y, z)."""
    return (rotation[0, 0] * x + rotation[0, 1] * y + rotation[0, 2] * z,
            rotation[1, 0] * x + rotation[1, 1] * y + rotation[1, 2] * z,
            rotation[2, 0] * x + rotation[2, 1] * y + rotation[2, 2] * z)


@jit
def listed_tap(tap_ids, tap_sums, listed, tap, weight):
    """Add ``weight`` to tap ``tap`` of the first ``listed`` of a sparse stencil's; the new count."""
    for q in range(listed):
        if tap_ids[q] == tap:
            tap_sums[q] += weight
            return listed
    tap_ids[listed] = tap
    tap_sums[listed] = weight
    return listed + 1


@jit
def sparse_stencil(tap_ids, tap_sums, listed, scale, sparse_taps, sparse_weights, start, room):
    """A sparse stencil's taps and uint16 weights from ``start`` on: how many (0: no room).

    The weights are ``tap_sums`` x ``scale`` in whole steps, the rounding's
    residue on the largest; taps whose weight rounds to 0 are dropped.
    """
    kept = 0
    given = 0
    largest = start
    for q in range(listed):
        step = int(tap_sums[q] * scale + 0.5)
        if step == 0:
            continue
        if kept == MAX_SPARSE_TAPS or start + kept >= room:
            return 0
        n = start + kept
        sparse_taps[n] = tap_ids[q]
        sparse_weights[n] = step
        given += step
        if step > sparse_weights[largest]:
            largest = n
        kept += 1
    if kept:
        sparse_weights[largest] += WEIGHT_SCALE - given
    return kept


@jit_parallel_blend
def apply_sparse(flat, texels, starts, taps, weights, out):
    """Blend the sparse stencils (:data:`SPARSE_TEXEL`) of the source.

    Parameters
    ----------
    flat : (Hs * Ws, C) float32
        The source image, one row per texel.
    texels : (n,) int64
        The destination texels (flat, row * Wd + column) with sparse stencils.
    starts : (n + 1,) int64
        Where each one's taps begin in ``taps`` and ``weights`` (and the last ends).
    taps, weights : (m,) int32, (m,) uint16
        Flat source texels and their weights in steps of 1 / :data:`WEIGHT_SCALE`.
    out : (Hd * Wd, C) float32
    """
    channels = out.shape[1]
    step = np.float32(1.0 / WEIGHT_SCALE)
    for t in prange(texels.shape[0]):
        texel = texels[t]
        for ch in range(channels):
            total = np.float32(0.0)
            for n in range(starts[t], starts[t + 1]):
                total += np.float32(weights[n]) * step * flat[taps[n], ch]
            out[texel, ch] = total


@jit_parallel_blend
def apply_stencils(flat, src_width, bases, shapes, weights, tile_offsets, row_start,
                   alpha_channel, fill, out):
    """Blend each texel's stencil (:func:`footprint_stencils`) of the source.

    Parameters
    ----------
    flat : (Hs * Ws * C,) float32
        The source image, flattened.
    src_width : int
        Source width Ws.
    bases, shapes : (rows, Wd) int32, (rows, Wd) uint8
        The stencils of destination rows from ``row_start`` on.
    weights : (m,) uint16
        Their weights, row by row.
    tile_offsets : (rows, ceil(Wd / TILE_COLUMNS)) int64
        Where the weights of texel (b, t * TILE_COLUMNS) begin.
    alpha_channel, fill
        Texels marked :data:`FILL_TEXEL` get ``fill`` (0 in alpha); those
        marked :data:`STAGED_TEXEL` stay as they are.
    out : (Hd, Wd, C) float32

    Notes
    -----
    In parallel over tiles of :data:`TILE_ROWS` x :data:`TILE_COLUMNS`
    texels, whose taps stay in cache where a whole row's would not (as in
    ``envmap.kernels.plan.gather_direct``); each texel's sums are kept in locals and stored
    once (a sum in ``out`` would be loaded and stored again for every tap:
    the compiler cannot tell ``out`` from ``flat``).  Three channels, the
    common case, are spelled out so that the compiler unrolls them.
    """
    channels = out.shape[2]
    step = np.float32(1.0 / WEIGHT_SCALE)
    stride = np.uint64(src_width * channels)
    texel_step = np.uint64(channels)
    rows, columns = bases.shape
    tiles_across = (columns + TILE_COLUMNS - 1) // TILE_COLUMNS
    tiles_down = (rows + TILE_ROWS - 1) // TILE_ROWS
    for tile in prange(tiles_down * tiles_across):
        first_row = (tile // tiles_across) * TILE_ROWS
        tile_column = tile % tiles_across
        for b in range(first_row, min(first_row + TILE_ROWS, rows)):
            apply_tile_row(flat, bases[b], shapes[b], weights, tile_offsets[b, tile_column],
                           tile_column * TILE_COLUMNS,
                           min((tile_column + 1) * TILE_COLUMNS, columns), stride, texel_step,
                           step, alpha_channel, fill, out[row_start + b])


@jit_blend
def apply_tile_row(flat, bases, shapes, weights, offset, first_column, stop_column, stride,
                   texel_step, step, alpha_channel, fill, out_row):
    """:func:`apply_stencils` of texels [first_column, stop_column) of one row."""
    channels = out_row.shape[1]
    for c in range(first_column, stop_column):
        base = bases[c]
        if base < 0:
            if base == FILL_TEXEL:
                for ch in range(channels):
                    out_row[c, ch] = 0.0 if ch == alpha_channel else fill
            continue
        shape = shapes[c]
        window_width = (shape & 15) + 1
        window_height = (shape >> 4) + 1
        first = np.uint64(base) * texel_step
        if channels == 3:
            s0 = np.float32(0.0)
            s1 = np.float32(0.0)
            s2 = np.float32(0.0)
            for dj in range(window_height):
                tap = first + np.uint64(dj) * stride
                for _ in range(window_width):
                    w = np.float32(weights[offset]) * step
                    offset += 1
                    s0 += w * flat[tap]
                    s1 += w * flat[tap + np.uint64(1)]
                    s2 += w * flat[tap + np.uint64(2)]
                    tap += np.uint64(3)
            out_row[c, 0] = s0
            out_row[c, 1] = s1
            out_row[c, 2] = s2
            continue
        for ch in range(channels):
            total = np.float32(0.0)
            at = offset
            for dj in range(window_height):
                tap = first + np.uint64(dj) * stride + np.uint64(ch)
                for _ in range(window_width):
                    total += np.float32(weights[at]) * step * flat[tap]
                    at += 1
                    tap += texel_step
            out_row[c, ch] = total
        offset += window_width * window_height

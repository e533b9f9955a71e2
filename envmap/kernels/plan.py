"""Two-stage conversion: compute where each destination texel samples, then gather.

Stage one does all the projection maths, in chunks of rows (orchestrated by
``envmap.sampling.plan.compute_plan_rows``): :func:`plan_directions` finds each
destination texel's direction in the source frame, then :func:`plan_taps`
(or, on a lat-long source, :func:`plan_taps_from_angles` after a vectorised
arctangent) turns it into a plan entry.  Stage two only filters:
:func:`gather_direct` blends the four taps the plan resolved, and
:func:`gather_leftovers` (bilinear) or :func:`gather_general` (other filters)
run the seamless filters where it could not.  A plan depends on the geometry
alone (layouts, sizes, presets, rotation), so repeated conversions with the
same geometry reuse it and pay for the gather only.

A plan stores, per destination texel, a tap code (the flat index of the
top-left bilinear tap where the gather can read the four taps directly, else
an encoding of the tap for the general path, or :data:`NO_DIRECTION`) and the
sample's fractional position between the taps.

The hot loops call the per-projection formulas of
:mod:`envmap.kernels.geometry` directly rather than their dispatchers
(``image_point``, ``texel_direction``) where they can: measured on one
thread, going through a dispatcher cost 12-30 ns more per texel than the
formulas it dispatches to (the cube branches: 26 -> 14 ns per texel for
destination directions, 44 -> 13.5 ns for source coordinates).
"""
from __future__ import annotations

import math

import numpy as np

from .codes import ANGULAR, BILINEAR, CUBE, LATLONG, MIRRORBALL, NO_CELL
from .filters import sample_weighted
from .geometry import (
    FACE_EDGE_INSIDE,
    cube_face_direction,
    cube_face_uv,
    disk_rim_point,
    image_point,
    latlong_direction,
    latlong_uv_of_angles,
    texel_direction,
)
from .jit import jit, jit_blend, jit_parallel, jit_parallel_blend, prange
from .taps import sample_cell

NO_DIRECTION = -1
"""Plan tap code: the destination texel sees no direction (it gets the fill)."""
FRACTION_SCALE = 65536.0
"""Plan fractions are stored as uint16 steps of 1 / 65536 texel."""
LAST_STEP = 65535
"""The largest stored fraction (it also takes the sliver just below the next texel)."""
TILE_ROWS = 32
TILE_COLUMNS = 32
"""Output tile of the direct gather (see :func:`gather_direct`)."""


@jit
def encode_general(i0, j0, width):
    """Tap code (<= -2) of a sample for the general path, from its top-left tap."""
    return -2 - ((j0 + 1) * (width + 2) + (i0 + 1))


@jit
def decode_general(code, width):
    """(i0, j0) of a general-path tap code."""
    value = -2 - code
    return value % (width + 2) - 1, value // (width + 2) - 1


@jit
def latlong_axis_tables(height, width, columns, rows):
    """Per-column and per-row factors of lat-long texel-centre directions.

    Parameters
    ----------
    height, width : int
        The lat-long's size.
    columns : (W, 3) float64
        Gets the direction at the longitude of column c on the equator,
        (sin lon, 0, cos lon).
    rows : (H, 3) float64
        Gets the direction at the latitude of row r on the prime meridian,
        (0, sin lat, cos lat).

    Notes
    -----
    The direction of texel (r, c) is then (columns[c, 0] rows[r, 2],
    rows[r, 1], columns[c, 2] rows[r, 2]): the very products
    :func:`envmap.kernels.geometry.latlong_direction` forms, with the sines
    and cosines taken once per column and row instead of once per texel.
    """
    for c in range(width):
        x, y, z, _ = latlong_direction((c + 0.5) / width, 0.5)
        columns[c, 0] = x
        columns[c, 1] = y
        columns[c, 2] = z
    for r in range(height):
        x, y, z, _ = latlong_direction(0.5, (r + 0.5) / height)
        rows[r, 0] = x
        rows[r, 1] = y
        rows[r, 2] = z


@jit
def plan_directions(target, latlong_columns, latlong_rows, src_from_dst, row_first, row_stop,
                    xyz):
    """Source-frame directions of the texel centres of destination rows [row_first, row_stop).

    Parameters
    ----------
    target : Layout
        The destination's :class:`~envmap.kernels.layout.Layout`.
    latlong_columns, latlong_rows : (Wd, 3), (Hd, 3) float64
        :func:`latlong_axis_tables` of a lat-long destination (unused otherwise).
    src_from_dst : (3, 3) float64
        Rotation from destination to source frame.
    row_first, row_stop : int
    xyz : (>= (row_stop - row_first) * Wd, 3) float64
        Filled row by row; NaN where the texel sees no direction.  Disk
        texels whose centre is off the disk but which overlap it take the
        rim point nearest their centre.
    """
    # the layout's fields, passed on one by one (see kernels.taps)
    dst_kind = target.kind
    dst_height = target.height
    dst_width = target.width
    dst_basis = target.basis
    dst_grid = target.grid
    dst_face = target.face_size
    dst_disk = dst_kind == MIRRORBALL or dst_kind == ANGULAR
    n = 0
    for r in range(row_first, row_stop):
        row = r + 0.5
        for c in range(dst_width):
            col = c + 0.5
            if dst_kind == LATLONG:
                scale = latlong_rows[r, 2]
                x = latlong_columns[c, 0] * scale
                y = latlong_rows[r, 1]
                z = latlong_columns[c, 2] * scale
                ok = True
            elif dst_kind == CUBE:
                # texel_direction's cube branch, spelled out so that the
                # cell lookup and face coordinates cost a few operations
                cell_column = int(math.floor(col / dst_face))
                cell_row = int(math.floor(row / dst_face))
                cell = dst_grid[cell_row, cell_column]
                ok = cell != NO_CELL
                if ok:
                    x, y, z, ok = cube_face_direction(cell, (col - cell_column * dst_face) / dst_face,
                                                      (row - cell_row * dst_face) / dst_face,
                                                      dst_basis)
                else:
                    x = y = z = 0.0
            else:
                x, y, z, ok = texel_direction(dst_kind, col, row, dst_height, dst_width,
                                              dst_basis, dst_grid, dst_face)
                if not ok and dst_disk:
                    rim_col, rim_row, touches = disk_rim_point(col, row, dst_height, dst_width)
                    if touches:
                        x, y, z, ok = texel_direction(dst_kind, rim_col, rim_row, dst_height,
                                                      dst_width, dst_basis, dst_grid, dst_face)
            if ok:
                xyz[n, 0] = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
                xyz[n, 1] = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
                xyz[n, 2] = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
            else:
                xyz[n, 0] = math.nan
                xyz[n, 1] = math.nan
                xyz[n, 2] = math.nan
            n += 1


@jit
def store_tap(src_kind, src_height, src_width, src_origin, src_face, scol, srow, cell,
              taps, fractions, b, c):
    """Write the plan entry of a sample at source texel coordinates (scol, srow).

    ``src_kind``, ``src_height``, ``src_width``, ``src_origin`` (6, 2) int64
    and ``src_face`` are the source's layout fields (one by one: this runs
    per texel, see :mod:`envmap.kernels.taps`), ``cell`` the cube cell of
    the point; the entry goes to ``taps[b, c]`` and ``fractions[b, c]``.

    The sample sits at (i0 + 0.5 + fx, j0 + 0.5 + fy), with (i0, j0) its
    top-left bilinear tap and (fx, fy) in [0, 1) stored as multiples of
    1 / 65536 (rounded to the nearest; the last step, 65535, also takes the
    sliver just below the next texel).  The tap code is the flat index
    ``j0 * Ws + i0`` where all four taps lie inside the image (lat-long) or
    the sampled cell (cube), so the gather reads them directly; elsewhere
    :func:`encode_general` of (i0, j0).
    """
    i0, j0, tx, ty = sample_cell(scol, srow)
    step_x = min(int(tx * FRACTION_SCALE + 0.5), LAST_STEP)
    step_y = min(int(ty * FRACTION_SCALE + 0.5), LAST_STEP)
    if src_kind == CUBE:
        # the entry does not name the cell, which is found again from the
        # point: one rounded onto the cell's far edge (a direction on a cube
        # edge, kept inside its cell by FACE_EDGE_INSIDE) would be read from
        # the neighbouring cell, so it stays a step inside
        end_i = src_origin[cell, 1] + src_face
        end_j = src_origin[cell, 0] + src_face
        if i0 + 0.5 + step_x / FRACTION_SCALE >= end_i:
            step_x = int((end_i - i0 - 0.5) * FRACTION_SCALE) - 1
        if j0 + 0.5 + step_y / FRACTION_SCALE >= end_j:
            step_y = int((end_j - j0 - 0.5) * FRACTION_SCALE) - 1
    fractions[b, c, 0] = step_x
    fractions[b, c, 1] = step_y
    if src_kind == LATLONG:
        low_i, high_i, low_j, high_j = 0, src_width - 1, 0, src_height - 1
    elif src_kind == CUBE:
        low_i = src_origin[cell, 1]
        low_j = src_origin[cell, 0]
        high_i = low_i + src_face - 1
        high_j = low_j + src_face - 1
    else:
        low_i, high_i, low_j, high_j = 1, 0, 1, 0  # disks: always the general path
    if low_i <= i0 and i0 < high_i and low_j <= j0 and j0 < high_j:
        taps[b, c] = j0 * src_width + i0
    else:
        taps[b, c] = encode_general(i0, j0, src_width)


@jit
def plan_taps(source, xyz, row_first, row_stop, taps, fractions):
    """Plan entries of band rows [row_first, row_stop) from their source-frame directions.

    Parameters
    ----------
    source : Layout
        The source's :class:`~envmap.kernels.layout.Layout`.
    xyz : (>= (row_stop - row_first) * Wd, 3) float64
        As written by :func:`plan_directions` for those rows.
    row_first, row_stop : int
    taps, fractions : (B, Wd) int32, (B, Wd, 2) uint16
        The band's plan.
    """
    src_kind = source.kind
    src_height = source.height
    src_width = source.width
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_face = source.face_size
    width = taps.shape[1]
    n = 0
    for b in range(row_first, row_stop):
        for c in range(width):
            x = xyz[n, 0]
            y = xyz[n, 1]
            z = xyz[n, 2]
            n += 1
            if math.isnan(x):
                taps[b, c] = NO_DIRECTION
                fractions[b, c, 0] = 0
                fractions[b, c, 1] = 0
                continue
            if src_kind == CUBE:
                # image_point's cube branch, spelled out (see plan_directions)
                cell, u, v = cube_face_uv(x, y, z, src_basis, src_axis_cell)
                scol = src_origin[cell, 1] + min(u, FACE_EDGE_INSIDE) * src_face
                srow = src_origin[cell, 0] + min(v, FACE_EDGE_INSIDE) * src_face
            else:
                scol, srow, cell = image_point(src_kind, x, y, z, src_height, src_width,
                                               src_basis, src_origin, src_axis_cell, src_face)
            store_tap(src_kind, src_height, src_width, src_origin, src_face, scol, srow, cell,
                      taps, fractions, b, c)


@jit
def plan_taps_from_angles(source, lon, lat, row_first, row_stop, taps, fractions):
    """Plan entries on a lat-long source from each texel's longitude and latitude.

    Parameters
    ----------
    source : Layout
        The lat-long source's :class:`~envmap.kernels.layout.Layout`.
    lon, lat : (>= (row_stop - row_first) * Wd,) float64
        ``atan2(x, z)`` and ``atan2(y, sqrt(x^2 + z^2))`` of the
        :func:`plan_directions` output (NaN: no direction), computed in bulk
        by the caller.
    row_first, row_stop, taps, fractions
        As for :func:`plan_taps`.
    """
    src_height = source.height
    src_width = source.width
    src_origin = source.origin
    width = taps.shape[1]
    n = 0
    for b in range(row_first, row_stop):
        for c in range(width):
            if math.isnan(lon[n]):
                taps[b, c] = NO_DIRECTION
                fractions[b, c, 0] = 0
                fractions[b, c, 1] = 0
            else:
                u, v = latlong_uv_of_angles(lon[n], lat[n])
                store_tap(LATLONG, src_height, src_width, src_origin, 1, u * src_width,
                          v * src_height, NO_CELL, taps, fractions, b, c)
            n += 1


@jit_blend
def bilerp(flat, p, step_x, step_y, tx, ty):
    """Bilinear blend of flat[p], flat[p + step_x], flat[p + step_y], flat[p + step_x + step_y].

    Two lerps along x, then one along y, in the precision of ``flat`` and
    ``tx``/``ty``: fewer operations than the four-weight sum, and the exact
    value wherever the taps are equal.  ``p``, ``step_x`` and ``step_y`` are
    uint64 (no wrap-around test per load).
    """
    top = flat[p]
    top += tx * (flat[p + step_x] - top)
    bottom = flat[p + step_y]
    bottom += tx * (flat[p + step_y + step_x] - bottom)
    return top + ty * (bottom - top)


@jit_parallel_blend
def gather_direct(flat, width, taps, fractions, row_start, out, tile_sums):
    """Bilinear samples whose four taps the plan resolved, straight from ``flat``.

    Parameters
    ----------
    flat : (Hs * Ws * C,) float32
        The source image, flattened.
    width : int
        Source width Ws.
    taps, fractions : (B, Wd) int32, (B, Wd, 2) uint16
        A band of the plan; texels with a negative tap code are left alone
        (:func:`gather_general` fills them).
    row_start : int
        Output row of the band's first row.
    out : (Hd, Wd, C) float32
    tile_sums : (gather_tile_count(B, Wd),) float32
        Filled with the sum of each tile's output values: finite unless a
        tap read a NaN or Inf (the lerps carry them even at weight 0) or the
        sum overflowed, so a finite total proves every value read was finite
        without a pass over the source.

    Notes
    -----
    The band is walked in tiles of :data:`TILE_ROWS` x :data:`TILE_COLUMNS`
    texels, in parallel over tiles: neighbouring output texels read
    neighbouring source texels, so a tile's taps stay in cache where a whole
    output row (on a cube face near the poles, a long curve across the
    lat-long) would not.  Measured on lat-long 4096 -> 1024² faces, one
    thread: 16 x 128 tiles 1.6x faster than rows on the side faces, 1.25x on
    the polar ones; square 32 x 32 tiles another 8-9 % on the whole (12 % on
    the polar faces, whose taps fan out across the lat-long's top and bottom
    rows) and 1-7 % on the way back.
    """
    channels = out.shape[2]
    # unsigned offsets: a signed index costs a wrap-around test per load
    # (negative indices count from the end), 15-20 % of this loop's time
    texel_step = np.uint64(channels)
    stride = np.uint64(width * channels)
    step = np.float32(1.0 / FRACTION_SCALE)
    rows, columns = taps.shape
    tiles_across = (columns + TILE_COLUMNS - 1) // TILE_COLUMNS
    tiles_down = (rows + TILE_ROWS - 1) // TILE_ROWS
    for tile in prange(tiles_down * tiles_across):
        first_row = (tile // tiles_across) * TILE_ROWS
        first_column = (tile % tiles_across) * TILE_COLUMNS
        total = np.float32(0.0)
        for b in range(first_row, min(first_row + TILE_ROWS, rows)):
            out_row = out[row_start + b]
            tap_row = taps[b]
            fraction_row = fractions[b]
            for c in range(first_column, min(first_column + TILE_COLUMNS, columns)):
                t = tap_row[c]
                if t < 0:
                    continue
                # float32 throughout (see bilerp)
                tx = np.float32(fraction_row[c, 0]) * step
                ty = np.float32(fraction_row[c, 1]) * step
                if channels == 3:
                    # a literal channel count lets the compiler unroll the texel
                    # and fold the offsets of its taps
                    p = np.uint64(t) * np.uint64(3)
                    red = bilerp(flat, p, np.uint64(3), stride, tx, ty)
                    green = bilerp(flat, p + np.uint64(1), np.uint64(3), stride, tx, ty)
                    blue = bilerp(flat, p + np.uint64(2), np.uint64(3), stride, tx, ty)
                    out_row[c, 0] = red
                    out_row[c, 1] = green
                    out_row[c, 2] = blue
                    total += red + green + blue
                else:
                    p = np.uint64(t) * texel_step
                    for ch in range(channels):
                        value = bilerp(flat, p + np.uint64(ch), texel_step, stride, tx, ty)
                        out_row[c, ch] = value
                        total += value
        tile_sums[tile] = total


def gather_tile_count(rows: int, columns: int) -> int:
    """Number of tiles :func:`gather_direct` walks in a band of rows x columns texels."""
    return (-(-rows // TILE_ROWS)) * (-(-columns // TILE_COLUMNS))


@jit
def sample_planned(src, src_kind, src_basis, src_origin, src_axis_cell, src_grid, src_face,
                   tap, fraction_x, fraction_y, filter_code, alpha_channel, fill, r, c, out):
    """Sample one destination texel (r, c) from its plan entry, through the seamless filters.

    ``src`` is the source image and ``src_*`` its layout's fields (one by
    one: this runs per texel, see :mod:`envmap.kernels.taps`).  Texels with
    tap code :data:`NO_DIRECTION` get ``fill`` (0 in alpha); the others are
    sampled with :func:`envmap.kernels.filters.sample_weighted`.
    """
    channels = src.shape[2]
    width = src.shape[1]
    if tap == NO_DIRECTION:
        for ch in range(channels):
            out[r, c, ch] = 0.0 if ch == alpha_channel else fill
        return
    if tap >= 0:
        i0 = tap % width
        j0 = tap // width
    else:
        i0, j0 = decode_general(tap, width)
    col = i0 + 0.5 + fraction_x * (1.0 / FRACTION_SCALE)
    row = j0 + 0.5 + fraction_y * (1.0 / FRACTION_SCALE)
    cell = 0
    if src_kind == CUBE:
        cell = src_grid[int(row // src_face), int(col // src_face)]
    for ch in range(channels):
        out[r, c, ch] = 0.0
    weight = sample_weighted(src, src_kind, col, row, cell, filter_code, src_basis,
                             src_origin, src_axis_cell, src_face, 1.0, out, r, c)
    scale = 1.0 / weight
    for ch in range(channels):
        out[r, c, ch] *= scale


@jit_parallel
def gather_general(src, source, taps, fractions, filter_code, alpha_channel, fill, row_start,
                   out):
    """Every texel of a band through the seamless filters (nearest and bicubic plans).

    Parameters
    ----------
    src : (Hs, Ws, C) float32
        The source image.
    source : Layout
        Its :class:`~envmap.kernels.layout.Layout`.
    taps, fractions, row_start, out
        As for :func:`gather_direct`.
    filter_code : int
    alpha_channel : int
        The alpha channel, or ``NO_CHANNEL``.
    fill : float
        Value of texels that see no direction (0 in alpha).
    """
    src_kind = source.kind
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_grid = source.grid
    src_face = source.face_size
    for b in prange(taps.shape[0]):
        for c in range(out.shape[1]):
            sample_planned(src, src_kind, src_basis, src_origin, src_axis_cell, src_grid,
                           src_face, taps[b, c], fractions[b, c, 0], fractions[b, c, 1],
                           filter_code, alpha_channel, fill, row_start + b, c, out)


@jit_parallel
def gather_leftovers(src, source, taps, fractions, leftovers, alpha_channel, fill, row_start,
                     out):
    """The bilinear samples :func:`gather_direct` leaves: those listed in ``leftovers``.

    Parameters as :func:`gather_general`; ``leftovers`` (K,) int64 holds the band-relative flat indices
    ``b * Wd + c`` of the texels whose tap code is negative (see
    ``envmap.sampling.plan.SamplingPlan``), so this pass costs nothing where the gather
    could read every sample directly.
    """
    src_kind = source.kind
    src_basis = source.basis
    src_origin = source.origin
    src_axis_cell = source.axis_cell
    src_grid = source.grid
    src_face = source.face_size
    width = out.shape[1]
    for k in prange(leftovers.shape[0]):
        b = leftovers[k] // width
        c = leftovers[k] % width
        sample_planned(src, src_kind, src_basis, src_origin, src_axis_cell, src_grid,
                       src_face, taps[b, c], fractions[b, c, 0], fractions[b, c, 1],
                       BILINEAR, alpha_channel, fill, row_start + b, c, out)


"""Which stored texel an integer tap reads: the one place seamlessness lives.

A filter asks for taps (i, j) around a sample point; :func:`resolve_tap`
says which texel of the source each one is.  Taps outside the image or
outside the sampled cell are made seamless:

* lat-long: columns wrap; a row past a pole continues on the opposite
  meridian (row -1 is row 0 shifted by half the width);
* cube cells: a tap past a face edge is the texel of the neighbouring face
  that the tap's direction (on the extended face plane) lands in;
* mirror ball and angular map: taps whose centre lies off the disk are
  dropped (the filters renormalise the remaining weights).

The helpers here find a sample's taps (:func:`sample_cell`), say when the
rules are not needed (:func:`inside_image_or_cell`) and what the rules do at
cube corners and disk rims (:func:`past_cube_corner`, :func:`disk_fallback`).

They run once or more per tap, so they take a layout's fields one by one
rather than a :class:`~envmap.kernels.layout.Layout`: a call of a compiled
function updates the reference count of every array it is passed (measured:
passing the four arrays of a layout made the plan 1.5 times, bilinear
samples 1.1-1.3 times as slow).
"""

from __future__ import annotations

import math

from .codes import ANGULAR, CUBE, LATLONG, MIRRORBALL
from .geometry import cube_face_direction, cube_face_uv
from .jit import jit


@jit
def resolve_tap(kind, i, j, height, width, k, cell_basis, cell_origin, axis_cell, face_size):
    """Stored texel of the integer tap (i, j): (row, column, valid).

    Parameters
    ----------
    kind : int
        The source's projection code.
    i, j : int
        Tap column and row; may lie outside the image or the cell.
    height, width : int
        The source's size.
    k : int
        The cube cell the sample point lies in (ignored for other projections).
    cell_basis, cell_origin, axis_cell : (6, 3, 3) float64, (6, 2) int64, (6,) int64
        The source's cube tables.
    face_size : int

    Returns
    -------
    row, col : int
        The texel read (inside the image).
    valid : bool
        False for a disk tap whose centre is off the disk.
    """
    if kind == LATLONG:
        if j < 0:
            j = -1 - j
            i += width // 2
        elif j >= height:
            j = 2 * height - 1 - j
            i += width // 2
        j = min(max(j, 0), height - 1)
        return j, i % width, True
    if kind == MIRRORBALL or kind == ANGULAR:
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
    if kind != CUBE:
        return False
    li = i - cell_origin[k, 1]
    lj = j - cell_origin[k, 0]
    return (li < 0 or li >= face_size) and (lj < 0 or lj >= face_size)


@jit
def texel_cell(grid, face_size, r, c):
    """(cell, grid row, grid column) of cube-layout texel (r, c); ``NO_CELL`` where empty.

    ``grid`` (GR, GC) int64 is the layout's cell index at each grid position.
    Every point of the texel, supersamples included, lies in that cell.
    """
    cell_row = r // face_size
    cell_column = c // face_size
    return grid[cell_row, cell_column], cell_row, cell_column


@jit
def disk_fallback(col, row, height, width):
    """Nearest texel (row, column) whose centre is inside the disk, for a point near the rim."""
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
def inside_image_or_cell(kind, i0, j0, height, width, k, cell_origin, face_size):
    """Whether the 2 x 2 taps from (i0, j0) lie inside a lat-long image or cube cell ``k``.

    Such taps need none of the seamless tap rules (False for disks).
    """
    if kind == LATLONG:
        return 0 <= i0 and i0 < width - 1 and 0 <= j0 and j0 < height - 1
    if kind == CUBE:
        low_i = cell_origin[k, 1]
        low_j = cell_origin[k, 0]
        return (low_i <= i0 and i0 < low_i + face_size - 1
                and low_j <= j0 and j0 < low_j + face_size - 1)
    return False

"""Scalar projection formulas (docs/conventions.md §3 and §4), compiled for use inside kernels.

Every function works on one direction or one image point in float64 and
returns plain tuples, so callers in hot loops allocate nothing.  Image points
are continuous coordinates ``(u, v)`` in [0, 1], ``u`` to the right and ``v``
down; a texel's centre is at ``((i + 0.5) / W, (j + 0.5) / H)``.

Another pixel-centre rule, texel i of N at ``u = (i + o) / (N - s)`` per axis
(``envmap.projections.presets.PIXEL_RULES``), enters only the step between
image points and continuous texel coordinates (:func:`image_point`,
:func:`texel_direction`, :func:`texel_coordinate`, :func:`image_fraction`):
texel i still covers the coordinates [i, i + 1) with its centre at i + 0.5,
so taps, filters and footprints are the same for every rule.  The default
(o, s) = (0.5, 0) is the identity, bit for bit.

Cube cells are described by the tables of a
:class:`~envmap.kernels.layout.Layout` (``basis``, ``origin``,
``axis_cell``, ``grid``); every function takes the ones it reads.
"""

from __future__ import annotations

import math

from .arctan import atan2
from .codes import (
    CUBE,
    LATLONG,
    MIRRORBALL,
    NEGATIVE_X,
    NEGATIVE_Y,
    NEGATIVE_Z,
    NO_CELL,
    POSITIVE_X,
    POSITIVE_Y,
    POSITIVE_Z,
)
from .jit import jit

PI = math.pi
TWO_PI = 2.0 * math.pi
RIM_TOLERANCE = 1.0 + 1e-12
"""Disk points up to this radius count as on the rim: the forward maps of rim
directions can round to a radius a few ulps above 1."""
FACE_EDGE_INSIDE = 1.0 - 1e-12
"""Largest face coordinate a direction maps to, so that edges stay in their cell."""


@jit
def normalize(x: float, y: float, z: float) -> tuple[float, float, float, bool]:
    """Scale (x, y, z) to unit length without overflow or underflow.

    Returns the unit vector and ``True``, or zeros and ``False`` when the
    input is zero or not finite.
    """
    m = max(abs(x), abs(y), abs(z))
    if not (m > 0.0) or m == math.inf:
        return 0.0, 0.0, 0.0, False
    x /= m
    y /= m
    z /= m
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n, True


# --- lat-long -------------------------------------------------------------


@jit
def latlong_uv(x: float, y: float, z: float) -> tuple[float, float]:
    """(u, v) of a unit direction on the lat-long map (atan2 forms).

    With :func:`envmap.kernels.arctan.atan2` (2 ulp, about a quarter of the
    time of the C library's) and ``sqrt`` for ``hypot``: a unit direction
    cannot overflow, and a subnormal x or z only loses what the angle cannot
    show.
    """
    lon = atan2(x, z)
    lat = atan2(y, math.sqrt(x * x + z * z))
    return latlong_uv_of_angles(lon, lat)


@jit
def latlong_uv_of_angles(lon: float, lat: float) -> tuple[float, float]:
    """(u, v) on the lat-long map of longitude atan2(x, z) and latitude (radians)."""
    return 0.5 - lon / TWO_PI, 0.5 - lat / PI


@jit
def latlong_direction(u: float, v: float) -> tuple[float, float, float, bool]:
    """Unit direction seen at (u, v) of a lat-long map; always valid."""
    lon = PI * (1.0 - 2.0 * u)
    lat = PI * (0.5 - v)
    c = math.cos(lat)
    return math.sin(lon) * c, math.sin(lat), math.cos(lon) * c, True


# --- disks (mirror ball, angular map) ---------------------------------------


@jit
def disk_point(u: float, v: float) -> tuple[float, float, float, bool]:
    """Disk coordinates (p, q), their radius and whether they lie on the disk.

    Points up to :data:`RIM_TOLERANCE` count as on the rim and are pulled onto it.
    """
    p = 2.0 * u - 1.0
    q = 1.0 - 2.0 * v
    r = math.hypot(p, q)
    if r > RIM_TOLERANCE:
        return p, q, r, False
    if r > 1.0:
        p /= r
        q /= r
        r = 1.0
    return p, q, r, True


# --- mirror ball ------------------------------------------------------------


@jit
def mirrorball_uv(x: float, y: float, z: float) -> tuple[float, float]:
    """(u, v) of a unit direction on the mirror ball.

    The normal is ``normalize(d + (0, 0, 1))``.  For z < 0 it is written as
    ``(x, y) / h`` scaled by ``h / |d + Z| = 1 / sqrt(1 + (h / (1 - z))^2)``,
    with ``h = hypot(x, y)``: this avoids both the cancellation in ``1 + z``
    and the underflow of ``x^2 + y^2`` near -Z.  The single direction -Z maps
    to the top of the rim, (0.5, 0).
    """
    if z >= 0.0:
        n = math.sqrt(x * x + y * y + (1.0 + z) * (1.0 + z))
        return 0.5 * (1.0 + x / n), 0.5 * (1.0 - y / n)
    h = math.hypot(x, y)
    if h == 0.0:
        return 0.5, 0.0
    m = max(abs(x), abs(y))
    cx = x / m
    cy = y / m
    hn = math.hypot(cx, cy)
    t = h / (1.0 - z)
    f = 1.0 / (hn * math.sqrt(1.0 + t * t))
    return 0.5 * (1.0 + cx * f), 0.5 * (1.0 - cy * f)


@jit
def mirrorball_direction(u: float, v: float) -> tuple[float, float, float, bool]:
    """Reflected direction at (u, v) of the mirror ball; invalid off the disk."""
    p, q, r, ok = disk_point(u, v)
    if not ok:
        return 0.0, 0.0, 0.0, False
    nz = math.sqrt((1.0 - r) * (1.0 + r))
    return 2.0 * nz * p, 2.0 * nz * q, (1.0 - r) * (1.0 + r) * 2.0 - 1.0, True


# --- angular map ------------------------------------------------------------


@jit
def angular_uv(x: float, y: float, z: float) -> tuple[float, float]:
    """(u, v) of a unit direction on the angular map (radius = angle / pi).

    The single direction -Z maps to the top of the rim, (0.5, 0), as on the
    mirror ball.
    """
    h = math.hypot(x, y)
    if h == 0.0:
        if z >= 0.0:
            return 0.5, 0.5
        return 0.5, 0.0
    rho = math.atan2(h, z) / PI
    # the in-plane direction from components rescaled first: x / h loses every
    # digit when x and y are denormal
    m = max(abs(x), abs(y))
    cx = x / m
    cy = y / m
    n = math.hypot(cx, cy)
    return 0.5 * (1.0 + rho * cx / n), 0.5 * (1.0 - rho * cy / n)


@jit
def angular_direction(u: float, v: float) -> tuple[float, float, float, bool]:
    """Direction at (u, v) of the angular map; invalid off the disk."""
    p, q, rho, ok = disk_point(u, v)
    if not ok:
        return 0.0, 0.0, 0.0, False
    if rho == 0.0:
        return 0.0, 0.0, 1.0, True
    theta = PI * rho
    s = math.sin(theta) / rho
    return s * p, s * q, math.cos(theta), True


# --- cube -------------------------------------------------------------------


@jit
def major_axis(x: float, y: float, z: float) -> int:
    """Axis code (0..5 for +X -X +Y -Y +Z -Z) of a direction's largest component.

    Ties on cube edges and corners go to X before Y before Z, and a zero
    component counts as positive, so every direction has exactly one face.
    """
    ax = abs(x)
    ay = abs(y)
    az = abs(z)
    if ax >= ay and ax >= az:
        return POSITIVE_X if x >= 0.0 else NEGATIVE_X
    if ay >= az:
        return POSITIVE_Y if y >= 0.0 else NEGATIVE_Y
    return POSITIVE_Z if z >= 0.0 else NEGATIVE_Z


@jit
def cube_face_uv(x, y, z, cell_basis, axis_cell) -> tuple[int, float, float]:
    """Cell index and face (u, v) in [0, 1] of a direction on a cube layout.

    ``cell_basis`` (6, 3, 3) float64 and ``axis_cell`` (6,) int64 are the
    layout's tables (:class:`~envmap.kernels.layout.Layout`).
    """
    k = axis_cell[major_axis(x, y, z)]
    fx = cell_basis[k, 0, 0]
    fy = cell_basis[k, 0, 1]
    fz = cell_basis[k, 0, 2]
    ma = x * fx + y * fy + z * fz
    a = (x * cell_basis[k, 1, 0] + y * cell_basis[k, 1, 1] + z * cell_basis[k, 1, 2]) / ma
    b = -(x * cell_basis[k, 2, 0] + y * cell_basis[k, 2, 1] + z * cell_basis[k, 2, 2]) / ma
    return k, 0.5 * (a + 1.0), 0.5 * (b + 1.0)


@jit
def cube_face_direction(k, u, v, cell_basis) -> tuple[float, float, float, bool]:
    """Unit direction at face (u, v) of cell k: normalize(F + a R - b U).

    ``cell_basis`` (6, 3, 3) float64 holds each cell's rows F, R, U; a = 2u - 1, b = 2v - 1.
    """
    a = 2.0 * u - 1.0
    b = 2.0 * v - 1.0
    x = cell_basis[k, 0, 0] + a * cell_basis[k, 1, 0] - b * cell_basis[k, 2, 0]
    y = cell_basis[k, 0, 1] + a * cell_basis[k, 1, 1] - b * cell_basis[k, 2, 1]
    z = cell_basis[k, 0, 2] + a * cell_basis[k, 1, 2] - b * cell_basis[k, 2, 2]
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n, True


# --- disk rim -----------------------------------------------------------------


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


# --- pixel-centre rules ---------------------------------------------------------


@jit
def texel_coordinate(u, size, offset, shrink):
    """Continuous texel coordinate (centres at i + 0.5) of image fraction ``u`` on an axis
    of ``size`` texels whose texel i sits at ``(i + offset) / (size - shrink)``."""
    # written so that texel centres' constants, offset 0.5 and shrink 0, fold away
    return u * (size - shrink) - (offset - 0.5)


@jit
def image_fraction(coordinate, size, offset, shrink):
    """Image fraction ``u`` of a continuous texel coordinate: the inverse of
    :func:`texel_coordinate`."""
    return (coordinate - (0.5 - offset)) / (size - shrink)


# --- dispatch on projection code -------------------------------------------
#
# The dispatchers take a layout's fields, not a Layout: a call of a compiled
# function updates the reference count of every array it is passed, and these
# run once or more per sample (measured: with a Layout, whose four arrays
# they would pass on to their helpers, the plan took 1.5 times as long).


@jit
def image_point(kind, x, y, z, height, width, cell_basis, cell_origin, axis_cell, face_size,
                offset_x=0.5, shrink_x=0.0, offset_y=0.5, shrink_y=0.0):
    """Continuous texel coordinates (column, row) of a unit direction.

    Parameters
    ----------
    kind : int
        Projection code (:mod:`envmap.kernels.codes`).
    x, y, z : float
        A unit direction.
    height, width : int
        Image size.
    cell_basis, cell_origin, axis_cell : (6, 3, 3) float64, (6, 2) int64, (6,) int64
        The cube tables (:class:`~envmap.kernels.layout.Layout`).
    face_size : int
    offset_x, shrink_x, offset_y, shrink_y : float
        The pixel-centre rule across and down (texel i of N at (i + o) / (N - s),
        of a face's N on a cube); the default is texel centres.

    Returns
    -------
    col, row : float
        Texel (i, j) covers [i, i + 1) x [j, j + 1); its centre is (i + 0.5, j + 0.5).
    cell : int
        The cube cell (:data:`~envmap.kernels.codes.NO_CELL` for other projections).
    """
    if kind == CUBE:
        k, u, v = cube_face_uv(x, y, z, cell_basis, axis_cell)
        # keep points on a face's far edges inside its own cell
        u = min(u, FACE_EDGE_INSIDE)
        v = min(v, FACE_EDGE_INSIDE)
        col = cell_origin[k, 1] + texel_coordinate(u, face_size, offset_x, shrink_x)
        row = cell_origin[k, 0] + texel_coordinate(v, face_size, offset_y, shrink_y)
        return col, row, k
    if kind == LATLONG:
        u, v = latlong_uv(x, y, z)
    elif kind == MIRRORBALL:
        u, v = mirrorball_uv(x, y, z)
    else:
        u, v = angular_uv(x, y, z)
    return (texel_coordinate(u, width, offset_x, shrink_x),
            texel_coordinate(v, height, offset_y, shrink_y), NO_CELL)


@jit
def texel_direction(kind, col, row, height, width, cell_basis, cell_grid, face_size,
                    offset_x=0.5, shrink_x=0.0, offset_y=0.5, shrink_y=0.0):
    """Unit direction seen at continuous texel coordinates (column, row).

    Parameters
    ----------
    kind : int
        Projection code.
    col, row : float
    height, width : int
        Image size.
    cell_basis, cell_grid : (6, 3, 3) float64, (GR, GC) int64
        The cube cells' axes, and the cell index at each (grid row, grid
        column), :data:`~envmap.kernels.codes.NO_CELL` where the layout is empty.
    face_size : int
    offset_x, shrink_x, offset_y, shrink_y : float
        The pixel-centre rule, as for :func:`image_point`.

    Returns
    -------
    x, y, z : float
        The unit direction (zeros where invalid).
    valid : bool
        False off a disk and in the empty cells of a cross.
    """
    if kind == CUBE:
        gc = int(math.floor(col / face_size))
        gr = int(math.floor(row / face_size))
        if gr < 0 or gc < 0 or gr >= cell_grid.shape[0] or gc >= cell_grid.shape[1]:
            return 0.0, 0.0, 0.0, False
        k = cell_grid[gr, gc]
        if k == NO_CELL:
            return 0.0, 0.0, 0.0, False
        u = image_fraction(col - gc * face_size, face_size, offset_x, shrink_x)
        v = image_fraction(row - gr * face_size, face_size, offset_y, shrink_y)
        return cube_face_direction(k, u, v, cell_basis)
    u = image_fraction(col, width, offset_x, shrink_x)
    v = image_fraction(row, height, offset_y, shrink_y)
    if kind == LATLONG:
        return latlong_direction(u, v)
    if kind == MIRRORBALL:
        return mirrorball_direction(u, v)
    return angular_direction(u, v)

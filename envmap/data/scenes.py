"""Analytic environments: radiance as a pure function of direction.

Each scene is a vectorised NumPy function that takes unit directions in the
envmap frame (right-handed, +Y up, the lat-long centre is +Z) and returns linear
RGB radiance. Because a scene is known exactly in every direction, it is the
ground truth that projections, conversions and filters are scored against, and
the source of the files in ``samples/``.

Public names
------------
:func:`sky_scene`
    An HDR outdoor scene: sky gradient, textured ground, soft horizon and three
    small, very bright suns (listed in :data:`SUNS`).
:func:`orientation_pattern`
    An LDR pattern that makes mirrors and rotations obvious: a direction-coded
    colour, a 15-degree graticule and the labels "+X" ... "-Z" written around
    the six axes (listed in :data:`AXIS_LABELS`).
:func:`direction_colours`
    Exactly ``(d + 1) / 2``, for tests that decode directions from colours.
:func:`text_bitmap`
    The built-in 5x7 bitmap font (:data:`GLYPHS_5X7`) that writes the labels.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Sun",
    "SUNS",
    "AxisLabel",
    "AXIS_LABELS",
    "GLYPHS_5X7",
    "LABEL_CELL",
    "LABEL_MARGIN",
    "sky_scene",
    "orientation_pattern",
    "direction_colours",
    "text_bitmap",
]


# --------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------


def _checked_directions(dirs: ArrayLike, dtype: type[np.floating]) -> NDArray[np.floating]:
    """Return `dirs` as a ``(..., 3)`` array of `dtype`, or raise ValueError."""
    array = np.asarray(dirs, dtype=dtype)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(
            f"`dirs` must have shape (..., 3) (one direction per row); got {array.shape}"
        )
    return array


def _unit_directions(dirs: ArrayLike) -> NDArray[np.float32]:
    """Return `dirs` as unit float32 ``(..., 3)`` directions; zero vectors stay zero.

    The scenes compute in float32: it is ample for radiance, and NumPy's
    float32 transcendental functions are several times faster.
    """
    array = _checked_directions(dirs, np.float32)
    length = np.sqrt(np.einsum("...i,...i->...", array, array))[..., None]
    return np.divide(array, length, out=np.zeros_like(array), where=length > 0)


def _vec32(values: tuple[float, float, float]) -> NDArray[np.float32]:
    """A colour or direction constant as a float32 (3,) array (keeps float32 data float32)."""
    return np.asarray(values, dtype=np.float32)


def _direction_from_angles(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """Unit direction for an azimuth (envmap longitude) and an elevation, in degrees.

    Azimuth 0 is +Z and azimuth 90 is +X (``lon = atan2(x, z)``); elevation 90
    is +Y.
    """
    lon, lat = np.radians(azimuth_deg), np.radians(elevation_deg)
    return (
        float(np.sin(lon) * np.cos(lat)),
        float(np.sin(lat)),
        float(np.cos(lon) * np.cos(lat)),
    )


def _smoothstep(edge0: float, edge1: float, x: NDArray[np.float32]) -> NDArray[np.float32]:
    """Hermite step from 0 at `edge0` to 1 at `edge1` (either order), elementwise."""
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _angle_between(dirs: NDArray[np.float32], axis: NDArray[np.float32]) -> NDArray[np.float32]:
    """Angle in radians between unit `dirs` (..., 3) and unit `axis` (3,).

    Uses ``2 asin(|d - a| / 2)``, which stays accurate for tiny angles, where
    ``acos(d . a)`` loses half its digits.
    """
    chord = np.sqrt(np.einsum("...i,...i->...", dirs - axis, dirs - axis))
    return 2.0 * np.arcsin(np.minimum(chord * 0.5, 1.0))


# --------------------------------------------------------------------------
# Sky scene
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Sun:
    """A small, uniformly bright disk in the sky.

    Attributes
    ----------
    azimuth_deg : float
        envmap longitude of the centre, ``atan2(x, z)`` in degrees: 0 is +Z
        (the lat-long centre), 90 is +X, -90 is -X, +-180 is -Z.
    elevation_deg : float
        Angle above the horizon, in degrees.
    angular_radius_deg : float
        Radius of the disk, in degrees.
    radiance : tuple of 3 float
        Linear RGB radiance inside the disk.
    """

    azimuth_deg: float
    elevation_deg: float
    angular_radius_deg: float
    radiance: tuple[float, float, float]

    @property
    def direction(self) -> tuple[float, float, float]:
        """Unit direction (x, y, z) of the disk's centre."""
        return _direction_from_angles(self.azimuth_deg, self.elevation_deg)

    @property
    def angular_radius(self) -> float:
        """Radius of the disk, in radians."""
        return float(np.radians(self.angular_radius_deg))


SUNS: tuple[Sun, ...] = (
    Sun(azimuth_deg=70.0, elevation_deg=30.0, angular_radius_deg=1.5,
        radiance=(6000.0, 5200.0, 4200.0)),
    Sun(azimuth_deg=-160.0, elevation_deg=6.0, angular_radius_deg=2.5,
        radiance=(1800.0, 700.0, 250.0)),
    Sun(azimuth_deg=-45.0, elevation_deg=55.0, angular_radius_deg=1.0,
        radiance=(900.0, 1000.0, 1300.0)),
)
"""The suns of :func:`sky_scene`, brightest first.

=======  =========  ======================  ======  ==================  ==========================
azimuth  elevation  direction (x, y, z)     radius  radiance (R, G, B)  look
=======  =========  ======================  ======  ==================  ==========================
+70      30         (0.814, 0.500, 0.296)   1.5     (6000, 5200, 4200)  white, towards +X
-160     6          (-0.340, 0.105, -0.935) 2.5     (1800, 700, 250)    orange, low, towards -Z
-45      55         (-0.406, 0.819, 0.406)  1.0     (900, 1000, 1300)   bluish, high, -X and +Z
=======  =========  ======================  ======  ==================  ==========================

Angles are in degrees. The disk is flat at ``radiance`` out to 0.95 of the
radius and fades linearly to 0 at 1.05 of it (:data:`SUN_EDGE`).
"""

SUN_EDGE = 0.1
"""Width of each sun's soft edge, as a fraction of its radius."""

SKY_ZENITH = (0.10, 0.22, 0.65)
"""Linear RGB radiance of the sky straight up (+Y)."""

SKY_HORIZON = (0.95, 1.10, 1.35)
"""Linear RGB radiance of the sky at the horizon."""

SKY_FALLOFF = 0.22
"""Scale, in ``sin(elevation)``, of the exponential from horizon to zenith colour."""

AUREOLE_RADIANCE = (3.0, 2.6, 1.9)
"""Peak linear RGB radiance of the glow around the first (brightest) sun."""

AUREOLE_WIDTH = 0.015
"""Scale of the glow around the first sun, in ``1 - cos(angle)`` (about 10 degrees)."""

HORIZON_SOFTNESS = float(np.sin(np.radians(1.0)))
"""Half-width, in ``sin(elevation)``, of the blend between ground and sky (1 degree)."""

GROUND_DARK = (0.10, 0.075, 0.040)
"""Linear RGB radiance of the brown ground squares."""

GROUND_LIGHT = (0.075, 0.115, 0.045)
"""Linear RGB radiance of the green ground squares."""

GROUND_ROAD = (0.30, 0.26, 0.19)
"""Linear RGB radiance of the pale road on the ground."""

GROUND_HAZE = (0.55, 0.60, 0.70)
"""Linear RGB radiance the ground fades to at the horizon (aerial perspective)."""

GROUND_CHECKER_CELL = 0.5
"""Side of a ground checker square, in units of the viewer's height above the ground."""

GROUND_CHECKER_OFFSET = (0.3, 0.15)
"""Offset (x, z) of the checker grid's origin, in cells, so the grid is not mirror symmetric."""

GROUND_TEXTURE_FADE = 4.0
"""Ground distance (viewer heights) over which checker and road fade, as ``exp(-(r/fade)^2)``."""

GROUND_HAZE_SCALE = 0.06
"""Scale, in ``sin(depression)``, of the fade of the ground into :data:`GROUND_HAZE`."""

ROAD_AZIMUTH_DEG = 125.0
"""Azimuth (envmap longitude, degrees) of the road, which starts below the viewer and runs one way."""

ROAD_HALF_WIDTH = 0.12
"""Half-width of the road, in viewer heights."""


def sky_scene(dirs: ArrayLike) -> NDArray[np.float32]:
    """Radiance of an HDR outdoor scene seen from a point above a flat ground.

    The scene is built to make orientation errors visible: no mirror through
    the x, y or z axis maps it to itself.

    - **Sky** (``y > 0``): ``zenith + (horizon - zenith) * exp(-y / falloff)``
      with :data:`SKY_ZENITH` (deep blue), :data:`SKY_HORIZON` (pale, brighter)
      and :data:`SKY_FALLOFF` = 0.22, plus a warm glow (:data:`AUREOLE_RADIANCE`,
      width :data:`AUREOLE_WIDTH`) around the first sun.
    - **Suns**: the three disks of :data:`SUNS`, at azimuth/elevation
      (+70, 30), (-160, 6) and (-45, 55) degrees, i.e. directions about
      (0.81, 0.50, 0.30), (-0.34, 0.10, -0.94) and (-0.41, 0.82, 0.41), radii
      1.5, 2.5 and 1.0 degrees, peak radiance 6000, 1800 and 1300. They are
      added on top of the sky.
    - **Ground** (``y < 0``): the plane one unit below the viewer, where
      direction d hits ``(x, z) / -y``. A checker of :data:`GROUND_CHECKER_CELL`
      squares, brown :data:`GROUND_DARK` and green :data:`GROUND_LIGHT`, with
      its origin offset by :data:`GROUND_CHECKER_OFFSET` cells, and a pale road
      (:data:`GROUND_ROAD`, half-width :data:`ROAD_HALF_WIDTH`) from the point
      below the viewer towards azimuth :data:`ROAD_AZIMUTH_DEG` = 125 degrees
      (+X and -Z). Checker and road fade with distance r as
      ``exp(-(r / 4)^2)`` (:data:`GROUND_TEXTURE_FADE`) to their mean, so the
      texture never becomes finer than about a degree; the ground then fades
      into :data:`GROUND_HAZE` near the horizon.
    - **Horizon**: ground and sky are blended with a smoothstep over
      ``|sin(elevation)| < sin(1 degree)`` (:data:`HORIZON_SOFTNESS`).

    Parameters
    ----------
    dirs : (..., 3) array_like of float
        Directions in the envmap frame. They are normalised here; a zero vector
        is treated as a point on the horizon.

    Returns
    -------
    (..., 3) float32 ndarray
        Linear RGB radiance, finite and non-negative (at most about 6000).

    Raises
    ------
    ValueError
        If the last axis of `dirs` does not have length 3.

    Examples
    --------
    >>> import numpy as np
    >>> sky_scene(np.array([0.0, 1.0, 0.0])).round(2)  # the zenith
    array([0.11, 0.23, 0.66], dtype=float32)
    >>> bool(sky_scene(SUNS[0].direction)[0] > 1000)
    True
    """
    d = _unit_directions(dirs)
    y = d[..., 1]
    radiance = np.zeros(d.shape, dtype=np.float32)

    # Each half is evaluated only where it shows; both overlap in the horizon band.
    sees_sky = y > -HORIZON_SOFTNESS
    sees_ground = y < HORIZON_SOFTNESS
    sky_weight = _smoothstep(-HORIZON_SOFTNESS, HORIZON_SOFTNESS, y)       # (...)
    radiance[sees_sky] = _sky_radiance(d[sees_sky]) * sky_weight[sees_sky, None]
    ground_weight = 1.0 - sky_weight[sees_ground, None]
    radiance[sees_ground] += _ground_radiance(d[sees_ground]) * ground_weight
    radiance += _suns_radiance(d)
    return radiance


def _sky_radiance(d: NDArray[np.float32]) -> NDArray[np.float32]:
    """Sky gradient plus the glow around the first sun; (..., 3) from (..., 3)."""
    zenith = _vec32(SKY_ZENITH)
    horizon = _vec32(SKY_HORIZON)
    height = np.maximum(d[..., 1], 0.0)                                    # (...)
    gradient = zenith + (horizon - zenith) * np.exp(-height / SKY_FALLOFF)[..., None]

    sun_axis = _vec32(SUNS[0].direction)
    one_minus_cos = 1.0 - d @ sun_axis                                     # (...)
    glow = np.exp(-one_minus_cos / AUREOLE_WIDTH)[..., None] * _vec32(AUREOLE_RADIANCE)
    return gradient + glow


def _ground_radiance(d: NDArray[np.float32]) -> NDArray[np.float32]:
    """Checker, road and haze of the ground plane; (..., 3) from (..., 3).

    Defined for every direction (the sky side is blended away by the caller):
    the depression is clamped so that directions at or above the horizon see
    the far, fully hazed ground.
    """
    depression = np.maximum(-d[..., 1], 1e-6)            # (...), sin of the angle below the horizon
    ground_x = d[..., 0] / depression                    # (...), hit point on the plane y = -1
    ground_z = d[..., 2] / depression
    distance = np.hypot(ground_x, ground_z)
    texture_weight = np.exp(-np.square(distance / GROUND_TEXTURE_FADE))    # (...), 1 near, 0 far

    # Checker: parity of the cell index, with an offset origin.
    cell_x = np.floor(ground_x / GROUND_CHECKER_CELL + GROUND_CHECKER_OFFSET[0])
    cell_z = np.floor(ground_z / GROUND_CHECKER_CELL + GROUND_CHECKER_OFFSET[1])
    light = np.mod(cell_x + cell_z, 2.0)                                   # (...), 0 or 1
    dark_colour, light_colour = _vec32(GROUND_DARK), _vec32(GROUND_LIGHT)
    mean_colour = 0.5 * (dark_colour + light_colour)
    contrast = ((light - 0.5) * texture_weight)[..., None]                # (..., 1), -0.5 .. 0.5
    checker_colour = mean_colour + contrast * (light_colour - dark_colour)

    # Road: a half-line on the ground from below the viewer towards ROAD_AZIMUTH_DEG.
    road_dir_x, _, road_dir_z = _direction_from_angles(ROAD_AZIMUTH_DEG, 0.0)
    along = ground_x * road_dir_x + ground_z * road_dir_z                  # (...)
    across = np.abs(ground_x * road_dir_z - ground_z * road_dir_x)         # (...)
    on_road = (along > 0.0) & (across < ROAD_HALF_WIDTH)
    road_weight = (on_road * texture_weight)[..., None]
    surface = checker_colour + (_vec32(GROUND_ROAD) - checker_colour) * road_weight

    haze_weight = np.exp(-depression / GROUND_HAZE_SCALE)[..., None]
    return surface + (_vec32(GROUND_HAZE) - surface) * haze_weight


def _suns_radiance(d: NDArray[np.float32]) -> NDArray[np.float32]:
    """Sum of the sun disks of :data:`SUNS`; (..., 3) from (..., 3)."""
    total = np.zeros(d.shape, dtype=np.float32)
    for sun in SUNS:
        axis = _vec32(sun.direction)
        radius = sun.angular_radius
        # Cheap rejection: only directions within twice the radius can be lit.
        near = d @ axis > np.cos(2.0 * radius)
        if not np.any(near):
            continue
        angle = _angle_between(d[near], axis)
        edge = SUN_EDGE * radius
        coverage = np.clip((radius - angle) / edge + 0.5, 0.0, 1.0)
        total[near] += coverage[:, None] * _vec32(sun.radiance)
    return total


# --------------------------------------------------------------------------
# Orientation pattern
# --------------------------------------------------------------------------

GLYPHS_5X7: Mapping[str, tuple[str, ...]] = {
    "+": (
        ".....",
        "..#..",
        "..#..",
        "#####",
        "..#..",
        "..#..",
        ".....",
    ),
    "-": (
        ".....",
        ".....",
        ".....",
        "#####",
        ".....",
        ".....",
        ".....",
    ),
    "X": (
        "#...#",
        "#...#",
        ".#.#.",
        "..#..",
        ".#.#.",
        "#...#",
        "#...#",
    ),
    "Y": (
        "#...#",
        "#...#",
        ".#.#.",
        "..#..",
        "..#..",
        "..#..",
        "..#..",
    ),
    "Z": (
        "#####",
        "....#",
        "...#.",
        "..#..",
        ".#...",
        "#....",
        "#####",
    ),
}
"""The built-in 5x7 bitmap font: seven rows (top first) of five columns, ``#`` is ink."""


def text_bitmap(text: str, *, spacing: int = 1) -> NDArray[np.bool_]:
    """Render `text` with the 5x7 font :data:`GLYPHS_5X7`.

    Parameters
    ----------
    text : str
        Characters to write; each must be a key of :data:`GLYPHS_5X7`.
    spacing : int, optional
        Blank columns between characters.

    Returns
    -------
    (7, 6 * len(text) - 1) bool ndarray
        True where there is ink; row 0 is the top, column 0 the left (for the
        default `spacing` of 1).

    Raises
    ------
    ValueError
        If `text` is empty or holds a character the font does not have.

    Examples
    --------
    >>> text_bitmap("-X").astype(int)[3]
    array([1, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0])
    """
    if not text:
        raise ValueError("`text` must hold at least one character; got ''")
    missing = sorted(set(text) - set(GLYPHS_5X7))
    if missing:
        raise ValueError(
            f"`text` holds characters the 5x7 font lacks: {missing}; "
            f"expected only {tuple(GLYPHS_5X7)}"
        )
    blank = np.zeros((7, spacing), dtype=bool)
    columns: list[NDArray[np.bool_]] = []
    for index, char in enumerate(text):
        if index:
            columns.append(blank)
        columns.append(np.array([[c == "#" for c in row] for row in GLYPHS_5X7[char]]))
    return np.concatenate(columns, axis=1)


@dataclass(frozen=True)
class AxisLabel:
    """Where and how an axis label is written on the sphere.

    The label is drawn on the plane tangent to the sphere at `forward`
    (gnomonic projection), so it reads upright and unmirrored to a viewer at
    the centre who looks along `forward` with `up` at the top of the view.
    ``right = forward x up``.

    Attributes
    ----------
    text : str
        The label, e.g. ``"+X"``.
    forward : tuple of 3 float
        The axis the label is centred on.
    up : tuple of 3 float
        Direction of the top of the letters.
    right : tuple of 3 float
        Direction of reading (``forward x up``).
    """

    text: str
    forward: tuple[float, float, float]
    up: tuple[float, float, float]
    right: tuple[float, float, float]


AXIS_LABELS: tuple[AxisLabel, ...] = (
    AxisLabel("+X", forward=(1.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), right=(0.0, 0.0, 1.0)),
    AxisLabel("-X", forward=(-1.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), right=(0.0, 0.0, -1.0)),
    AxisLabel("+Y", forward=(0.0, 1.0, 0.0), up=(0.0, 0.0, -1.0), right=(-1.0, 0.0, 0.0)),
    AxisLabel("-Y", forward=(0.0, -1.0, 0.0), up=(0.0, 0.0, 1.0), right=(-1.0, 0.0, 0.0)),
    AxisLabel("+Z", forward=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0), right=(-1.0, 0.0, 0.0)),
    AxisLabel("-Z", forward=(0.0, 0.0, -1.0), up=(0.0, 1.0, 0.0), right=(1.0, 0.0, 0.0)),
)
"""The six labels of :func:`orientation_pattern`.

The four horizontal axes use +Y as up. The poles use the up of a viewer who
faces +Z (the lat-long centre) and tilts the head back or forward: +Y is
written with up = -Z, -Y with up = +Z, and both read towards -X. These are the
orientations of the up and down cells of a horizontal cross whose front is +Z,
so in such a cross every label is upright.
"""

LABEL_CELL = float(np.tan(np.radians(1.5)))
"""Side of one font pixel on the tangent plane (about 1.5 degrees at the axis)."""

LABEL_MARGIN = 1
"""Font pixels of plain backing plate around the text of each label."""

LABEL_INK = 0.0
"""Value of the label's letters (all channels)."""

LABEL_PLATE = 0.9
"""Value of the plate behind the letters (all channels)."""

PATTERN_GRID_STEP_DEG = 15.0
"""Spacing, in degrees, of the graticule's parallels and meridians."""

PATTERN_MINOR_HALF_WIDTH_DEG = 0.2
"""Half-width, in degrees, of ordinary graticule lines."""

PATTERN_MAJOR_HALF_WIDTH_DEG = 0.4
"""Half-width of the equator and the meridians through +-X and +-Z."""

PATTERN_MINOR_SHADE = 0.45
"""Factor the base colour is multiplied by on an ordinary line."""

PATTERN_MAJOR_SHADE = 0.15
"""Factor the base colour is multiplied by on a major line."""

PATTERN_LINE_SOFTNESS_DEG = 0.1
"""Width, in degrees, of the antialiased edge of each line."""


def direction_colours(dirs: ArrayLike) -> NDArray[np.float32]:
    """Colour-code directions: exactly ``(d + 1) / 2``.

    Parameters
    ----------
    dirs : (..., 3) array_like of float
        Directions; not normalised.

    Returns
    -------
    (..., 3) float32 ndarray
        ``(d + 1) / 2`` computed in float64 and rounded once to float32 (for
        float32 input this equals the float32 arithmetic result).

    Raises
    ------
    ValueError
        If the last axis of `dirs` does not have length 3.

    Examples
    --------
    >>> direction_colours([[1.0, 0.0, -1.0]])
    array([[1. , 0.5, 0. ]], dtype=float32)
    """
    d = _checked_directions(dirs, np.float64)
    return ((d + 1.0) / 2.0).astype(np.float32)


def orientation_pattern(dirs: ArrayLike) -> NDArray[np.float32]:
    """An LDR pattern that shows the axes and reveals any mirror or rotation.

    Three layers, from the bottom:

    1. **Base colour** ``0.5 + 0.4 d``: each channel grows with one axis (red
       with x, green with y, blue with z), slightly desaturated from
       :func:`direction_colours`. It alone differs between d and any mirror
       image of d off the mirror plane.
    2. **Graticule**: parallels and meridians every 15 degrees, darkening the
       base colour to 0.45 of it. The equator and the meridians through +-X
       and +-Z are wider and darker (0.15). Meridians stop at the last
       parallels, +-75 degrees, so the polar caps hold only the +-Y labels.
       Line half-widths are 0.2 and 0.4 degrees, measured on the
       sphere, with antialiased edges 0.1 degree wide.
    3. **Labels**: "+X", "-X", "+Y", "-Y", "+Z" and "-Z", black (0) on a
       light plate (0.9), written with the 5x7 font :data:`GLYPHS_5X7` on the
       tangent plane of each axis as listed in :data:`AXIS_LABELS` (centred on
       the axis; font pixels :data:`LABEL_CELL` = tan 1.5 degrees, so the text
       is about 10 degrees tall and 16 degrees wide, with a one-pixel plate
       margin). Seen from inside with the label's up at the top, the text reads
       correctly; in a mirrored image it reads backwards ("X+").

    Parameters
    ----------
    dirs : (..., 3) array_like of float
        Directions in the envmap frame. They are normalised here; a zero vector
        gives the base colour 0.5.

    Returns
    -------
    (..., 3) float32 ndarray
        Values in [0, 1]; meant as linear values (sRGB-encode them for
        display, as 8-bit sample files do).

    Raises
    ------
    ValueError
        If the last axis of `dirs` does not have length 3.

    Examples
    --------
    >>> orientation_pattern([1.0, 0.0, 0.0])  # the plate between "+" and "X"
    array([0.9, 0.9, 0.9], dtype=float32)
    """
    d = _unit_directions(dirs)
    colour = 0.5 + 0.4 * d
    colour *= _graticule_shade(d)[..., None]
    for label in AXIS_LABELS:
        _paint_label(colour, d, label)
    return np.clip(colour, 0.0, 1.0)


def _line_cover(distance_deg: NDArray[np.float32], half_width_deg: float) -> NDArray[np.float32]:
    """Antialiased coverage (1 on the line, 0 off it) at a distance from a line, in degrees."""
    soft = 0.5 * PATTERN_LINE_SOFTNESS_DEG
    return 1.0 - _smoothstep(half_width_deg - soft, half_width_deg + soft, distance_deg)


def _graticule_shade(d: NDArray[np.float32]) -> NDArray[np.float32]:
    """Multiplicative shade (..., ) of the 15-degree graticule, from unit (..., 3)."""
    step = PATTERN_GRID_STEP_DEG
    last_parallel = 90.0 - step
    lat = np.degrees(np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2])))
    lon = np.degrees(np.arctan2(d[..., 0], d[..., 2]))

    # Parallels: distance to the nearest of -75 ... +75 degrees.
    nearest_parallel = np.clip(np.round(lat / step) * step, -last_parallel, last_parallel)
    parallel_distance = np.abs(lat - nearest_parallel)
    on_equator = nearest_parallel == 0.0

    # Meridians: exact angular distance to the nearest meridian's great circle.
    lon_offset = np.radians(lon - np.round(lon / step) * step)
    cos_lat = np.cos(np.radians(lat))
    meridian_distance = np.degrees(np.arcsin(np.minimum(np.abs(np.sin(lon_offset)) * cos_lat, 1.0)))
    on_major_meridian = np.mod(np.round(lon / step), 90.0 / step) == 0.0
    meridian_region = np.abs(lat) <= last_parallel

    minor_cover = np.maximum(
        _line_cover(parallel_distance, PATTERN_MINOR_HALF_WIDTH_DEG) * ~on_equator,
        _line_cover(meridian_distance, PATTERN_MINOR_HALF_WIDTH_DEG)
        * (meridian_region & ~on_major_meridian),
    )
    major_cover = np.maximum(
        _line_cover(parallel_distance, PATTERN_MAJOR_HALF_WIDTH_DEG) * on_equator,
        _line_cover(meridian_distance, PATTERN_MAJOR_HALF_WIDTH_DEG)
        * (meridian_region & on_major_meridian),
    )
    shade = 1.0 - (1.0 - PATTERN_MINOR_SHADE) * minor_cover
    return np.minimum(shade, 1.0 - (1.0 - PATTERN_MAJOR_SHADE) * major_cover)


def _label_plate(label: AxisLabel) -> NDArray[np.float32]:
    """The label's text on its plate, (rows, cols) float32: ink and plate values."""
    ink = np.pad(text_bitmap(label.text), LABEL_MARGIN, constant_values=False)
    return np.where(ink, LABEL_INK, LABEL_PLATE).astype(np.float32)


def _paint_label(colour: NDArray[np.float32], d: NDArray[np.float32], label: AxisLabel) -> None:
    """Overwrite `colour` (..., 3) with `label` where unit `d` (..., 3) falls on its plate."""
    plate = _label_plate(label)
    rows, cols = plate.shape
    # Only directions within a cone around the axis can reach the plate.
    half_diagonal = LABEL_CELL * 0.5 * np.hypot(rows, cols)
    forward_cos = d @ _vec32(label.forward)                                  # (...)
    near = forward_cos > 1.0 / np.sqrt(1.0 + half_diagonal**2)
    if not np.any(near):
        return
    near_dirs = d[near]                                                    # (N, 3)
    depth = forward_cos[near]
    # Gnomonic coordinates on the tangent plane, in font pixels from the plate's top-left corner.
    across = (near_dirs @ _vec32(label.right)) / depth / LABEL_CELL + 0.5 * cols
    down = -(near_dirs @ _vec32(label.up)) / depth / LABEL_CELL + 0.5 * rows
    col = np.floor(across).astype(np.intp)
    row = np.floor(down).astype(np.intp)
    inside = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
    values = plate[row[inside], col[inside]]
    painted = colour[near]
    painted[inside] = values[:, None]
    colour[near] = painted

"""From a photograph of a mirror ball to an environment map: :func:`unwrap`.

The frame is the ``mirrorball`` layout's (docs/conventions.md §3): the ball at the
origin, the camera on +Z looking along -Z at the ball's centre, the photograph's
right +X and up +Y.  For a ball away from the image centre that frame is turned, by
the least rotation, so that -Z is the ray through the ball's centre.

For each output direction ``d`` the point of the sphere that shows it is found in the
plane of the camera's axis and ``d``: with the normal ``n(a) = cos(a) Z + sin(a) e``
(``e`` the unit part of ``d`` across Z) and the camera at ``C = D Z`` (``D`` the
ball's distance in radii, ``sin(alpha) = 1 / D``), the ray from C to ``n`` reflects
into a direction at an angle from +Z that grows with ``a``, from 0 at the centre to
``pi - alpha`` at the visible rim; that angle is solved for ``a`` by bisection.  The
orthographic camera has ``a = phi / 2``, today's ``mirrorball`` formula.  The point
is projected into the photograph and sampled bilinearly.

What the ball cannot show (the cone of half-angle ``alpha`` behind it, and the last
pixel inside the rim, which mixes with the backdrop) gets alpha 0 and colour 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..environment import EnvironmentMap
from ..errors import PhotoError
from ..limits import MAX_SIZE, check_memory
from .ball import Circle
from .camera import Camera

__all__ = ["Unwrapped", "unwrap", "ball_frame", "ball_distance", "default_size", "RIM_PX",
           "BISECTION_STEPS"]

RIM_PX = 1.0
"""Width inside the silhouette, in pixels, left unseen: those pixels mix ball and backdrop."""

BISECTION_STEPS = 52
"""Halvings of an angle interval: float64 precision for any distance."""

TABLE_SIZE = 4097
"""Samples of the reflected angle tabulated against the normal's angle, for one distance."""

MAX_UNWRAP_SUPERSAMPLE = 8
"""Largest K of the K x K directions averaged per output texel."""

CHUNK_SUB_TEXELS = 1 << 18
"""Directions traced at a time (the band of output rows holding about this many)."""

BYTES_PER_SUB_TEXEL = 16
"""Memory held per traced direction: its float32 direction and validity, and the copy per K x K block."""

NEWTON_STEPS = 2
"""Newton steps polishing the tabulated inverse (float64 precision from the table's start)."""


@dataclass(frozen=True, eq=False)
class Unwrapped:
    """An unwrapped ball.

    Attributes
    ----------
    env : EnvironmentMap
        RGBA, alpha 0 where the ball shows nothing (colour 0 there too).
    distance : float
        The camera's distance from the ball's centre in ball radii (inf for the
        orthographic camera).
    unseen_angle : float
        Half-angle in degrees of the cone behind the ball that it cannot show,
        rim pixels included.
    seen : float
        Share of the sphere's solid angle with alpha > 0.
    """

    env: EnvironmentMap
    distance: float
    unseen_angle: float
    seen: float


def ball_distance(circle: Circle, camera: Camera) -> float:
    """The camera's distance from the ball's centre in radii: ``sqrt(1 + (f / r)^2)``."""
    if camera.orthographic:
        return math.inf
    if not circle.r > 0:
        raise PhotoError(f"the ball's radius must be > 0 pixels; got {circle.r}")
    return math.hypot(1.0, float(camera.focal_px or 0.0) / circle.r)


def ball_frame(circle: Circle, camera: Camera) -> np.ndarray:
    """(3, 3) rotation taking the ball's frame to the camera's (``p_cam = M p_ball``).

    The least rotation that turns -Z onto the ray through the ball's centre
    (an axis-angle rotation about ``-Z x b``); the identity for an orthographic
    camera or a centred ball.
    """
    if camera.orthographic:
        return np.eye(3)
    b = camera.rays(np.array(circle.cx), np.array(circle.cy))
    minus_z = np.array([0.0, 0.0, -1.0])
    axis = np.cross(minus_z, b)
    sine = float(np.linalg.norm(axis))
    if sine < 1e-15:
        return np.eye(3)
    axis /= sine
    angle = math.atan2(sine, float(minus_z @ b))
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _reflected_angle(a: np.ndarray, distance: float) -> np.ndarray:
    """Angle from +Z of the reflection at the normal ``n(a)`` of the ray from ``D Z``."""
    cos_a, sin_a = np.cos(a), np.sin(a)
    length = np.sqrt(1.0 + distance * distance - 2.0 * distance * cos_a)
    v_z, v_e = (cos_a - distance) / length, sin_a / length
    v_n = (1.0 - distance * cos_a) / length
    return np.arctan2(v_e - 2.0 * v_n * sin_a, v_z - 2.0 * v_n * cos_a)


def _normal_angle(phi: np.ndarray, distance: float) -> tuple[np.ndarray, float]:
    """The normal's angle ``a`` from +Z that reflects into ``phi``; and the visible limit of a.

    The reflected angle grows monotonically with ``a`` for one distance, so it is
    tabulated once, inverted by interpolation, then polished by two Newton steps.
    """
    if math.isinf(distance):
        return 0.5 * phi, 0.5 * math.pi
    a_max = math.acos(1.0 / distance)
    grid = np.linspace(0.0, a_max, TABLE_SIZE)
    a = np.interp(phi, _reflected_angle(grid, distance), grid)
    step = 1e-7 * a_max
    for _ in range(NEWTON_STEPS):
        inner = np.clip(a, step, a_max - step)
        slope = (_reflected_angle(inner + step, distance)
                 - _reflected_angle(inner - step, distance)) / (2.0 * step)
        a = np.clip(a - (_reflected_angle(a, distance) - phi) / slope, 0.0, a_max)
    return a, a_max


def _seen_limit(circle: Circle, camera: Camera, distance: float) -> float:
    """Largest normal angle ``a`` whose point is at least :data:`RIM_PX` inside the rim."""
    inner = max(circle.r - RIM_PX, 0.0)
    if math.isinf(distance):
        return math.asin(min(inner / circle.r, 1.0))
    focal = float(camera.focal_px or 0.0)
    # image radius, in the turned camera, of the point at normal angle a
    rho = lambda a: focal * math.sin(a) / (distance - math.cos(a))
    low, high = 0.0, math.acos(1.0 / distance)
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if rho(middle) < inner else (low, middle)
    return low


def _sample(photo: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear samples of the photograph at continuous points; and where they fall inside."""
    height, width = photo.shape[:2]
    fx, fy = x - 0.5, y - 0.5
    inside = (fx >= 0) & (fy >= 0) & (fx <= width - 1) & (fy <= height - 1)
    fx = np.clip(np.nan_to_num(fx), 0.0, width - 1.000001)
    fy = np.clip(np.nan_to_num(fy), 0.0, height - 1.000001)
    i, j = np.floor(fx).astype(np.intp), np.floor(fy).astype(np.intp)
    a, b = (fx - i)[..., None], (fy - j)[..., None]
    top = photo[j, i] * (1 - a) + photo[j, i + 1] * a
    bottom = photo[j + 1, i] * (1 - a) + photo[j + 1, i + 1] * a
    return top * (1 - b) + bottom * b, inside


def _sub_texel_directions(layout: str, size: int, supersample: int, preset: str):
    """Directions of a K x K grid inside every texel: ((H, W, K*K, 3), (H, W, K*K) valid)."""
    from .. import texel_directions

    k = supersample
    dirs, valid = texel_directions(layout, size * k, preset)
    if layout == "faces":
        six, n = dirs.shape[0], dirs.shape[1]
        dirs = dirs.reshape(six * n, n, 3)
        valid = valid.reshape(six * n, n)
    height, width = dirs.shape[0] // k, dirs.shape[1] // k
    dirs = dirs.reshape(height, k, width, k, 3).transpose(0, 2, 1, 3, 4).reshape(height, width, k * k, 3)
    valid = valid.reshape(height, k, width, k).transpose(0, 2, 1, 3).reshape(height, width, k * k)
    return dirs.astype(np.float64), valid


def unwrap(photo: np.ndarray, circle: Circle, camera: Camera | None = None, *,
           layout: str = "latlong", size: int | None = None, preset: str = "openexr",
           rotate=None, reflectance: float = 1.0, supersample: int = 2,
           progress: Callable[[int, int], None] | None = None) -> Unwrapped:
    """Unwrap a photograph of a mirror ball into an environment map.

    Parameters
    ----------
    photo : (H, W, C) array_like
        Linear pixels; the first three channels are colour.
    circle : Circle
        The ball (:func:`find_ball`, or given).
    camera : Camera, optional
        The camera; default: orthographic (the ``mirrorball`` layout's model).
    layout, size, preset : optional
        The output map.  Default size: the lat-long width (or face edge, disk
        edge) with about as many texels across the ball's front as it has pixels
        (``4 r`` for a lat-long).
    rotate : (yaw, pitch, roll) degrees or (3, 3) matrix, optional
        Rotation of the result, as :func:`envmap.convert` applies it
        (``out(d) = ball(R^T d)``).
    reflectance : float
        The ball's reflectance; the colour is divided by it.
    supersample : int
        K x K directions averaged per output texel.
    progress : callable, optional
        ``progress(rows_done, rows_total)`` after each band of output rows.

    Returns
    -------
    Unwrapped
    """
    from ..rotation import as_rotation

    photo = np.asarray(photo, dtype=np.float32)
    if photo.ndim == 2:
        photo = photo[..., None]
    if photo.ndim != 3:
        raise PhotoError(f"the photograph must have shape (H, W, C); got {photo.shape}")
    if camera is None:
        camera = Camera(photo.shape[1], photo.shape[0], None)
    if (camera.width, camera.height) != (photo.shape[1], photo.shape[0]):
        raise PhotoError(f"the camera is for {camera.width}x{camera.height} photographs; "
                         f"got {photo.shape[1]}x{photo.shape[0]}")
    if not (circle.r > 1.0 and math.isfinite(circle.cx) and math.isfinite(circle.cy)):
        raise PhotoError(f"expected a ball at least 1 pixel in radius at a finite position; got {circle}")
    if not (math.isfinite(reflectance) and reflectance > 0):
        raise PhotoError(f"reflectance: expected a number > 0; got {reflectance!r}")
    if size is None:
        size = default_size(layout, circle.r)
    k = int(supersample)
    if not 1 <= k <= MAX_UNWRAP_SUPERSAMPLE:
        raise PhotoError(f"supersample: expected 1 to {MAX_UNWRAP_SUPERSAMPLE}; got {supersample!r}")
    if not 1 <= int(size) <= MAX_SIZE:
        raise PhotoError(f"size: expected 1 to {MAX_SIZE}; got {size!r}")
    from .. import get_projection

    height, width = get_projection(layout, preset).image_shape(int(size))
    check_memory(height * width * k * k * BYTES_PER_SUB_TEXEL, "unwrapping the ball")
    colour = photo[..., : min(3, photo.shape[-1])]
    distance = ball_distance(circle, camera)
    frame = ball_frame(circle, camera)
    rotation = as_rotation(rotate)
    limit = _seen_limit(circle, camera, distance)
    centre = None if camera.orthographic else \
        distance * camera.rays(np.array(circle.cx), np.array(circle.cy))
    dirs, valid = _sub_texel_directions(layout, size, k, preset)
    rgb = np.zeros(dirs.shape[:2] + (colour.shape[-1],), dtype=np.float32)
    alpha = np.zeros(dirs.shape[:2], dtype=np.float32)
    rows = max(1, CHUNK_SUB_TEXELS // (dirs.shape[1] * k * k))
    for top in range(0, dirs.shape[0], rows):
        part = slice(top, min(top + rows, dirs.shape[0]))
        rgb[part], alpha[part] = _unwrap_rows(colour, circle, camera, distance, frame, centre,
                                              limit, dirs[part].astype(np.float64) @ rotation,
                                              valid[part])
        if progress is not None:
            progress(part.stop, dirs.shape[0])
    rgb /= np.float32(reflectance)
    pixels = np.concatenate([rgb, alpha[..., None]], axis=-1).astype(np.float32)
    names = ("R", "G", "B")[: rgb.shape[-1]] + ("A",)
    if layout == "faces":
        pixels = pixels.reshape(6, size, size, pixels.shape[-1])
    env = EnvironmentMap.from_array(pixels, layout, preset=preset, channel_names=names,
                                    alpha_channel=len(names) - 1)
    from .. import solid_angles

    omega = solid_angles(layout, size, preset).reshape(alpha.shape)
    seen_share = float((omega * alpha).sum() / (4.0 * math.pi))
    unseen = 180.0 - math.degrees(float(_reflected_angle(np.array(limit), distance))) \
        if not math.isinf(distance) else 180.0 - math.degrees(2.0 * limit)
    return Unwrapped(env, distance, unseen, seen_share)


def _unwrap_rows(colour: np.ndarray, circle: Circle, camera: Camera, distance: float,
                 frame: np.ndarray, centre: np.ndarray | None, limit: float, d: np.ndarray,
                 valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One band of output rows: (h, w, C) colour sums / K^2 and (h, w) alpha.

    ``d`` is (h, w, K*K, 3) float64, already turned into the ball's frame.
    """
    phi = np.arctan2(np.hypot(d[..., 0], d[..., 1]), d[..., 2])
    across = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ex = np.where(across > 0, d[..., 0] / across, 1.0)
        ey = np.where(across > 0, d[..., 1] / across, 0.0)
    a, _ = _normal_angle(phi, distance)
    seen = valid & (a <= limit)
    point = np.stack([np.sin(a) * ex, np.sin(a) * ey, np.cos(a)], axis=-1)
    if centre is None:
        x = circle.cx + circle.r * point[..., 0]
        y = circle.cy - circle.r * point[..., 1]
    else:
        x, y = camera.project(point @ frame.T + centre)
    values, inside = _sample(colour, x, y)
    weight = (seen & inside).astype(np.float32)
    count = np.float32(weight.shape[-1])
    return (values * weight[..., None]).sum(axis=-2) / count, weight.sum(axis=-1) / count


def default_size(layout: str, radius: float) -> int:
    """The size unwrap picks: about one texel per photograph pixel across the ball's front.

    ``4 r`` for a lat-long's width, ``r`` for a cube's face, ``2 r`` for a disk.
    """
    from ..projections import CUBE_LAYOUTS

    if layout == "latlong":
        return max(16, 2 * round(2.0 * radius))
    if layout in CUBE_LAYOUTS:
        return max(8, round(radius))
    return max(16, round(2.0 * radius))

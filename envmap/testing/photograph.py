"""Synthetic photographs of a mirror ball, ray traced apart from :mod:`envmap.photo`.

Ground truth for finding the ball, unwrapping it through a real (pinhole) camera,
merging exposures and merging views.  It shares no code with ``envmap.photo``: it
shoots one ray per sub-pixel from a pinhole at the origin, solves the quadratic of the
ray and the sphere, reflects the ray about the normal and looks the reflected direction
up in a scene given as a function of world directions.  Rays that miss the ball see a
cluttered backdrop (random rectangles and noise, in pixel space).

Frames.  The camera looks along its -Z with +X right and +Y up; a pixel ``(x, y)``
(x right, y down, pixel centres at ``i + 0.5``) sees along ``(x - W/2, H/2 - y, -f)``.
The world frame is the one envmap's ``mirrorball`` layout uses for a ball straight
ahead: the ball at the origin and the camera on its +Z axis.  For a ball off the
image centre the camera frame is tied to the world by the rotation that takes the
ball's direction ``b`` to -Z with no roll, written here as the closed form
``I + [v]x + [v]x^2 / (1 + c)`` with ``v = b x (-Z)``, ``c = b . (-Z)``.  A second
view is the same set-up with the world turned by ``yaw`` degrees about +Y first (the
camera moves to ``R_y(yaw) Z``): world direction ``R_y(yaw) d_view``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Shot",
    "SyntheticPhoto",
    "sky",
    "with_photographer",
    "backdrop",
    "take_photograph",
    "expose",
    "srgb_encode",
    "yaw_matrix",
    "SUN_DIRECTION",
    "SUN_RADIUS_DEG",
    "SUN_RADIANCE",
]

Scene = Callable[[NDArray[np.float64]], NDArray[np.float64]]
"""Unit world directions (N, 3) in, linear RGB radiance (N, 3) out."""

SUN_DIRECTION = (0.45, 0.6, 0.66)
"""Where the sky's sun is (normalised on use)."""

SUN_RADIUS_DEG = 3.0
"""The sun's angular radius."""

SUN_RADIANCE = 400.0
"""The sun's radiance, far above what one exposure of the sky holds."""


def _unit(v) -> NDArray[np.float64]:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def sky(d: NDArray[np.float64], sun: bool = True) -> NDArray[np.float64]:
    """A smooth known environment: a coloured gradient, soft blobs and a small bright sun.

    Parameters
    ----------
    d : (N, 3) float64
        Unit directions.
    sun : bool
        Whether the sun is in it.

    Returns
    -------
    (N, 3) float64
    """
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    t = 0.5 + 0.5 * y
    out = np.stack([0.25 + 0.35 * t, 0.3 + 0.3 * t, 0.35 + 0.5 * t], axis=1)
    out *= (1.0 + 0.25 * np.sin(3.0 * x + 1.0) * np.cos(2.0 * z))[:, None]
    for centre, colour, width in (((1, 0.1, 0), (0.9, 0.3, 0.1), 0.35),
                                  ((-0.5, -0.3, 0.8), (0.1, 0.7, 0.2), 0.3),
                                  ((0.2, -0.8, -0.5), (0.2, 0.2, 0.9), 0.4),
                                  ((-0.7, 0.4, -0.6), (0.8, 0.8, 0.2), 0.3)):
        c = _unit(centre)
        out += np.asarray(colour) * np.exp(-(1.0 - d @ c) / (width * width / 2.0))[:, None]
    if sun:
        s = _unit(SUN_DIRECTION)
        inside = d @ s >= math.cos(math.radians(SUN_RADIUS_DEG))
        out[inside] = SUN_RADIANCE
    return out


def with_photographer(scene: Scene, yaw: float, radius_deg: float = 12.0,
                      value: float = 0.02) -> Scene:
    """The scene with a dark disk (the camera and the photographer) at ``R_y(yaw) Z``."""
    where = yaw_matrix(yaw) @ np.array([0.0, 0.0, 1.0])
    cos_radius = math.cos(math.radians(radius_deg))

    def shown(d: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.array(scene(d), dtype=np.float64)
        out[d @ where >= cos_radius] = value
        return out

    return shown


def yaw_matrix(yaw: float) -> NDArray[np.float64]:
    """Rotation by ``yaw`` degrees about +Y, taking +Z towards +X."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def backdrop(height: int, width: int, seed: int = 1, grain: float = 0.15) -> NDArray[np.float64]:
    """(H, W, 3) linear clutter: a gradient, 60 random rectangles, bars and pixel noise.

    ``grain`` is the relative amplitude of the per-pixel noise.
    """
    rng = np.random.default_rng(seed)
    rows = np.linspace(0.0, 1.0, height)[:, None, None]
    image = np.broadcast_to(0.15 + 0.2 * rows * np.array([1.0, 0.9, 0.7]), (height, width, 3)).copy()
    for _ in range(60):
        h, w = rng.integers(8, max(9, height // 4)), rng.integers(8, max(9, width // 4))
        top, left = rng.integers(0, height - h), rng.integers(0, width - w)
        image[top:top + h, left:left + w] = rng.uniform(0.02, 0.9, 3)
    for _ in range(12):
        column = rng.integers(0, width - 3)
        image[:, column:column + 2] = rng.uniform(0.0, 0.6, 3)
    image *= rng.uniform(1.0 - grain, 1.0 + grain, (height, width, 1))
    return image


@dataclass(frozen=True)
class Shot:
    """Where the camera and the ball are.

    Attributes
    ----------
    width, height : int
        The photograph in pixels.
    fov : float
        Degrees along the longer side.
    centre : (float, float)
        Pixel where the ball's centre is seen.
    radius_px : float
        ``f tan(alpha)``: the ball's radius as a camera turned towards it sees it.
    yaw : float
        The view: the world turned by this many degrees about +Y.
    reflectance : float
        The ball's.
    """

    width: int = 640
    height: int = 480
    fov: float = 40.0
    centre: tuple[float, float] = (320.0, 240.0)
    radius_px: float = 200.0
    yaw: float = 0.0
    reflectance: float = 0.8

    @property
    def focal(self) -> float:
        return 0.5 * max(self.width, self.height) / math.tan(math.radians(self.fov) / 2.0)

    @property
    def distance(self) -> float:
        """The camera's distance from the ball's centre, in ball radii."""
        return math.sqrt(1.0 + (self.focal / self.radius_px) ** 2)


@dataclass(frozen=True)
class SyntheticPhoto:
    """A rendered photograph: linear radiance (before exposure), and what the ball covers."""

    radiance: NDArray[np.float64]
    coverage: NDArray[np.float64]
    shot: Shot


def _camera_to_world(b: NDArray[np.float64]) -> NDArray[np.float64]:
    """No-roll rotation taking unit ``b`` to -Z (closed form)."""
    target = np.array([0.0, 0.0, -1.0])
    v = np.cross(b, target)
    c = float(b @ target)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + (k @ k) / (1.0 + c)


def take_photograph(scene: Scene, shot: Shot, *, supersample: int = 3, seed: int = 1,
                    clutter: bool = True, grain: float = 0.15) -> SyntheticPhoto:
    """Ray trace a photograph of a mirror ball of radius 1 reflecting ``scene``.

    Each pixel averages ``supersample`` x ``supersample`` rays on a regular grid.
    """
    f = shot.focal
    cx, cy = shot.centre
    b = _unit(np.array([cx - shot.width / 2.0, shot.height / 2.0 - cy, -f]))
    ball = shot.distance * b
    to_world = yaw_matrix(shot.yaw) @ _camera_to_world(b)
    back = backdrop(shot.height, shot.width, seed, grain) if clutter else \
        np.full((shot.height, shot.width, 3), 0.3)
    k = supersample
    radiance = np.zeros((shot.height, shot.width, 3))
    coverage = np.zeros((shot.height, shot.width))
    offsets = (np.arange(k) + 0.5) / k
    for row0 in range(0, shot.height, 64):
        rows = np.arange(row0, min(row0 + 64, shot.height))
        ys = (rows[:, None, None, None] + offsets[None, None, :, None]) * np.ones((1, shot.width, 1, k))
        xs = (np.arange(shot.width)[None, :, None, None] + offsets[None, None, None, :]) \
            * np.ones((len(rows), 1, k, 1))
        rays = _unit(np.stack([xs - shot.width / 2.0, shot.height / 2.0 - ys,
                               np.full(xs.shape, -f)], axis=-1))
        along = rays @ ball
        disc = along * along - (ball @ ball - 1.0)
        hit = disc >= 0.0
        t = along - np.sqrt(np.where(hit, disc, 0.0))
        normal = t[..., None] * rays - ball
        reflected = rays - 2.0 * np.sum(rays * normal, axis=-1, keepdims=True) * normal
        values = np.zeros(rays.shape)
        if hit.any():
            world = _unit(reflected[hit]) @ to_world.T
            values[hit] = shot.reflectance * np.asarray(scene(world), dtype=np.float64)
        values[~hit] = np.broadcast_to(back[rows][:, :, None, None, :], values.shape)[~hit]
        radiance[rows] = values.mean(axis=(2, 3))
        coverage[rows] = hit.mean(axis=(2, 3))
    return SyntheticPhoto(radiance, coverage, shot)


def srgb_encode(linear: NDArray[np.float64]) -> NDArray[np.float64]:
    """The IEC 61966-2-1 curve, written out here."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def expose(photo: SyntheticPhoto, time: float, *, noise: float = 0.0, bits: int | None = None,
           seed: int = 0) -> NDArray:
    """One exposure: radiance times ``time``, noise, clipped at 1.

    ``bits=None`` gives linear float32 values; ``bits=8`` sRGB-encoded uint8 codes,
    ``bits=16`` linear uint16 codes.  ``noise`` is the standard deviation of
    Gaussian noise added to the linear values (relative to white).
    """
    rng = np.random.default_rng(seed)
    linear = photo.radiance * time
    if noise:
        linear = linear + rng.normal(0.0, noise, linear.shape)
    linear = np.clip(linear, 0.0, 1.0)
    if bits is None:
        return linear.astype(np.float32)
    if bits == 8:
        return np.round(srgb_encode(linear) * 255.0).astype(np.uint8)
    return np.round(linear * 65535.0).astype(np.uint16)

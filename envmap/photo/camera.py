"""The camera that took a photograph: a pinhole with its principal point at the image centre.

A photograph's pixel ``(x, y)`` (continuous, ``x`` to the right and ``y`` down, pixel
centres at ``i + 0.5``; docs/conventions.md §2) sees along the camera-frame ray::

    r = (x - W/2,  -(y - H/2),  -f)

so the camera looks along its own -Z with +X to the right of the photograph and +Y up;
``f`` is the focal length in pixels.  ``focal_px=None`` is the orthographic camera of
envmap's ``mirrorball`` layout (parallel rays along -Z).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import PhotoError

__all__ = ["Camera", "FULL_FRAME_MM", "camera_from_fov", "camera_from_focal", "camera_from_metadata"]

FULL_FRAME_MM = 36.0
"""The longer side of a 35 mm film frame, which EXIF's 35 mm-equivalent focal length refers to."""

MAX_FOV = 170.0
"""Widest field of view (degrees along the longer side) a pinhole model is asked to cover."""


@dataclass(frozen=True)
class Camera:
    """A pinhole camera, or the orthographic one (``focal_px is None``).

    Attributes
    ----------
    width, height : int
        The photograph's size in pixels.
    focal_px : float or None
        Focal length in pixels; None for parallel rays.
    """

    width: int
    height: int
    focal_px: float | None = None

    @property
    def orthographic(self) -> bool:
        """Whether the rays are parallel (the ``mirrorball`` layout's idealised camera)."""
        return self.focal_px is None

    @property
    def fov(self) -> float:
        """Field of view in degrees along the longer side (0 for the orthographic camera)."""
        if self.focal_px is None:
            return 0.0
        return math.degrees(2.0 * math.atan(0.5 * max(self.width, self.height) / self.focal_px))

    def rays(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Unit camera-frame rays through image points.

        Parameters
        ----------
        x, y : (...) array_like
            Continuous pixel coordinates.

        Returns
        -------
        (..., 3) float64
        """
        if self.focal_px is None:
            raise PhotoError("the orthographic camera has parallel rays; expected a focal length")
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        r = np.stack([x - 0.5 * self.width, 0.5 * self.height - y,
                      np.full(np.broadcast(x, y).shape, -self.focal_px)], axis=-1)
        return r / np.linalg.norm(r, axis=-1, keepdims=True)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image points ``(x, y)`` of camera-frame points in front of the camera ((..., 3) in)."""
        if self.focal_px is None:
            raise PhotoError("the orthographic camera has no projection centre; expected a focal length")
        depth = -points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = 0.5 * self.width + self.focal_px * points[..., 0] / depth
            y = 0.5 * self.height - self.focal_px * points[..., 1] / depth
        return x, y


def _shape(shape: tuple[int, ...]) -> tuple[int, int]:
    height, width = int(shape[0]), int(shape[1])
    return height, width


def camera_from_fov(fov: float | None, shape: tuple[int, ...]) -> Camera:
    """A camera from its field of view in degrees along the photograph's longer side.

    Parameters
    ----------
    fov : float or None
        Degrees, in (0, 170]; None for the orthographic camera.
    shape : tuple
        The photograph's (H, W, ...) shape.
    """
    height, width = _shape(shape)
    if fov is None:
        return Camera(width, height, None)
    if not (math.isfinite(fov) and 0.0 < fov <= MAX_FOV):
        raise PhotoError(f"field of view: expected degrees in (0, {MAX_FOV:g}]; got {fov!r}")
    focal = 0.5 * max(width, height) / math.tan(math.radians(fov) / 2.0)
    return Camera(width, height, focal)


def camera_from_focal(focal_mm: float, sensor_mm: float, shape: tuple[int, ...]) -> Camera:
    """A camera from its lens's focal length and its sensor's longer side, both in mm."""
    height, width = _shape(shape)
    for name, value in (("focal length", focal_mm), ("sensor size", sensor_mm)):
        if not (math.isfinite(value) and value > 0.0):
            raise PhotoError(f"{name}: expected millimetres > 0; got {value!r}")
    return Camera(width, height, focal_mm / sensor_mm * max(width, height))


def camera_from_metadata(metadata: Mapping[str, Any], shape: tuple[int, ...]) -> Camera | None:
    """The camera EXIF describes, or None when it does not say.

    ``Exif:FocalLengthIn35mmFilm`` is read against a 36 mm frame; without it,
    ``Exif:FocalLength`` with ``Exif:FocalPlaneXResolution`` (pixels per
    ``Exif:FocalPlaneResolutionUnit``: 2 inch, 3 cm, 4 mm).
    """
    equivalent = _number(metadata.get("Exif:FocalLengthIn35mmFilm"))
    if equivalent:
        return camera_from_focal(equivalent, FULL_FRAME_MM, shape)
    focal = _number(metadata.get("Exif:FocalLength"))
    density = _number(metadata.get("Exif:FocalPlaneXResolution"))
    if focal and density:
        unit_mm = {2: 25.4, 3: 10.0, 4: 1.0}.get(int(_number(
            metadata.get("Exif:FocalPlaneResolutionUnit")) or 2), 25.4)
        height, width = _shape(shape)
        return Camera(width, height, focal * density / unit_mm)
    return None


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) and number > 0 else None

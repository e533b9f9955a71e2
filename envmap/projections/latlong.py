"""Lat-long (equirectangular) maps, 2:1 (docs/conventions.md §3).

::

    u:   0      0.25    0.5    0.75     1
        -Z ---- +X ---- +Z ---- -X ---- -Z      top row: +Y, bottom row: -Y

``lon = pi (1 - 2u)``, ``lat = pi (1/2 - v)``,
``d = (sin lon cos lat, sin lat, cos lon cos lat)``; the inverse uses atan2.
"""

from __future__ import annotations

import numpy as np

from ..conventions import LATLONG
from .base import Projection

__all__ = ["LatLong"]


class LatLong(Projection):
    """The lat-long projection; ``size`` is the image width (height = size / 2)."""

    name = "latlong"
    kind = LATLONG
    aspect = (2, 1)

    def image_shape(self, size: int) -> tuple[int, int]:
        return (max(1, size // 2), 2 * max(1, size // 2))

    def size_of(self, shape: tuple[int, int]) -> int:
        return int(shape[1])

    def solid_angles(self, shape: tuple[int, int]) -> np.ndarray:
        height, width = shape
        edges = np.pi * (0.5 - np.arange(height + 1) / height)
        rows = (2.0 * np.pi / width) * (np.sin(edges[:-1]) - np.sin(edges[1:]))
        return np.repeat(rows[:, None], width, axis=1)

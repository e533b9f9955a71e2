"""Square images whose disk holds the whole sphere: mirror ball and angular map.

Both look along -Z from a camera on +Z, image right +X, image up +Y: the centre
shows +Z and the rim shows the single direction -Z (docs/conventions.md §3).  Disk
coordinates are ``p = 2u - 1``, ``q = 1 - 2v``.

* mirror ball: ``n = (p, q, sqrt(1 - p^2 - q^2))`` and ``d = w - 2 (w.n) n``
  for the view ray ``w = (0, 0, -1)``; inversely ``n = normalize(d + Z)``;
* angular map: the radius is proportional to the angle from +Z,
  ``hypot(p, q) = theta / pi``.

Texels whose centre is off the disk are invalid.  The direction -Z maps to
the top of the rim, (u, v) = (0.5, 0).
"""

from __future__ import annotations

import numpy as np

from ..conventions import ANGULAR, MIRRORBALL
from .base import Projection

__all__ = ["MirrorBall", "Angular"]

SOLID_ANGLE_SUBDIVISIONS = 8
"""Quadrature cells per texel edge used for the solid angle of disk texels."""


class _Disk(Projection):
    aspect = (1, 1)

    def image_shape(self, size: int) -> tuple[int, int]:
        return (size, size)

    def size_of(self, shape: tuple[int, int]) -> int:
        return int(shape[1])

    def solid_angles(self, shape: tuple[int, int]) -> np.ndarray:
        from ..kernels.solid_angle import disk_solid_angles

        out = np.zeros(shape, dtype=np.float64)
        disk_solid_angles(self.kind, SOLID_ANGLE_SUBDIVISIONS, out)
        return out

    def support_mask(self, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) bool: texels that overlap the disk (also rim texels whose centre is off it)."""
        height, width = shape
        edges_p = np.arange(width + 1) * (2.0 / width) - 1.0
        edges_q = 1.0 - np.arange(height + 1) * (2.0 / height)
        near_p = np.clip(0.0, edges_p[:-1], edges_p[1:])
        near_q = np.clip(0.0, edges_q[1:], edges_q[:-1])
        return near_p[None, :] ** 2 + near_q[:, None] ** 2 < 1.0


class MirrorBall(_Disk):
    """An orthographic photograph of a mirror sphere; ``size`` is the image edge."""

    name = "mirrorball"
    kind = MIRRORBALL


class Angular(_Disk):
    """Debevec's angular map (light probe); ``size`` is the image edge."""

    name = "angular"
    kind = ANGULAR

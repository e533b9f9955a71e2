"""Per-texel solid angles of the disk projections, by quadrature."""

from __future__ import annotations

import math

from .codes import MIRRORBALL
from .jit import jit, jit_parallel, prange


@jit
def disk_density(kind, p, q):
    """Solid angle per unit area of disk coordinates (p, q), 0 off the disk.

    Mirror ball: 4 everywhere on the disk.  Angular map: pi sin(pi rho) / rho.
    """
    rho = math.hypot(p, q)
    if rho > 1.0:
        return 0.0
    if kind == MIRRORBALL:
        return 4.0
    if rho < 1e-8:
        return math.pi * math.pi
    return math.pi * math.sin(math.pi * rho) / rho


@jit_parallel
def disk_solid_angles(kind, subdivisions, out):
    """Fill ``out`` with each texel's solid angle.

    Parameters
    ----------
    kind : int
        ``MIRRORBALL`` or ``ANGULAR``.
    subdivisions : int
        n: the quadrature's cells per texel and axis.
    out : (H, W) float64

    Notes
    -----
    A texel is split into ``subdivisions`` x ``subdivisions`` cells and the
    density is integrated with the midpoint rule; texels wholly inside the
    disk are exact for the mirror ball and second-order for the angular map.
    """
    height, width = out.shape
    du = 2.0 / width
    dv = 2.0 / height
    n = subdivisions
    for j in prange(height):
        for i in range(width):
            total = 0.0
            for b in range(n):
                q = 1.0 - (j + (b + 0.5) / n) * dv
                for a in range(n):
                    p = (i + (a + 0.5) / n) * du - 1.0
                    total += disk_density(kind, p, q)
            out[j, i] = total * du * dv / (n * n)

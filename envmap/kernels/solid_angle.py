"""Per-texel solid angles of the disk projections, by quadrature."""

from __future__ import annotations

import math

import numpy as np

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
    A mirror ball's density is constant on the disk: its texels get 4 x the
    exact area of their overlap with the disk (:func:`disk_overlap`).  An
    angular map's texel is split into ``subdivisions`` x ``subdivisions``
    cells and the density integrated with the midpoint rule (second-order).
    """
    height, width = out.shape
    du = 2.0 / width
    dv = 2.0 / height
    n = subdivisions
    for j in prange(height):
        for i in range(width):
            if kind == MIRRORBALL:
                out[j, i] = 4.0 * disk_overlap(i * du - 1.0, (i + 1) * du - 1.0,
                                               1.0 - (j + 1) * dv, 1.0 - j * dv)
                continue
            total = 0.0
            for b in range(n):
                q = 1.0 - (j + (b + 0.5) / n) * dv
                for a in range(n):
                    p = (i + (a + 0.5) / n) * du - 1.0
                    total += disk_density(kind, p, q)
            out[j, i] = total * du * dv / (n * n)


@jit
def half_chord_integral(x):
    """Integral of sqrt(1 - t^2) from 0 to x, for -1 <= x <= 1."""
    return 0.5 * (x * math.sqrt(max(1.0 - x * x, 0.0)) + math.asin(x))


@jit
def disk_overlap(x0, x1, y0, y1):
    """Exact area of the rectangle [x0, x1] x [y0, y1] inside the unit disk.

    The integral over x of the overlap of [y0, y1] with [-s(x), s(x)],
    s = sqrt(1 - x^2), split where s(x) crosses |y0| or |y1|: on each piece
    both bounds are constants or +-s, integrated in closed form.
    """
    a = max(x0, -1.0)
    b = min(x1, 1.0)
    if a >= b:
        return 0.0
    cuts = np.empty(6)
    count = 0
    cuts[count] = a
    count += 1
    for y in (y0, y1):
        if abs(y) < 1.0:
            c = math.sqrt(1.0 - y * y)
            for x in (-c, c):
                if a < x < b:
                    cuts[count] = x
                    count += 1
    cuts[count] = b
    count += 1
    cuts[:count].sort()
    area = 0.0
    for k in range(count - 1):
        lo = cuts[k]
        hi = cuts[k + 1]
        if hi <= lo:
            continue
        m = 0.5 * (lo + hi)
        s = math.sqrt(max(1.0 - m * m, 0.0))
        top = min(y1, s)
        bottom = max(y0, -s)
        if top <= bottom:
            continue
        chord = half_chord_integral(hi) - half_chord_integral(lo)
        # top: y1 (constant) or s; bottom: y0 or -s
        area += chord if top == s else y1 * (hi - lo)
        area -= -chord if bottom == -s else y0 * (hi - lo)
    return area

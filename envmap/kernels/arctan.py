"""A fast arc tangent, ``atan2``, for the per-sample paths of the kernels.

glibc's ``atan2`` takes about 20 ns and a long chain of dependent
operations; a lat-long look-up needs two (longitude and latitude), and they
were the largest cost of the renderer's shading and of the resampler's
samples.  This one is Cephes' ``atan``: the ratio of the smaller to the
larger magnitude, t in [0, 1], is reduced to [-0.21, 0.66] by
``atan(t) = pi/4 + atan((t - 1) / (t + 1))`` above 0.66, a (4, 5) rational
function of t^2 gives the arc tangent there, and octant and quadrant are
restored with the low bits of pi/4, pi/2 and pi added back.

It is within 2 ulp of :func:`math.atan2` (4.5e-16 radians; a lat-long texel
spans some 1e-3 radians), with the same signs of zero and the same values on
the axes; it is written with selects and ``np.true_divide`` (no
zero-division check), so that a loop calling it vectorises.
``tests/test_render_lookup.py`` checks it against :func:`math.atan2`.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import jit

PIO2 = math.pi / 2.0
PIO4 = math.pi / 4.0
LOW_PIO2 = 6.123233995736765886130e-17
"""pi/2 minus its float64 value (twice it for pi, half for pi/4)."""
INV_TWO_PI = 1.0 / (2.0 * math.pi)
INV_PI = 1.0 / math.pi

# Cephes atan.c: atan(z) = z + z^3 P(z^2) / Q(z^2) on |z| <= 0.66
P0 = -8.750608600031904122785e-1
P1 = -1.615753718733365076637e1
P2 = -7.500855792314704667340e1
P3 = -1.228866684490136173410e2
P4 = -6.485021904942025371773e1
Q0 = 2.485846490142306297962e1
Q1 = 1.650270098316988542046e2
Q2 = 4.328810604912902668951e2
Q3 = 4.853903996359136964868e2
Q4 = 1.945506571482613964425e2


@jit
def atan2(y, x):
    """``math.atan2(y, x)`` for finite arguments, within 2 ulp (see the module notes)."""
    ax = abs(x)
    ay = abs(y)
    num = min(ax, ay)
    den = max(ax, ay)
    big = num > 0.66 * den
    top = num - den if big else num
    bottom = num + den if big else den
    z = np.true_divide(top, bottom if bottom > 0.0 else 1.0)    # (0, 0) gives 0
    zz = z * z
    p = (((P0 * zz + P1) * zz + P2) * zz + P3) * zz + P4
    q = ((((zz + Q0) * zz + Q1) * zz + Q2) * zz + Q3) * zz + Q4
    angle = ((PIO4 if big else 0.0)
             + (z + z * zz * np.true_divide(p, q) + (0.5 * LOW_PIO2 if big else 0.0)))
    angle = (PIO2 - angle) + LOW_PIO2 if ay > ax else angle
    angle = (math.pi - angle) + 2.0 * LOW_PIO2 if math.copysign(1.0, x) < 0.0 else angle
    return math.copysign(angle, y)


@jit
def latlong_points(qx, qy, qz, count, height, width, cols, rows):
    """Continuous lat-long texel coordinates of the unit directions ``(qx, qy, qz)[:count]``.

    The formulas of ``envmap.kernels.geometry.latlong_uv`` times the image
    size (``height``, ``width``), with :func:`atan2` and ``sqrt`` for
    ``hypot`` (the directions have unit length, so nothing can overflow).
    Fills ``cols[:count]`` and ``rows[:count]``. The loop has no branches or
    calls, so the compiler vectorises it: about 4.5 ns a direction instead of
    some 40 with the C library's arc tangent (the renderer and the
    look-development frame look a million directions up per frame).
    """
    for i in range(count):
        x = qx[i]
        y = qy[i]
        z = qz[i]
        lon = atan2(x, z)
        lat = atan2(y, math.sqrt(x * x + z * z))
        cols[i] = (0.5 - lon * INV_TWO_PI) * width
        rows[i] = (0.5 - lat * INV_PI) * height

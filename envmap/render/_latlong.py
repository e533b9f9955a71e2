"""Lat-long texel points of many directions at once, for the shading kernel.

The renderer looks up a lat-long map about a million times per 512 x 512
frame at spp 4, and each lookup takes two arc tangents (longitude and
latitude): with glibc's ``atan2`` (about 20 ns each, and a long chain of
dependent operations) they were the largest cost of a frame.
:func:`latlong_points` computes the texel points of a whole row of samples
in one loop without branches or calls, which the compiler vectorises: about
4.5 ns per direction instead of some 40, with the same results to 2 units
in the last place.

The arc tangent is :func:`envmap.kernels.arctan.atan2` (within 2 ulp of
:func:`math.atan2`, and written so that a loop calling it vectorises).
``tests/test_render_lookup.py`` checks both against NumPy.
"""

from __future__ import annotations

import math

from ..kernels.arctan import INV_PI, INV_TWO_PI, atan2
from ..kernels.jit import jit

__all__ = ["atan2", "latlong_points"]


@jit
def latlong_points(qx, qy, qz, count, height, width, cols, rows):
    """Continuous texel coordinates of the unit directions ``(qx, qy, qz)[:count]``.

    The formulas of ``envmap.kernels.geometry.latlong_uv`` times the image
    size (``height``, ``width``), with :func:`atan2` and ``sqrt`` for
    ``hypot`` (the directions have unit length, so nothing can overflow).
    Fills ``cols[:count]`` and ``rows[:count]``.
    """
    for i in range(count):
        x = qx[i]
        y = qy[i]
        z = qz[i]
        lon = atan2(x, z)
        lat = atan2(y, math.sqrt(x * x + z * z))
        cols[i] = (0.5 - lon * INV_TWO_PI) * width
        rows[i] = (0.5 - lat * INV_PI) * height

"""Angular size of texels, used to pick the mip level of each sample.

Every function returns the largest angular extent (radians) of a texel at
continuous texel coordinates (column, row): the length of its longer side on
the sphere.  Comparing the destination's extent with the source's gives the
minification ratio.
"""

from __future__ import annotations

import math

from .._jit import jit


@jit
def texel_extent(kind, col, row, height, width, face_size, cell_origin, k):
    """Longer side, in radians, of the texel at (col, row).

    * lat-long: a row spans pi / H; a column spans cos(lat) 2 pi / W <= pi / H;
    * cube: at face point (a, b) the texel sides are
      (2 / N) sqrt(1 + b^2) / (1 + a^2 + b^2) and the same with a, b swapped;
    * mirror ball: the radial side (4 / S) / sqrt(1 - rho^2) is the longer;
    * angular map: the radial side 2 pi / S is the longer.
    """
    if kind == 0:
        return math.pi / height
    if kind == 3:
        a = 2.0 * (col - cell_origin[k, 1]) / face_size - 1.0
        b = 2.0 * (row - cell_origin[k, 0]) / face_size - 1.0
        s = 1.0 + a * a + b * b
        return (2.0 / face_size) * math.sqrt(1.0 + max(a * a, b * b)) / s
    if kind == 1:
        p = 2.0 * col / width - 1.0
        q = 1.0 - 2.0 * row / height
        rim = max(1.0 - (p * p + q * q), 1.0 / (width * width))
        return (4.0 / width) / math.sqrt(rim)
    return 2.0 * math.pi / width

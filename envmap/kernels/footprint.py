"""Solid angle of texels, used to pick the mip level of each sample.

The level of detail of a sample is half the log2 of the ratio between the
solid angle its destination texel covers (divided among the supersamples)
and the solid angle of a source texel where it lands: the pyramid level
whose texels cover as much of the sphere as the destination sample does.
"""

from __future__ import annotations

import math

from .jit import jit


@jit
def texel_solid_angle(kind, col, row, height, width, face_size, cell_origin, k):
    """Solid angle (steradians) of a texel-sized patch at texel coordinates (col, row).

    * lat-long: (2 pi / W)(pi / H) cos(lat), held above its value half a
      texel from the pole so that the pole rows stay finite;
    * cube: (2 / N)^2 / (1 + a^2 + b^2)^(3/2) at face point (a, b);
    * mirror ball: 16 / (W H), the same everywhere on the disk;
    * angular map: (2 / W)(2 / H) pi sin(pi rho) / rho, held above its value
      half a texel from the rim.
    """
    if kind == 0:
        lat = math.pi * (0.5 - row / height)
        floor = math.sin(0.5 * math.pi / height)
        return (2.0 * math.pi / width) * (math.pi / height) * max(math.cos(lat), floor)
    if kind == 3:
        a = 2.0 * (col - cell_origin[k, 1]) / face_size - 1.0
        b = 2.0 * (row - cell_origin[k, 0]) / face_size - 1.0
        s = 1.0 + a * a + b * b
        return (2.0 / face_size) ** 2 / (s * math.sqrt(s))
    if kind == 1:
        return 16.0 / (width * height)
    p = 2.0 * col / width - 1.0
    q = 1.0 - 2.0 * row / height
    rho = min(math.hypot(p, q), 1.0 - 1.0 / width)
    density = math.pi * math.pi if rho < 1e-8 else math.pi * math.sin(math.pi * rho) / rho
    return (2.0 / width) * (2.0 / height) * density

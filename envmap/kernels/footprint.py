"""Solid angle of texels, and what it decides: mip levels and sample counts.

The level of detail of a sample is half the log2 of the ratio between the
solid angle its destination texel covers (divided among the supersamples)
and the solid angle of a source texel where it lands: the pyramid level
whose texels cover as much of the sphere as the destination sample does.
The same ratio gives the adaptive number of samples per axis
(:func:`samples_per_axis`).
"""

from __future__ import annotations

import math

from .codes import CUBE, LATLONG, MIRRORBALL
from .geometry import image_point, texel_direction
from .jit import jit


@jit
def latlong_texel_solid_angle(row, height, width):
    """Solid angle of a texel-sized patch at ``row`` of a lat-long of height x width.

    (2 pi / W)(pi / H) cos(lat), held above its value half a texel from the
    pole so that the pole rows stay finite.
    """
    lat = math.pi * (0.5 - row / height)
    floor = math.sin(0.5 * math.pi / height)
    return (2.0 * math.pi / width) * (math.pi / height) * max(math.cos(lat), floor)


@jit
def cube_texel_solid_angle(col, row, face_size):
    """Solid angle of a texel-sized patch at face texel coordinates (col, row).

    (2 / N)^2 / (1 + a^2 + b^2)^(3/2) at face point (a, b) in [-1, 1]^2;
    ``col`` and ``row`` count from the face's top-left corner.
    """
    a = 2.0 * col / face_size - 1.0
    b = 2.0 * row / face_size - 1.0
    s = 1.0 + a * a + b * b
    return (2.0 / face_size) ** 2 / (s * math.sqrt(s))


@jit
def texel_solid_angle(kind, col, row, height, width, face_size, cell_origin, k):
    """Solid angle (steradians) of a texel-sized patch at texel coordinates (col, row).

    Parameters
    ----------
    kind : int
        Projection code.
    col, row : float
        Continuous texel coordinates.
    height, width, face_size : int
        Image size and face edge (0 unless a cube).
    cell_origin : (6, 2) int64
        The cube cells' top-left texels.
    k : int
        The cube cell of the point (ignored for other projections).

    Notes
    -----
    * lat-long: :func:`latlong_texel_solid_angle`;
    * cube: :func:`cube_texel_solid_angle`;
    * mirror ball: 16 / (W H), the same everywhere on the disk;
    * angular map: (2 / W)(2 / H) pi sin(pi rho) / rho, held above its value
      half a texel from the rim.
    """
    if kind == LATLONG:
        return latlong_texel_solid_angle(row, height, width)
    if kind == CUBE:
        return cube_texel_solid_angle(col - cell_origin[k, 1], row - cell_origin[k, 0], face_size)
    if kind == MIRRORBALL:
        return 16.0 / (width * height)
    p = 2.0 * col / width - 1.0
    q = 1.0 - 2.0 * row / height
    rho = min(math.hypot(p, q), 1.0 - 1.0 / width)
    density = math.pi * math.pi if rho < 1e-8 else math.pi * math.sin(math.pi * rho) / rho
    return (2.0 / width) * (2.0 / height) * density


@jit
def samples_per_axis(dst_omega, src_omega, density, fewest, most):
    """``ceil(density sqrt(dst_omega / src_omega))`` within [fewest, most].

    ``density`` samples per source texel and axis, so that every source texel
    under a destination texel's footprint is sampled and the texel's mean
    (hence the flux) is integrated.  Where ``most`` is not enough, the mip
    level of each sample makes up the rest.
    """
    count = int(math.ceil(density * math.sqrt(dst_omega / src_omega) - 1e-9))
    return min(max(count, fewest), most)


@jit
def adaptive_count(src_kind, dst_kind, col, row, height, width, dst_basis, dst_grid,
                   dst_origin, dst_face, src_from_dst, src_height, src_width, src_basis,
                   src_origin, src_axis_cell, src_face, density, fewest, most,
                   dst_rule=(0.5, 0.0, 0.5, 0.0), src_rule=(0.5, 0.0, 0.5, 0.0)):
    """Samples per axis for the destination texel centred at (col, row).

    :func:`samples_per_axis` of the solid angles of the destination texel
    (kind ``dst_kind``, size ``height`` x ``width``, tables ``dst_*``) and of
    the source texel (``src_*``) its centre's direction lands in, after the
    rotation ``src_from_dst`` (3, 3).  The tables are taken one by one (see
    :func:`envmap.kernels.geometry.image_point`): this runs once a texel.
    ``dst_rule`` and ``src_rule`` are the pixel-centre rules (offset_x,
    shrink_x, offset_y, shrink_y).
    """
    x, y, z, ok = texel_direction(dst_kind, col, row, height, width, dst_basis, dst_grid,
                                  dst_face, dst_rule[0], dst_rule[1], dst_rule[2], dst_rule[3])
    if not ok:
        return fewest
    tx = src_from_dst[0, 0] * x + src_from_dst[0, 1] * y + src_from_dst[0, 2] * z
    ty = src_from_dst[1, 0] * x + src_from_dst[1, 1] * y + src_from_dst[1, 2] * z
    tz = src_from_dst[2, 0] * x + src_from_dst[2, 1] * y + src_from_dst[2, 2] * z
    scol, srow, k = image_point(src_kind, tx, ty, tz, src_height, src_width, src_basis,
                                src_origin, src_axis_cell, src_face, src_rule[0], src_rule[1],
                                src_rule[2], src_rule[3])
    kd = 0
    if dst_kind == CUBE:
        kd = dst_grid[int(math.floor(row / dst_face)), int(math.floor(col / dst_face))]
    return samples_per_axis(texel_solid_angle(dst_kind, col, row, height, width, dst_face,
                                              dst_origin, kd),
                            texel_solid_angle(src_kind, scol, srow, src_height, src_width,
                                              src_face, src_origin, k), density, fewest, most)

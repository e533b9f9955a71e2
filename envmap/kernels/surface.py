"""Surface points of camera samples on the triangles a raster pass found.

For each covered sample, :func:`surface_points` intersects the sample's ray
with the plane of its triangle: the barycentrics interpolate the vertex
normals and texture coordinates (perspective-correctly, since they come from
the ray itself), and the same plane met by the rays of the next sample to
the right and below gives the texture coordinates' derivatives. The plain
NumPy version is :func:`envmap.lookdev.geometry.surface_hits_reference`.

Camera rays follow :meth:`envmap.render.camera.Camera.rays`: the sample at
column c, row r of the k-times grid has image-plane coordinates
``a = (c + 0.5 - W k / 2) / f`` and ``b = (H k / 2 - (r + 0.5)) / f``; a
pinhole's ray leaves the eye along ``forward + a right + b up``, an
orthographic camera's leaves ``eye + a right + b up`` along ``forward``.
"""

from __future__ import annotations

import math

from .jit import jit, jit_parallel, prange

CAMERA_EYE, CAMERA_FORWARD, CAMERA_RIGHT, CAMERA_UP = 0, 3, 6, 9
"""Offsets of the camera vectors in the ``camera`` parameter array."""
CAMERA_FOCAL, CAMERA_WIDTH, CAMERA_HEIGHT, CAMERA_ORTHO = 12, 13, 14, 15
"""Offsets of the focal length (pixels of the sample grid), the sample grid's size and the
orthographic flag (1.0 for orthographic)."""
CAMERA_SIZE = 16
"""Length of the ``camera`` parameter array."""

POINT_X, POINT_NORMAL, POINT_GEOMETRIC, POINT_UV, POINT_DX, POINT_DY = 0, 3, 6, 9, 11, 13
"""Offsets of each output in a row of ``out``: position, unit normal, unit face normal (both
turned towards the ray's origin), texture coordinates, their change to the next sample right
and below;"""
POINT_T, POINT_B = 15, 16
"""the distance along the unit ray, and the barycentrics (b1, b2) of vertices 1 and 2;"""
POINT_VIEW, POINT_ORIGIN_Y = 18, 21
"""the unit vector from the point back along the ray, and the height of the ray's origin."""
POINT_SIZE = 22
"""Length of a row of ``out``."""


@jit
def camera_ray(ex, ey, ez, fx, fy, fz, rx, ry, rz, ux, uy, uz, ortho, a, b):
    """(origin, unit direction) of the ray at image-plane coordinates (a, b).

    A pinhole's ray leaves the eye along ``forward + a right + b up``; an
    orthographic camera's leaves ``eye + a right + b up`` along ``forward``.
    """
    if ortho:
        return ex + a * rx + b * ux, ey + a * ry + b * uy, ez + a * rz + b * uz, fx, fy, fz
    dx = fx + a * rx + b * ux
    dy = fy + a * ry + b * uy
    dz = fz + a * rz + b * uz
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    return ex, ey, ez, dx / length, dy / length, dz / length


@jit_parallel
def surface_points(index, ids, camera, vertices, faces, normals, texcoords, derivatives, out):
    """Fill ``out`` (N, POINT_SIZE) with the surface point of each listed sample.

    Without ``derivatives`` (no texture reads them) the neighbours' rays are
    skipped and the derivative columns are zero.

    Parameters
    ----------
    index : (N,) int64
        Flat sample indices (row * W k + column) of covered samples.
    ids : (H k * W k,) int32
        The triangle of every sample (a raster pass).
    camera : (CAMERA_SIZE,) float64
        See the offsets ``CAMERA_*``.
    vertices, normals : (V, 3) float64
    faces : (F, 3) int64
    texcoords : (V, 2) float64
    derivatives : bool
    out : (N, POINT_SIZE) float64
    """
    ex, ey, ez = camera[CAMERA_EYE], camera[CAMERA_EYE + 1], camera[CAMERA_EYE + 2]
    fx, fy, fz = camera[CAMERA_FORWARD], camera[CAMERA_FORWARD + 1], camera[CAMERA_FORWARD + 2]
    rx, ry, rz = camera[CAMERA_RIGHT], camera[CAMERA_RIGHT + 1], camera[CAMERA_RIGHT + 2]
    ux, uy, uz = camera[CAMERA_UP], camera[CAMERA_UP + 1], camera[CAMERA_UP + 2]
    focal = camera[CAMERA_FOCAL]
    width = int(camera[CAMERA_WIDTH])
    half_w = 0.5 * camera[CAMERA_WIDTH]
    half_h = 0.5 * camera[CAMERA_HEIGHT]
    ortho = camera[CAMERA_ORTHO] != 0.0
    step = 1.0 / focal
    for n in prange(index.shape[0]):
        sample = index[n]
        row = sample // width
        col = sample - row * width
        face = ids[sample]
        i0, i1, i2 = faces[face, 0], faces[face, 1], faces[face, 2]
        p0x, p0y, p0z = vertices[i0, 0], vertices[i0, 1], vertices[i0, 2]
        e1x, e1y, e1z = vertices[i1, 0] - p0x, vertices[i1, 1] - p0y, vertices[i1, 2] - p0z
        e2x, e2y, e2z = vertices[i2, 0] - p0x, vertices[i2, 1] - p0y, vertices[i2, 2] - p0z
        a = (col + 0.5 - half_w) * step
        b = (half_h - (row + 0.5)) * step
        b1 = b2 = t = 0.0
        c1 = c2 = d1 = d2 = 0.0
        dirx = diry = dirz = 0.0
        ox, oy, oz = ex, ey, ez
        # the ray, then its neighbours to the right (+1/f in a) and below (-1/f in b)
        for which in range(3 if derivatives else 1):
            aa = a + step if which == 1 else a
            bb = b - step if which == 2 else b
            qx, qy, qz, dx, dy, dz = camera_ray(ex, ey, ez, fx, fy, fz, rx, ry, rz, ux, uy, uz,
                                                ortho, aa, bb)
            # Moller-Trumbore against the triangle's plane
            px = dy * e2z - dz * e2y
            py = dz * e2x - dx * e2z
            pz = dx * e2y - dy * e2x
            inv = 1.0 / (e1x * px + e1y * py + e1z * pz)
            sx, sy, sz = qx - p0x, qy - p0y, qz - p0z
            qqx = sy * e1z - sz * e1y
            qqy = sz * e1x - sx * e1z
            qqz = sx * e1y - sy * e1x
            u = (sx * px + sy * py + sz * pz) * inv
            v = (dx * qqx + dy * qqy + dz * qqz) * inv
            if which == 0:
                b1, b2 = u, v
                t = (e2x * qqx + e2y * qqy + e2z * qqz) * inv
                dirx, diry, dirz = dx, dy, dz
                ox, oy, oz = qx, qy, qz
            elif which == 1:
                c1, c2 = u - b1, v - b2
            else:
                d1, d2 = u - b1, v - b2
        b0 = 1.0 - b1 - b2
        gx = e1y * e2z - e1z * e2y
        gy = e1z * e2x - e1x * e2z
        gz = e1x * e2y - e1y * e2x
        glen = math.sqrt(gx * gx + gy * gy + gz * gz)
        facing = -1.0 if gx * dirx + gy * diry + gz * dirz > 0.0 else 1.0
        scale = facing / max(glen, 1e-300)
        nx = b0 * normals[i0, 0] + b1 * normals[i1, 0] + b2 * normals[i2, 0]
        ny = b0 * normals[i0, 1] + b1 * normals[i1, 1] + b2 * normals[i2, 1]
        nz = b0 * normals[i0, 2] + b1 * normals[i1, 2] + b2 * normals[i2, 2]
        nscale = facing / max(math.sqrt(nx * nx + ny * ny + nz * nz), 1e-300)
        out[n, POINT_X] = ox + t * dirx
        out[n, POINT_X + 1] = oy + t * diry
        out[n, POINT_X + 2] = oz + t * dirz
        out[n, POINT_NORMAL] = nx * nscale
        out[n, POINT_NORMAL + 1] = ny * nscale
        out[n, POINT_NORMAL + 2] = nz * nscale
        out[n, POINT_GEOMETRIC] = gx * scale
        out[n, POINT_GEOMETRIC + 1] = gy * scale
        out[n, POINT_GEOMETRIC + 2] = gz * scale
        for c in range(2):
            t0, t1, t2 = texcoords[i0, c], texcoords[i1, c], texcoords[i2, c]
            out[n, POINT_UV + c] = b0 * t0 + b1 * t1 + b2 * t2
            out[n, POINT_DX + c] = (t1 - t0) * c1 + (t2 - t0) * c2
            out[n, POINT_DY + c] = (t1 - t0) * d1 + (t2 - t0) * d2
        out[n, POINT_T] = t
        out[n, POINT_B] = b1
        out[n, POINT_B + 1] = b2
        out[n, POINT_VIEW] = -dirx
        out[n, POINT_VIEW + 1] = -diry
        out[n, POINT_VIEW + 2] = -dirz
        out[n, POINT_ORIGIN_Y] = oy

"""Procedural meshes: the sample meshes, and test and benchmark geometry.

Every function returns ``(vertices, faces, normals)``: (V, 3) float64,
(F, 3) int64 wound counter-clockwise seen from outside (so
``(v1 - v0) x (v2 - v0)`` points out), and (V, 3) float64 unit normals, or
``None`` where the shape leaves them to be computed.

Public names
------------
:func:`torus_knot`, :func:`bumpy_sphere`, :func:`icosphere`, :func:`grid_patch`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["torus_knot", "bumpy_sphere", "icosphere", "grid_patch"]

Shape = tuple[NDArray[np.float64], NDArray[np.int64], "NDArray[np.float64] | None"]


def torus_knot(p: int = 2, q: int = 3, *, segments: int = 512, sides: int = 48,
               major: float = 1.0, minor: float = 0.45, tube: float = 0.25) -> Shape:
    """A tube around the (p, q) torus knot, lying in the XZ plane (+Y up).

    The centre line is ``((R + r cos qt) cos pt, r sin qt, (R + r cos qt) sin pt)``
    for t in [0, 2 pi). Each ring of ``sides`` vertices lies in the plane
    normal to the line; its normals are the exact normals of the tube.

    Parameters
    ----------
    p, q : int
        Windings around the torus's axis and through its hole.
    segments, sides : int
        Rings along the knot and vertices per ring; the mesh has
        ``2 segments sides`` triangles.
    major, minor : float
        R and r of the underlying torus.
    tube : float
        Tube radius.
    """
    t = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)          # (S,)

    def centre(t: NDArray[np.float64]) -> NDArray[np.float64]:
        ring = major + minor * np.cos(q * t)
        return np.stack([ring * np.cos(p * t), minor * np.sin(q * t), ring * np.sin(p * t)], -1)

    line = centre(t)                                                       # (S, 3)
    # analytic tangent: d centre / dt
    ring = major + minor * np.cos(q * t)
    d_ring = -minor * q * np.sin(q * t)
    tangent = np.stack([d_ring * np.cos(p * t) - ring * p * np.sin(p * t),
                        minor * q * np.cos(q * t),
                        d_ring * np.sin(p * t) + ring * p * np.cos(p * t)], -1)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # the tangent is never vertical (the line always moves round the Y axis), so
    # a frame built from +Y is smooth and closes up after a full turn
    normal = np.cross(tangent, [0.0, 1.0, 0.0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    binormal = np.cross(tangent, normal)
    angle = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)         # (K,)
    radial = (np.cos(angle)[None, :, None] * normal[:, None, :]
              + np.sin(angle)[None, :, None] * binormal[:, None, :])       # (S, K, 3)
    vertices = (line[:, None, :] + tube * radial).reshape(-1, 3)
    normals = radial.reshape(-1, 3)
    faces = _ring_faces(segments, sides)
    # wind outwards: check one triangle against its normals
    v = vertices[faces[0]]
    if np.dot(np.cross(v[1] - v[0], v[2] - v[0]), normals[faces[0]].sum(axis=0)) < 0:
        faces = faces[:, [0, 2, 1]]
    return vertices, faces, normals


def _ring_faces(segments: int, sides: int) -> NDArray[np.int64]:
    """Two triangles per quad of a closed tube of ``segments`` rings of ``sides`` vertices."""
    i = np.arange(segments)[:, None]
    j = np.arange(sides)[None, :]
    a = i * sides + j
    b = ((i + 1) % segments) * sides + j
    c = ((i + 1) % segments) * sides + (j + 1) % sides
    d = i * sides + (j + 1) % sides
    first = np.stack([a, b, c], -1).reshape(-1, 3)
    second = np.stack([a, c, d], -1).reshape(-1, 3)
    return np.concatenate([first, second]).astype(np.int64)


def icosphere(subdivisions: int = 4) -> Shape:
    """A unit sphere from a subdivided icosahedron; normals are the positions.

    ``20 * 4 ** subdivisions`` triangles, nearly equal in size.
    """
    phi = (1.0 + math.sqrt(5.0)) / 2.0
    vertices = np.array([[-1, phi, 0], [1, phi, 0], [-1, -phi, 0], [1, -phi, 0],
                         [0, -1, phi], [0, 1, phi], [0, -1, -phi], [0, 1, -phi],
                         [phi, 0, -1], [phi, 0, 1], [-phi, 0, -1], [-phi, 0, 1]], np.float64)
    faces = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                      [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                      [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                      [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], np.int64)
    vertices /= np.linalg.norm(vertices, axis=1, keepdims=True)
    for _ in range(subdivisions):
        vertices, faces = _subdivide(vertices, faces)
    return vertices, faces, vertices.copy()


def _subdivide(vertices, faces):
    """Split every triangle into four, with the new vertices pushed onto the sphere."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.sort(edges, axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    middle = vertices[unique[:, 0]] + vertices[unique[:, 1]]
    middle /= np.linalg.norm(middle, axis=1, keepdims=True)
    base = len(vertices)
    count = len(faces)
    m01 = base + inverse[:count]
    m12 = base + inverse[count:2 * count]
    m20 = base + inverse[2 * count:]
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    new_faces = np.concatenate([
        np.stack([a, m01, m20], -1), np.stack([b, m12, m01], -1),
        np.stack([c, m20, m12], -1), np.stack([m01, m12, m20], -1)])
    return np.concatenate([vertices, middle]), new_faces.astype(np.int64)


def bumpy_sphere(subdivisions: int = 5, *, dimples: int = 32, depth: float = 0.035,
                 width_deg: float = 12.0, ripple: float = 0.01) -> Shape:
    """A unit sphere with round dimples and a faint ripple; normals left to be computed.

    The dimples sit at ``dimples`` directions spread by a golden-angle
    spiral; each is a smooth Gaussian dent of ``depth`` and angular width
    ``width_deg``. The ripple is ``ripple * sin(7 longitude) cos(latitude)``.
    The dents are concave, so the mesh reflects itself in places.
    """
    vertices, faces, _ = icosphere(subdivisions)
    k = np.arange(dimples) + 0.5
    z = 1.0 - 2.0 * k / dimples
    azimuth = math.pi * (3.0 - math.sqrt(5.0)) * k
    centres = np.stack([np.sqrt(1 - z * z) * np.cos(azimuth), z,
                        np.sqrt(1 - z * z) * np.sin(azimuth)], -1)         # (D, 3)
    cosine = np.clip(vertices @ centres.T, -1.0, 1.0)                      # (V, D)
    angle = np.arccos(cosine)
    sigma = math.radians(width_deg) / 2.0
    dent = depth * np.exp(-0.5 * (angle / sigma) ** 2).sum(axis=1)         # (V,)
    lon = np.arctan2(vertices[:, 0], vertices[:, 2])
    lat = np.arcsin(np.clip(vertices[:, 1], -1, 1))
    radius = 1.0 - dent + ripple * np.sin(7.0 * lon) * np.cos(lat)
    return vertices * radius[:, None], faces, None


def grid_patch(rows: int, cols: int, *, size: float = 1.0, jitter: float = 0.0,
               seed: int = 0) -> Shape:
    """A flat square in the XY plane (normal +Z), split into ``2 rows cols`` triangles.

    Interior vertices are moved by up to ``jitter`` of a cell (edges stay
    straight), and each quad is split along a random diagonal, so tests see
    edges at many slopes. The square spans ``[-size/2, size/2]^2``.
    """
    rng = np.random.default_rng(seed)
    ys, xs = np.meshgrid(np.linspace(-0.5, 0.5, rows + 1), np.linspace(-0.5, 0.5, cols + 1),
                         indexing="ij")
    cell = np.array([1.0 / cols, 1.0 / rows])
    offset = rng.uniform(-jitter, jitter, size=xs.shape + (2,)) * cell
    interior = np.zeros(xs.shape, bool)
    interior[1:-1, 1:-1] = True
    xs = xs + np.where(interior, offset[..., 0], 0.0)
    ys = ys + np.where(interior, offset[..., 1], 0.0)
    vertices = np.stack([xs * size, ys * size, np.zeros_like(xs)], -1).reshape(-1, 3)
    index = np.arange((rows + 1) * (cols + 1)).reshape(rows + 1, cols + 1)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, 1:].ravel(), index[1:, :-1].ravel()
    flip = rng.random(a.shape) < 0.5
    first = np.where(flip[:, None], np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    second = np.where(flip[:, None], np.stack([a, c, d], -1), np.stack([b, c, d], -1))
    faces = np.concatenate([first, second]).astype(np.int64)
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    return vertices, faces, normals

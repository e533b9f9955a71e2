"""A scene's triangles in world space, and what each camera sample sees of them.

:func:`merge` joins the scene's meshes into one :class:`Geometry` (one
raster pass draws them all); :func:`clip_above` keeps the parts above the
ground plane (the far clipping plane of the shadow pass, the near side of
the mirror); :func:`mirrored` reflects geometry in the plane for the mirror
pass. :func:`surface_hits` rasterizes a geometry and, for every covered
sample, intersects the sample's ray with the triangle it sees: the
barycentrics of that intersection interpolate normals and texture
coordinates perspective-correctly, and the intersections of the
neighbouring samples' rays with the same triangle's plane give the texture
coordinates' derivatives for mip-mapping (exact, with no special case at
the triangle's edges).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..render.camera import Camera
from ..render.mesh import Mesh
from ..render.raster import triangle_ids

__all__ = ["Part", "Geometry", "SurfaceHits", "Rays", "merge", "clip_above", "mirrored",
           "surface_hits", "surface_hits_reference", "sample_rays", "vertex_tangents",
           "camera_parameters"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Part:
    """One object's triangles in world space.

    Attributes
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    normals : (V, 3) float64
        Unit vertex normals.
    texcoords : (V, 2) float64 or None
        Texture coordinates (u right, v up).
    """

    vertices: F64
    faces: NDArray[np.int64]
    normals: F64
    texcoords: F64 | None = None


@dataclass(frozen=True, eq=False)
class Geometry:
    """Every object of a scene in one mesh.

    Attributes
    ----------
    mesh : Mesh
        World-space vertices; ``mesh.faces`` may have dropped degenerate triangles.
    texcoords : (V, 2) float64
        Zeros for objects without texture coordinates.
    face_object : (F,) int32
        The object each face of ``mesh.faces`` belongs to.
    tangents : (V, 4) float64 or None
        Unit tangent (along +u) and the sign of the bitangent, for normal maps.
    """

    mesh: Mesh
    texcoords: F64
    face_object: NDArray[np.int32]
    tangents: F64 | None = None


def vertex_tangents(vertices: F64, faces: NDArray[np.int64], normals: F64, texcoords: F64) -> F64:
    """Per-vertex tangent frames from texture coordinates.

    Each face's tangent (the direction of increasing u on it) and bitangent
    (increasing v) are summed at its vertices; the tangent is made
    orthogonal to the normal, and the fourth component records whether the
    bitangent is ``n x t`` (+1) or its opposite (-1).

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    normals : (V, 3) float64
    texcoords : (V, 2) float64

    Returns
    -------
    (V, 4) float64
    """
    p0, p1, p2 = (vertices[faces[:, i]] for i in range(3))
    t0, t1, t2 = (texcoords[faces[:, i]] for i in range(3))
    e1, e2 = p1 - p0, p2 - p0
    d1, d2 = t1 - t0, t2 - t0
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.abs(det) > 1e-20, 1.0 / det, 0.0)[:, None]
    face_t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * inv
    face_b = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * inv
    tangent = np.zeros_like(vertices)
    bitangent = np.zeros_like(vertices)
    for corner in range(3):
        np.add.at(tangent, faces[:, corner], face_t)
        np.add.at(bitangent, faces[:, corner], face_b)
    tangent -= normals * np.einsum("ij,ij->i", tangent, normals)[:, None]
    length = np.linalg.norm(tangent, axis=1)
    # vertices without a usable u direction get any unit vector orthogonal to the normal
    fallback = np.cross(normals, np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    tangent = np.where((length > 1e-20)[:, None], tangent / np.maximum(length, 1e-300)[:, None],
                       fallback / np.linalg.norm(fallback, axis=1, keepdims=True))
    sign = np.where(np.einsum("ij,ij->i", np.cross(normals, tangent), bitangent) < 0.0, -1.0, 1.0)
    return np.concatenate([tangent, sign[:, None]], axis=1)


def merge(parts: Sequence[Part], *, tangents: bool = False, source: str = "scene") -> Geometry:
    """One :class:`Geometry` of several parts (object ``i`` is ``parts[i]``).

    Parameters
    ----------
    parts : sequence of Part
    tangents : bool
        Compute tangent frames (only needed for normal maps).
    source : str
        Name used in messages.

    Returns
    -------
    Geometry
    """
    vertices = np.concatenate([p.vertices for p in parts])
    normals = np.concatenate([p.normals for p in parts])
    texcoords = np.concatenate([p.texcoords if p.texcoords is not None
                                else np.zeros((len(p.vertices), 2)) for p in parts])
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
    faces = np.concatenate([p.faces + offsets[i] for i, p in enumerate(parts)])
    vertex_object = np.repeat(np.arange(len(parts), dtype=np.int32), np.diff(offsets))
    mesh = Mesh.from_arrays(vertices, faces, normals, source=source)
    frames = vertex_tangents(mesh.vertices, mesh.faces, mesh.normals, texcoords) if tangents else None
    return Geometry(mesh, texcoords, vertex_object[mesh.faces[:, 0]], frames)


def clip_above(part: Part, height: float) -> Part | None:
    """The part of ``part`` on or above the plane y = ``height`` (None if nothing is).

    Triangles crossing the plane are cut along it; positions, normals and
    texture coordinates of the new vertices are interpolated along the cut
    edges, and windings are kept.

    Parameters
    ----------
    part : Part
    height : float

    Returns
    -------
    Part or None
    """
    faces = part.faces
    attributes = [part.vertices, part.normals]
    if part.texcoords is not None:
        attributes.append(part.texcoords)
    table = np.concatenate(attributes, axis=1)                               # (V, D)
    above = part.vertices[:, 1] >= height
    count = above[faces].sum(axis=1)                                         # (F,)
    kept = [faces[count == 3]]
    extra: list[F64] = []
    base = len(table)
    for odd_above, cut in ((True, count == 1), (False, count == 2)):
        tri = faces[cut]
        if len(tri) == 0:
            continue
        side = above[tri] if odd_above else ~above[tri]
        first = np.argmax(side, axis=1)                                      # the lone vertex
        order = (first[:, None] + np.arange(3)) % 3                          # cyclic: same winding
        tri = np.take_along_axis(tri, order, axis=1)
        a, b, c = (table[tri[:, i]] for i in range(3))
        sa, sb, sc = (part.vertices[tri[:, i], 1] - height for i in range(3))
        ab = a + ((sa / (sa - sb))[:, None]) * (b - a)                       # on the plane
        ac = a + ((sa / (sa - sc))[:, None]) * (c - a)
        n = len(tri)
        i_ab = base + np.arange(n)
        i_ac = base + n + np.arange(n)
        extra += [ab, ac]
        base += 2 * n
        if odd_above:
            kept.append(np.stack([tri[:, 0], i_ab, i_ac], axis=1))
        else:
            kept.append(np.stack([i_ab, tri[:, 1], tri[:, 2]], axis=1))
            kept.append(np.stack([i_ab, tri[:, 2], i_ac], axis=1))
    out_faces = np.concatenate(kept)
    if len(out_faces) == 0:
        return None
    full = np.concatenate([table] + extra) if extra else table
    normals = full[:, 3:6]
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    return Part(np.ascontiguousarray(full[:, 0:3]), out_faces, normals,
                None if part.texcoords is None else np.ascontiguousarray(full[:, 6:8]))


def mirrored(part: Part, height: float) -> Part:
    """``part`` reflected in the plane y = ``height`` (windings reversed, so still outward).

    Parameters
    ----------
    part : Part
    height : float

    Returns
    -------
    Part
    """
    vertices = part.vertices.copy()
    vertices[:, 1] = 2.0 * height - vertices[:, 1]
    normals = part.normals * np.array([1.0, -1.0, 1.0])
    return Part(vertices, part.faces[:, [0, 2, 1]], normals, part.texcoords)


@dataclass(frozen=True, eq=False)
class Rays:
    """Every sample's ray of a view, and the steps to its neighbours' rays.

    For a pinhole camera the unnormalised ray through sample (x, y) is
    ``forward + a right + b up``; the next sample's differs by
    ``right / f`` (or ``-up / f`` below), so ``directions + step_x *
    inverse_length`` points along the right-hand neighbour's ray (a positive
    multiple of it, which is all ray-plane barycentrics need). For an
    orthographic camera the origin moves instead.

    Attributes
    ----------
    origins : (N, 3) float64
        A broadcast view of the eye for a pinhole camera.
    directions : (N, 3) float64
        Unit directions.
    inverse_length : (N,) float64
        1 / |forward + a right + b up| (ones for an orthographic camera).
    step_x, step_y : (3,) float64
        The neighbour steps (of the direction, or of the origin when orthographic).
    perspective : bool
    width : int
        Samples per row.
    """

    origins: F64
    directions: F64
    inverse_length: F64
    step_x: F64
    step_y: F64
    perspective: bool
    width: int

    def neighbour(self, index: NDArray[np.int64], axis: int) -> tuple[F64, F64]:
        """(origins, directions) of the rays one sample right (axis 0) or down (axis 1).

        Directions are not unit length (see the class notes).
        """
        step = self.step_x if axis == 0 else self.step_y
        if self.perspective:
            return (self.origins[index],
                    self.directions[index] + step * self.inverse_length[index, None])
        return self.origins[index] + step, self.directions[index]


def sample_rays(camera: Camera, k: int) -> Rays:
    """Every sample's ray, row by row.

    Parameters
    ----------
    camera : Camera
    k : int
        Samples per pixel along each axis.

    Returns
    -------
    Rays
    """
    width, height = camera.width * k, camera.height * k
    f = camera.focal(k)
    a = (np.arange(width) + 0.5 - 0.5 * width) / f                          # (W,)
    b = (0.5 * height - (np.arange(height) + 0.5)) / f                      # (H,)
    plane = (a[None, :, None] * camera.right + b[:, None, None] * camera.up)  # (H, W, 3)
    plane = plane.reshape(-1, 3)
    count = width * height
    if camera.perspective:
        directions = plane + camera.forward
        inverse = 1.0 / np.sqrt(np.einsum("ij,ij->i", directions, directions))
        directions *= inverse[:, None]
        origins = np.broadcast_to(camera.eye, (count, 3))
        return Rays(origins, directions, inverse, camera.right / f, -camera.up / f, True, width)
    origins = plane + camera.eye
    directions = np.broadcast_to(camera.forward, (count, 3))
    return Rays(origins, directions, np.ones(count), camera.right / f, -camera.up / f, False, width)


def _unit(vectors: F64) -> F64:
    """Rows scaled to unit length (zero rows stay zero), in place."""
    length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    vectors /= np.maximum(length, 1e-300)[:, None]
    return vectors


@dataclass(frozen=True, eq=False)
class SurfaceHits:
    """The visible points of a geometry at the covered samples of a view.

    Attributes
    ----------
    index : (N,) int64
        Flat sample index (row * W k + column).
    obj : (N,) int32
        The object seen.
    t : (N,) float64
        Distance along the sample's unit ray.
    position, normal, geometric : (N, 3) float64
        The point, its interpolated unit normal and its face's unit normal,
        both turned to face the ray's origin.
    uv, duv_dx, duv_dy : (N, 2) float64
        Texture coordinates and their change to the next sample right and down.
    view : (N, 3) float64
        Unit vector from the point back along the ray (towards the eye).
    origin_y : (N,) float64
        Height of the ray's origin (the eye's, or an orthographic ray's start).
    tangent : (N, 3) float64 or None
        Unit tangent orthogonal to ``normal`` (bitangent = sign * normal x tangent).
    sign : (N,) float64 or None
    """

    index: NDArray[np.int64]
    obj: NDArray[np.int32]
    t: F64
    position: F64
    normal: F64
    geometric: F64
    uv: F64
    duv_dx: F64
    duv_dy: F64
    view: F64
    origin_y: F64
    tangent: F64 | None = None
    sign: F64 | None = None


def _barycentrics(origins: F64, directions: F64, v0: F64, e1: F64, e2: F64
                  ) -> tuple[F64, F64, F64]:
    """(b1, b2, t) of rays against the planes of triangles (v0, v0 + e1, v0 + e2)."""
    p = np.cross(directions, e2)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.einsum("ij,ij->i", e1, p)
    s = origins - v0
    q = np.cross(s, e1)
    b1 = np.einsum("ij,ij->i", s, p) * inv
    b2 = np.einsum("ij,ij->i", directions, q) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    return b1, b2, t


def camera_parameters(camera: Camera, k: int) -> F64:
    """The ``camera`` parameter array of the frame kernels (:mod:`envmap.kernels.surface`).

    Parameters
    ----------
    camera : Camera
    k : int
        Samples per pixel along each axis.

    Returns
    -------
    (CAMERA_SIZE,) float64
    """
    from ..kernels import surface as kernel

    params = np.zeros(kernel.CAMERA_SIZE)
    params[kernel.CAMERA_EYE:kernel.CAMERA_EYE + 3] = camera.eye
    params[kernel.CAMERA_FORWARD:kernel.CAMERA_FORWARD + 3] = camera.forward
    params[kernel.CAMERA_RIGHT:kernel.CAMERA_RIGHT + 3] = camera.right
    params[kernel.CAMERA_UP:kernel.CAMERA_UP + 3] = camera.up
    params[kernel.CAMERA_FOCAL] = camera.focal(k)
    params[kernel.CAMERA_WIDTH] = camera.width * k
    params[kernel.CAMERA_HEIGHT] = camera.height * k
    params[kernel.CAMERA_ORTHO] = 0.0 if camera.perspective else 1.0
    return params


def _tangent_frames(frames: F64, weights: F64, normal: F64, facing: F64) -> tuple[F64, F64]:
    """Interpolated unit tangents orthogonal to ``normal``, and the bitangents' signs.

    ``frames`` (N, 3, 4) are the corners' tangent frames, ``weights`` (N, 3)
    the barycentrics, ``facing`` (N,) -1 where the face is seen from behind.
    """
    tangent = np.einsum("nkc,nk->nc", frames[:, :, :3], weights)
    tangent -= normal * np.einsum("ij,ij->i", tangent, normal)[:, None]
    return _unit(tangent), frames[:, 0, 3] * facing


def surface_hits(geometry: Geometry, camera: Camera, k: int, rays: Rays | None = None, *,
                 derivatives: bool = True, keep: NDArray[np.bool_] | None = None
                 ) -> SurfaceHits:
    """Rasterize ``geometry`` and describe the surface point of every covered sample.

    The points come from :func:`envmap.kernels.surface.surface_points`
    (:func:`surface_hits_reference` is the same in NumPy).

    Parameters
    ----------
    geometry : Geometry
    camera : Camera
        World coordinates.
    k : int
        Samples per pixel along each axis.
    rays : Rays, optional
        Unused (the kernel makes each ray itself); accepted so both versions
        take the same arguments.
    derivatives : bool
        Compute the texture coordinates' derivatives (zeros otherwise: only
        textures read them).
    keep : (H k * W k,) bool, optional
        Only the samples marked here are described (the others are left out
        as if uncovered): the mirror pass needs no point where an object is
        seen directly.

    Returns
    -------
    SurfaceHits
    """
    from ..kernels import surface as kernel

    mesh = geometry.mesh
    ids = triangle_ids(mesh, camera, k).reshape(-1)
    covered = ids >= 0
    if keep is not None:
        covered &= keep
    index = np.flatnonzero(covered)
    out = np.empty((len(index), kernel.POINT_SIZE))
    kernel.surface_points(index, ids, camera_parameters(camera, k), mesh.vertices, mesh.faces,
                          mesh.normals, geometry.texcoords, derivatives, out)
    face = ids[index]

    def part(offset: int, size: int) -> F64:
        return out[:, offset:offset + size]

    normal = part(kernel.POINT_NORMAL, 3)
    tangent = sign = None
    if geometry.tangents is not None:
        corners = mesh.faces[face]
        b1, b2 = out[:, kernel.POINT_B], out[:, kernel.POINT_B + 1]
        v = mesh.vertices
        facing = np.where(np.einsum("ij,ij->i", part(kernel.POINT_GEOMETRIC, 3),
                                    np.cross(v[corners[:, 1]] - v[corners[:, 0]],
                                             v[corners[:, 2]] - v[corners[:, 0]])) < 0.0, -1.0, 1.0)
        tangent, sign = _tangent_frames(geometry.tangents[corners],
                                        np.stack([1.0 - b1 - b2, b1, b2], axis=1), normal, facing)
    return SurfaceHits(index, geometry.face_object[face], out[:, kernel.POINT_T],
                       part(kernel.POINT_X, 3), normal, part(kernel.POINT_GEOMETRIC, 3),
                       part(kernel.POINT_UV, 2), part(kernel.POINT_DX, 2), part(kernel.POINT_DY, 2),
                       part(kernel.POINT_VIEW, 3), out[:, kernel.POINT_ORIGIN_Y], tangent, sign)


def surface_hits_reference(geometry: Geometry, camera: Camera, k: int, rays: Rays | None = None
                           ) -> SurfaceHits:
    """NumPy version of :func:`surface_hits` (the reference of its kernel).

    Parameters
    ----------
    geometry : Geometry
    camera : Camera
        World coordinates.
    k : int
        Samples per pixel along each axis.
    rays : Rays, optional
        :func:`sample_rays` of this view, if made already.

    Returns
    -------
    SurfaceHits
    """
    mesh = geometry.mesh
    rays = sample_rays(camera, k) if rays is None else rays
    ids = triangle_ids(mesh, camera, k).reshape(-1)
    index = np.flatnonzero(ids >= 0)
    face = ids[index]
    corners = mesh.faces[face]                                               # (N, 3)
    v0 = mesh.vertices[corners[:, 0]]
    e1 = mesh.vertices[corners[:, 1]] - v0
    e2 = mesh.vertices[corners[:, 2]] - v0
    origins, directions = rays.origins[index], rays.directions[index]
    b1, b2, t = _barycentrics(origins, directions, v0, e1, e2)
    weights = np.stack([1.0 - b1 - b2, b1, b2], axis=1)                      # (N, 3)

    geometric = _unit(np.cross(e1, e2))
    facing = np.where(np.einsum("ij,ij->i", geometric, directions) > 0.0, -1.0, 1.0)[:, None]
    geometric *= facing
    normal = _unit(np.einsum("nkc,nk->nc", mesh.normals[corners], weights) * facing)

    uv_corners = geometry.texcoords[corners]                                 # (N, 3, 2)
    uv = np.einsum("nkc,nk->nc", uv_corners, weights)
    derivatives = []
    for axis in (0, 1):
        o2, d2 = rays.neighbour(index, axis)
        c1, c2, _ = _barycentrics(o2, d2, v0, e1, e2)
        c1 -= b1
        c2 -= b2
        derivatives.append((uv_corners[:, 1] - uv_corners[:, 0]) * c1[:, None]
                           + (uv_corners[:, 2] - uv_corners[:, 0]) * c2[:, None])
    tangent = sign = None
    if geometry.tangents is not None:
        tangent, sign = _tangent_frames(geometry.tangents[corners], weights, normal, facing[:, 0])
    position = origins + t[:, None] * directions
    return SurfaceHits(index, geometry.face_object[face], t, position, normal, geometric, uv,
                       derivatives[0], derivatives[1], -directions, origins[:, 1].copy(),
                       tangent, sign)

"""Driving the rasterizer kernels: triangle setup, binning, visibility queries.

:func:`prepare` runs the stages of :mod:`envmap.render._raster_kernels` that
come before drawing (projection, classification, clipping, binning) and
returns a :class:`RasterSetup`. The renderer draws from it; the queries
:func:`visibility` and :func:`coverage_counts` draw it into full-size
buffers, for tests and analysis.

Everything happens in the mesh's unit frame (:class:`envmap.render.mesh.Mesh`);
:func:`unit_camera` moves a world camera there.

Back faces
----------
``backfaces="shade"`` (the default) draws triangles from both sides: seen
from behind, a triangle shows the inside of the mirror (the normal is
negated before shading). ``backfaces="cull"`` skips triangles whose outer
side faces away from the eye, as a GPU's back-face culling does; on an open
mesh the background then shows through.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .camera import Camera, CameraError
from .mesh import Mesh
from .options import BACKFACE_MODES, BAND_PIXEL_ROWS, check_supersample, resolve_aliases

__all__ = ["RasterSetup", "Scratch", "prepare", "unit_camera", "view_array", "visibility", "triangle_ids",
           "coverage_counts", "BACKFACE_MODES", "NEAR_PLANE", "GUARD_BAND"]

NEAR_PLANE = 1e-6
"""Distance of the near clip plane from the eye, in the unit frame (mesh radius 1)."""

GUARD_BAND = 2
"""Clip planes lie this many image sizes outside the image on each side."""


@dataclass(frozen=True, eq=False)
class RasterSetup:
    """Raster triangles of one view, binned by bands of sample rows.

    Attributes
    ----------
    view : (16,) float64
        Camera on the sample grid (see ``_raster_kernels.project_vertices``).
    k : int
        Samples per pixel along each axis (k^2 per pixel).
    width, height : int
        Sample-grid size (image size times k).
    band_rows : int
        Sample rows per band.
    tri_fixed, tri_q, tri_src, tri_box : ndarray
        Raster triangles: (N, 6) int64 fixed-point corners, (N, 3) float64
        depth keys, (N,) int64 source triangles, (N, 4) int64 sample boxes.
    bins, offsets : (B,) int64, (bands + 1,) int64
        Raster triangles per band: ``bins[offsets[b]:offsets[b + 1]]``.
    clipped : int
        Source triangles that needed clipping.
    """

    view: NDArray[np.float64]
    k: int
    width: int
    height: int
    band_rows: int
    tri_fixed: NDArray[np.int64]
    tri_q: NDArray[np.float64]
    tri_src: NDArray[np.int64]
    tri_box: NDArray[np.int64]
    bins: NDArray[np.int64]
    offsets: NDArray[np.int64]
    clipped: int


class Scratch:
    """Work buffers kept between renders of one mesh (see ``renderer.draw``).

    :meth:`take` hands out a buffer of a given name, shape and dtype,
    reusing the one from the previous call when it fits, so that a
    turntable or any loop over views of the same mesh does not allocate,
    zero and page in some 15 MB per frame. Contents are left as they were:
    only buffers that the kernels overwrite completely are taken from it.
    One scratch serves one render at a time.
    """

    def __init__(self) -> None:
        self._buffers: dict[str, np.ndarray] = {}

    def take(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype``, the same memory as last time if it fits.

        Parameters
        ----------
        name : str
            The buffer's name (one buffer per name).
        shape : tuple of int
        dtype : numpy dtype

        Returns
        -------
        ndarray
            Of ``shape``; contents left as they were.
        """
        shape = tuple(int(n) for n in shape)
        size = int(np.prod(shape))
        buffer = self._buffers.get(name)
        if buffer is None or buffer.dtype != np.dtype(dtype) or buffer.size < size:
            buffer = np.empty(size, dtype)
            self._buffers[name] = buffer
        return buffer[:size].reshape(shape)


def _zeros(name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
    """:meth:`Scratch.take` without a scratch: a new zero-filled array."""
    return np.zeros(shape, dtype)


def unit_camera(mesh: Mesh, camera: Camera) -> Camera:
    """The camera moved into the mesh's unit frame (same image, same directions).

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        In world coordinates.

    Returns
    -------
    Camera

    Raises
    ------
    CameraError
        When the eye or the orthographic height cannot be represented there.
    """
    eye = mesh.to_unit(camera.eye)
    if not np.all(np.isfinite(eye)):
        raise CameraError(f"the camera eye {camera.eye.tolist()} is too far from the mesh to "
                          "be represented")
    ortho = None if camera.ortho is None else camera.ortho / mesh.world_scale
    if ortho is not None and not (np.isfinite(ortho) and ortho > 0):
        raise CameraError(f"`ortho` {camera.ortho!r} is out of range for this mesh's size")
    return replace(camera, eye=eye, ortho=ortho)


def view_array(camera: Camera, k: int) -> NDArray[np.float64]:
    """The camera array of the kernels, for the k x k sample grid.

    Parameters
    ----------
    camera : Camera
    k : int
        Samples per pixel along each axis.

    Returns
    -------
    (16,) float64
        Eye (0:3), right (3:6), up (6:9), forward (9:12), focal length (12)
        and image centre (13:15) on the sample grid, 1.0 if perspective (15).
    """
    view = np.zeros(16)
    view[0:3] = camera.eye
    view[3:6] = camera.right
    view[6:9] = camera.up
    view[9:12] = camera.forward
    view[12] = camera.focal(k)
    view[13] = 0.5 * camera.width * k
    view[14] = 0.5 * camera.height * k
    view[15] = 1.0 if camera.perspective else 0.0
    return view


def prepare(mesh: Mesh, camera: Camera, k: int = 1, *, backfaces: str = "shade",
            band_rows: int | None = None, scratch: Scratch | None = None) -> RasterSetup:
    """Project, classify, clip and bin the mesh's triangles for a unit-frame camera.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        In the mesh's unit frame (see :func:`unit_camera`).
    k : int
        Samples per pixel along each axis.
    backfaces : {"shade", "cull"}
    band_rows : int, optional
        Sample rows per band; by default ``BAND_PIXEL_ROWS k`` (8 k).
    scratch : Scratch, optional
        Where to take the per-vertex and per-triangle buffers from; the
        result then shares them (and is only valid until the scratch's next
        use). By default they are new arrays.

    Returns
    -------
    RasterSetup
    """
    from ._raster_kernels import (
        FAN_SLOTS,
        MAX_POLYGON,
        clip_triangles,
        count_bins,
        fill_bins,
        project_vertices,
        setup_triangles,
    )

    if backfaces not in BACKFACE_MODES:
        raise CameraError(f"`backfaces` must be one of {', '.join(BACKFACE_MODES)}; "
                          f"got {backfaces!r}")
    width, height = camera.width * k, camera.height * k
    view = view_array(camera, k)
    guard = GUARD_BAND * max(width, height)
    limits = np.array([NEAR_PLANE, -guard, width + guard, -guard, height + guard], np.float64)
    positions = mesh.unit_vertices
    faces = mesh.faces

    # every entry of these is written by the kernels (tri_* wherever the box is
    # not empty), so reused buffers need no clearing
    take = _zeros if scratch is None else scratch.take
    vertices, count = len(positions), len(faces)
    clip = take("clip", (vertices, 7))                                     # (V, 7)
    outcode = take("outcode", (vertices,), np.int64)                       # (V,)
    project_vertices(positions, view, limits, clip, outcode)
    status = take("status", (count,), np.int8)
    tri_fixed = take("tri_fixed", (count, 6), np.int64)
    tri_q = take("tri_q", (count, 3))
    tri_src = take("tri_src", (count,), np.int64)
    tri_box = take("tri_box", (count, 4), np.int64)
    setup_triangles(faces, clip, outcode, positions, view, backfaces == "cull", width, height,
                    status, tri_fixed, tri_q, tri_src, tri_box)
    todo = np.flatnonzero(status == 2).astype(np.int64)
    if len(todo):
        extra = FAN_SLOTS * len(todo)
        tri_fixed = np.concatenate([tri_fixed, np.zeros((extra, 6), np.int64)])
        tri_q = np.concatenate([tri_q, np.zeros((extra, 3))])
        tri_src = np.concatenate([tri_src, np.zeros(extra, np.int64)])
        tri_box = np.concatenate([tri_box, np.zeros((extra, 4), np.int64)])
        poly_a = np.zeros((MAX_POLYGON, 4))
        poly_b = np.zeros((MAX_POLYGON, 4))
        clip_triangles(todo, faces, clip, view, limits, width, height, count, poly_a, poly_b,
                       tri_fixed, tri_q, tri_src, tri_box)

    band_rows = int(band_rows or BAND_PIXEL_ROWS * k)
    bands = -(-height // band_rows)
    offsets = np.zeros(bands + 1, np.int64)
    count_bins(tri_box, band_rows, offsets)
    bins = take("bins", (int(offsets[-1]),), np.int64)                     # all filled
    fill_bins(tri_box, band_rows, offsets, np.zeros(bands, np.int64), bins)
    return RasterSetup(view, k, width, height, band_rows, tri_fixed, tri_q, tri_src, tri_box,
                       bins, offsets, len(todo))


def _draw(mesh: Mesh, unit: Camera, k: int, backfaces: str, count_only: bool):
    from ._raster_kernels import rasterize_bands

    setup = prepare(mesh, unit, k, backfaces=backfaces)
    depth = np.full((setup.height, setup.width), -np.inf)
    ids = np.full((setup.height, setup.width), 0 if count_only else -1, np.int32)
    rasterize_bands(setup.bins, setup.offsets, setup.band_rows, setup.tri_fixed, setup.tri_q,
                    setup.tri_src, setup.tri_box, depth, ids, count_only)
    return setup, depth, ids


def _grid(supersample: int | None, spp: int | None) -> int:
    """k from ``supersample`` or the deprecated ``spp`` = k^2 (with a warning)."""
    if spp is not None:
        supersample = resolve_aliases({"spp": spp, "supersample": supersample},
                                      stacklevel=4)["supersample"]
    return check_supersample(1 if supersample is None else supersample)


def visibility(mesh: Mesh, camera: Camera, supersample: int | None = None, *,
               backfaces: str = "shade", spp: int | None = None
               ) -> tuple[NDArray[np.int32], NDArray[np.float64]]:
    """The triangle seen at every sample, and its depth.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        In world coordinates.
    supersample : int, optional
        k (default 1): the sample grid is (H k, W k), as in
        :func:`envmap.render.render`.
    backfaces : {"shade", "cull"}
    spp : int, optional
        Deprecated: k^2 rather than k.

    Returns
    -------
    ids : (H k, W k) int32
        Index into ``mesh.faces`` of the nearest triangle, -1 where none.
    depth : (H k, W k) float64
        Distance of the visible point in front of the eye plane, in world
        units (inf where none). It comes from the camera ray's intersection
        with the triangle's plane, as in shading, not from the z-buffer,
        whose keys are interpolated between vertices snapped to 1/256 of a
        sample.
    """
    k = _grid(supersample, spp)
    unit = unit_camera(mesh, camera)
    _, _, ids = _draw(mesh, unit, k, backfaces, count_only=False)
    rows, cols = np.nonzero(ids >= 0)
    origins, directions = unit.rays(cols + 0.5, rows + 0.5, scale=k)       # (N, 3) each
    corners = mesh.unit_vertices[mesh.faces[ids[rows, cols]]]              # (N, 3, 3)
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.einsum("ij,ij->i", corners[:, 0] - origins, normal)
             / np.einsum("ij,ij->i", directions, normal))
    depth = np.full(ids.shape, np.inf)
    depth[rows, cols] = t * (directions @ unit.forward) * mesh.world_scale
    return ids, depth


def triangle_ids(mesh: Mesh, camera: Camera, supersample: int = 1, *,
                 backfaces: str = "shade") -> NDArray[np.int32]:
    """The nearest triangle at every sample, without :func:`visibility`'s depths.

    For callers that intersect the rays themselves (the look-development
    passes compute barycentrics, positions and texture derivatives per sample).

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        In world coordinates.
    supersample : int
        k: the sample grid is (H k, W k).
    backfaces : {"shade", "cull"}

    Returns
    -------
    (H k, W k) int32
        Index into ``mesh.faces``, -1 where no triangle covers the sample.
    """
    k = check_supersample(supersample)
    _, _, ids = _draw(mesh, unit_camera(mesh, camera), k, backfaces, count_only=False)
    return ids


def coverage_counts(mesh: Mesh, camera: Camera, supersample: int | None = None, *,
                    backfaces: str = "shade", spp: int | None = None) -> NDArray[np.int32]:
    """How many raster triangles cover every sample, without depth testing.

    With the top-left fill rule, a surface without overlaps gives exactly 1
    inside its outline and 0 outside.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
        In world coordinates.
    supersample : int, optional
        k (default 1), as in :func:`visibility`.
    backfaces : {"shade", "cull"}
    spp : int, optional
        Deprecated: k^2 rather than k.

    Returns
    -------
    (H k, W k) int32
    """
    k = _grid(supersample, spp)
    _, _, counts = _draw(mesh, unit_camera(mesh, camera), k, backfaces, count_only=True)
    return counts

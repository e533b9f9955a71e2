"""Measuring environment mapping's limitation: reflections that would hit the mesh.

An environment map stands for light from infinitely far away. The renderer
looks every reflected ray up in it, including the rays that, in a concave
part of the mesh, would first hit the mesh itself (a real mirror would show
itself there, possibly many times). :func:`self_reflection_mask` finds those
pixels: it reconstructs the surface point and reflected ray at each covered
pixel centre, exactly as the renderer does, and casts the ray against the
mesh through a uniform grid (:mod:`envmap.render._trace_kernels`).

Public names
------------
:func:`self_reflection_mask`, :class:`SelfReflection`, :func:`build_grid`,
:func:`surface_rays`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .camera import Camera
from .mesh import Mesh, as_mesh
from .options import resolve_aliases

__all__ = ["SelfReflection", "self_reflection_mask", "build_grid", "Grid", "surface_rays",
           "SELF_HIT_EPSILON"]

SELF_HIT_EPSILON = 1e-6
"""Hits nearer than this to the reflecting point are ignored (unit frame, radius 1)."""


class Grid(NamedTuple):
    """A uniform grid of cells listing the triangles whose bounding boxes touch them.

    Attributes
    ----------
    low : (3,) float64
        Lower corner.
    cell_size : (3,) float64
    dims : (3,) int64
        Cells per axis.
    cell_start : (cells + 1,) int64
    cell_items : (M,) int64
        Triangles of cell c: ``cell_items[cell_start[c]:cell_start[c + 1]]``.
    """

    low: NDArray[np.float64]
    cell_size: NDArray[np.float64]
    dims: NDArray[np.int64]
    cell_start: NDArray[np.int64]
    cell_items: NDArray[np.int64]


def build_grid(positions: NDArray[np.float64], faces: NDArray[np.int64],
               cells_per_triangle: float = 2.0) -> Grid:
    """A uniform grid over the mesh with about ``cells_per_triangle`` cells per triangle.

    Parameters
    ----------
    positions : (V, 3) float64
    faces : (F, 3) int64
    cells_per_triangle : float

    Returns
    -------
    Grid
        Its triangles per cell, for :func:`envmap.render._trace_kernels.any_hit`.
    """
    corners = positions[faces]                                             # (F, 3, 3)
    tri_low = corners.min(axis=1)
    tri_high = corners.max(axis=1)
    low = tri_low.min(axis=0)
    high = tri_high.max(axis=0)
    extent = np.maximum(high - low, 1e-9 * max(float(np.max(high - low)), 1e-300))
    pad = 1e-6 * extent
    low, extent = low - pad, extent + 2 * pad
    density = (cells_per_triangle * len(faces) / float(np.prod(extent))) ** (1.0 / 3.0)
    dims = np.clip(np.ceil(extent * density), 1, 256).astype(np.int64)
    cell_size = extent / dims
    lo = np.clip(np.floor((tri_low - low) / cell_size), 0, dims - 1).astype(np.int64)  # (F, 3)
    hi = np.clip(np.floor((tri_high - low) / cell_size), 0, dims - 1).astype(np.int64)
    span = hi - lo + 1                                                     # (F, 3)
    counts = span.prod(axis=1)
    owner = np.repeat(np.arange(len(faces)), counts)                       # (M,)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    local = np.arange(int(counts.sum())) - first
    s1, s2 = span[owner, 1], span[owner, 2]
    i = lo[owner, 0] + local // (s1 * s2)
    j = lo[owner, 1] + (local // s2) % s1
    k = lo[owner, 2] + local % s2
    cell = (i * dims[1] + j) * dims[2] + k
    order = np.argsort(cell, kind="stable")
    cell_items = np.ascontiguousarray(owner[order])
    cell_start = np.zeros(int(np.prod(dims)) + 1, np.int64)
    np.cumsum(np.bincount(cell, minlength=int(np.prod(dims))), out=cell_start[1:])
    return Grid(low, cell_size, dims, cell_start, cell_items)


def surface_rays(mesh: Mesh, unit: Camera, ids: NDArray[np.int32]):
    """Surface points and reflected rays at the pixel centres a triangle covers.

    Mirrors the renderer's shading step in NumPy: the camera ray meets the
    covering triangle's plane, the normal is interpolated from the vertex
    normals (negated on back faces) and the ray is reflected.

    Parameters
    ----------
    mesh : Mesh
    unit : Camera
        In the mesh's unit frame.
    ids : (H, W) int32
        Covering triangle per pixel centre (-1 where none).

    Returns
    -------
    rows, cols : (N,) int64
    points, reflected : (N, 3) float64
        Unit-frame surface points and unit reflected directions.
    triangles : (N,) int64
    """
    rows, cols = np.nonzero(ids >= 0)
    triangles = ids[rows, cols].astype(np.int64)
    origins, directions = unit.rays(cols + 0.5, rows + 0.5)               # (N, 3) each
    p = mesh.unit_vertices[mesh.faces[triangles]]                          # (N, 3, 3)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    pvec = np.cross(directions, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tvec = origins - p[:, 0]
        u = np.einsum("ij,ij->i", tvec, pvec) * inv
        qvec = np.cross(tvec, e1)
        v = np.einsum("ij,ij->i", directions, qvec) * inv
        t = np.einsum("ij,ij->i", e2, qvec) * inv
    u, v = np.clip(np.nan_to_num(u), 0, None), np.clip(np.nan_to_num(v), 0, None)
    total = np.maximum(u + v, 1.0)
    u, v = u / total, v / total
    w = 1.0 - u - v
    n = mesh.normals[mesh.faces[triangles]]                                # (N, 3, 3)
    normal = w[:, None] * n[:, 0] + u[:, None] * n[:, 1] + v[:, None] * n[:, 2]
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    geometric = np.cross(e1, e2)
    back = np.einsum("ij,ij->i", geometric, directions) > 0
    normal[back] *= -1.0
    points = origins + np.nan_to_num(t)[:, None] * directions
    d_dot_n = np.einsum("ij,ij->i", directions, normal)
    reflected = directions - 2.0 * d_dot_n[:, None] * normal
    reflected /= np.linalg.norm(reflected, axis=1, keepdims=True)
    return rows, cols, points, reflected, triangles


class SelfReflection(NamedTuple):
    """Which pixels environment mapping gets wrong.

    Attributes
    ----------
    mask : (H, W) bool
        The reflected ray at the pixel centre would hit the mesh again.
    covered : (H, W) bool
        The pixel centre sees the mesh.
    camera : Camera
        The camera (world coordinates).
    """

    mask: NDArray[np.bool_]
    covered: NDArray[np.bool_]
    camera: Camera

    @property
    def fraction(self) -> float:
        """Share of the covered pixels that are affected."""
        covered = int(self.covered.sum())
        return float(self.mask.sum()) / covered if covered else 0.0


def self_reflection_mask(mesh: Any, *, backfaces: str = "shade", **camera: Any) -> SelfReflection:
    """Pixels (centre samples) whose reflected ray would hit the mesh itself.

    Parameters
    ----------
    mesh : Mesh, path, trimesh.Trimesh or (vertices, faces[, normals])
    backfaces : {"shade", "cull"}
    **camera
        ``resolution``, ``camera``, ``eye``, ``target``, ``up``, ``orbit``,
        ``fov``, ``ortho``, as for :func:`envmap.render.render` (``size`` is a
        deprecated name of ``resolution``).

    Returns
    -------
    SelfReflection
    """
    from ._raster_kernels import rasterize_bands
    from ._trace_kernels import any_hit
    from .raster import prepare
    from .renderer import resolve_camera

    mesh = as_mesh(mesh)
    if "size" in camera:
        camera = resolve_aliases(camera)
    unit, world, _ = resolve_camera(mesh, **camera)
    setup = prepare(mesh, unit, 1, backfaces=backfaces)
    depth = np.full((setup.height, setup.width), -np.inf)
    ids = np.full((setup.height, setup.width), -1, np.int32)
    rasterize_bands(setup.bins, setup.offsets, setup.band_rows, setup.tri_fixed, setup.tri_q,
                    setup.tri_src, setup.tri_box, depth, ids, False)
    rows, cols, points, reflected, triangles = surface_rays(mesh, unit, ids)
    grid = build_grid(mesh.unit_vertices, mesh.faces)
    hits = np.zeros(len(rows), bool)
    any_hit(np.ascontiguousarray(points), np.ascontiguousarray(reflected), triangles,
            SELF_HIT_EPSILON, mesh.unit_vertices, mesh.faces, grid.low, grid.cell_size,
            grid.dims, grid.cell_start, grid.cell_items, hits)
    mask = np.zeros(ids.shape, bool)
    mask[rows[hits], cols[hits]] = True
    return SelfReflection(mask, ids >= 0, world)

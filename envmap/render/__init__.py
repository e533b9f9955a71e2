"""CPU preview renderer: a mesh as a perfect mirror under any environment map.

:func:`render` (also :func:`render_mesh`, the same function under a name
that does not clash with this package) rasterizes a mesh with a z-buffer and
shades it as a mirror, in ``reflect`` mode (the reflection vector per sample,
looked up seamlessly in the environment's own layout) or ``spheremap`` mode
(per-vertex ``(1 + n) / 2`` texture coordinates in a mirror ball).

Public names
------------
:func:`render`, :func:`render_mesh`, :class:`RenderResult`
    Render to an array.
:func:`render_file`, :func:`render_turntable`
    Render from files to files (what ``envmap render`` calls).
:class:`Camera`
    Look-at, orbit and automatic framing.
:class:`Mesh`, :func:`load_mesh`
    Meshes from OBJ, PLY, STL, OFF, glTF/GLB files or arrays.
:func:`visibility`, :func:`coverage_counts`
    Rasterizer queries (triangle ids, depths, coverage counts per sample).
:func:`self_reflection_mask`
    Pixels whose reflected ray would hit the mesh again (the limit of
    environment mapping).
:func:`display`
    Exposure and tone curve used for PNG/JPEG previews.

The package itself is callable and does what :func:`render` does, so
``envmap.render(mesh, env, ...)`` works although ``envmap.render`` names
this package (``envmap.render.render`` and ``envmap.render.render_mesh`` are
the function).

Importing this package does not import numba; kernels compile (and are
cached on disk) at the first render.
"""

from __future__ import annotations

import sys
import types
from typing import Any

from .analysis import self_reflection_mask
from .camera import Camera, CameraError
from .mesh import MESH_EXTENSIONS, Mesh, MeshError, load_mesh
from .options import MAX_SUPERSAMPLE, MODES
from .output import FRAME_TOKEN, render_file, render_turntable
from .raster import coverage_counts, visibility
from .renderer import RenderError, RenderResult, render
from .tonemap import display

render_mesh = render
"""The same function as :func:`render`: ``envmap.render`` is also this package's name."""


class _CallablePackage(types.ModuleType):
    """This package's module type: calling the package calls :func:`render`."""

    def __call__(self, *args: Any, **kwargs: Any) -> RenderResult:
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage

__all__ = [
    "render",
    "render_mesh",
    "RenderResult",
    "RenderError",
    "render_file",
    "render_turntable",
    "FRAME_TOKEN",
    "Camera",
    "CameraError",
    "Mesh",
    "MeshError",
    "load_mesh",
    "MESH_EXTENSIONS",
    "visibility",
    "coverage_counts",
    "self_reflection_mask",
    "display",
    "MODES",
    "MAX_SUPERSAMPLE",
]

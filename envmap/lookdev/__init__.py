"""Look-development previews: assets with their materials and textures, lit by a map,
on a ground that catches their shadow or mirrors them, with billboards around them.

This package sits above the renderer (:mod:`envmap.render`: rasterizer,
camera, meshes) and image-based lighting (:mod:`envmap.ibl`: irradiance,
prefiltered chains, the DFG table, the dominant light); nothing below
imports it.

Public names
------------
:func:`render_scene`, :func:`render_scene_file`, :func:`render_scene_turntable`
    Render a :class:`Scene` (or a scene file) to an array or to files.
:class:`Scene`, :class:`SceneObject`, :func:`load_scene`
    What a preview shows; scene files are TOML (docs/lookdev.md).
:class:`Material`, :data:`MATERIALS`
    ``mirror``, ``metal``, ``plastic``, ``diffuse``.
:class:`Ground`, :data:`GROUND_MODES`
    ``none``, ``shadow``, ``mirror``, ``shadow+mirror``.
:class:`Billboard`
    A cut-out picture turning about its axis to face the viewer.
:class:`Texture`, :func:`load_texture`, :func:`parse_texture_matrix`, :data:`WRAPS`
    Mip-mapped textures.
:class:`Lighting`
    The image-based lighting a scene's materials read.
"""

from __future__ import annotations

from .billboard import Billboard
from .frame import draw, prepare, render_scene, scene_camera
from .ground import GROUND_MODES, Ground
from .lighting import Lighting
from .materials import MATERIALS, Material, shade
from .output import render_scene_file, render_scene_turntable
from .scene import Scene, SceneObject, load_scene, transform_matrix
from .texture import WRAPS, Texture, load_texture, parse_texture_matrix

__all__ = [
    "render_scene",
    "render_scene_file",
    "render_scene_turntable",
    "Scene",
    "SceneObject",
    "load_scene",
    "transform_matrix",
    "Material",
    "MATERIALS",
    "shade",
    "Ground",
    "GROUND_MODES",
    "Billboard",
    "Texture",
    "load_texture",
    "parse_texture_matrix",
    "WRAPS",
    "Lighting",
    "prepare",
    "draw",
    "scene_camera",
]

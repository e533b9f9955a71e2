"""Meshes with what look development needs of their files: texture coordinates and materials.

glTF/GLB and OBJ files go through trimesh, which gives texture coordinates
(v up; it flips glTF's) and materials: a glTF PBR material becomes a
``metal`` (metallic factor 1 without a metallic texture) or ``plastic``
:class:`Material` with its base colour, roughness and metalness factors,
and its base-colour (sRGB), metallic-roughness (roughness in G, metalness
in B) and normal textures; an OBJ material its diffuse colour and texture
(as ``plastic``). Other files (PLY, STL, OFF) and arrays carry geometry only
and are read by :func:`envmap.render.load_mesh`.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MeshError
from ..render.mesh import Mesh, as_mesh, import_trimesh, load_mesh, smooth_normals, stored_normals
from .materials import Material
from .texture import Texture

__all__ = ["Asset", "load_asset", "TEXTURED_EXTENSIONS"]

F64 = NDArray[np.float64]

TEXTURED_EXTENSIONS = (".obj", ".glb", ".gltf")
"""Mesh files whose texture coordinates and materials are read."""


@dataclass(frozen=True, eq=False)
class Asset:
    """A mesh and what its file says about its surface.

    Attributes
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int64
    normals : (V, 3) float64
    texcoords : (V, 2) float64 or None
    material : Material or None
    textures : dict of str to Texture
        By slot (``base``, ``roughness``, ``normal``).
    source : str
    """

    vertices: F64
    faces: NDArray[np.int64]
    normals: F64
    texcoords: F64 | None = None
    material: Material | None = None
    textures: dict[str, Texture] = field(default_factory=dict)
    source: str = "mesh"


def _from_mesh(mesh: Mesh) -> Asset:
    return Asset(mesh.vertices, mesh.faces, mesh.normals, None, None, {}, mesh.source or "mesh")


def _image(image: Any, *, colour: bool, source: str) -> Texture | None:
    if image is None:
        return None
    return Texture.from_array(np.asarray(image), srgb=colour, source=source)


def _factor(value: Any, default: float) -> float:
    return default if value is None else float(value)


def _material(visual: Any, source: str) -> tuple[Material | None, dict[str, Texture]]:
    """A Material and its textures from a trimesh visual (None without a material)."""
    material = getattr(visual, "material", None)
    if material is None:
        return None, {}
    textures: dict[str, Texture] = {}
    if hasattr(material, "metallicFactor"):                      # glTF PBR
        factor = material.baseColorFactor
        rgb: tuple[float, ...] = (0.8, 0.8, 0.8)
        if factor is not None:
            values = np.asarray(factor)
            scale = 255.0 if values.dtype == np.uint8 else 1.0
            rgb = tuple(float(c) / scale for c in values[:3])
        for slot, image, is_colour in (("base", material.baseColorTexture, True),
                                       ("roughness", material.metallicRoughnessTexture, False),
                                       ("normal", material.normalTexture, False)):
            texture = _image(image, colour=is_colour, source=f"{source} ({slot} texture)")
            if texture is not None:
                textures[slot] = texture
        metalness = _factor(material.metallicFactor, 1.0)
        kind = "metal" if metalness >= 1.0 and "roughness" not in textures else "plastic"
        return Material.parse(kind, base_colour=rgb, roughness=_factor(material.roughnessFactor, 1.0),
                              metalness=metalness), textures
    diffuse = getattr(material, "diffuse", None)
    rgb = ((0.8, 0.8, 0.8) if diffuse is None
           else tuple(float(c) / 255.0 for c in np.asarray(diffuse)[:3]))
    texture = _image(getattr(material, "image", None), colour=True, source=f"{source} (texture)")
    if texture is not None:
        textures["base"] = texture
        rgb = (1.0, 1.0, 1.0)
    return Material.parse("plastic", base_colour=rgb, roughness=0.5), textures


def load_asset(mesh: Any) -> Asset:
    """Read a mesh with its texture coordinates and material when its file has them.

    Parameters
    ----------
    mesh : path, Mesh, trimesh.Trimesh or (vertices, faces[, normals])

    Returns
    -------
    Asset

    Raises
    ------
    MeshError
        For a file that cannot be read or holds no triangles.
    """
    if not isinstance(mesh, (str, os.PathLike)):
        return _from_mesh(as_mesh(mesh))
    path = Path(mesh)
    if path.suffix.lower() not in TEXTURED_EXTENSIONS or not path.is_file():
        return _from_mesh(load_mesh(path))
    trimesh = import_trimesh()
    name = str(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="scene", process=False)
    except Exception as error:  # trimesh raises many types for malformed files
        message = " ".join(str(error).split()) or type(error).__name__
        raise MeshError(f"{name}: cannot read mesh: {message}") from error
    # trimesh gives every OBJ a placeholder material; only a material library is a material
    has_materials = path.suffix.lower() != ".obj" or b"mtllib" in path.read_bytes()
    pieces = []
    for node in loaded.graph.nodes_geometry:
        transform, geometry_name = loaded.graph[node]
        geometry = loaded.geometry.get(geometry_name)
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        matrix = np.asarray(transform, np.float64)
        vertices = np.asarray(geometry.vertices, np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
        faces = np.asarray(geometry.faces, np.int64)
        if np.linalg.det(matrix[:3, :3]) < 0:
            faces = faces[:, [0, 2, 1]]
        uv = getattr(geometry.visual, "uv", None)
        uv = None if uv is None or len(uv) != len(vertices) else np.asarray(uv, np.float64)
        stored = stored_normals(geometry)
        normals = (stored @ np.linalg.inv(matrix[:3, :3]) if stored is not None
                   else smooth_normals(vertices, faces, merge=True))
        material, textures = _material(geometry.visual, name) if has_materials else (None, {})
        pieces.append((vertices, faces, normals, uv, material, textures))
    if not pieces:
        raise MeshError(f"{name}: the file holds no triangles")
    offsets = np.cumsum([0] + [len(p[0]) for p in pieces[:-1]])
    vertices = np.concatenate([p[0] for p in pieces])
    faces = np.concatenate([p[1] + o for p, o in zip(pieces, offsets)])
    normals = np.concatenate([p[2] for p in pieces])
    texcoords = None
    if any(p[3] is not None for p in pieces):
        texcoords = np.concatenate([p[3] if p[3] is not None else np.zeros((len(p[0]), 2))
                                    for p in pieces])
    # one material per file: the first part's (files mixing materials take the first)
    material, textures = pieces[0][4], pieces[0][5]
    cleaned = Mesh.from_arrays(vertices, faces, normals, source=name)
    return Asset(cleaned.vertices, cleaned.faces, cleaned.normals, texcoords, material, textures, name)

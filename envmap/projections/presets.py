"""Cube-face conventions ("presets") as data.

A preset says how a program orients and names the six faces of a cube map.
It is a table, in the program's own frame, of each face's axis F, image right
R and image up U, plus the matrix that takes the program's frame to envmap's
(right-handed, +Y up; docs/conventions.md §1).  A new preset is one more entry in
:data:`PRESETS`.

Presets only concern cube faces: a lat-long, mirror ball or angular map is the
same image in every one of these programs (each shows it in its own way, and
that way is its frame M), and every cross is fixed by seamlessness and by its
front face showing the lat-long centre.  A cube written with an engine's preset
shows in that engine what the engine shows for the source lat-long itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..conventions import AXES, FACE_NAMES
from ..errors import LayoutError

__all__ = ["Preset", "PRESETS", "get_preset"]

_AXIS = {"+x": 0, "-x": 1, "+y": 2, "-y": 3, "+z": 4, "-z": 5}


@dataclass(frozen=True)
class Preset:
    """One program's cube-face convention.

    Attributes
    ----------
    name : str
        Name used by the CLI (``--preset``) and the API.
    description : str
        One line for help texts.
    faces : tuple of 6 (F, R, U) tuples of str
        For the faces in storage order, their axis, image right and image up,
        written as ``"+x"``... in the program's own frame.
    to_envmap : (3, 3) tuple
        Matrix taking a direction in the program's frame to envmap's frame
        (a signed permutation), ``d_envmap = M d_program``: for programs that
        read lat-longs, the way they show an OpenEXR-convention lat-long, so
        that a cube written for them shows what they show for the lat-long.
    face_names : tuple of 6 str
        File-name tokens of the faces, in storage order.
    source : str
        Where the convention was read.
    verified : str
        How it is checked.
    """

    name: str
    description: str
    faces: tuple[tuple[str, str, str], ...]
    to_envmap: tuple[tuple[float, float, float], ...] = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    face_names: tuple[str, ...] = FACE_NAMES
    source: str = ""
    verified: str = ""

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) float64 M with ``d_envmap = M d_program``."""
        return np.asarray(self.to_envmap, dtype=np.float64)

    @property
    def gl_table(self) -> bool:
        """Whether the faces follow the GL / KTX / DDS table (in the program's frame)."""
        return self.faces == _GL_FACES

    @property
    def mirrored(self) -> bool:
        """True when the program's frame is a mirror image of envmap's (det M = -1)."""
        return bool(np.linalg.det(self.matrix) < 0)

    def face_axes(self) -> np.ndarray:
        """(6, 3) int64 axis codes of F, R and U of each stored face, in envmap's frame."""
        matrix = np.asarray(self.to_envmap, dtype=np.float64)
        table = np.empty((6, 3), dtype=np.int64)
        axes = np.asarray(AXES)
        for face, vectors in enumerate(self.faces):
            for slot, name in enumerate(vectors):
                world = matrix @ axes[_AXIS[name]]
                table[face, slot] = int(np.flatnonzero((axes == world).all(axis=1))[0])
        return table


PresetName = Literal["openexr", "gl", "unity", "unreal", "godot", "threejs", "threejs-cubetexture",
                     "gltf", "filament", "blender", "cmft", "py360convert", "skylibs", "usd",
                     "mitsuba"]
"""Type of a preset name (the keys of :data:`PRESETS`)."""

_OPENEXR_FACES = (
    ("+x", "+z", "+y"),
    ("-x", "-z", "+y"),
    ("+y", "+x", "+z"),
    ("-y", "+x", "-z"),
    ("+z", "-x", "+y"),
    ("-z", "+x", "+y"),
)
"""OpenEXR's cube (ImfEnvmap): upright, non-mirrored views from inside a right-handed world."""

_GL_FACES = (
    ("+x", "-z", "+y"),
    ("-x", "+z", "+y"),
    ("+y", "+x", "-z"),
    ("-y", "+x", "+z"),
    ("+z", "+x", "+y"),
    ("-z", "-x", "+y"),
)
"""The GL / Vulkan / Direct3D / KTX cube-map table: (sc, tc) with s right and t down, so
up = -tc; faces +X -X +Y -Y +Z -Z, rows from the top."""


def _gl_preset(name: str, description: str, matrix, source: str, verified: str) -> Preset:
    return Preset(name=name, description=description, faces=_GL_FACES, to_envmap=matrix,
                  source=source, verified=verified)


_IDENTITY = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
_MIRROR_X = ((-1, 0, 0), (0, 1, 0), (0, 0, 1))
_THREE = ((0, 0, -1), (0, 1, 0), (1, 0, 0))

PRESETS: dict[str, Preset] = {
    preset.name: preset
    for preset in (
        Preset(name="openexr", description="OpenEXR's cube (ImfEnvmap), envmap's own frame",
               faces=_OPENEXR_FACES,
               source="openexr src/lib/OpenEXR/ImfEnvmap.{h,cpp}",
               verified="the OpenEXR library reads envmap's cube attribute (tests/test_io.py)"),
        _gl_preset("gl", "OpenGL / Direct3D / Vulkan / KTX / DDS faces of envmap's directions "
                   "seen in a left-handed frame (a GL face labelled L holds diag(-1, 1, 1) L)",
                   _MIRROR_X, "KTX 2.0 specification, faceCount and Cubemap Orientation",
                   "the GL spec's face selection (tests/test_projections.py)"),
        _gl_preset("unity", "Unity: the GL table in Unity's left-handed world, oriented as "
                   "Skybox/Panoramic shows a lat-long (its centre at +X)",
                   ((0, 0, 1), (0, 1, 0), (1, 0, 0)),
                   "Unity built-in shaders, DefaultResourcesExtra/Skybox-Panoramic.shader",
                   "Skybox/Panoramic's lat-long formula and the GL look-up "
                   "(tests/test_presets.py); the importer is closed source, not verified"),
        _gl_preset("unreal", "Unreal: the GL table in Unreal's left-handed Z-up world (sky in "
                   "the +Z face), as its long-lat cube import orients a lat-long",
                   ((-1, 0, 0), (0, 0, 1), (0, -1, 0)),
                   "Unreal TextureCompressorModule.cpp (LookupLongLat, TransformSideToWorldSpace)",
                   "the importer's long-lat formula and the GL look-up (tests/test_presets.py); "
                   "assumes shaders sample with the world vector"),
        _gl_preset("godot", "Godot 4: the GL table in Godot's right-handed Y-up world, as its "
                   "panorama sky shows a lat-long (the OpenEXR convention)", _IDENTITY,
                   "Godot servers/rendering/renderer_rd/shaders/environment/sky.glsl",
                   "sky.glsl's panorama formula and the GL look-up (tests/test_presets.py)"),
        _gl_preset("threejs", "three.js: equirect display, PMREM and render-target cubes "
                   "(lat-long centre at +X); also glTF viewers", _THREE,
                   "three.js src/renderers/shaders/ShaderChunk/common.glsl.js (equirectUv)",
                   "equirectUv and the GL look-up (tests/test_presets.py)"),
        _gl_preset("threejs-cubetexture", "three.js CubeTexture from six images, which the "
                   "shader samples at (-x, y, z)", ((0, 0, -1), (0, 1, 0), (-1, 0, 0)),
                   "three.js src/renderers/webgl/WebGLMaterials.js (flipEnvMap)",
                   "equirectUv with flipEnvMap = -1 and the GL look-up (tests/test_presets.py)"),
        _gl_preset("gltf", "glTF viewers and KTX2 cubes for glTF (glTF-IBL-Sampler's output, "
                   "the frame of glTF PR #1761): the same as threejs", _THREE,
                   "KhronosGroup/glTF-IBL-Sampler lib/source/shaders/filter.frag (dirToUV)",
                   "dirToUV and the GL look-up (tests/test_presets.py)"),
        _gl_preset("filament", "Filament: cmgen's KTX cubes (mirrored by default), sampled with "
                   "Filament's world vector", _IDENTITY,
                   "google/filament libs/ibl/src/CubemapUtils.cpp, tools/cmgen/src/cmgen.cpp",
                   "cmgen's equirect formula after its default mirror and the GL look-up "
                   "(tests/test_presets.py)"),
        _gl_preset("blender", "Blender / Cycles (Z up; it reads lat-longs, not cubes): the GL "
                   "table in Blender's world, as Cycles shows a lat-long (centre at +X)",
                   ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
                   "blender intern/cycles/kernel/camera/projection.h (direction_to_equirectangular)",
                   "Cycles' equirect formula and the GL look-up (tests/test_presets.py)"),
        _gl_preset("cmft", "cmft: the GL table with its lat-long centre on the +Z face (as gl)",
                   _MIRROR_X, "dariomanesku/cmft src/cmft/cubemaputils.h (latLongFromVec)",
                   "latLongFromVec and the GL look-up (tests/test_presets.py); cmft reads "
                   "envmap's DDS files (tests/test_containers.py)"),
        _gl_preset("py360convert", "py360convert (1.0 and later): the GL table in its "
                   "left-handed frame (as gl)", _MIRROR_X,
                   "sunset1995/py360convert py360convert/utils.py (xyz2uv), after PR #28",
                   "xyz2uv and the GL look-up (tests/test_presets.py); benchmarks/peers.py "
                   "compares faces"),
        _gl_preset("skylibs", "skylibs: its lat-long centre is -Z; the GL table in its frame",
                   ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),
                   "soravux/skylibs envmap/projections.py (world2latlong)",
                   "world2latlong and the GL look-up (tests/test_presets.py)"),
        Preset(name="usd", description="USD DomeLight: the OpenEXR convention (as openexr)",
               faces=_OPENEXR_FACES, source="openusd.org UsdLuxDomeLight schema",
               verified="the schema quotes OpenEXR's convention (identity)"),
        Preset(name="mitsuba", description="Mitsuba 3 envmap: the OpenEXR convention (as openexr)",
               faces=_OPENEXR_FACES, source="mitsuba-renderer/mitsuba3 src/emitters/envmap.cpp",
               verified="direction_to_uv and the OpenEXR convention (tests/test_presets.py)"),
    )
}
"""Every known preset, by name."""


def get_preset(name: str) -> Preset:
    """The preset called ``name``; raises :class:`LayoutError` listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise LayoutError(
            f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}"
        ) from None

"""Cube-face conventions ("presets") as data.

A preset says how a program orients and names the six faces of a cube map.
It is a table, in the program's own frame, of each face's axis F, image right
R and image up U, plus the matrix that takes the program's frame to envmap's
(right-handed, +Y up; docs/conventions.md §1).  A new preset is one more entry in
:data:`PRESETS`.

Presets only concern cube faces: a lat-long, mirror ball or angular map is the
same image in every one of these programs (each shows it in its own way, and
that way is its frame M).  A preset also says where its program puts the faces
in a cross: which cell holds which face and which cells are turned
(:data:`CROSS_TABLES`).  A cube written with an engine's preset shows in that
engine what the engine shows for the source lat-long itself.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from ..conventions import AXES, FACE_NAMES
from ..errors import LayoutError
from .registry import registry_entry

__all__ = ["Preset", "PRESETS", "PixelRule", "PIXEL_RULES", "PixelRuleName", "CrossCell",
           "CROSS_TABLES", "get_preset", "load_preset", "USER_PRESET_SUFFIX"]

_AXIS = {"+x": 0, "-x": 1, "+y": 2, "-y": 3, "+z": 4, "-z": 5}


@dataclass(frozen=True)
class PixelRule:
    """Where a program puts texel i of N along an image axis, as a fraction of the image.

    Attributes
    ----------
    name : str
        As presets and preset files name it.
    across, down : str
        The rule along the image's width and its height (``(i + 0.5) / N``...).
    description : str
        One line for listings.
    numbers : (4,) tuple of float
        (o, s) across, then down: texel i of N at ``(i + o) / (N - s)``, as the
        kernels take it (``envmap.kernels.layout.Layout``).
    """

    name: str
    across: str
    down: str
    description: str
    numbers: tuple[float, float, float, float] = (0.5, 0.0, 0.5, 0.0)


PIXEL_RULES: dict[str, PixelRule] = {
    rule.name: rule
    for rule in (
        PixelRule("centre", "(i + 0.5) / N", "(j + 0.5) / N",
                  "texel centres, as GPUs sample and OpenImageIO reads by default"),
        PixelRule("edge", "i / (N - 1)", "j / (N - 1)",
                  "edge-inclusive: the first and last texels on the image's edges "
                  "(OpenEXR's ImfEnvmap, OpenImageIO's oiio:sampleborder)", (0.0, 1.0, 0.0, 1.0)),
        PixelRule("corner", "i / N", "j / N",
                  "texel i at its top-left corner, half a texel before the centres",
                  (0.0, 0.0, 0.0, 0.0)),
        PixelRule("centre-edge", "(i + 0.5) / N", "j / (N - 1)",
                  "centres across, edge-inclusive down (rows on the poles)", (0.5, 0.0, 0.0, 1.0)),
    )
}
"""Every pixel-centre rule, by name.  envmap's own is ``centre``; a preset records
the rule its program uses, which ``convert(pixel_centres=...,
source_pixel_centres=...)`` (``--pixel-centres``, ``--from-pixel-centres``) applies."""


PixelRuleName = Literal["centre", "edge", "corner", "centre-edge", "preset"]
"""Type of a ``pixel_centres`` argument: a key of :data:`PIXEL_RULES`, or ``"preset"`` (the
rule the preset's program uses for the layout)."""


@dataclass(frozen=True)
class CrossCell:
    """Where a cross holds one stored face.

    Attributes
    ----------
    row, col : int
        Position in the cross's grid of face-sized squares (rows from the top).
    face : str
        The face's axis in the program's frame (``"+x"``...), naming a stored face.
    turns : int
        Quarter turns clockwise of the stored face's image in this cell (0 to 3).
    """

    row: int
    col: int
    face: str
    turns: int = 0


CrossTable = tuple[tuple[str, tuple[CrossCell, ...]], ...]
"""The cells of each cross layout (``hcross``, ``vcross``), as (layout, cells) pairs."""

CROSS_TABLES: dict[str, CrossTable] = {
    # the cross every GL-table program reads and writes: cmft image.cpp
    # imageCrossFromCubemap (the diagrams "-X +Z +X -Z" and the vertical one, -Z flipped
    # in x and y), Unity's 6-frame layout (Skybox-Panoramic.shader ToCubeCoords: face
    # centres per layout, -Z turned for the vertical cross only), Filament's crossToCubemap
    "gl": (
        ("hcross", (CrossCell(0, 1, "+y"), CrossCell(1, 0, "-x"), CrossCell(1, 1, "+z"),
                    CrossCell(1, 2, "+x"), CrossCell(1, 3, "-z"), CrossCell(2, 1, "-y"))),
        ("vcross", (CrossCell(0, 1, "+y"), CrossCell(1, 0, "-x"), CrossCell(1, 1, "+z"),
                    CrossCell(1, 2, "+x"), CrossCell(2, 1, "-y"), CrossCell(3, 1, "-z", 2))),
    ),
    # envmap's own cross of OpenEXR faces: seamless, +Z in front, the upright views of a
    # right-handed world; +-Y (and the vertical cross's -Z) turned 180 degrees
    "openexr": (
        ("hcross", (CrossCell(0, 1, "+y", 2), CrossCell(1, 0, "+x"), CrossCell(1, 1, "+z"),
                    CrossCell(1, 2, "-x"), CrossCell(1, 3, "-z"), CrossCell(2, 1, "-y", 2))),
        ("vcross", (CrossCell(0, 1, "+y", 2), CrossCell(1, 0, "+x"), CrossCell(1, 1, "+z"),
                    CrossCell(1, 2, "-x"), CrossCell(2, 1, "-y", 2), CrossCell(3, 1, "-z", 2))),
    ),
}
"""Cross conventions, by name: every face table implies one (the GL table the ``gl``
cross, OpenEXR's the ``openexr`` cross); a preset file may name either."""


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
    pixel_centres : str
        The program's pixel-centre rule (a key of :data:`PIXEL_RULES`); conversions
        apply it when asked (``pixel_centres="preset"``), else use texel centres.
    pixel_source : str
        Where the rule was read.
    face_pixel_centres : str
        The rule of the program's cube faces (the face edge is N), where it differs
        from its lat-longs' (OpenEXR's and cmft's faces are edge-inclusive, Unreal's
        are texel centres).
    face_pixel_source : str
        Where that rule was read.
    crosses : str
        The key of :data:`CROSS_TABLES` giving the program's crosses.
    cross_source : str
        Where the cross layout was read.
    """

    name: str
    description: str
    faces: tuple[tuple[str, str, str], ...]
    to_envmap: tuple[tuple[float, float, float], ...] = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    face_names: tuple[str, ...] = FACE_NAMES
    source: str = ""
    verified: str = ""
    pixel_centres: str = "centre"
    pixel_source: str = "GPU texture sampling (texel centres)"
    face_pixel_centres: str = "centre"
    face_pixel_source: str = "GPU cube-map sampling (texel centres)"
    crosses: str = "openexr"
    cross_source: str = "envmap's cross (seamless, +Z in front)"

    def cross_cells(self, layout: str) -> tuple[CrossCell, ...]:
        """The six :class:`CrossCell` of ``layout`` (``hcross`` or ``vcross``)."""
        return dict(CROSS_TABLES[self.crosses])[layout]

    def cell_axes(self, layout: str) -> list[tuple[int, int, int, int, int]]:
        """(row, col, F, R, U) of each cell of a cross, axis codes in envmap's frame.

        A cell holds the stored face named by its axis, turned as the cell says.
        """
        matrix = np.asarray(self.to_envmap, dtype=np.float64)
        axes = np.asarray(AXES)
        by_axis = {face[0]: face for face in self.faces}
        cells = []
        for cell in self.cross_cells(layout):
            turned = _turned(by_axis[cell.face], cell.turns, None)
            codes = [int(np.flatnonzero((axes == matrix @ axes[_AXIS[a]]).all(axis=1))[0])
                     for a in turned]
            cells.append((cell.row, cell.col, codes[0], codes[1], codes[2]))
        return cells

    @property
    def pixel_rule(self) -> PixelRule:
        """The :class:`PixelRule` of :attr:`pixel_centres`."""
        return PIXEL_RULES[self.pixel_centres]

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

_OPENEXR_FACES: tuple[tuple[str, str, str], ...] = (
    ("+x", "+z", "+y"),
    ("-x", "-z", "+y"),
    ("+y", "+x", "+z"),
    ("-y", "+x", "-z"),
    ("+z", "-x", "+y"),
    ("-z", "+x", "+y"),
)
"""OpenEXR's cube (ImfEnvmap): upright, non-mirrored views from inside a right-handed world."""

_GL_FACES: tuple[tuple[str, str, str], ...] = (
    ("+x", "-z", "+y"),
    ("-x", "+z", "+y"),
    ("+y", "+x", "-z"),
    ("-y", "+x", "+z"),
    ("+z", "+x", "+y"),
    ("-z", "-x", "+y"),
)
"""The GL / Vulkan / Direct3D / KTX cube-map table: (sc, tc) with s right and t down, so
up = -tc; faces +X -X +Y -Y +Z -Z, rows from the top."""


_GL_CROSS_SOURCE = ("the GL programs' cross: cmft image.cpp imageCrossFromCubemap, Unity "
                    "Skybox-Panoramic.shader's 6-frame layout")


def _gl_preset(name: str, description: str, matrix, source: str, verified: str,
               pixels: tuple[str, str] | None = None) -> Preset:
    if pixels is None:
        pixels = ("centre", "GPU texture sampling (texel centres)")
    return Preset(name=name, description=description, faces=_GL_FACES, to_envmap=matrix,
                  source=source, verified=verified, pixel_centres=pixels[0],
                  pixel_source=pixels[1], crosses="gl", cross_source=_GL_CROSS_SOURCE)


_IDENTITY = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
_MIRROR_X = ((-1, 0, 0), (0, 1, 0), (0, 0, 1))
_THREE = ((0, 0, -1), (0, 1, 0), (1, 0, 0))

PRESETS: dict[str, Preset] = {
    preset.name: preset
    for preset in (
        Preset(name="openexr", description="OpenEXR's cube (ImfEnvmap), envmap's own frame",
               faces=_OPENEXR_FACES,
               source="openexr src/lib/OpenEXR/ImfEnvmap.{h,cpp}",
               verified="the OpenEXR library reads envmap's cube attribute (tests/test_io.py)",
               pixel_centres="edge",
               pixel_source="ImfEnvmap.cpp LatLongMap: (x - min.x) / (max.x - min.x)",
               face_pixel_centres="edge",
               face_pixel_source="ImfEnvmap.cpp CubeMap::direction: positionInFace / (sof - 1)"),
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
                   "assumes shaders sample with the world vector",
                   ("corner", "the long-lat importer's LookupFiltered: texel floor(u W) at u = i / W "
                    "(read from the code)")),
        _gl_preset("godot", "Godot 4: the GL table in Godot's right-handed Y-up world, as its "
                   "panorama sky shows a lat-long (the OpenEXR convention)", _IDENTITY,
                   "Godot servers/rendering/renderer_rd/shaders/environment/sky.glsl",
                   "sky.glsl's panorama formula and the GL look-up (tests/test_presets.py)"),
        _gl_preset("threejs", "three.js: equirect display, PMREM and render-target cubes "
                   "(lat-long centre at +X); also glTF viewers", _THREE,
                   "three.js src/renderers/shaders/ShaderChunk/common.glsl.js (equirectUv)",
                   "equirectUv and the GL look-up (tests/test_presets.py)"),
        _gl_preset("threejs-cubetexture", "three.js cube textures that are not render targets "
                   "(six images, KTX2 and DDS files), which the shader samples at (-x, y, z)",
                   ((0, 0, -1), (0, 1, 0), (-1, 0, 0)),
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
                   "(tests/test_presets.py)",
                   ("edge", "CubemapUtils.cpp equirectangularToCubemap: u scaled by (W - 1)")),
        _gl_preset("blender", "Blender / Cycles (Z up; it reads lat-longs, not cubes): the GL "
                   "table in Blender's world, as Cycles shows a lat-long (centre at +X)",
                   ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
                   "blender intern/cycles/kernel/camera/projection.h (direction_to_equirectangular)",
                   "Cycles' equirect formula and the GL look-up (tests/test_presets.py)",
                   ("centre", "measured in Blender 3.4.1: texel centres (i + 0.5) / W")),
        replace(_gl_preset("cmft", "cmft: the GL table with its lat-long centre on the +Z face "
                           "(as gl)",
                           _MIRROR_X, "dariomanesku/cmft src/cmft/cubemaputils.h (latLongFromVec)",
                           "latLongFromVec and the GL look-up (tests/test_presets.py); cmft reads "
                           "envmap's DDS files (tests/test_containers.py)",
                           ("edge", "image.cpp imageLatLongFromCubemap: xx / (W - 1)")),
                face_pixel_centres="edge",
                face_pixel_source="image.cpp imageLatLongFromCubemap: face texel at u (N - 1)"),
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
               verified="direction_to_uv and the OpenEXR convention (tests/test_presets.py)",
               pixel_centres="centre-edge",
               pixel_source="envmap.cpp: a half-texel shift across, v (H - 1) down"),
    )
}
"""Every known preset, by name."""


USER_PRESET_SUFFIX = ".toml"
"""A preset name ending so is a file: a studio's own convention (see :func:`load_preset`)."""

_FACE_TABLES = {"gl": _GL_FACES, "openexr": _OPENEXR_FACES}
_ROTATIONS = {0: 0, 90: 1, 180: 2, 270: 3}


def _turned(face: tuple[str, str, str], quarter_turns: int, flip: str | None
            ) -> tuple[str, str, str]:
    """A face's (F, R, U) after turning its image clockwise and flipping it."""
    negate = {"+x": "-x", "-x": "+x", "+y": "-y", "-y": "+y", "+z": "-z", "-z": "+z"}
    axis, right, up = face
    for _ in range(quarter_turns):           # clockwise: the old up becomes the new right
        right, up = up, negate[right]
    if flip == "horizontal":
        right = negate[right]
    elif flip == "vertical":
        up = negate[up]
    return axis, right, up


def load_preset(path: str) -> Preset:
    """A preset from a TOML file, for conventions no built-in preset covers.

    Keys: ``name`` and ``description`` (strings); ``faces``: ``"gl"``,
    ``"openexr"`` or six ``[F, R, U]`` triples of ``"+x"``-style axis names in
    storage order; ``matrix``: M, a 3x3 signed permutation with
    ``d_envmap = M d_program`` (default the identity); ``face_names``: six
    file tokens; ``rotate``: per stored face token, 0, 90, 180 or 270 degrees
    clockwise; ``flip``: per token, ``"horizontal"`` or ``"vertical"``;
    ``pixel_centres``: a key of :data:`PIXEL_RULES` (default
    ``"centre"``); ``face_pixel_centres``: ``centre`` or ``edge``, its cube faces' (default: ``pixel_centres``
    where it is one of those);
    ``crosses``: a key of :data:`CROSS_TABLES` (default ``"openexr"``
    for OpenEXR's faces, else ``"gl"``); ``source``: where the convention comes from.

    Raises
    ------
    LayoutError
        Naming the file and the key, what was expected and what was found.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    def fail(key: str, expected: str, found: object) -> LayoutError:
        return LayoutError(f"{path}: key '{key}': expected {expected}; found {found!r}")

    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise LayoutError(f"{path}: cannot read preset: no such file") from None
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise LayoutError(f"{path}: cannot read preset: {error}") from None
    known = {"name", "description", "faces", "matrix", "face_names", "rotate", "flip", "source",
             "pixel_centres", "face_pixel_centres", "crosses"}
    for key in data:
        if key not in known:
            raise fail(key, f"one of {', '.join(sorted(known))}", key)
    name = data.get("name", path)
    if not isinstance(name, str) or not name:
        raise fail("name", "a non-empty string", name)
    faces_value = data.get("faces", "gl")
    faces: tuple[tuple[str, str, str], ...]
    if isinstance(faces_value, str):
        if faces_value not in _FACE_TABLES:
            raise fail("faces", "'gl', 'openexr' or six [F, R, U] triples", faces_value)
        faces = _FACE_TABLES[faces_value]
    else:
        if (not isinstance(faces_value, list) or len(faces_value) != 6
                or any(not isinstance(f, list) or len(f) != 3
                       or any(a not in _AXIS for a in f) for f in faces_value)):
            raise fail("faces", "six [F, R, U] triples of +x, -x, +y, -y, +z, -z", faces_value)
        faces = tuple((str(f[0]), str(f[1]), str(f[2])) for f in faces_value)
    matrix = data.get("matrix", [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    array = np.asarray(matrix, dtype=object)
    if (array.shape != (3, 3) or any(v not in (-1, 0, 1) for v in array.ravel())
            or not np.array_equal(np.abs(array.astype(int)).sum(axis=0), [1, 1, 1])
            or not np.array_equal(np.abs(array.astype(int)).sum(axis=1), [1, 1, 1])):
        raise fail("matrix", "a 3x3 signed permutation such as [[0, 0, 1], [0, 1, 0], [1, 0, 0]]",
                   matrix)
    face_names = data.get("face_names", list(FACE_NAMES))
    if (not isinstance(face_names, list) or len(face_names) != 6 or len(set(face_names)) != 6
            or not all(isinstance(n, str) and n and "/" not in n for n in face_names)):
        raise fail("face_names", "six different file tokens", face_names)
    pixel_centres = data.get("pixel_centres", "centre")
    if pixel_centres not in PIXEL_RULES:
        raise fail("pixel_centres", "one of " + ", ".join(PIXEL_RULES), pixel_centres)
    face_pixel_centres = data.get("face_pixel_centres",
                                  pixel_centres if pixel_centres in ("centre", "edge") else "centre")
    if face_pixel_centres not in ("centre", "edge"):
        raise fail("face_pixel_centres", "centre or edge", face_pixel_centres)
    crosses = data.get("crosses", "openexr" if faces_value == "openexr" else "gl")
    if crosses not in CROSS_TABLES:
        raise fail("crosses", "one of " + ", ".join(CROSS_TABLES), crosses)
    turned = list(faces)
    for key, table, allowed in (("rotate", data.get("rotate", {}), tuple(_ROTATIONS)),
                                ("flip", data.get("flip", {}), ("horizontal", "vertical"))):
        if not isinstance(table, dict):
            raise fail(key, "a table of face token = value", table)
        for token, value in table.items():
            if token not in face_names:
                raise fail(f"{key}.{token}", f"a face token ({', '.join(face_names)})", token)
            if value not in allowed:
                raise fail(f"{key}.{token}", "one of " + ", ".join(map(str, allowed)), value)
            k = face_names.index(token)
            turned[k] = (_turned(turned[k], _ROTATIONS[value], None) if key == "rotate"
                         else _turned(turned[k], 0, value))
    for k, (axis, right, up) in enumerate(turned):
        vectors = [np.asarray(AXES[_AXIS[a]]) for a in (axis, right, up)]
        if abs(np.linalg.det(np.array(vectors))) != 1 or len({a[1] for a in (axis, right, up)}) != 3:
            raise fail("faces", "axes F, R, U of each face along three different axes",
                       list(turned[k]))
    preset = Preset(name=name, description=str(data.get("description", f"from {path}")),
                    faces=tuple(turned), to_envmap=tuple(
                        (float(row[0]), float(row[1]), float(row[2])) for row in matrix),
                    face_names=tuple(face_names), source=str(data.get("source", path)),
                    verified="user preset (not verified by envmap)",
                    pixel_centres=pixel_centres, pixel_source=f"{path} (pixel_centres)",
                    face_pixel_centres=face_pixel_centres,
                    face_pixel_source=f"{path} (face_pixel_centres)",
                    crosses=crosses, cross_source=f"{path} (crosses)")
    seen = sorted(int(axis) for axis in preset.face_axes()[:, 0])
    if seen != list(range(6)):
        raise fail("faces", "the six faces looking along six different axes", faces_value)
    return preset


def get_preset(name: str) -> Preset:
    """The preset called ``name``, or loaded from ``name`` when it is a ``.toml`` file.

    Raises
    ------
    LayoutError
        For an unknown name (the message lists the known ones) or an invalid file.
    """
    if isinstance(name, str) and name.endswith(USER_PRESET_SUFFIX):
        return _user_preset(name)
    return registry_entry(PRESETS, name, "preset", also=" or a .toml file")


def _user_preset(path: str) -> Preset:
    import os

    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:
        stamp = -1
    return _load_cached(path, stamp)


@functools.lru_cache(maxsize=16)
def _load_cached(path: str, stamp: int) -> Preset:
    return load_preset(path)

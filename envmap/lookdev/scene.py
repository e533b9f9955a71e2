"""What a look-development preview shows: objects, billboards, a ground, the map and the light.

:class:`Scene` holds the description; :func:`load_scene` reads one from a
TOML file (docs/lookdev.md lists its keys), resolving paths relative to the
file. Every key is checked: an unknown or malformed one is a one-line error
naming the file and the key.

Transforms of objects are ``translate``, ``rotate`` (degrees about X, then
Y, then Z, applied in that order) and ``scale`` (one number or three),
applied scale first, or a whole row-major 4 x 4 ``matrix``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import RenderError
from .billboard import Billboard
from .ground import Ground
from .materials import Material

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scene", "SceneObject", "load_scene", "transform_matrix", "CAMERA_KEYS"]

F64 = NDArray[np.float64]

CAMERA_KEYS = ("orbit", "eye", "target", "up", "fov", "ortho", "resolution", "supersample",
               "background", "exposure")
"""Keys of a scene's ``[camera]`` table (the options of ``envmap render`` of the same names)."""


@dataclass(frozen=True)
class SceneObject:
    """One mesh of a scene.

    Attributes
    ----------
    mesh : str or Mesh-like
        A mesh file (OBJ, PLY, STL, OFF, glTF/GLB) or anything
        :func:`envmap.render.mesh.as_mesh` takes.
    material : Material or None
        None: the file's own (glTF) material, else a mirror.
    transform : (4, 4) float64
        Object to world.
    """

    mesh: Any
    material: Material | None = None
    transform: F64 = field(default_factory=lambda: np.eye(4))


@dataclass(frozen=True, eq=False)
class Scene:
    """A look-development scene.

    Attributes
    ----------
    environment : str or EnvironmentMap
        The map that lights the scene and shows behind it.
    objects : tuple of SceneObject
    billboards : tuple of Billboard
    ground : Ground
    light : (3,) float or None
        Direction towards the light that casts the shadow; None finds the
        map's dominant light.
    camera : dict
        Defaults for the view (keys of :data:`CAMERA_KEYS`).
    layout : str or None
        The environment's layout when its file does not tell it.
    source : str or None
        The scene file.
    """

    environment: Any
    objects: tuple[SceneObject, ...] = ()
    billboards: tuple[Billboard, ...] = ()
    ground: Ground = field(default_factory=Ground)
    light: tuple[float, float, float] | None = None
    camera: Mapping[str, Any] = field(default_factory=dict)
    layout: str | None = None
    source: str | None = None


def _axis_rotation(axis: int, degrees: float) -> F64:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    rotation = np.eye(3)
    rotation[i, i] = rotation[j, j] = c
    rotation[i, j], rotation[j, i] = -s, s
    return rotation


def transform_matrix(translate: Sequence[float] = (0.0, 0.0, 0.0),
                     rotate: Sequence[float] = (0.0, 0.0, 0.0),
                     scale: float | Sequence[float] = 1.0) -> F64:
    """The 4 x 4 object-to-world matrix ``T R S`` with ``R = Rz Ry Rx`` (degrees).

    Parameters
    ----------
    translate : (3,) float
    rotate : (3,) float
        Degrees about X, then Y, then Z (right-hand rule).
    scale : float or (3,) float

    Returns
    -------
    (4, 4) float64
    """
    factors = np.broadcast_to(np.asarray(scale, np.float64), (3,))
    rotation = _axis_rotation(2, rotate[2]) @ _axis_rotation(1, rotate[1]) @ _axis_rotation(0, rotate[0])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation * factors
    matrix[:3, 3] = translate
    return matrix


class _Table:
    """A TOML table being read: typed getters that name the file and the key in errors."""

    def __init__(self, data: Mapping[str, Any], where: str, base: Path) -> None:
        self.data = dict(data)
        self.where = where
        self.base = base
        self.used: set[str] = set()

    def fail(self, key: str, expected: str) -> RenderError:
        return RenderError(f"{self.where}: `{key}` must be {expected}; got {self.data[key]!r}")

    def get(self, key: str) -> Any:
        self.used.add(key)
        return self.data.get(key)

    def number(self, key: str, *, positive: bool = False) -> float | None:
        value = self.get(key)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or (positive and value <= 0):
            raise self.fail(key, "a positive number" if positive else "a number")
        return float(value)

    def vector(self, key: str, count: tuple[int, ...] = (3,)) -> tuple[float, ...] | None:
        value = self.get(key)
        if value is None:
            return None
        if isinstance(value, (int, float)) and not isinstance(value, bool) and 1 in count:
            value = [value]
        if not isinstance(value, list) or len(value) not in count or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value):
            raise self.fail(key, f"a list of {' or '.join(map(str, count))} numbers")
        return tuple(float(v) for v in value)

    def text(self, key: str) -> str | None:
        value = self.get(key)
        if value is None:
            return None
        if not isinstance(value, str):
            raise self.fail(key, "a string")
        return value

    def path(self, key: str) -> str | None:
        value = self.text(key)
        if value is None:
            return None
        path = Path(value).expanduser()
        return str(path if path.is_absolute() else self.base / path)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise RenderError(f"{self.where}: unknown key(s) {', '.join(map(repr, unknown))}")


def _material(table: _Table) -> Material | None:
    kind = table.text("material")
    textures = table.get("texture")
    if textures is not None and not (isinstance(textures, dict)
                                     and all(isinstance(v, str) for v in textures.values())):
        raise table.fail("texture", "a table of slot = path (e.g. texture = { base = \"wood.png\" })")
    options: dict[str, Any] = {}
    for key, name in (("roughness", "roughness"), ("metalness", "metalness"), ("f0", "f0")):
        value = table.number(key)
        if value is not None:
            options[name] = value
    colour = table.vector("base-colour", (1, 3))
    if colour is not None:
        options["base_colour"] = colour * 3 if len(colour) == 1 else colour
    if textures:
        options["textures"] = {slot: str(Path(table.base, path)) for slot, path in textures.items()}
    matrix = table.get("texture-matrix")
    if matrix is not None:
        options["texture_matrix"] = _texture_matrix(table, "texture-matrix", matrix)
    wrap = table.text("wrap")
    if wrap is not None:
        options["wrap"] = wrap
    if kind is None and not options:
        return None
    try:
        return Material.parse(kind or "mirror", **options)
    except RenderError as error:
        raise RenderError(f"{table.where}: {error}") from None


def _texture_matrix(table: _Table, key: str, value: Any) -> F64:
    from .texture import parse_texture_matrix

    try:
        return parse_texture_matrix(value)
    except (ValueError, RenderError) as error:
        raise RenderError(f"{table.where}: `{key}`: {error}") from None


def _object(table: _Table) -> SceneObject:
    mesh = table.path("path")
    if mesh is None:
        raise RenderError(f"{table.where}: needs `path`, the mesh file")
    matrix = table.vector("matrix", (16,))
    if matrix is not None:
        transform = np.asarray(matrix, np.float64).reshape(4, 4)
    else:
        transform = transform_matrix(table.vector("translate") or (0.0, 0.0, 0.0),
                                     table.vector("rotate") or (0.0, 0.0, 0.0),
                                     table.vector("scale", (1, 3)) or (1.0,))
    if abs(np.linalg.det(transform[:3, :3])) < 1e-300:
        raise RenderError(f"{table.where}: the transform squashes the mesh flat (determinant 0)")
    material = _material(table)
    table.done()
    return SceneObject(mesh, material, transform)


def _billboard(table: _Table) -> Billboard:
    image = table.path("image")
    position = table.vector("position")
    height = table.number("height", positive=True)
    if image is None or position is None or height is None:
        raise RenderError(f"{table.where}: needs `image`, `position` and `height`")
    board = Billboard(image, position, height, table.vector("axis") or (0.0, 1.0, 0.0),  # type: ignore[arg-type]
                      table.number("width", positive=True))
    table.done()
    return board


def _ground(table: _Table) -> Ground:
    options: dict[str, Any] = {}
    mode = table.text("mode")
    if mode is not None:
        options["mode"] = mode
    for key, name in (("height", "height"), ("reflectance", "reflectance"),
                      ("shadow-strength", "shadow_strength")):
        value = table.number(key)
        if value is not None:
            options[name] = value
    colour = table.vector("colour", (1, 3))
    if colour is not None:
        options["colour"] = colour * 3 if len(colour) == 1 else colour
    texture = table.path("texture")
    if texture is not None:
        options["texture"] = texture
    matrix = table.get("texture-matrix")
    if matrix is not None:
        options["texture_matrix"] = _texture_matrix(table, "texture-matrix", matrix)
    wrap = table.text("wrap")
    if wrap is not None:
        options["wrap"] = wrap
    table.done()
    try:
        return Ground(**options)
    except RenderError as error:
        raise RenderError(f"{table.where}: {error}") from None


def _camera(table: _Table) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, count in (("orbit", (2, 3)), ("eye", (3,)), ("target", (3,)), ("up", (3,)),
                       ("resolution", (2,))):
        value = table.vector(key, count)
        if value is not None and key == "resolution":
            if not all(v == int(v) and v > 0 for v in value):
                raise table.fail(key, "[width, height] in whole pixels")
            value = tuple(int(v) for v in value)
        if value is not None:
            out[key] = value
    for key in ("fov", "ortho"):
        number = table.number(key, positive=True)
        if number is not None:
            out[key] = number
    exposure = table.number("exposure")
    if exposure is not None:
        out["exposure"] = exposure
    supersample = table.number("supersample", positive=True)
    if supersample is not None:
        if supersample != int(supersample):
            raise table.fail("supersample", "a whole number k (k x k samples a pixel)")
        out["supersample"] = int(supersample)
    background = table.get("background")
    if background is not None:
        out["background"] = background if isinstance(background, str) else ",".join(
            str(v) for v in background)
    table.done()
    return out


def load_scene(path: str | Path) -> Scene:
    """Read a scene file (TOML; see docs/lookdev.md).

    Parameters
    ----------
    path : path

    Returns
    -------
    Scene

    Raises
    ------
    RenderError
        A missing or malformed file, or a key that is unknown or of the wrong
        kind (one line naming the file and the key).
    """
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise RenderError(f"{name}: no such scene file" if not path.exists()
                          else f"{name}: expected a scene file (TOML), found a directory")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise RenderError(f"{name}: not a TOML scene file: {' '.join(str(error).split())}") from None
    base = path.resolve().parent
    top = _Table(data, name, base)
    environment = top.path("environment")
    if environment is None:
        raise RenderError(f"{name}: needs `environment`, the map that lights the scene")
    layout = top.text("layout")

    def tables(key: str, many: bool) -> list[_Table]:
        value = top.get(key)
        if value is None:
            return []
        items = value if many and isinstance(value, list) else [value]
        if not all(isinstance(item, dict) for item in items):
            raise RenderError(f"{name}: `{key}` must be {'[[' + key + ']] tables' if many else 'a table'}")
        return [_Table(item, f"{name} [{key}{f' {i + 1}' if many else ''}]", base)
                for i, item in enumerate(items)]

    objects = tuple(_object(t) for t in tables("mesh", True))
    billboards = tuple(_billboard(t) for t in tables("billboard", True))
    grounds = tables("ground", False)
    ground = _ground(grounds[0]) if grounds else Ground()
    light = None
    for table in tables("light", False):
        light = table.vector("direction")
        table.done()
        if light is not None and not np.linalg.norm(light) > 0:
            raise RenderError(f"{table.where}: `direction` must not be zero")
    cameras = tables("camera", False)
    camera = _camera(cameras[0]) if cameras else {}
    top.done()
    if not objects and not billboards:
        raise RenderError(f"{name}: the scene has nothing to show; add a [[mesh]] or a [[billboard]]")
    return Scene(environment, objects, billboards, ground, light, camera, layout, name)  # type: ignore[arg-type]

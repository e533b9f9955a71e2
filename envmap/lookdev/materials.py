"""Materials of look-development previews, and their shading under a :class:`Lighting`.

Four kinds (:data:`MATERIALS`, one table):

* ``mirror`` -- the map along the reflected direction R, times the base colour
  (a tint); no Fresnel unless ``f0`` is given (then Schlick's, with that F0);
* ``metal`` -- GGX, F0 = the base colour (metalness 1), the split sum;
* ``plastic`` -- GGX with the dielectric F0 (0.04) over a Lambertian base
  (metalness 0);
* ``diffuse`` -- Lambertian: base colour x E(n)/pi.

The split sum (Karis 2013, Filament): with R = reflect(-v, n),
F0 = mix(f0, base colour, metalness) and (A, B) the DFG table at (n.v, roughness),

    specular = LD(R, roughness) x (F0 A + B)
    diffuse  = (1 - metalness) x base colour x E(n)/pi x (1 - (F0 A + B))

``F0 A + B`` is the specular lobe's directional albedo (the energy it
reflects at this n.v); the diffuse layer gets what it leaves, so in a white
furnace (a map of 1 everywhere) specular + diffuse <= 1 for any base colour in
[0, 1]. n.v is clamped to :data:`MIN_N_DOT_V` (grazing and back-facing normals).
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..environment import EnvironmentMap
from ..errors import ArgumentError, RenderError
from .lighting import Lighting
from .texture import TEXTURE_SLOTS, WRAPS, parse_texture_matrix

__all__ = ["MATERIALS", "MaterialKind", "Material", "TEXTURE_SLOTS", "MIN_N_DOT_V",
           "DEFAULT_F0", "shade", "prepare_lighting", "schlick"]

MIN_N_DOT_V = 1e-4
"""n.v is clamped to at least this (grazing and back-facing normals stay finite)."""

DEFAULT_F0 = 0.04
"""F0 of a dielectric (plastic): 4 %, an index of refraction of 1.5."""


@dataclass(frozen=True)
class MaterialKind:
    """One row of :data:`MATERIALS`: what a kind reads and its defaults.

    Attributes
    ----------
    name : str
    specular : str or None
        ``"map"`` (the map itself along R), ``"ggx"`` (prefiltered levels and
        the DFG table), or None.
    diffuse : bool
        Has a Lambertian layer, weighted by 1 - metalness: reads the irradiance
        unless the metalness is 1 (a metal's default).
    metalness : float or None
        Default metalness (None: the kind has none).
    roughness : float
        Default roughness.
    base_colour : tuple of 3 float
        Default base colour (linear RGB).
    description : str
    """

    name: str
    specular: str | None
    diffuse: bool
    metalness: float | None
    roughness: float
    base_colour: tuple[float, float, float]
    description: str

    @property
    def needs_dfg(self) -> bool:
        """Reads the DFG table."""
        return self.specular == "ggx"


MATERIALS: dict[str, MaterialKind] = {
    kind.name: kind for kind in (
        MaterialKind("mirror", "map", False, None, 0.0, (1.0, 1.0, 1.0),
                     "a perfect mirror: the map along R, tinted by the base colour"),
        MaterialKind("metal", "ggx", True, 1.0, 0.3, (0.8, 0.8, 0.8),
                     "GGX, F0 the base colour: prefiltered map x (F0 A + B)"),
        MaterialKind("plastic", "ggx", True, 0.0, 0.5, (0.8, 0.8, 0.8),
                     "GGX with F0 = f0 (0.04) over a Lambertian base colour"),
        MaterialKind("diffuse", None, True, 0.0, 1.0, (0.8, 0.8, 0.8),
                     "Lambertian: base colour x irradiance E(n)/pi"),
    )
}
"""Every material kind, by name: ``mirror``, ``metal``, ``plastic``, ``diffuse``."""


def _unit_interval(name: str, value: Any, kind: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise RenderError(f"{kind} material: {name} must be a number in [0, 1]; "
                          f"got {value!r}") from None
    if not 0.0 <= number <= 1.0:
        raise RenderError(f"{kind} material: {name} must be in [0, 1]; got {value!r}")
    return number


def _numbers(value: Any) -> list[Any]:
    """Numbers from a string ("0.8,0.2,0.1" or "0.8 0.2 0.1"), a scalar or a sequence."""
    if isinstance(value, str):
        return [part for part in value.replace(",", " ").split() if part]
    if isinstance(value, (int, float)):
        return [value]
    return list(np.asarray(value, dtype=object).reshape(-1))


@dataclass(frozen=True)
class Material:
    """A material: its kind, colour, roughness, Fresnel and textures.

    Attributes
    ----------
    kind : str
        A key of :data:`MATERIALS`.
    base_colour : tuple of 3 float
        Linear RGB in [0, 1]: the albedo of the diffuse layer, F0's colour for
        a metal, the tint of a mirror.  Default: the kind's (0.8 grey; white
        for a mirror).
    roughness : float
        Perceptual roughness in [0, 1] (alpha = roughness^2, as envmap.ibl);
        a mirror's is 0.
    metalness : float or None
        In [0, 1]; default the kind's (metal 1, plastic and diffuse 0).
    f0 : float or None
        Dielectric F0 in [0, 1]; default 0.04 for metal and plastic, none (no
        Fresnel) for a mirror.
    textures : mapping of str to str
        Slot (:data:`TEXTURE_SLOTS`) to image path; only stored here.
    texture_matrix : tuple of 4 tuples of 4 float, or None
        Applied to texture coordinates (only the first two used after it);
        given in any form :func:`envmap.lookdev.texture.parse_texture_matrix`
        reads (16 numbers, a 4 x 4 list, ``scale=2,2;offset=0.5,0``).
    wrap : str
        One of :data:`envmap.lookdev.texture.WRAPS`.
    """

    kind: str
    base_colour: tuple[float, float, float] | None = None
    roughness: float | None = None
    metalness: float | None = None
    f0: float | None = None
    textures: Mapping[str, str] = field(default_factory=dict)
    texture_matrix: tuple[tuple[float, ...], ...] | None = None
    wrap: str = "repeat"

    def __post_init__(self) -> None:
        if self.kind not in MATERIALS:
            raise RenderError(f"unknown material {self.kind!r}; expected one of "
                              f"{', '.join(MATERIALS)}")
        entry = MATERIALS[self.kind]
        kind = self.kind
        colour = entry.base_colour if self.base_colour is None else self.base_colour
        values = _numbers(colour)
        if len(values) == 1:
            values = values * 3
        if len(values) != 3:
            raise RenderError(f"{kind} material: base_colour must be 3 numbers (linear RGB) "
                              f"or one grey; got {colour!r}")
        rgb = tuple(_unit_interval("base_colour", value, kind) for value in values)
        if self.roughness is not None:
            roughness = _unit_interval("roughness", self.roughness, kind)
        elif "roughness" in (self.textures or {}):
            roughness = 1.0        # a roughness texture is used as it is (the factor glTF's is)
        else:
            roughness = entry.roughness
        if entry.specular == "map" and roughness != 0.0:
            raise RenderError(f"mirror material: roughness must be 0; got {self.roughness!r} "
                              f"(a rough reflection is a metal)")
        metalness = entry.metalness
        if self.metalness is not None:
            if entry.metalness is None or entry.specular is None:
                raise RenderError(f"{kind} material: has no metalness; got {self.metalness!r}")
            metalness = _unit_interval("metalness", self.metalness, kind)
        f0 = self.f0
        if f0 is not None:
            if entry.specular is None:
                raise RenderError(f"{kind} material: has no f0; got {f0!r}")
            f0 = _unit_interval("f0", f0, kind)
        elif entry.specular == "ggx":
            f0 = DEFAULT_F0
        textures = dict(self.textures or {})
        for slot, path in textures.items():
            if slot not in TEXTURE_SLOTS:
                raise RenderError(f"{kind} material: unknown texture slot {slot!r}; expected "
                                  f"one of {', '.join(TEXTURE_SLOTS)}")
            if not isinstance(path, str) or not path:
                raise RenderError(f"{kind} material: texture {slot} must be a file path; "
                                  f"got {path!r}")
        if "roughness" in textures and entry.specular != "ggx":
            raise RenderError(f"{kind} material: a roughness texture needs metal or plastic")
        matrix = self.texture_matrix
        if matrix is not None:
            try:
                parsed = parse_texture_matrix(matrix)
            except (ArgumentError, TypeError, ValueError) as error:
                raise RenderError(f"{kind} material: {error}") from None
            if not np.all(np.isfinite(parsed)):
                raise RenderError(f"{kind} material: texture_matrix must be finite; got {matrix!r}")
            matrix = tuple(tuple(float(value) for value in row) for row in parsed)
        if self.wrap not in WRAPS:
            raise RenderError(f"{kind} material: unknown wrap {self.wrap!r}; expected one of "
                              f"{', '.join(WRAPS)}")
        for name, value in (("base_colour", rgb), ("roughness", roughness),
                            ("metalness", metalness), ("f0", f0),
                            ("textures", types.MappingProxyType(textures)),
                            ("texture_matrix", matrix)):
            object.__setattr__(self, name, value)

    def __hash__(self) -> int:
        return hash((self.kind, self.base_colour, self.roughness, self.metalness, self.f0,
                     tuple(sorted(self.textures.items())), self.texture_matrix, self.wrap))

    @classmethod
    def parse(cls, kind: str, **options: Any) -> Material:
        """A material from command-line or TOML values.

        Parameters
        ----------
        kind : str
            A key of :data:`MATERIALS`.
        **options
            ``base_colour`` ("0.8,0.2,0.1", one grey, or a list), ``roughness``,
            ``metalness``, ``f0`` (numbers or their text), ``textures`` (a
            mapping slot -> path, or "slot=path" strings), ``texture_matrix``
            (what :func:`envmap.lookdev.texture.parse_texture_matrix` reads), ``wrap``.
            Dashes in names are read as underscores (``base-colour``).

        Raises
        ------
        RenderError
            For an unknown option or a value out of its domain.
        """
        known = ("base_colour", "roughness", "metalness", "f0", "textures", "texture_matrix",
                 "wrap")
        given: dict[str, Any] = {}
        for name, value in options.items():
            key = name.replace("-", "_")
            if key not in known:
                raise RenderError(f"{kind} material: unknown option {name!r}; expected one of "
                                  f"{', '.join(known)}")
            if value is not None:
                given[key] = value
        if "textures" in given:
            given["textures"] = _parse_textures(kind, given["textures"])
        for key in ("roughness", "metalness", "f0"):
            if isinstance(given.get(key), str):
                given[key] = given[key].strip()
        return cls(str(kind).strip(), **given)

    @property
    def entry(self) -> MaterialKind:
        """This kind's row of :data:`MATERIALS`."""
        return MATERIALS[self.kind]

    @property
    def textured_roughness(self) -> bool:
        """The roughness comes from a texture (needs a whole prefiltered chain)."""
        return "roughness" in self.textures

    @property
    def needs_irradiance(self) -> bool:
        """Reads the irradiance (a diffuse layer of some weight)."""
        return self.entry.diffuse and (self.metalness or 0.0) < 1.0


def _parse_textures(kind: str, value: Any) -> dict[str, str]:
    if isinstance(value, Mapping):
        return {str(slot): value[slot] for slot in value}
    items = [value] if isinstance(value, str) else list(value)
    out: dict[str, str] = {}
    for item in items:
        slot, sep, path = str(item).partition("=")
        if not sep or not slot.strip() or not path.strip():
            raise RenderError(f"{kind} material: a texture must be SLOT=PATH; got {item!r}")
        out[slot.strip()] = path.strip()
    return out


def prepare_lighting(env: EnvironmentMap, materials: Iterable[Material], *,
                     quality: str = "balanced") -> Lighting:
    """The (cached) :class:`Lighting` a set of materials reads from a map.

    Levels only for the roughness values present (a whole chain when one of
    them has a roughness texture), the irradiance only when some material has
    a diffuse layer.
    """
    materials = list(materials)
    roughness = [m.roughness for m in materials
                 if m.entry.specular == "ggx" and not m.textured_roughness]
    return Lighting.prepare(
        env, roughness,  # type: ignore[arg-type]
        textured_roughness=any(m.textured_roughness for m in materials),
        needs_irradiance=any(m.needs_irradiance for m in materials), quality=quality)


def schlick(f0: np.ndarray | float, n_dot_v: np.ndarray) -> np.ndarray:
    """Schlick's Fresnel, F0 + (1 - F0)(1 - n.v)^5.

    Parameters
    ----------
    f0 : float or (N, C) array
    n_dot_v : (N,) array

    Returns
    -------
    (N, 1) or (N, C) float32
    """
    weight = (np.float32(1.0) - n_dot_v.astype(np.float32)) ** 5
    f0 = np.asarray(f0, dtype=np.float32)
    return (f0 + (np.float32(1.0) - f0) * weight[:, None]).astype(np.float32, copy=False)


def _column(name: str, value: Any, count: int) -> np.ndarray:
    array = np.asarray(value, dtype=np.float32)
    if array.ndim == 0:
        return np.full(count, array, dtype=np.float32)
    if array.shape != (count,):
        raise RenderError(f"`{name}` must have shape ({count},); got {array.shape}")
    return array


def shade(material: Material, lighting: Lighting, normals: np.ndarray, view: np.ndarray,
          base_colour: np.ndarray | None = None, roughness: np.ndarray | float | None = None,
          metalness: np.ndarray | float | None = None) -> np.ndarray:
    """The radiance leaving surface samples of one material towards the eye.

    Parameters
    ----------
    material : Material
    lighting : Lighting
        Prepared for this material (:func:`prepare_lighting`).
    normals : (N, 3) array_like
        Unit shading normals (after any normal map).
    view : (N, 3) array_like
        Unit vectors from the surface towards the eye.
    base_colour : (N, 3) array_like, optional
        Linear RGB per sample (a texture); default the material's.
    roughness : (N,) array_like or float, optional
        Per sample; default the material's.
    metalness : (N,) array_like or float, optional
        Per sample; default the material's (0 for a kind without one).

    Returns
    -------
    (N, 3) float32
        Linear radiance (the map's first three channels).
    """
    entry = material.entry
    n = np.asarray(normals, dtype=np.float32)
    v = np.asarray(view, dtype=np.float32)
    if n.ndim != 2 or n.shape[1] != 3 or v.shape != n.shape:
        raise RenderError(f"`normals` and `view` must both have shape (N, 3); got {n.shape} "
                          f"and {v.shape}")
    count = n.shape[0]
    if base_colour is None:
        colour = np.broadcast_to(np.asarray(material.base_colour, dtype=np.float32), (count, 3))
    else:
        colour = np.asarray(base_colour, dtype=np.float32)
        if colour.shape != (count, 3):
            raise RenderError(f"`base_colour` must have shape ({count}, 3); got {colour.shape}")
    if count == 0:
        return np.zeros((0, 3), dtype=np.float32)
    n_dot_v = np.einsum("ij,ij->i", n, v)
    clamped = np.maximum(n_dot_v, np.float32(MIN_N_DOT_V))
    out: np.ndarray | None = None
    albedo: np.ndarray | float = 0.0
    metal: np.ndarray | float = 0.0
    if entry.specular is not None:
        reflected = (np.float32(2.0) * n_dot_v)[:, None] * n
        reflected -= v
        if entry.specular == "map":
            out = _rgb(lighting.prefiltered(reflected, 0.0))
            out *= colour
            if material.f0 is not None:
                out *= schlick(material.f0, clamped)
        else:
            rho = _column("roughness", material.roughness if roughness is None else roughness,
                          count)
            metal = _column("metalness", material.metalness if metalness is None else metalness,
                            count)
            f0 = np.float32(material.f0)
            scale_bias = lighting.dfg(clamped, rho)
            low, high = float(metal.min()), float(metal.max())
            if low == high == 1.0:                           # F0 = mix(f0, colour, metalness)
                albedo = colour * scale_bias[:, :1]
            else:
                albedo = (colour - f0) * (metal[:, None] if low != high else np.float32(low))
                albedo += f0
                albedo *= scale_bias[:, :1]
            albedo += scale_bias[:, 1:]                      # F0 A + B
            out = _rgb(lighting.prefiltered(reflected, rho))
            out *= albedo
    if entry.diffuse:
        weight = np.float32(1.0) - metal
        if np.ndim(weight) == 0 or float(weight.max()) > 0.0:
            diffuse = _rgb(lighting.irradiance(n))
            diffuse *= colour
            if entry.specular is not None:
                diffuse *= np.float32(1.0) - albedo
                diffuse *= weight[:, None]
            out = diffuse if out is None else out + diffuse
    return np.zeros((count, 3), dtype=np.float32) if out is None else out


def _rgb(values: np.ndarray) -> np.ndarray:
    """The first three channels of (N, C) float32 values, writable (one channel: grey)."""
    if values.shape[1] == 3:
        return values
    if values.shape[1] == 1:
        return np.repeat(values, 3, axis=1)
    return np.ascontiguousarray(values[:, :3])

"""Roughness of each level of a specular mip chain: the mappings engines use, one table.

A specular chain of ``count`` levels stores, at level ``k``, the map blurred by
a GGX lobe of perceptual roughness rho_k (alpha = rho_k^2).  Engines differ in
which rho they expect at a level: the shader turns a material's roughness
into a level with its own rule, and the chain must be made with its inverse.
Each entry here is that inverse, ``roughness(level, count, size)``, where
``size`` is the face edge of level 0.

:data:`PRESET_MAPPINGS` names the mapping each cube-face preset's engine
uses (presets of tools that make no IBL get ``filament``, the default).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ArgumentError

__all__ = ["Mapping", "MAPPINGS", "PRESET_MAPPINGS", "get_mapping", "level_roughness",
           "mapping_for_preset"]

UNITY_SPECCUBE_LINEAR = 1.7
UNITY_SPECCUBE_QUADRATIC = 0.7
"""Unity's ``perceptualRoughnessToMipmapLevel``: lod01 = rho (1.7 - 0.7 rho)."""

UNREAL_ROUGHEST_MIP = 1.0
UNREAL_ROUGHNESS_MIP_SCALE = 1.2
"""Unreal's ``ComputeReflectionCaptureMipFromRoughness``: mip counted from the 1x1
level = 1 - 1.2 log2(rho)."""

BABYLON_LOD_SCALE = 0.8
"""Babylon's bake: alpha(level) = 2^(level / 0.8) / size (level 0 the map itself)."""


@dataclass(frozen=True)
class Mapping:
    """One roughness mapping.

    Attributes
    ----------
    name : str
    rule : callable
        ``rule(level, count, size) -> rho`` in [0, 1].
    description : str
        The engine rule it inverts, for help texts and ``ibl.json``.
    """

    name: str
    rule: Callable[[int, int, int], float]
    description: str


def _lod01(level: int, count: int) -> float:
    return 0.0 if count <= 1 else level / (count - 1)


def _filament(level: int, count: int, size: int) -> float:
    return 1.0 - math.sqrt(max(0.0, 1.0 - _lod01(level, count)))


def _linear(level: int, count: int, size: int) -> float:
    return _lod01(level, count)


def _unity(level: int, count: int, size: int) -> float:
    lod01 = _lod01(level, count)
    a, b = UNITY_SPECCUBE_QUADRATIC, UNITY_SPECCUBE_LINEAR
    return (b - math.sqrt(max(0.0, b * b - 4.0 * a * lod01))) / (2.0 * a)


def _unreal(level: int, count: int, size: int) -> float:
    from_1x1 = math.log2(size) - level
    return min(1.0, 2.0 ** ((UNREAL_ROUGHEST_MIP - from_1x1) / UNREAL_ROUGHNESS_MIP_SCALE))


def _babylon(level: int, count: int, size: int) -> float:
    if level == 0:
        return 0.0
    return min(1.0, math.sqrt(2.0 ** (level / BABYLON_LOD_SCALE) / size))


MAPPINGS: dict[str, Mapping] = {
    entry.name: entry for entry in (
        Mapping("filament", _filament,
                "Filament: rho = 1 - sqrt(1 - level/(count-1)) (runtime lod = rho (2 - rho))"),
        Mapping("linear", _linear,
                "glTF-IBL-Sampler, KHR: rho = level/(count-1)"),
        Mapping("unity", _unity,
                "Unity: level/(count-1) = rho (1.7 - 0.7 rho), solved for rho"),
        Mapping("unreal", _unreal,
                "Unreal: log2(size) - level = 1 - 1.2 log2(rho), solved for rho (at most 1)"),
        Mapping("babylon", _babylon,
                "Babylon: alpha = rho^2 = 2^(level/0.8)/size (level 0: the map)"),
    )
}
"""Every roughness mapping, by name; the first is the default."""

PRESET_MAPPINGS: dict[str, str] = {
    "openexr": "filament",
    "gl": "filament",
    "unity": "unity",
    "unreal": "unreal",
    "godot": "filament",
    "threejs": "linear",
    "threejs-cubetexture": "linear",
    "gltf": "linear",
    "filament": "filament",
    "blender": "filament",
    "cmft": "filament",
    "py360convert": "filament",
    "skylibs": "filament",
    "usd": "filament",
    "mitsuba": "filament",
}
"""The roughness mapping of each preset's engine (``filament`` where it makes no IBL)."""


def get_mapping(name: str) -> Mapping:
    """The table entry of a mapping.

    Raises
    ------
    ArgumentError
        For an unknown name; the message lists the known ones.
    """
    if name not in MAPPINGS:
        raise ArgumentError(f"unknown roughness mapping {name!r}; expected one of "
                            f"{', '.join(MAPPINGS)}")
    return MAPPINGS[name]


def mapping_for_preset(preset: str) -> str:
    """The mapping of a preset's engine (``filament`` for presets not in the table)."""
    return PRESET_MAPPINGS.get(preset, "filament")


def level_roughness(mapping: str, count: int, size: int) -> list[float]:
    """Perceptual roughness of each of ``count`` levels of a chain whose level 0 has ``size``.

    Returns
    -------
    list of float
        ``count`` values in [0, 1], level 0 first.
    """
    rule = get_mapping(mapping).rule
    return [float(min(1.0, max(0.0, rule(level, count, size)))) for level in range(count)]

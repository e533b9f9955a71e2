"""The inputs the IBL methods read: a cube with its pyramid, texel lists, output directions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ArgumentError
from ..projections import CUBE_LAYOUTS, get_projection

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = ["source_cube", "texels", "cube_directions", "output_preset", "check_size"]

SOURCE_FACE_MAX = 1024
"""Largest face edge of the internal source cube (a bigger input is read through its mips)."""


def output_preset(env: EnvironmentMap, preset: str | None) -> str:
    """The preset of the outputs: as asked, else the input cube's, else ``openexr``."""
    if preset is not None:
        from ..projections.presets import get_preset

        get_preset(preset)
        return preset
    return env.preset if env.layout in CUBE_LAYOUTS else "openexr"


def check_size(name: str, value: int) -> int:
    """A positive integer size, or an ArgumentError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ArgumentError(f"`{name}` must be a positive integer; got {value!r}")
    return int(value)


def source_cube(env: EnvironmentMap, quality: str) -> EnvironmentMap:
    """The map as six power-of-two faces (``faces``, preset ``openexr``), non-finite values 0.

    The face edge is the input's natural one rounded up to a power of two
    (at most :data:`SOURCE_FACE_MAX`); a cube input of that size is
    rearranged, not resampled.
    """
    from ..convert import natural_size

    natural = natural_size(env, "faces")
    face = 1 << max(0, int(np.ceil(np.log2(max(natural, 1)))))
    face = min(face, SOURCE_FACE_MAX)
    cube = env.convert("faces", size=face, preset="openexr", quality=quality, nan="zero")
    pixels = cube.pixels
    if not np.isfinite(pixels).all():
        pixels = np.where(np.isfinite(pixels), pixels, np.float32(0.0))
        cube = cube.with_pixels(pixels, "faces", "openexr")
    return cube


def texels(env: EnvironmentMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every source texel that holds part of the sphere, for the brute-force sums.

    Returns
    -------
    dirs : (M, 3) float64
        Texel-centre directions.
    values : (M, C) float64
        Values (non-finite ones as 0).
    omega : (M,) float64
        Exact solid angles.
    """
    dirs, valid = env.directions()
    omega = env.solid_angles().astype(np.float64)
    keep = valid.reshape(-1) & (omega.reshape(-1) > 0)
    values = env.pixels.reshape(-1, env.channels).astype(np.float64)[keep]
    values[~np.isfinite(values)] = 0.0
    return (np.ascontiguousarray(dirs.reshape(-1, 3).astype(np.float64)[keep]),
            np.ascontiguousarray(values), np.ascontiguousarray(omega.reshape(-1)[keep]))


def cube_directions(size: int, preset: str) -> np.ndarray:
    """(6 N^2, 3) float64 texel-centre directions of ``faces`` of edge ``size`` in a preset."""
    projection = get_projection("faces", preset)
    dirs, _ = projection.texel_directions(projection.image_shape(size))
    dirs = dirs.reshape(-1, 3).astype(np.float64)
    return np.ascontiguousarray(dirs / np.linalg.norm(dirs, axis=1, keepdims=True))

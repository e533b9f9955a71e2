"""Conversion between any two layouts, in one generic sampling pass (SPEC §3)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from .conventions import FILTER_CODES
from .environment import EnvironmentMap
from .errors import EnvmapError, LayoutError
from .presets import get_preset
from .projections import LAYOUT_NAMES, get_projection
from .rotation import RotationLike, as_rotation

__all__ = ["convert", "sample", "natural_size", "FilterName"]

FilterName = Literal["nearest", "bilinear"]

_WIDTH_PER_SIZE = {"latlong": 1.0, "mirrorball": 2.0, "angular": 1.0, "faces": 4.0,
                   "hcross": 4.0, "vcross": 4.0, "hstrip": 4.0, "vstrip": 4.0}
"""Lat-long width equivalent to one unit of each layout's ``size``."""


def natural_size(source: EnvironmentMap, to: str) -> int:
    """The output ``size`` that keeps the source's resolution.

    Sizes are matched through the equivalent lat-long width W: a cube face
    of W/4, a mirror ball of W/2 and an angular map of W.
    """
    width = source.size * _WIDTH_PER_SIZE[source.layout]
    size = max(1, int(round(width / _WIDTH_PER_SIZE[to])))
    return size + (size % 2) if to == "latlong" else size


def convert(
    env: EnvironmentMap,
    to: str,
    size: int | None = None,
    filter: FilterName = "bilinear",
    rotate: RotationLike = None,
    preset: str = "openexr",
    *,
    supersample: int = 1,
    fill: float = 0.0,
) -> EnvironmentMap:
    """Resample an environment map into another layout.

    Parameters
    ----------
    env : EnvironmentMap
        The source.
    to : str
        Output layout: ``latlong``, ``mirrorball``, ``angular``, ``faces``,
        ``hcross``, ``vcross``, ``hstrip`` or ``vstrip``.
    size : int, optional
        Output size: the width for ``latlong`` (height = size / 2), the face
        edge for cube layouts, the image edge for ``mirrorball`` and
        ``angular``.  By default the source's resolution is kept
        (:func:`natural_size`).
    filter : {"nearest", "bilinear"}
        Source filter; both are seamless across the lat-long seam and poles
        and across cube edges and corners.
    rotate : (yaw, pitch, roll) degrees or (3, 3) matrix, optional
        Rotation of the environment applied in the same pass:
        ``out(d) = in(R^T d)``.
    preset : str
        Face convention of the output's faces and strips (``openexr``, ``gl``).
    supersample : int
        Average a k x k grid of samples per output texel (antialiasing when
        the output is smaller than the source).
    fill : float
        Value of output texels that see no direction (outside the disk of a
        mirror ball or angular map, empty cells of a cross); alpha there is 0.

    Returns
    -------
    EnvironmentMap
        float32 pixels, same channels and metadata as ``env``.
    """
    from .kernels.resample import resample

    if to not in LAYOUT_NAMES:
        raise LayoutError(f"unknown layout {to!r}; expected one of {', '.join(LAYOUT_NAMES)}")
    if filter not in FILTER_CODES:
        raise EnvmapError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTER_CODES)}")
    get_preset(preset)
    if size is None:
        size = natural_size(env, to)
    if int(size) != size or size < 1:
        raise EnvmapError(f"`size` must be a positive integer; got {size!r}")
    if to == "latlong" and size % 2:
        raise EnvmapError(f"`size` of a lat-long is its width and must be even; got {size}")
    supersample = int(supersample)
    if supersample < 1:
        raise EnvmapError(f"`supersample` must be at least 1; got {supersample}")
    rotation = as_rotation(rotate)

    source = env.projection
    source_image = env.image
    source_tables = source.tables(source_image.shape[:2])
    target = get_projection(to, preset)
    height, width = target.image_shape(int(size))
    target_tables = target.tables((height, width))
    out = np.zeros((height, width, env.channels), dtype=np.float32)
    alpha = -1 if env.alpha_channel is None else env.alpha_channel
    resample(
        source_image, source.kind, source_tables.basis, source_tables.origin,
        source_tables.axis_cell, source_tables.face_size,
        out, target.kind, target_tables.basis, target_tables.grid, target_tables.face_size,
        np.ascontiguousarray(rotation.T), FILTER_CODES[filter], supersample, alpha, float(fill),
    )
    if to == "faces":
        out = out.reshape(6, int(size), int(size), env.channels)
    return env.with_pixels(out, to, preset)


def sample(env: EnvironmentMap, dirs: np.ndarray, filter: FilterName = "bilinear") -> np.ndarray:
    """The environment's value along directions, in its own layout, seamlessly.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    dirs : (..., 3) array_like
        Directions (normalised here; zero or non-finite ones give 0).
    filter : {"nearest", "bilinear"}

    Returns
    -------
    (..., C) float32
    """
    from .kernels.resample import sample_directions

    if filter not in FILTER_CODES:
        raise EnvmapError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTER_CODES)}")
    dirs = np.asarray(dirs, dtype=np.float64)
    if dirs.shape[-1:] != (3,):
        raise EnvmapError(f"`dirs` must have shape (..., 3); got {dirs.shape}")
    flat = np.ascontiguousarray(dirs.reshape(-1, 3))
    image = env.image
    tables = env.projection.tables(image.shape[:2])
    out = np.zeros((flat.shape[0], 1, env.channels), dtype=np.float32)
    sample_directions(image, env.projection.kind, tables.basis, tables.origin, tables.axis_cell,
                      tables.face_size, flat, FILTER_CODES[filter], out)
    return out.reshape(dirs.shape[:-1] + (env.channels,))

"""Mip levels for the files that hold them: cube containers and tiled OpenEXR.

Every level is box-filtered and weighted by solid angle (empty cross cells
weigh nothing), so each keeps the flux of the one above.  A cube container
(``.dds``, ``.ktx2``) holds the faces' chain down to 1 x 1 texel.  A tiled
OpenEXR holds OpenEXR's own chain (``MIPMAP_LEVELS``, rounded down): level k
is max(1, floor(edge / 2^k)) on each axis, down to 1 x 1.  While the image
halves exactly (a lat-long whose edges are even, a cube layout down to
1-texel faces) a level is the 2 x 2 mean of the one above
(:func:`envmap.sampling.mipmap.build_pyramid`); the levels OpenEXR asks for
beyond that (odd edges, or a strip of 1-texel faces shrinking to one texel)
are the weighted mean of the block of texels each covers.

- :func:`mip_levels` -- the levels below level 0 a map's file takes.
- :func:`write` -- :func:`envmap.io.write_map.write`, with ``mips=True``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ImageIOError
from ..projections import get_layout, get_projection
from ._exr_attributes import exr_level_shapes
from ._formats import CUBE_EXTENSIONS, format_for_path

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = ["mip_levels", "openexr_levels", "write"]


def write(env: EnvironmentMap, path: str | Path, *, mips: bool = False,
          **options: Any) -> list[Path]:
    """Write a map as :func:`envmap.io.write_map.write` does; ``mips`` adds its mip levels.

    Parameters
    ----------
    env : EnvironmentMap
    path : str or Path
        ``.dds``/``.ktx2`` (a cube layout) or ``.exr`` (a lat-long or a cube
        layout other than ``faces``) when ``mips`` is True.
    mips : bool
        Write the mip levels (see :func:`mip_levels`).
    **options
        As for :func:`envmap.io.write_map.write`.
    """
    from .write_map import write as write_map

    levels = mip_levels(env, path) if mips else None
    return write_map(env, path, mip_levels=levels, **options)


def mip_levels(env: EnvironmentMap, path: str | Path) -> list[np.ndarray]:
    """The mip levels below level 0 that writing ``env`` to ``path`` takes.

    Returns
    -------
    list of arrays
        For a cube container: (6, n, n, C) GL faces, n = N/2 ... 1.  For
        OpenEXR: (h, w, C) images of the map's own layout, OpenEXR's chain.

    Raises
    ------
    ImageIOError
        For a format without mip levels, a layout they do not suit, or a
        cube whose face edge is not a power of two (naming the file).
    """
    file_format = format_for_path(Path(path), "write")
    layout = get_layout(env.layout)
    if file_format.cube:
        from ..sampling.mipmap import cube_mip_chain
        from .write_map import gl_faces

        _check_power_of_two(env, path)
        return cube_mip_chain(gl_faces(env.pixels, env.layout, env.preset))[1:]
    if file_format.name != "openexr":
        raise ImageIOError(f"{path}: mip levels are written into cube containers "
                           f"({', '.join(CUBE_EXTENSIONS)}) and tiled OpenEXR (.exr); "
                           f"{file_format.label} holds one image")
    if env.layout == "faces" or not (layout.is_cube or env.layout == "latlong"):
        raise ImageIOError(f"{path}: a tiled OpenEXR with mip levels holds a lat-long or one "
                           f"cube image (a strip or cross); this map is {env.layout!r}")
    if layout.is_cube:
        _check_power_of_two(env, path)
    return openexr_levels(env.pixels, env.layout, env.preset)[1:]


def _check_power_of_two(env: EnvironmentMap, path: str | Path) -> None:
    if env.size & (env.size - 1):
        raise ImageIOError(f"{path}: mip levels halve the faces down to 1 texel; the face edge "
                           f"must be a power of two, got {env.size}")


def openexr_levels(pixels: np.ndarray, layout: str, preset: str = "openexr") -> list[np.ndarray]:
    """Every level of OpenEXR's rounded-down mip chain of one image, level 0 first.

    Parameters
    ----------
    pixels : (H, W, C) float32
        A lat-long or a cube layout's image.
    layout, preset : str
        What the image is (for solid angles and empty cells).

    Returns
    -------
    list of (h, w, C) float32
        The shapes of :func:`envmap.io._exr_attributes.exr_level_shapes`.
    """
    from ..sampling.mipmap import build_pyramid

    image = np.ascontiguousarray(pixels, dtype=np.float32)
    projection = get_projection(layout, preset)
    shape = image.shape[:2]
    _, valid = projection.texel_directions(shape)
    weights = projection.solid_angles(shape) * valid
    pyramid = build_pyramid(projection, image, weights)
    levels = [pyramid.level(k).copy() for k in range(pyramid.count)]
    # the weight of each texel of the last exact level: the sum of those under it
    block = 1 << (pyramid.count - 1)
    height, width = levels[-1].shape[:2]
    level_weights = weights.reshape(height, block, width, block).sum(axis=(1, 3))
    shapes = exr_level_shapes(*shape)
    for target in shapes[len(levels):]:
        level, level_weights = _block_mean(levels[-1], level_weights, target)
        levels.append(level)
    return levels


def _block_mean(image: np.ndarray, weights: np.ndarray, shape: tuple[int, int]
                ) -> tuple[np.ndarray, np.ndarray]:
    """Weighted means of the blocks of ``image`` under each texel of a (h, w) level.

    Output row r covers source rows floor(r H / h) up to floor((r + 1) H / h)
    (the same for columns): every source texel lies under exactly one output
    texel, whose weight is the sum of theirs.
    """
    height, width = image.shape[:2]
    rows = (np.arange(shape[0]) * height) // shape[0]
    cols = (np.arange(shape[1]) * width) // shape[1]
    weighted = image.astype(np.float64) * weights[..., None]
    sums = np.add.reduceat(np.add.reduceat(weighted, rows, axis=0), cols, axis=1)
    total = np.add.reduceat(np.add.reduceat(weights, rows, axis=0), cols, axis=1)
    mean = np.divide(sums, total[..., None], out=np.zeros_like(sums), where=total[..., None] > 0)
    return mean.astype(np.float32), total

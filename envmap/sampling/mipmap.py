"""Prefiltered pyramids (mip levels) of environment maps.

Each level halves the previous one; a texel is the solid-angle-weighted mean
of its 2 x 2 block, with invalid texels (off a disk, empty cross cells)
weighted 0.  Flux is therefore kept level to level, lat-long rows near the
poles count for what they cover, cube cells never mix (cells are aligned
2 x 2 blocks), and disk images never pull in the black outside the disk.
Levels are built while the image halves exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import LATLONG
from ..projections import Projection

__all__ = ["Pyramid", "build_pyramid", "single_level"]


@dataclass(frozen=True)
class Pyramid:
    """Every level of an image, packed for the kernels.

    Attributes
    ----------
    levels : (M,) float32
        Level pixels, flattened (H_l, W_l, C) one after another.
    offsets : (L,) int64
        Start of each level in ``levels``.
    dims : (L, 3) int64
        (height, width, face size) of each level (face size 0 unless a cube).
    origins : (L, 6, 2) int64
        Cube cell origins of each level (zeros for other projections).
    """

    levels: np.ndarray
    offsets: np.ndarray
    dims: np.ndarray
    origins: np.ndarray

    @property
    def count(self) -> int:
        """Number of levels."""
        return int(self.offsets.shape[0])

    def level(self, index: int) -> np.ndarray:
        """(H_l, W_l, C) view of one level."""
        height, width, _ = self.dims[index]
        channels = self._channels()
        start = self.offsets[index]
        return self.levels[start:start + height * width * channels].reshape(height, width,
                                                                            channels)

    def _channels(self) -> int:
        height, width, _ = self.dims[0]
        end = self.offsets[1] if self.count > 1 else self.levels.shape[0]
        return int(end // (height * width))


def _level_dims(projection: Projection, shape: tuple[int, int]) -> tuple[int, int, int]:
    tables = projection.tables(shape)
    return int(shape[0]), int(shape[1]), int(tables.face_size)


def single_level(projection: Projection, image: np.ndarray) -> Pyramid:
    """A one-level "pyramid" that shares the image's memory (no copy)."""
    shape = image.shape[:2]
    tables = projection.tables(shape)
    return Pyramid(
        levels=image.reshape(-1),
        offsets=np.zeros(1, dtype=np.int64),
        dims=np.array([_level_dims(projection, shape)], dtype=np.int64),
        origins=np.asarray(tables.origin, dtype=np.int64)[None].copy(),
    )


def build_pyramid(projection: Projection, image: np.ndarray,
                  weights: np.ndarray | None = None, *, isotropic: bool = False) -> Pyramid:
    """Build every level of ``image`` down to the smallest exact halving.

    Parameters
    ----------
    projection : Projection
        The image's projection (gives solid angles, validity and cells).
    image : (H, W, C) float32
    weights : (H, W) float64, optional
        Texel weights of level 0; default: solid angle times validity.
    isotropic : bool
        For a lat-long: filter each level's rows along their length
        (:func:`latlong_isotropic`), for targets whose texels are square on
        the sphere (cubes, disks), read at the rows' resolution.

    Returns
    -------
    Pyramid
    """
    from ..kernels.jit import threads_for
    from ..kernels.pyramid import downsample

    shape = image.shape[:2]
    if weights is None:
        weights = projection.solid_angles(shape) * _sampling_validity(projection, shape)
    levels = [np.ascontiguousarray(image, dtype=np.float32)]
    dims = [_level_dims(projection, shape)]
    origins = [np.asarray(projection.tables(shape).origin, dtype=np.int64)]
    while _halves(dims[-1]):
        height, width, face = dims[-1]
        out = np.zeros((height // 2, width // 2, image.shape[2]), dtype=np.float32)
        out_weights = np.zeros((height // 2, width // 2), dtype=np.float64)
        with threads_for(out.size * 4 * 2.0):  # ~2 ns per source value
            downsample(levels[-1], weights, out, out_weights)
        levels.append(out)
        weights = out_weights
        dims.append((height // 2, width // 2, face // 2))
        origins.append(origins[-1] // 2)
    if isotropic and projection.kind == LATLONG:
        levels = levels[:1] + [latlong_isotropic(level) for level in levels[1:]]
    sizes = [level.size for level in levels]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    return Pyramid(
        levels=np.concatenate([level.reshape(-1) for level in levels]),
        offsets=offsets,
        dims=np.array(dims, dtype=np.int64),
        origins=np.stack(origins).astype(np.int64),
    )


def latlong_isotropic(image: np.ndarray) -> np.ndarray:
    """A lat-long level whose texels each integrate a square patch of the sphere.

    A lat-long texel at latitude phi is 1 / cos(phi) times narrower than it is
    tall. Each row is box-filtered along its length over 1 / cos(phi) texels
    (at most the whole row; exactly, piecewise constant, wrapping around the
    seam), so a level read at its rows' resolution integrates longitude as
    far as latitude; a row's mean, hence the flux, is unchanged.

    Parameters
    ----------
    image : (H, W, C) float32

    Returns
    -------
    (H, W, C) float32
    """
    height, width, _ = image.shape
    latitude = np.pi * (0.5 - (np.arange(height) + 0.5) / height)
    box = np.minimum(1.0 / np.cos(latitude), width)                 # texels, per row
    out = np.empty_like(image)
    columns = np.arange(width) + 0.5                                 # texel centres
    for row in np.flatnonzero(box > 1.0 + 1e-9):
        values = image[row].astype(np.float64)                       # (W, C)
        # prefix integral over three periods, so the box may wrap the seam
        tripled = np.concatenate([values, values, values])
        integral = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(tripled, axis=0)])
        half = box[row] / 2
        upper = _row_integral(integral, tripled, columns + half + width)
        lower = _row_integral(integral, tripled, columns - half + width)
        out[row] = ((upper - lower) / box[row]).astype(np.float32)
    plain = box <= 1.0 + 1e-9
    out[plain] = image[plain]
    return out


def _row_integral(integral: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The integral of piecewise-constant ``values`` from 0 to each ``x`` (texel units)."""
    whole = np.floor(x).astype(np.int64)
    return integral[whole] + (x - whole)[:, None] * values[np.minimum(whole, len(values) - 1)]


def _halves(dims: tuple[int, int, int]) -> bool:
    height, width, face = dims
    if face:
        return face % 2 == 0 and face >= 2
    return height % 2 == 0 and width % 2 == 0 and min(height, width) >= 2


def _sampling_validity(projection: Projection, shape: tuple[int, int]) -> np.ndarray:
    """Texels the kernels may read: centre on the disk, or inside a cube cell."""
    _, valid = projection.texel_directions(shape)
    return valid


def cube_mip_chain(faces: np.ndarray, count: int | None = None) -> list[np.ndarray]:
    """A box-filtered, solid-angle-weighted mip chain of six cube faces.

    Each texel of level k + 1 is the mean of the 2 x 2 texels under it,
    weighted by their solid angles (:func:`build_pyramid` of the faces as a
    strip), so every level keeps the flux of the one above it (a cube
    texel's solid angle is the sum of its four children's).

    Parameters
    ----------
    faces : (6, N, N, C) array_like
        Level 0; N a power of two.
    count : int, optional
        Levels wanted, level 0 included; default all, down to 1 x 1.

    Returns
    -------
    list of (6, N / 2^k, N / 2^k, C) float32 arrays
        Level 0 first.

    Raises
    ------
    ArgumentError
        For a face size that is not a power of two, or a count beyond the chain.
    """
    from ..errors import ArgumentError
    from ..projections import get_projection

    level = np.asarray(faces, dtype=np.float32)
    size = level.shape[1]
    if level.ndim != 4 or level.shape[0] != 6 or level.shape[2] != size or size < 1:
        raise ArgumentError(f"expected faces of shape (6, N, N, C); got {level.shape}")
    if size & (size - 1):
        raise ArgumentError(f"a mip chain needs a power-of-two face size; got {size}")
    full = size.bit_length()
    count = full if count is None else count
    if not 1 <= count <= full:
        raise ArgumentError(f"a {size}-texel face has 1 to {full} mip levels; got {count}")
    # the faces are a vstrip in memory: its pyramid is the chain, level by level
    pyramid = build_pyramid(get_projection("faces", "gl"),
                            np.ascontiguousarray(level.reshape(6 * size, size, -1)))
    return [pyramid.level(k).reshape(6, size >> k, size >> k, -1).copy() for k in range(count)]

"""Cube layouts (crosses, strips, six faces) and single cube faces.

A cube layout is one image made of six face cells (``envmap.projections.layouts``); a
``faces`` environment is held as a (6, N, N, C) array, which is laid out in
memory exactly like a ``vstrip`` image of shape (6N, N, C).

A face is a view from the cube's centre: for face coordinates ``a = 2u - 1``
(right) and ``b = 2v - 1`` (down), ``d = normalize(F + a R - b U)``.
"""

from __future__ import annotations

import functools

import numpy as np

from ..conventions import CUBE
from ..errors import LayoutError
from .base import Projection
from .layouts import GRID_SHAPES, CubeTables, cube_tables

__all__ = ["CubeLayout", "cube_texel_solid_angles"]


def cube_texel_solid_angles(face_size: int) -> np.ndarray:
    """(N, N) float64 solid angle of each texel of one face (corner formula).

    ``A(x, y) = atan2(x y, sqrt(x^2 + y^2 + 1))`` over the texel's corners in
    face coordinates [-1, 1]^2; the six faces sum to 4 pi.
    """
    edges = np.linspace(-1.0, 1.0, face_size + 1)
    x, y = np.meshgrid(edges, edges)
    corner = np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))
    return corner[1:, 1:] - corner[:-1, 1:] - corner[1:, :-1] + corner[:-1, :-1]


class CubeLayout(Projection):
    """A cube layout (``hcross``, ``vcross``, ``hstrip``, ``vstrip``, ``grid2x3``, ``grid3x2``
    or ``faces``).

    Parameters
    ----------
    name : str
        Layout name.
    preset : str
        Face convention of strips and faces (``openexr`` or ``gl``...).

    ``size`` is the face edge N.
    """

    kind = CUBE

    def __init__(self, name: str, preset: str = "openexr") -> None:
        if name not in GRID_SHAPES:
            raise LayoutError(f"unknown cube layout {name!r}")
        self.name = name
        self.preset = preset
        rows, cols = GRID_SHAPES[name]
        self.grid_shape = (rows, cols)
        self.aspect = (cols, rows)

    def image_shape(self, size: int) -> tuple[int, int]:
        rows, cols = self.grid_shape
        return (rows * size, cols * size)

    def size_of(self, shape: tuple[int, int]) -> int:
        return int(shape[1]) // self.grid_shape[1]

    def tables(self, shape: tuple[int, int]) -> CubeTables:
        return cube_tables(self.name, self.preset, self.size_of(shape))

    def solid_angles(self, shape: tuple[int, int]) -> np.ndarray:
        size = self.size_of(shape)
        face = cube_texel_solid_angles(size)
        out = np.zeros(tuple(shape[:2]), dtype=np.float64)
        for row, col in zip(*np.nonzero(self.tables(shape).grid >= 0)):
            out[row * size:(row + 1) * size, col * size:(col + 1) * size] = face
        return out

    def __repr__(self) -> str:
        return f"CubeLayout({self.name!r}, preset={self.preset!r})"


@functools.lru_cache(maxsize=8)
def rearrangement(source: str, source_preset: str, target: str, target_preset: str,
                  face_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Where each texel of one cube layout comes from in another: a pure rearrangement.

    Cube layouts hold the same texels in other places and orientations, so
    each target texel centre looks exactly where one source texel centre
    does (docs/conventions.md §5).

    Parameters
    ----------
    source, source_preset : str
        The layout and preset the pixels are in.
    target, target_preset : str
        The layout and preset wanted.
    face_size : int
        N, the face edge.

    Returns
    -------
    index : (H, W) int64
        Flat index into the source image (H_s x W_s, faces as a vstrip) of
        every target texel; 0 where ``valid`` is False.
    valid : (H, W) bool
        False in the empty cells of crosses.

    Both are cached per geometry and read-only.
    """
    source_projection = CubeLayout(source, source_preset)
    target_projection = CubeLayout(target, target_preset)
    height, width = source_projection.image_shape(face_size)
    dirs, valid = target_projection.texel_directions(target_projection.image_shape(face_size))
    uv, seen = source_projection.to_uv(np.where(valid[..., None], dirs, 1.0), (height, width))
    column = np.clip(np.floor(uv[..., 0] * width).astype(np.int64), 0, width - 1)
    row = np.clip(np.floor(uv[..., 1] * height).astype(np.int64), 0, height - 1)
    valid = valid & seen
    index = np.where(valid, row * width + column, 0)
    index.flags.writeable = False
    valid.flags.writeable = False
    return index, valid

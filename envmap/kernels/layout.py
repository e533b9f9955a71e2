"""An image's projection as the kernels address it: one value, :class:`Layout`.

A kernel that reads or writes an image in some projection takes its
:class:`Layout` (numba passes a NamedTuple of scalars and arrays as one
struct: measured as fast as the separate arguments it replaces), so that a
tap reads ``resolve_tap(source, i, j, k)`` rather than ten positional
parameters.  Cube layouts fill the tables; the other projections carry
placeholders of the same types (``envmap.projections.layouts.EMPTY_TABLES``),
so that one compiled signature serves every projection.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .codes import NO_CELL
from .jit import jit

__all__ = ["Layout", "NO_GRID", "layout_of", "sampling_layout"]


class Layout(NamedTuple):
    """Projection code, image size and cube tables of one image.

    Attributes
    ----------
    kind : int
        Projection code (:mod:`envmap.kernels.codes`).
    height, width : int
        Image size in texels.
    face_size : int
        Face edge in texels (0 unless a cube layout).
    basis : (6, 3, 3) float64
        For cell k, the rows are F (face axis), R (image right) and U (image up).
    origin : (6, 2) int64
        For cell k, the (row, column) of its top-left texel in the image.
    axis_cell : (6,) int64
        For axis code a (+X -X +Y -Y +Z -Z), the cell whose F is that axis.
    grid : (GR, GC) int64
        Cell index at each grid position of face-sized squares,
        :data:`~envmap.kernels.codes.NO_CELL` where the layout is empty.
    """

    kind: int
    height: int
    width: int
    face_size: int
    basis: np.ndarray
    origin: np.ndarray
    axis_cell: np.ndarray
    grid: np.ndarray


NO_GRID = np.full((1, 1), NO_CELL, dtype=np.int64)
"""Placeholder grid of a layout that is only sampled (never walked texel by texel)."""
NO_GRID.setflags(write=False)  # the type of the projections' read-only tables


def layout_of(kind: int, shape: tuple[int, ...], tables: Any) -> Layout:
    """The :class:`Layout` of an image of ``shape`` (height, width, ...).

    ``tables`` is any object with the attributes ``basis``, ``origin``,
    ``axis_cell``, ``grid`` and ``face_size`` (``Projection.tables(shape)``).
    """
    return Layout(int(kind), int(shape[0]), int(shape[1]), int(tables.face_size), tables.basis,
                  tables.origin, tables.axis_cell, tables.grid)


@jit
def sampling_layout(kind, height, width, face_size, basis, origin, axis_cell):
    """The :class:`Layout` of an image that is only sampled, inside a kernel.

    Parameters
    ----------
    kind, height, width, face_size : int
    basis, origin, axis_cell : (6, 3, 3) float64, (6, 2) int64, (6,) int64
        As the fields of :class:`Layout`; the grid is :data:`NO_GRID`.
    """
    return Layout(kind, height, width, face_size, basis, origin, axis_cell, NO_GRID)

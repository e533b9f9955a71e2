"""An image's projection as the kernels address it: one value, :class:`Layout`.

The kernels called from Python take an image's :class:`Layout` (numba passes
a NamedTuple of scalars and arrays as one struct) instead of its code, size
and cube tables one by one, and take the fields apart once, at the top.  The
helpers they call per sample or per tap take the fields they read: a call of
a compiled function updates the reference count of every array it is passed
(an atomic add and a subtract each), so passing a layout's four arrays to
them measured 1.1-1.5 times as slow (and compiled a third slower).

Cube layouts fill the tables; the other projections carry placeholders of
the same types (``envmap.projections.layouts.EMPTY_TABLES``), so that one
compiled signature serves every projection.  Inside ``prange`` loops, use
the fields: numba's parallel loops cannot capture a NamedTuple made before
them (a layout passed in as an argument is fine).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = ["Layout", "layout_of", "CENTRE_RULE"]

CENTRE_RULE = (0.5, 0.0, 0.5, 0.0)
"""(offset_x, shrink_x, offset_y, shrink_y) of texel centres: texel i of N at (i + 0.5) / N."""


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
    offset_x, shrink_x, offset_y, shrink_y : float
        The pixel-centre rule across and down: texel i of N (the width, the
        height, or a cube face's edge) at ``(i + offset) / (N - shrink)``
        (:func:`envmap.kernels.geometry.texel_coordinate`); texel centres,
        (0.5, 0), by default.
    """

    kind: int
    height: int
    width: int
    face_size: int
    basis: np.ndarray
    origin: np.ndarray
    axis_cell: np.ndarray
    grid: np.ndarray
    offset_x: float = 0.5
    shrink_x: float = 0.0
    offset_y: float = 0.5
    shrink_y: float = 0.0


def layout_of(kind: int, shape: tuple[int, ...], tables: Any,
              rule: tuple[float, float, float, float] = CENTRE_RULE) -> Layout:
    """The :class:`Layout` of an image of ``shape`` (height, width, ...).

    ``tables`` is any object with the attributes ``basis``, ``origin``,
    ``axis_cell``, ``grid`` and ``face_size`` (``Projection.tables(shape)``);
    ``rule`` the pixel-centre rule (offset_x, shrink_x, offset_y, shrink_y).
    """
    return Layout(int(kind), int(shape[0]), int(shape[1]), int(tables.face_size), tables.basis,
                  tables.origin, tables.axis_cell, tables.grid, *(float(v) for v in rule))


"""Cube layouts as tables of cells: pure rearrangements of six faces.

Each cell is a face placed at a (row, column) of a grid of face-sized squares,
with its axis F, image right R and image up U given as axis codes
(0..5 = +X -X +Y -Y +Z -Z).  A cross is the preset's (its ``crosses`` table):
with ``openexr`` (the default) it is envmap's, seamless with the front cell
showing +Z (the lat-long centre); with the GL-table presets it is the cross
cmft, Unity and Filament slice, the preset's stored faces as they are, in the
program's own frame::

    openexr hcross (4:3)        GL presets' hcross       vcross (3:4): the same
          [+Y]                        [+Y]               rows, one column of
    [+X] [+Z] [-X] [-Z]         [-X] [+Z] [+X] [-Z]      three; -Z under -Y,
          [-Y]                        [-Y]               turned 180 degrees

``hstrip`` (6:1), ``vstrip`` (1:6), ``grid2x3`` (2 columns, 3 rows) and
``grid3x2`` (3 columns, 2 rows) hold the faces in storage order
+X -X +Y -Y +Z -Z, read row by row, each oriented as the preset says;
``faces`` is six files (or an array of shape (6, N, N, C)) in the same order
and orientation.  ``vstrip`` with the ``openexr`` preset is OpenEXR's cube;
the grids are the slices Godot's cube import reads (``2x3``, ``3x2``: columns
x rows, row by row).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..conventions import AXES
from .presets import get_preset
from .registry import CUBE_LAYOUTS, LAYOUTS

__all__ = ["Cell", "CUBE_LAYOUTS", "CROSS_LAYOUTS", "cells_of", "CubeTables", "cube_tables"]

GRID_SHAPES: dict[str, tuple[int, int]] = {
    name: layout.grid for name, layout in LAYOUTS.items() if layout.grid is not None
}
"""(rows, columns) of face-sized cells of each cube layout (from the layout registry)."""

CROSS_LAYOUTS = ("hcross", "vcross")
"""The cube layouts whose cells a preset places (:attr:`Preset.crosses`)."""


@dataclass(frozen=True)
class Cell:
    """One face of a cube layout.

    Attributes
    ----------
    row, col : int
        Position in the layout's grid of face-sized squares.
    axis, right, up : int
        Axis codes of the face's direction F, image right R and image up U.
    """

    row: int
    col: int
    axis: int
    right: int
    up: int


def cells_of(layout: str, preset: str = "openexr") -> tuple[Cell, ...]:
    """The six cells of a cube layout, in face storage order for strips and faces.

    Parameters
    ----------
    layout : str
        One of :data:`CUBE_LAYOUTS`.
    preset : str
        Face convention: the faces' orientation, and for crosses which cell holds
        which face and which cells are turned (the preset's cross table).
    """
    if layout in CROSS_LAYOUTS:
        return tuple(Cell(*cell) for cell in get_preset(preset).cell_axes(layout))
    axes = get_preset(preset).face_axes()
    columns = GRID_SHAPES[layout][1]        # strips and grids: storage order, row by row
    return tuple(Cell(k // columns, k % columns, *map(int, axes[k])) for k in range(6))


@dataclass(frozen=True)
class CubeTables:
    """The arrays the kernels need to address a cube layout.

    Attributes
    ----------
    basis : (6, 3, 3) float64
        Rows F, R, U of each cell.
    origin : (6, 2) int64
        (row, column) of each cell's top-left texel.
    axis_cell : (6,) int64
        Cell holding each axis code.
    grid : (GR, GC) int64
        Cell index at each grid position, -1 where the layout is empty.
    face_size : int
        Face edge in texels.
    """

    basis: np.ndarray
    origin: np.ndarray
    axis_cell: np.ndarray
    grid: np.ndarray
    face_size: int


@lru_cache(maxsize=64)
def cube_tables(layout: str, preset: str, face_size: int) -> CubeTables:
    """Kernel tables of a cube layout at a face size (cached, read-only)."""
    cells = cells_of(layout, preset)
    axes = np.asarray(AXES, dtype=np.float64)
    basis = np.stack([axes[[c.axis, c.right, c.up]] for c in cells])
    origin = np.array([(c.row * face_size, c.col * face_size) for c in cells], dtype=np.int64)
    axis_cell = np.empty(6, dtype=np.int64)
    for k, cell in enumerate(cells):
        axis_cell[cell.axis] = k
    grid = np.full(GRID_SHAPES[layout], -1, dtype=np.int64)
    for k, cell in enumerate(cells):
        grid[cell.row, cell.col] = k
    tables = CubeTables(basis, origin, axis_cell, grid, face_size)
    for array in (basis, origin, axis_cell, grid):
        array.setflags(write=False)
    return tables


EMPTY_TABLES = CubeTables(
    basis=np.zeros((6, 3, 3)),
    origin=np.zeros((6, 2), dtype=np.int64),
    axis_cell=np.zeros(6, dtype=np.int64),
    grid=np.full((1, 1), -1, dtype=np.int64),
    face_size=0,
)
"""Placeholder tables passed to kernels for projections that are not cubes."""
for _array in (EMPTY_TABLES.basis, EMPTY_TABLES.origin, EMPTY_TABLES.axis_cell, EMPTY_TABLES.grid):
    _array.setflags(write=False)  # same numba type as cached tables: one compiled signature

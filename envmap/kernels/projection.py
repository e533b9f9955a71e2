"""Projections over arrays: directions of texels and points, points of directions.

The array kernels behind ``envmap.projections.Projection`` (``to_uv``,
``to_direction``, ``texel_directions``); the scalar formulas are those of
:mod:`envmap.kernels.geometry`.
"""

from __future__ import annotations

import math

from .geometry import image_point, texel_direction
from .geometry import normalize as normalize_direction
from .jit import jit_parallel, prange


@jit_parallel
def directions_of_texels(layout, dirs, valid):
    """Fill ``dirs`` and ``valid`` with the direction of every texel centre.

    Parameters
    ----------
    layout : Layout
        The image's :class:`~envmap.kernels.layout.Layout` (H x W).
    dirs : (H, W, 3) float32
        Unit directions (zeros where invalid).
    valid : (H, W) bool
        False off a disk and in the empty cells of a cross.
    """
    kind = layout.kind
    height = layout.height
    width = layout.width
    basis = layout.basis
    grid = layout.grid
    face_size = layout.face_size
    for r in prange(height):
        for c in range(width):
            x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, basis, grid,
                                          face_size)
            dirs[r, c, 0] = x
            dirs[r, c, 1] = y
            dirs[r, c, 2] = z
            valid[r, c] = ok


@jit_parallel
def points_of_directions(layout, dirs, points, valid):
    """Fill ``points`` with the continuous texel coordinates of each of ``dirs``.

    Parameters
    ----------
    layout : Layout
        The image's :class:`~envmap.kernels.layout.Layout`.
    dirs : (N, 3) float64
        Directions; they are normalised first, and zero or non-finite ones
        are invalid.
    points : (N, 2) float64
        (column, row) of each direction; NaN where invalid.
    valid : (N,) bool
    """
    kind = layout.kind
    height = layout.height
    width = layout.width
    basis = layout.basis
    origin = layout.origin
    axis_cell = layout.axis_cell
    face_size = layout.face_size
    for n in prange(dirs.shape[0]):
        x, y, z, ok = normalize_direction(dirs[n, 0], dirs[n, 1], dirs[n, 2])
        if not ok:
            points[n, 0] = math.nan
            points[n, 1] = math.nan
            valid[n] = False
            continue
        col, row, _ = image_point(kind, x, y, z, height, width, basis, origin, axis_cell,
                                  face_size)
        points[n, 0] = col
        points[n, 1] = row
        valid[n] = True


@jit_parallel
def directions_of_points(layout, points, dirs, valid):
    """Fill ``dirs`` with the direction seen at each continuous texel point of ``points``.

    Parameters
    ----------
    layout : Layout
        The image's :class:`~envmap.kernels.layout.Layout`.
    points : (N, 2) float64
        (column, row) of each point.
    dirs : (N, 3) float64
        Unit directions (zeros where invalid).
    valid : (N,) bool
        False off a disk and in the empty cells of a cross.
    """
    kind = layout.kind
    height = layout.height
    width = layout.width
    basis = layout.basis
    grid = layout.grid
    face_size = layout.face_size
    for n in prange(points.shape[0]):
        x, y, z, ok = texel_direction(kind, points[n, 0], points[n, 1], height, width, basis,
                                      grid, face_size)
        dirs[n, 0] = x
        dirs[n, 1] = y
        dirs[n, 2] = z
        valid[n] = ok

"""Billboards: textured rectangles that turn about their own axis to face the viewer.

A billboard stands on ``position`` and rises ``height`` along ``axis`` (a
tree's trunk). It turns only about that axis: its face normal is the
direction to the eye with the axis component removed, so it stays upright
when seen from above (and is seen edge-on from straight above). The
texture's alpha cuts the shape out (texels with alpha below
:data:`ALPHA_CUTOFF` are holes).

Billboards are few, so each sample's ray is intersected with each of them
analytically (no raster pass); the texture coordinates' derivatives come
from the neighbouring samples' rays, as for meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import RenderError

__all__ = ["Billboard", "ALPHA_CUTOFF", "billboard_frame", "intersect_billboard"]

F64 = NDArray[np.float64]

ALPHA_CUTOFF = 0.5
"""Texels with less alpha than this are cut out."""


@dataclass(frozen=True)
class Billboard:
    """A camera-facing textured rectangle.

    Attributes
    ----------
    image : str
        Its texture (colour, with alpha for the cut-out).
    position : (3,) float
        The middle of its bottom edge, world coordinates.
    height : float
        World units along ``axis``.
    axis : (3,) float
        The axis it turns about (default +Y).
    width : float or None
        World units across; None keeps the image's aspect ratio.
    """

    image: str
    position: tuple[float, float, float]
    height: float
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    width: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(float(self.height)) and self.height > 0):
            raise RenderError(f"billboard {self.image}: `height` must be a positive number; "
                              f"got {self.height!r}")
        if self.width is not None and not (math.isfinite(float(self.width)) and self.width > 0):
            raise RenderError(f"billboard {self.image}: `width` must be a positive number; "
                              f"got {self.width!r}")
        axis = np.asarray(self.axis, np.float64)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 0:
            raise RenderError(f"billboard {self.image}: `axis` must be a non-zero X,Y,Z; "
                              f"got {self.axis!r}")
        position = np.asarray(self.position, np.float64)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise RenderError(f"billboard {self.image}: `position` must be X,Y,Z; "
                              f"got {self.position!r}")


def billboard_frame(board: Billboard, eye: F64, aspect: float, fallback: F64
                    ) -> tuple[F64, F64, F64, F64]:
    """Where a billboard stands when seen from ``eye``.

    Parameters
    ----------
    board : Billboard
    eye : (3,) float64
        The viewpoint.
    aspect : float
        The image's width / height (used when ``board.width`` is None).
    fallback : (3,) float64
        A direction to face when the eye lies on the axis (the camera's
        backward direction).

    Returns
    -------
    origin : (3,) float64
        The bottom-left corner.
    across : (3,) float64
        From the bottom-left to the bottom-right corner (texture u).
    along : (3,) float64
        From the bottom-left to the top-left corner (texture v).
    normal : (3,) float64
        Unit face normal, towards the eye.
    """
    axis = np.asarray(board.axis, np.float64)
    axis = axis / np.linalg.norm(axis)
    position = np.asarray(board.position, np.float64)
    normal = None
    for towards in (np.asarray(eye, np.float64) - position, np.asarray(fallback, np.float64),
                    np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        flat = towards - axis * float(towards @ axis)
        length = float(np.linalg.norm(flat))
        if length > 1e-9 * max(1.0, float(np.linalg.norm(towards))):
            normal = flat / length
            break
    assert normal is not None                  # two of the candidates are orthogonal
    right = np.cross(axis, normal)             # the viewer's right: forward x up
    width = board.width if board.width is not None else board.height * aspect
    origin = position - 0.5 * width * right
    return origin, width * right, board.height * axis, normal


def intersect_billboard(origin: F64, across: F64, along: F64, normal: F64, origins: F64,
                        directions: F64) -> tuple[F64, F64]:
    """Ray parameters and texture coordinates where rays meet a billboard's plane.

    Parameters
    ----------
    origin, across, along, normal : (3,) float64
        From :func:`billboard_frame`.
    origins, directions : (N, 3) float64
        Rays (unit directions).

    Returns
    -------
    t : (N,) float64
        Distance along the ray; inf where the ray misses the rectangle or
        runs parallel to it, or the rectangle is behind.
    uv : (N, 2) float64
        Texture coordinates (u along ``across``, v along ``along``), also
        outside the rectangle (for derivatives).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((origin - origins) @ normal) / (directions @ normal)
    hit = origins + t[:, None] * directions - origin
    uv = np.stack([hit @ across / float(across @ across), hit @ along / float(along @ along)], axis=1)
    inside = (t > 0) & np.all((uv >= 0.0) & (uv <= 1.0), axis=1) & np.isfinite(t)
    return np.where(inside, t, np.inf), uv

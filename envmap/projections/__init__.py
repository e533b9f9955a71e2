"""Projections: small objects mapping directions <-> image points.

``get_projection(name, preset)`` returns the object for any layout name:
``latlong``, ``mirrorball``, ``angular``, ``faces``, ``hcross``, ``vcross``,
``hstrip``, ``vstrip``, ``grid2x3`` or ``grid3x2``.
"""

from __future__ import annotations

from .base import Projection
from .cube import CubeLayout, cube_texel_solid_angles
from .disk import Angular, MirrorBall
from .latlong import LatLong
from .registry import CUBE_LAYOUTS, LAYOUT_NAMES, LAYOUTS, Layout, LayoutName, get_layout

__all__ = [
    "Projection",
    "LatLong",
    "MirrorBall",
    "Angular",
    "CubeLayout",
    "LAYOUT_NAMES",
    "LAYOUTS",
    "CUBE_LAYOUTS",
    "Layout",
    "LayoutName",
    "get_layout",
    "get_projection",
    "cube_texel_solid_angles",
]

_SPHERICAL: dict[str, type[Projection]] = {
    "latlong": LatLong, "mirrorball": MirrorBall, "angular": Angular}
"""The projection class of each spherical projection kind of the layout registry."""


def get_projection(name: str, preset: str = "openexr") -> Projection:
    """The projection object of a layout name.

    Raises
    ------
    LayoutError
        For an unknown name; the message lists the known ones.
    """
    layout = get_layout(name)
    if layout.is_cube:
        return CubeLayout(name, preset)
    return _SPHERICAL[layout.projection]()

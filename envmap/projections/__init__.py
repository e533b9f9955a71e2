"""Projections: small objects mapping directions <-> image points.

``get_projection(name, preset)`` returns the object for any layout name:
``latlong``, ``mirrorball``, ``angular``, ``faces``, ``hcross``, ``vcross``,
``hstrip`` or ``vstrip``.
"""

from __future__ import annotations

from ..errors import LayoutError
from .base import Projection
from .cube import CubeLayout, cube_texel_solid_angles
from .disk import Angular, MirrorBall
from .latlong import LatLong
from .layouts import CUBE_LAYOUTS

__all__ = [
    "Projection",
    "LatLong",
    "MirrorBall",
    "Angular",
    "CubeLayout",
    "LAYOUT_NAMES",
    "get_projection",
    "cube_texel_solid_angles",
]

LAYOUT_NAMES: tuple[str, ...] = ("latlong", "mirrorball", "angular") + CUBE_LAYOUTS
"""Every layout name envmap reads and writes."""

_SPHERICAL = {"latlong": LatLong, "mirrorball": MirrorBall, "angular": Angular}


def get_projection(name: str, preset: str = "openexr") -> Projection:
    """The projection object of a layout name.

    Raises
    ------
    LayoutError
        For an unknown name; the message lists the known ones.
    """
    if name in _SPHERICAL:
        return _SPHERICAL[name]()
    if name in CUBE_LAYOUTS:
        return CubeLayout(name, preset)
    raise LayoutError(f"unknown layout {name!r}; expected one of {', '.join(LAYOUT_NAMES)}")

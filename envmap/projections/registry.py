"""The layout registry: every layout envmap reads and writes, as one table.

A layout is a name for one way of laying the sphere of directions out in an
image.  Everything else that needs to know about layouts (the projection
objects, layout detection from an aspect ratio, the default output size, the
CLI's choices and help, the recipes, the docs) reads this table.  Adding a
layout is one entry here plus its projection class.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, TypeVar

from ..errors import LayoutError

__all__ = ["Layout", "LAYOUTS", "LAYOUT_NAMES", "CUBE_LAYOUTS", "LayoutName", "ProjectionKind",
           "get_layout", "registry_entry", "layout_for_aspect", "layout_help"]

T = TypeVar("T")

LayoutName = Literal["latlong", "mirrorball", "angular", "faces", "hcross", "vcross", "hstrip",
                     "vstrip", "grid2x3", "grid3x2"]
"""Type of a layout name (the keys of :data:`LAYOUTS`)."""

ProjectionKind = Literal["latlong", "mirrorball", "angular", "cube"]
"""The projection a layout uses: one of the three spherical ones, or a cube."""


@dataclass(frozen=True)
class Layout:
    """One layout.

    Attributes
    ----------
    name : str
        The layout's name, as users type it.
    projection : {"latlong", "mirrorball", "angular", "cube"}
        The projection it uses.
    aspect : (int, int) or None
        Width : height that identifies the layout in a file without other
        hints; None where the aspect is shared (square images) or not one
        image (``faces``).
    grid : (int, int) or None
        (rows, columns) of face-sized cells of a cube layout; None otherwise.
    width_per_size : float
        Lat-long width equivalent to one unit of ``size``: a ``size`` of N
        keeps the resolution of a lat-long N x width_per_size wide.
    size_means : str
        What ``size`` is for this layout, in words.
    description : str
        One line for help texts and docs.
    """

    name: str
    projection: ProjectionKind
    aspect: tuple[int, int] | None
    grid: tuple[int, int] | None
    width_per_size: float
    size_means: str
    description: str

    def equivalent_width(self, size: int) -> float:
        """The width of the lat-long whose texels are the size of this layout's at ``size``."""
        return size * self.width_per_size

    @property
    def is_cube(self) -> bool:
        """True for the layouts made of six cube faces."""
        return self.projection == "cube"


LAYOUTS: dict[str, Layout] = {
    layout.name: layout
    for layout in (
        Layout("latlong", "latlong", (2, 1), None, 1.0, "the width (height = size / 2)",
               "equirectangular, 2:1; the centre column is +Z"),
        Layout("mirrorball", "mirrorball", None, None, 2.0, "the image edge",
               "orthographic view of a mirror sphere from +Z, square"),
        Layout("angular", "angular", None, None, 1.0, "the image edge",
               "angular light probe, radius proportional to angle from +Z, square"),
        Layout("faces", "cube", None, (6, 1), 4.0, "the face edge",
               "six square face files (a {face} pattern), or a (6, N, N, C) array"),
        Layout("hcross", "cube", (4, 3), (3, 4), 4.0, "the face edge",
               "horizontal cross, 4:3"),
        Layout("vcross", "cube", (3, 4), (4, 3), 4.0, "the face edge",
               "vertical cross, 3:4, the back face turned 180 degrees"),
        Layout("hstrip", "cube", (6, 1), (1, 6), 4.0, "the face edge",
               "the six faces side by side, 6:1"),
        Layout("vstrip", "cube", (1, 6), (6, 1), 4.0, "the face edge",
               "the six faces stacked, 1:6 (OpenEXR's cube with the openexr preset)"),
        Layout("grid2x3", "cube", (2, 3), (3, 2), 4.0, "the face edge",
               "the six faces in 2 columns and 3 rows, read row by row, 2:3 (Godot's 2x3)"),
        Layout("grid3x2", "cube", (3, 2), (2, 3), 4.0, "the face edge",
               "the six faces in 3 columns and 2 rows, read row by row, 3:2 (Godot's 3x2)"),
    )
}
"""Every layout, by name, in the order they are listed to users."""

LAYOUT_NAMES: tuple[str, ...] = tuple(LAYOUTS)
"""Every layout name envmap reads and writes."""

CUBE_LAYOUTS: tuple[str, ...] = tuple(name for name, layout in LAYOUTS.items() if layout.is_cube)
"""Names of the layouts made of cube faces."""


def registry_entry(table: Mapping[str, T], name: str, what: str,
                   error: type[Exception] = LayoutError, also: str = "") -> T:
    """The entry of ``table`` called ``name``, or ``error`` listing the known names.

    The one look-up of every registry (layouts, presets, quality levels...).
    """
    try:
        return table[name]
    except (KeyError, TypeError):
        raise error(f"unknown {what} {name!r}; expected one of {', '.join(table)}{also}"
                    ) from None


def get_layout(name: str) -> Layout:
    """The registry entry of a layout name.

    Raises
    ------
    LayoutError
        For an unknown name; the message lists the known ones.
    """
    return registry_entry(LAYOUTS, name, "layout")


def layout_for_aspect(width: int, height: int) -> str | None:
    """The layout whose aspect ratio an image of width x height has, if exactly one does."""
    for layout in LAYOUTS.values():
        if layout.aspect is None:
            continue
        ratio_w, ratio_h = layout.aspect
        if width * ratio_h == height * ratio_w and width % ratio_w == 0:
            return layout.name
    return None


def aspect_summary() -> str:
    """'2:1 (latlong), 4:3 (hcross), ...', for messages."""
    return ", ".join(f"{layout.aspect[0]}:{layout.aspect[1]} ({layout.name})"
                     for layout in LAYOUTS.values() if layout.aspect is not None)


def layout_help() -> str:
    """One paragraph listing the layouts, for help texts."""
    return "; ".join(f"{layout.name}: {layout.description}" for layout in LAYOUTS.values())

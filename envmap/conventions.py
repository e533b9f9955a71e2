"""Named constants that fix envmap's conventions (see ``docs/conventions.md``).

World frame: right-handed, +Y up.  A direction is where you look from the
centre of the environment to see a colour.  Images are stored row 0 at the
top, and texel (column i, row j) of a W x H image has its centre at
``u = (i + 0.5) / W``, ``v = (j + 0.5) / H``.
"""

from __future__ import annotations

# The kernels' codes are defined, with their docstrings, in envmap.kernels.codes
# (kernels import nothing from the rest of envmap; that module imports no numba).
from .kernels.codes import ANGULAR, BICUBIC, BILINEAR, CUBE, LATLONG, MIRRORBALL, NEAREST

__all__ = [
    "AXES",
    "AXIS_NAMES",
    "FACE_NAMES",
    "FACE_TOKEN",
    "LAYOUT_ATTRIBUTE",
    "PRESET_ATTRIBUTE",
    "LATLONG",
    "MIRRORBALL",
    "ANGULAR",
    "CUBE",
    "PROJECTION_CODES",
    "NEAREST",
    "BILINEAR",
    "BICUBIC",
    "FILTER_CODES",
]

AXES: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0),
    (-1.0, 0.0, 0.0),
    (0.0, 1.0, 0.0),
    (0.0, -1.0, 0.0),
    (0.0, 0.0, 1.0),
    (0.0, 0.0, -1.0),
)
"""The six cube axes in face order +X -X +Y -Y +Z -Z (index = axis code)."""

AXIS_NAMES: tuple[str, ...] = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
"""Human names of the axis codes 0..5."""

FACE_NAMES: tuple[str, ...] = ("px", "nx", "py", "ny", "pz", "nz")
"""Default file-name tokens of the six faces, in face order."""

FACE_TOKEN = "{face}"
"""The token a ``faces`` file-name pattern must contain."""

LAYOUT_ATTRIBUTE = "envmap:layout"
"""Metadata key under which envmap records the layout of files it writes."""
PRESET_ATTRIBUTE = "envmap:preset"
"""Metadata key under which envmap records the face preset of files it writes."""

# Projection codes shared by the Python objects and the numba kernels: LATLONG,
# MIRRORBALL, ANGULAR, CUBE (imported above from envmap.kernels.codes).

PROJECTION_CODES: dict[str, int] = {
    "latlong": LATLONG,
    "mirrorball": MIRRORBALL,
    "angular": ANGULAR,
}
"""Kernel code of each projection that is not a cube layout."""

# Filter codes: NEAREST, BILINEAR, BICUBIC (imported above).
FILTER_CODES: dict[str, int] = {"nearest": NEAREST, "bilinear": BILINEAR, "bicubic": BICUBIC}
"""Kernel code of each filter name."""

"""The integer codes the kernels dispatch on, by name.

Plain module-level ints: numba reads them as compile-time constants, so
``kind == CUBE`` compiles to the same comparison as ``kind == 3``.  The rest
of envmap takes them from here (``envmap.conventions`` re-exports them):
``envmap.kernels`` imports nothing from envmap outside itself.
"""

from __future__ import annotations

__all__ = [
    "LATLONG",
    "MIRRORBALL",
    "ANGULAR",
    "CUBE",
    "NEAREST",
    "BILINEAR",
    "BICUBIC",
    "POSITIVE_X",
    "NEGATIVE_X",
    "POSITIVE_Y",
    "NEGATIVE_Y",
    "POSITIVE_Z",
    "NEGATIVE_Z",
    "NO_CELL",
    "NO_CHANNEL",
]

# --- projections ---------------------------------------------------------------

LATLONG = 0
"""Kernel code of the lat-long (equirectangular) projection."""
MIRRORBALL = 1
"""Kernel code of the mirror-ball projection."""
ANGULAR = 2
"""Kernel code of the angular (light probe) projection."""
CUBE = 3
"""Kernel code of every cube layout (a table of face cells)."""

# --- filters -------------------------------------------------------------------

NEAREST = 0
"""Kernel code of nearest-texel sampling."""
BILINEAR = 1
"""Kernel code of bilinear sampling."""
BICUBIC = 2
"""Kernel code of Catmull-Rom bicubic sampling, clamped to the nearest taps' range."""

# --- cube axes -----------------------------------------------------------------

POSITIVE_X = 0
"""Axis code of +X (the axis codes index ``envmap.conventions.AXES``)."""
NEGATIVE_X = 1
"""Axis code of -X."""
POSITIVE_Y = 2
"""Axis code of +Y."""
NEGATIVE_Y = 3
"""Axis code of -Y."""
POSITIVE_Z = 4
"""Axis code of +Z."""
NEGATIVE_Z = 5
"""Axis code of -Z."""

# --- absent things ---------------------------------------------------------------

NO_CELL = -1
"""Cell index of an empty grid position of a cross, and of points not on a cube."""
NO_CHANNEL = -1
"""Channel index meaning "none" (an image without alpha)."""

"""Cube-face conventions ("presets") as data.

A preset says how a program orients and names the six faces of a cube map.
It is a table, in the program's own frame, of each face's axis F, image right
R and image up U, plus the matrix that takes the program's frame to envmap's
(right-handed, +Y up; docs/conventions.md §1).  A new preset is one more entry in
:data:`PRESETS`.

Presets only concern cube faces: a lat-long, mirror ball or angular map is the
same image in every one of these programs, and every cross is fixed by
seamlessness and by its front face showing the lat-long centre.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..conventions import AXES, FACE_NAMES
from ..errors import LayoutError

__all__ = ["Preset", "PRESETS", "get_preset"]

_AXIS = {"+x": 0, "-x": 1, "+y": 2, "-y": 3, "+z": 4, "-z": 5}


@dataclass(frozen=True)
class Preset:
    """One program's cube-face convention.

    Attributes
    ----------
    name : str
        Name used by the CLI (``--preset``) and the API.
    description : str
        One line for help texts.
    faces : tuple of 6 (F, R, U) tuples of str
        For the faces in storage order, their axis, image right and image up,
        written as ``"+x"``... in the program's own frame.
    to_envmap : (3, 3) tuple
        Matrix taking a direction in the program's frame to envmap's frame.
    face_names : tuple of 6 str
        File-name tokens of the faces, in storage order.
    """

    name: str
    description: str
    faces: tuple[tuple[str, str, str], ...]
    to_envmap: tuple[tuple[float, float, float], ...] = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    face_names: tuple[str, ...] = FACE_NAMES

    def face_axes(self) -> np.ndarray:
        """(6, 3) int64 axis codes of F, R and U of each stored face, in envmap's frame."""
        matrix = np.asarray(self.to_envmap, dtype=np.float64)
        table = np.empty((6, 3), dtype=np.int64)
        axes = np.asarray(AXES)
        for face, vectors in enumerate(self.faces):
            for slot, name in enumerate(vectors):
                world = matrix @ axes[_AXIS[name]]
                table[face, slot] = int(np.flatnonzero((axes == world).all(axis=1))[0])
        return table


PresetName = Literal["openexr", "gl"]
"""Type of a preset name (the keys of :data:`PRESETS`)."""

PRESETS: dict[str, Preset] = {
    preset.name: preset
    for preset in (
        Preset(
            name="openexr",
            description="OpenEXR's cube (ImfEnvmap): upright, non-mirrored views from inside",
            faces=(
                ("+x", "+z", "+y"),
                ("-x", "-z", "+y"),
                ("+y", "+x", "+z"),
                ("-y", "+x", "-z"),
                ("+z", "-x", "+y"),
                ("-z", "+x", "+y"),
            ),
        ),
        Preset(
            name="gl",
            description="OpenGL / Direct3D / Vulkan / KTX / DDS cube maps (left-handed labels)",
            # The GL table (sc, tc) with s right and t down, so up = -tc.
            faces=(
                ("+x", "-z", "+y"),
                ("-x", "+z", "+y"),
                ("+y", "+x", "-z"),
                ("-y", "+x", "+z"),
                ("+z", "+x", "+y"),
                ("-z", "-x", "+y"),
            ),
            # A GL face labelled L holds envmap's directions M d_gl, M = diag(-1, 1, 1).
            to_envmap=((-1, 0, 0), (0, 1, 0), (0, 0, 1)),
        ),
    )
}
"""Every known preset, by name."""


def get_preset(name: str) -> Preset:
    """The preset called ``name``; raises :class:`LayoutError` listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise LayoutError(
            f"unknown preset {name!r}; expected one of {', '.join(sorted(PRESETS))}"
        ) from None

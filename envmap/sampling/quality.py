"""The sampling vocabulary as registries: quality levels, filters and NaN policies.

``convert``, recipes, the CLI's choices and help texts, and the docs all read
these tables; a new level, filter or policy is one entry.  The measurements
behind the levels are in docs/accuracy.md.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

from ..conventions import BICUBIC, BILINEAR, NEAREST
from ..errors import ArgumentError
from ..projections.registry import registry_entry

__all__ = ["QualityLevel", "QUALITY_LEVELS", "QualityName", "Filter", "FILTERS", "FilterName",
           "NanPolicy", "NAN_POLICIES", "NanPolicyName", "ADAPTIVE_DEFAULT", "get_quality",
           "choice_help"]

QualityName = Literal["fast", "balanced", "best"]
"""Type of a quality level's name (the keys of :data:`QUALITY_LEVELS`)."""
FilterName = Literal["nearest", "bilinear", "bicubic"]
"""Type of a filter's name (the keys of :data:`FILTERS`)."""
NanPolicyName = Literal["error", "zero", "keep"]
"""Type of a NaN policy's name (the keys of :data:`NAN_POLICIES`)."""

ADAPTIVE_DEFAULT: tuple[float, int, int] = (2.0, 2, 8)
"""(density, fewest, most) of ``supersample="adaptive"`` when a level names none."""


@dataclass(frozen=True)
class Filter:
    """One reconstruction filter.

    Attributes
    ----------
    name : str
        As users type it.
    code : int
        The kernels' code for it (``envmap.conventions``).
    description : str
        One line for help texts.
    """

    name: str
    code: int
    description: str


FILTERS: dict[str, Filter] = {
    f.name: f for f in (
        Filter("nearest", NEAREST, "the nearest texel"),
        Filter("bilinear", BILINEAR, "four taps, seamless across seams, poles and cube edges"),
        Filter("bicubic", BICUBIC, "Catmull-Rom, clamped to the nearest taps' range (never rings)"),
    )
}
"""Every filter, by name."""


@dataclass(frozen=True)
class NanPolicy:
    """What a conversion does with NaN and Inf input values.

    Attributes
    ----------
    name : str
        As users type it.
    description : str
        One line for help texts.
    """

    name: str
    description: str


NAN_POLICIES: dict[str, NanPolicy] = {
    p.name: p for p in (
        NanPolicy("error", "refuse the input, saying how many there are and where the first is"),
        NanPolicy("zero", "read them as 0"),
        NanPolicy("keep", "let them spread into the texels that read them"),
    )
}
"""Every NaN policy, by name; the first is the default."""


@dataclass(frozen=True)
class QualityLevel:
    """What one ``quality`` means: a filter, a sample count and their weights.

    Attributes
    ----------
    name : str
        As users type it.
    filter : str
        The filter (a key of :data:`FILTERS`).
    supersample : int or "adaptive"
        Samples per output texel and axis; ``"adaptive"`` picks them per
        texel from the source texels under it.
    adaptive : (float, int, int)
        For ``"adaptive"``: (samples per source texel and axis, fewest, most
        per axis).
    prefilter : bool
        Read minified samples from a solid-angle-weighted mip pyramid.
    lod_bias : float
        Added to the mip level of every sample.
    weights : {"equal", "solid_angle"}
        How samples and bilinear taps are weighted.
    description : str
        One line for help texts and docs.
    """

    name: str
    filter: str
    supersample: int | Literal["adaptive"]
    adaptive: tuple[float, int, int]
    prefilter: bool
    lod_bias: float
    weights: Literal["equal", "solid_angle"]
    description: str

    @property
    def solid_angle_weights(self) -> bool:
        """True when samples and taps are weighted by solid angle."""
        return self.weights == "solid_angle"

    def __getitem__(self, key: str) -> object:
        """``level["filter"]``: the mapping spelling of releases before 0.2 (deprecated)."""
        warnings.warn("QUALITY_LEVELS entries are QualityLevel objects; read attributes "
                      f"(level.{key}) instead of keys", DeprecationWarning, stacklevel=2)
        return getattr(self, key)


QUALITY_LEVELS: dict[str, QualityLevel] = {
    level.name: level for level in (
        QualityLevel("fast", "bilinear", 1, ADAPTIVE_DEFAULT, False, 0.0, "equal",
                     "one bilinear tap per output texel: previews, magnification"),
        QualityLevel("balanced", "bilinear", "adaptive", (1.5, 2, 4), True, 0.0, "solid_angle",
                     "about 1.5 samples per source texel and axis (2x2 to 4x4), mip levels "
                     "beyond, weighted by solid angle: the default"),
        QualityLevel("best", "bilinear", "adaptive", (2.0, 4, 8), True, 0.0, "solid_angle",
                     "about 2 samples per source texel and axis (4x4 to 8x8), mip levels "
                     "beyond, weighted by solid angle: final assets"),
    )
}
"""What each ``quality`` means, by name.

``fast`` takes one bilinear tap per texel and aliases when the output is
smaller.  ``balanced`` (the default) and ``best`` integrate each output
texel's footprint with stratified bilinear samples, read minified samples from
solid-angle-weighted mip levels, and weigh each sample by the output's solid
angle and each bilinear tap by tent x the square root of its own solid angle
over the sample's, which keeps energy and stops round trips from walking.
From 16x minification on, both instead split each source texel's solid angle
among the output texels it overlaps (``envmap.sampling.flux``): a box filter
that keeps every texel's flux.
``filter=`` and ``supersample=`` override a level's choice.  Between cube
layouts of one face size, without a rotation, every level and filter copies
texels (layouts are rearrangements), unless ``supersample=`` asks for samples.
What each level costs and how accurate it is: docs/accuracy.md.
"""


def get_quality(name: str) -> QualityLevel:
    """The registry entry of a quality level.

    Raises
    ------
    ArgumentError
        For an unknown name; the message lists the known ones.
    """
    return registry_entry(QUALITY_LEVELS, name, "quality", ArgumentError)


def choice_help(registry: dict[str, Filter] | dict[str, NanPolicy] | dict[str, QualityLevel]
                ) -> str:
    """'name: description; ...' of a registry, for help texts."""
    return "; ".join(f"{name}: {entry.description}" for name, entry in registry.items())

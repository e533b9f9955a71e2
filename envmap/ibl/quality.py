"""What each ``quality`` means for image-based lighting: one table.

The names are those of :data:`envmap.QUALITY_LEVELS` with the same meaning
(``fast`` for previews, ``balanced`` the default, ``best`` for final assets;
the error of each is measured by ``benchmarks/ibl.py``), plus ``exact``: the
float64 brute-force sums over every source texel that the others are scored
against (small sizes only).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ArgumentError

__all__ = ["IblQuality", "IBL_QUALITY", "get_ibl_quality"]


@dataclass(frozen=True)
class IblQuality:
    """One quality level of the IBL outputs.

    Attributes
    ----------
    name : str
    convert : str
        The conversion quality of the source cube (a power-of-two cube at about
        the input's resolution, whose mips are level 0 and the sampled source).
    samples : int
        GGX samples per texel of every blurred specular level (0: brute force).
    irradiance_face : int
        Face edge of the prefiltered cube the irradiance is summed over
        (0: every source texel).
    sum_pairs : float
        A blurred level is summed exactly over a mip of the source (instead
        of sampled) when (output texels) x (mip texels) is at most this, or
        when the sums cost less time than the samples would.
    lod_bias : float
        Added to each sample's mip level: 0.5 log2 K of Krivanek & Colbert's
        footprint factor K (Filament and Babylon use K = 4, bias 1; measured
        here against the exact mode with each sample read at the nearest
        level, K = 1/4 gives the least error from 64 to 512 samples: a
        larger K blurs the lobe, a smaller one brings back noise).
    description : str
    core_texels : float
        A summed level is summed over the smallest mip whose texels are at
        most 1/core_texels of the lobe's core (2 alpha radians).  Measured
        against the exact mode at level 2 of a 256 chain (alpha 0.05): 2
        (32^2 faces) 0.12-0.24 % RMS, 4 (64^2 faces, a quarter of the
        time) 0.04-0.07 %.
    """

    name: str
    convert: str
    samples: int
    irradiance_face: int
    sum_pairs: float
    lod_bias: float
    description: str
    core_texels: float = 4.0


IBL_QUALITY: dict[str, IblQuality] = {
    level.name: level for level in (
        IblQuality("fast", "fast", 64, 16, 1e7, 0.0,
                   "64 GGX samples a texel, irradiance from a 16x16-face cube: previews", 2.0),
        IblQuality("balanced", "fast", 128, 32, 1e9, -1.0,
                   "128 GGX samples a texel, irradiance from a 32x32-face cube: the default",
                   2.0),
        IblQuality("best", "balanced", 512, 64, 1e9, -1.0,
                   "512 GGX samples a texel, irradiance from a 64x64-face cube: final assets"),
        IblQuality("exact", "best", 0, 0, 0.0, 0.0,
                   "float64 sums over every source texel (small sizes only): the reference"),
    )
}
"""Every IBL quality level, by name (``balanced`` is the default)."""


def get_ibl_quality(name: str) -> IblQuality:
    """The table entry of a quality level.

    Raises
    ------
    ArgumentError
        For an unknown name; the message lists the known ones.
    """
    if name not in IBL_QUALITY:
        raise ArgumentError(f"unknown quality {name!r}; expected one of {', '.join(IBL_QUALITY)}")
    return IBL_QUALITY[name]

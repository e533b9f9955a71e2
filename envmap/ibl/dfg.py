"""The split sum's DFG table: the scale and bias of F0, by n.v and roughness.

For n.v = cos_v and perceptual roughness rho (alpha = rho^2), with GGX D,
Smith's height-correlated visibility V (Heitz 2014; Filament's
``V_SmithGGXCorrelated``) and Schlick's Fresnel F = F0 + (1 - F0) Fc,
Fc = (1 - v.h)^5, the specular integral ``int D V F n.l dl`` is
``F0 scale + bias`` with ``scale = int D V (1 - Fc) n.l dl`` and
``bias = int D V Fc n.l dl``.  The multiple-scattering variant stores
(bias, scale + bias), which energy compensation reads
(``1 + F0 (1 / (scale + bias) - 1)``).

Integrated by sampling GGX's visible normals (Heitz 2018), whose weights
stay below 1 even at grazing n.v, over a Hammersley set of
:data:`DFG_SAMPLES` points, in float64; stored as float32.
"""

from __future__ import annotations

import numpy as np

from ._sequence import hammersley
from ._source import check_size

__all__ = ["dfg_table", "disk_points", "DFG_SAMPLES"]

DFG_SAMPLES = 4096
"""Hammersley points per table entry."""

NS_PER_DFG_SAMPLE = 25.0
"""Serial cost of one sample of :func:`envmap.kernels.ibl.dfg_integrate`."""


def disk_points(count: int) -> np.ndarray:
    """(count, 2) float64: the Hammersley set mapped to the unit disk, sqrt(u1) (cos, sin)(2 pi u2)."""
    points = hammersley(count)
    radius = np.sqrt(points[:, 0])
    phi = 2.0 * np.pi * points[:, 1]
    return np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)


def dfg_table(size: int = 128, multiscatter: bool = False, *, samples: int = DFG_SAMPLES
              ) -> np.ndarray:
    """The DFG table on texel centres.

    Parameters
    ----------
    size : int
        Entries per axis.
    multiscatter : bool
        Store (bias, scale + bias) instead of (scale, bias).
    samples : int
        Hammersley points per entry.

    Returns
    -------
    (size, size, 2) float32
        Row j is roughness (j + 0.5) / size, column i is n.v = (i + 0.5) / size.
    """
    from ..kernels.ibl import dfg_integrate
    from ..kernels.jit import threads_for

    size = check_size("size", size)
    samples = check_size("samples", samples)
    centres = (np.arange(size, dtype=np.float64) + 0.5) / size
    out = np.zeros((size, size, 2), dtype=np.float64)
    with threads_for(size * size * samples * NS_PER_DFG_SAMPLE):
        dfg_integrate(centres, centres ** 2, disk_points(samples), bool(multiscatter), out)
    return out.astype(np.float32)

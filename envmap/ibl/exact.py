"""The exact reference mode (``quality="exact"``): float64 sums over every source texel.

For each output direction r and every texel j of the map as given (its own
layout and size, exact solid angles Omega_j, value L_j at its centre l_j):

* irradiance, ``E(n)/pi = (1/pi) sum_j L_j max(0, n.l_j) Omega_j``;
* specular, ``LD(r) = sum_j L_j D(h_j) max(0, r.l_j) Omega_j / sum_j D(h_j)
  max(0, r.l_j) Omega_j`` with h_j = normalize(r + l_j), D the GGX
  distribution of alpha = rho^2 (r.h_j = sqrt((1 + r.l_j) / 2)).

The cost is (output texels) x (source texels); :data:`EXACT_MAX_PAIRS` bounds it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ArgumentError
from ._source import cube_directions, texels

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = ["EXACT_MAX_PAIRS", "check_exact", "exact_sums", "exact_irradiance", "exact_specular"]

EXACT_MAX_PAIRS = 2.0e10
"""Most (output texel, source texel) pairs the exact mode takes (about a minute here)."""

NS_PER_PAIR = 4.0
"""Serial cost of one pair of :func:`envmap.kernels.ibl.lobe_sums` (measured 3-5 ns)."""


def check_exact(outputs: int, env: EnvironmentMap) -> None:
    """Refuse, before any work, exact sums for ``outputs`` texels beyond :data:`EXACT_MAX_PAIRS`."""
    sources = int(np.count_nonzero(env.solid_angles() > 0))
    pairs = float(outputs) * sources
    if pairs > EXACT_MAX_PAIRS:
        raise ArgumentError(
            f"quality 'exact' sums every source texel for every output texel: "
            f"{outputs} x {sources} = {pairs:.3g} pairs, more than its limit "
            f"{EXACT_MAX_PAIRS:.3g}; use a smaller size or input, or quality 'best'")


def exact_sums(out_dirs: np.ndarray, env: EnvironmentMap, lobe: str, roughness: float = 1.0
               ) -> np.ndarray:
    """The exact lobe sums at arbitrary directions.

    Parameters
    ----------
    out_dirs : (N, 3) array_like
        Unit directions.
    env : EnvironmentMap
        The source, any layout.
    lobe : {"cosine", "ggx", "power"}
    roughness : float
        Perceptual roughness of the GGX lobe (> 0), or the exponent p of the
        ``power`` lobe max(0, r.l)^p (normalised), as Phong-type prefilters use.

    Returns
    -------
    (N, C) float64
    """
    from ..kernels.ibl import COSINE_LOBE, GGX_LOBE, POWER_LOBE, lobe_sums
    from ..kernels.jit import threads_for

    dirs = np.ascontiguousarray(np.asarray(out_dirs, dtype=np.float64).reshape(-1, 3))
    check_exact(dirs.shape[0], env)
    src_dirs, values, omega = texels(env)
    pairs = float(dirs.shape[0]) * src_dirs.shape[0]
    if lobe == "ggx" and not roughness > 0:
        raise ArgumentError(f"the exact GGX lobe needs a roughness above 0; got {roughness}")
    out = np.zeros((dirs.shape[0], values.shape[1]), dtype=np.float64)
    codes = {"cosine": COSINE_LOBE, "ggx": GGX_LOBE, "power": POWER_LOBE}
    if lobe not in codes:
        raise ArgumentError(f"unknown lobe {lobe!r}; expected one of {', '.join(codes)}")
    alpha = float(roughness) if lobe == "power" else float(roughness) ** 2
    with threads_for(pairs * NS_PER_PAIR):
        lobe_sums(dirs, src_dirs, values, omega, alpha, codes[lobe], out)
    return out


def exact_irradiance(env: EnvironmentMap, size: int, preset: str) -> np.ndarray:
    """(6, size, size, C) float64 exact E/pi at the texel centres of ``faces`` in a preset."""
    out = exact_sums(cube_directions(size, preset), env, "cosine")
    return out.reshape(6, size, size, -1)


def exact_specular(env: EnvironmentMap, size: int, roughness: float, preset: str) -> np.ndarray:
    """(6, size, size, C) float64 exact LD at the texel centres of ``faces`` in a preset."""
    out = exact_sums(cube_directions(size, preset), env, "ggx", roughness)
    return out.reshape(6, size, size, -1)

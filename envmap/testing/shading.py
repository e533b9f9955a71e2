"""Brute-force float64 references for shading under a lat-long map (from docs/ibl.md's definitions).

Every texel of the map is a point light of its radiance times its solid
angle; nothing here calls envmap's IBL, sampling or projection code. Used
by the look-development benchmark to score rendered spheres.

* :func:`exact_irradiance` -- ``E(n)/pi = (1/pi) sum L(l) max(0, n.l) dOmega``;
* :func:`exact_prefiltered` -- the split-sum lobe with n = v = r,
  ``sum L D(h) max(0, r.l) dOmega / sum D(h) max(0, r.l) dOmega``;
* :func:`exact_dfg` -- Smith height-correlated GGX scale and bias of F0;
* :func:`tone` -- the ``x / (1 + x)`` curve the scores are taken after.
"""

from __future__ import annotations

import math

import numpy as np

from .reference import latlong_direction

__all__ = ["latlong_texels", "exact_irradiance", "exact_prefiltered", "exact_dfg", "tone", "psnr"]

CHUNK = 64
"""Output directions summed against the whole map at a time."""


def latlong_texels(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Texel-centre directions (T, 3) and radiance x solid angle (T, C) of a lat-long image.

    The solid angle of row j of H is ``(2 pi / W) (cos theta_top - cos theta_bottom)``
    with theta the polar angle from +Y.
    """
    height, width = image.shape[:2]
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    dirs = latlong_direction(uu, vv).reshape(-1, 3)
    edges = np.cos(np.pi * np.arange(height + 1) / height)
    omega = (2.0 * np.pi / width) * (edges[:-1] - edges[1:])                 # (H,)
    weighted = image.astype(np.float64) * omega[:, None, None]
    return dirs, weighted.reshape(-1, image.shape[2])


def exact_irradiance(image: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """E(n)/pi at unit ``normals`` (N, 3) under a lat-long ``image`` (H, W, C): (N, C) float64."""
    dirs, weighted = latlong_texels(image)
    out = np.empty((len(normals), weighted.shape[1]))
    for start in range(0, len(normals), CHUNK):
        cos = np.maximum(normals[start:start + CHUNK] @ dirs.T, 0.0)
        out[start:start + CHUNK] = cos @ weighted / math.pi
    return out


def exact_prefiltered(image: np.ndarray, directions: np.ndarray, roughness: float) -> np.ndarray:
    """The GGX split-sum prefiltered radiance LD(r) at unit ``directions`` (N, 3): (N, C).

    ``roughness`` is perceptual (alpha = roughness^2).
    """
    dirs, weighted = latlong_texels(image)
    height, width = image.shape[:2]
    edges = np.cos(np.pi * np.arange(height + 1) / height)
    omega = np.repeat((2.0 * np.pi / width) * (edges[:-1] - edges[1:]), width)
    alpha2 = roughness ** 4
    out = np.empty((len(directions), weighted.shape[1]))
    for start in range(0, len(directions), CHUNK):
        r = directions[start:start + CHUNK]
        cos_l = r @ dirs.T                                                   # (n, T)
        # n.h for h = normalize(r + l): cos(half the angle) = sqrt((1 + r.l) / 2)
        cos_h2 = np.clip((1.0 + cos_l) / 2.0, 0.0, 1.0)
        d = alpha2 / (math.pi * ((alpha2 - 1.0) * cos_h2 + 1.0) ** 2)
        w = d * np.maximum(cos_l, 0.0)
        out[start:start + CHUNK] = (w @ weighted) / (w @ omega)[:, None]
    return out


def exact_dfg(n_dot_v: np.ndarray, roughness: np.ndarray, *, count: int = 1 << 16
              ) -> np.ndarray:
    """(scale, bias) of F0 for GGX with Smith height-correlated visibility: (N, 2) float64.

    A dense stratified quadrature over half vectors (``count`` points of the
    GGX distribution of normals, by inverting its CDF in cos(theta_h)).
    """
    n_dot_v = np.atleast_1d(np.asarray(n_dot_v, np.float64))
    roughness = np.broadcast_to(np.asarray(roughness, np.float64), n_dot_v.shape)
    side = int(math.isqrt(count))
    a = (np.arange(side) + 0.5) / side
    grid_1, grid_2 = np.meshgrid(a, a)
    u1, u2 = grid_1.ravel(), grid_2.ravel()
    out = np.empty((len(n_dot_v), 2))
    for i, (cos_v, rho) in enumerate(zip(n_dot_v, roughness)):
        alpha = max(rho * rho, 1e-4)
        alpha2 = alpha * alpha
        v = np.array([math.sqrt(max(0.0, 1.0 - cos_v * cos_v)), 0.0, cos_v])
        cos_h = np.sqrt((1.0 - u1) / (1.0 + (alpha2 - 1.0) * u1))
        sin_h = np.sqrt(1.0 - cos_h * cos_h)
        phi = 2.0 * math.pi * u2
        h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
        v_h = h @ v
        l_vec = 2.0 * v_h[:, None] * h - v
        n_l = l_vec[:, 2]
        keep = (n_l > 0.0) & (v_h > 0.0)
        n_l, v_h, cos_h = n_l[keep], v_h[keep], cos_h[keep]
        lam_v = n_l * math.sqrt(cos_v * cos_v * (1.0 - alpha2) + alpha2)
        lam_l = cos_v * np.sqrt(n_l * n_l * (1.0 - alpha2) + alpha2)
        vis = 0.5 / (lam_v + lam_l)
        # the pdf of l is D (n.h) / (4 v.h): D cancels from D V n.l / pdf
        weight = vis * n_l * 4.0 * v_h / cos_h
        fc = (1.0 - v_h) ** 5
        out[i, 0] = np.sum(weight * (1.0 - fc)) / len(u1)
        out[i, 1] = np.sum(weight * fc) / len(u1)
    return out


def tone(values: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """``x / (1 + x)`` of ``values * scale``."""
    x = np.maximum(np.asarray(values, np.float64) * scale, 0.0)
    return x / (1.0 + x)


def psnr(image: np.ndarray, reference: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB of values in [0, 1] (peak 1)."""
    mse = float(np.mean((np.asarray(image, np.float64) - np.asarray(reference, np.float64)) ** 2))
    return math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)

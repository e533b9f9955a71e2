"""Real spherical harmonics: exact projection of a map, irradiance from the coefficients,
and export in each engine's convention.

Basis (envmap's, ``condon-shortley``): the orthonormal real harmonics with
the Condon-Shortley phase, as Filament and cmft use them, evaluated at the
direction's (x, y, z) in the frame of the coefficients (envmap's, or a
preset's program frame) with z as the polar axis:
``Y_l^0 = K_l^0 P_l^0(z)``, ``Y_l^m = sqrt 2 K_l^m cos(m phi) P_l^m(z)`` and
``Y_l^-m = sqrt 2 K_l^m sin(m phi) P_l^m(z)`` (m > 0), phi = atan2(y, x),
``K_l^m = sqrt((2l + 1) (l - m)! / (4 pi (l + m)!))``, P_l^m including
(-1)^m.  Coefficient i = l (l + 1) + m; so Y_1^-1 = -sqrt(3 / 4pi) y,
Y_1^0 = sqrt(3 / 4pi) z, Y_1^1 = -sqrt(3 / 4pi) x.

Coefficients are the radiance's: ``c_lm = sum_j L_j Y_lm(l_j) Omega_j`` over
every texel with its exact solid angle (the projection is exact up to
float64 rounding and the texel-centre quadrature).  Irradiance is
``E(n)/pi = sum_lm (A_l / pi) c_lm Y_lm(n)`` with the clamped-cosine zonal
factors A_l = pi, 2pi/3, pi/4, 0, -pi/24, ...
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ArgumentError
from ._source import texels

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = ["sh_basis", "sh_coefficients", "sh_irradiance", "zonal_cosine", "SHConvention",
           "SH_CONVENTIONS", "export_sh", "coefficient_count"]

MAX_ORDER = 16
"""Highest order (band) :func:`sh_coefficients` takes."""

PROJECTION_CHUNK = 1 << 18
"""Texels projected at a time (bounds the basis array's memory)."""


def coefficient_count(order: int) -> int:
    """(order + 1)^2 coefficients up to and including band ``order``."""
    return (order + 1) ** 2


def _check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not (
            0 <= order <= MAX_ORDER):
        raise ArgumentError(f"`order` must be an integer from 0 to {MAX_ORDER}; got {order!r}")
    return int(order)


def sh_basis(order: int, dirs: np.ndarray) -> np.ndarray:
    """The real SH basis (Condon-Shortley phase, orthonormal) at unit directions.

    Parameters
    ----------
    order : int
        Highest band l.
    dirs : (..., 3) array_like
        Unit directions.

    Returns
    -------
    (..., (order + 1)^2) float64
        Index l (l + 1) + m.
    """
    order = _check_order(order)
    d = np.asarray(dirs, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    phi = np.arctan2(y, x)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    out = np.empty(d.shape[:-1] + (coefficient_count(order),), dtype=np.float64)
    # associated Legendre P_l^m(z) with the Condon-Shortley phase, by the usual recurrences
    p_mm = np.ones_like(z)
    for m in range(order + 1):
        if m > 0:
            p_mm = -(2 * m - 1) * sin_t * p_mm
        p_prev, p_cur = None, p_mm
        for ell in range(m, order + 1):
            if ell == m + 1:
                p_prev, p_cur = p_cur, (2 * m + 1) * z * p_mm
            elif ell > m + 1:
                assert p_prev is not None
                p_prev, p_cur = p_cur, ((2 * ell - 1) * z * p_cur
                                        - (ell + m - 1) * p_prev) / (ell - m)
            k = math.sqrt((2 * ell + 1) / (4 * math.pi)
                          * math.factorial(ell - m) / math.factorial(ell + m))
            if m == 0:
                out[..., ell * (ell + 1)] = k * p_cur
            else:
                out[..., ell * (ell + 1) + m] = math.sqrt(2.0) * k * np.cos(m * phi) * p_cur
                out[..., ell * (ell + 1) - m] = math.sqrt(2.0) * k * np.sin(m * phi) * p_cur
    return out


def zonal_cosine(order: int) -> np.ndarray:
    """(order + 1,) float64 A_l / pi of the clamped cosine: 1, 2/3, 1/4, 0, -1/24, ..."""
    factors = np.zeros(_check_order(order) + 1)
    for ell in range(order + 1):
        if ell == 0:
            factors[ell] = 1.0
        elif ell == 1:
            factors[ell] = 2.0 / 3.0
        elif ell % 2 == 0:
            half = ell // 2
            factors[ell] = (2.0 * (-1) ** (half - 1) / ((ell + 2) * (ell - 1))
                            * math.factorial(ell) / (2 ** ell * math.factorial(half) ** 2))
    return factors


def sh_coefficients(env: EnvironmentMap, order: int = 2, *, frame: np.ndarray | None = None
                    ) -> np.ndarray:
    """Exact solid-angle-weighted projection of a map onto the real SH basis.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    order : int
        Highest band (2: nine coefficients).
    frame : (3, 3) array_like, optional
        Matrix taking envmap's directions to the frame of the coefficients
        (for a preset, the transpose of its ``matrix``); default envmap's frame.

    Returns
    -------
    ((order + 1)^2, C) float64
        Radiance coefficients, envmap's basis (:func:`sh_basis`).
    """
    order = _check_order(order)
    dirs, values, omega = texels(env)
    if frame is not None:
        dirs = dirs @ np.asarray(frame, dtype=np.float64).T
    out = np.zeros((coefficient_count(order), values.shape[1]), dtype=np.float64)
    for start in range(0, dirs.shape[0], PROJECTION_CHUNK):
        stop = start + PROJECTION_CHUNK
        basis = sh_basis(order, dirs[start:stop]) * omega[start:stop, None]
        out += basis.T @ values[start:stop]
    return out


def sh_irradiance(coeffs: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Irradiance E(n)/pi at directions, from radiance coefficients.

    Parameters
    ----------
    coeffs : ((order + 1)^2, C) or ((order + 1)^2,) array_like
        Radiance coefficients in envmap's basis.
    directions : (..., 3) array_like
        Unit normals, in the coefficients' frame.

    Returns
    -------
    (..., C) float64, or (...) for one-dimensional ``coeffs``
    """
    c = np.asarray(coeffs, dtype=np.float64)
    order = math.isqrt(c.shape[0]) - 1
    if coefficient_count(order) != c.shape[0]:
        raise ArgumentError(f"`coeffs` must have (order + 1)^2 rows; got {c.shape[0]}")
    bands = np.repeat(np.arange(order + 1), 2 * np.arange(order + 1) + 1)
    scaled = c * zonal_cosine(order)[bands].reshape((-1,) + (1,) * (c.ndim - 1))
    basis = sh_basis(order, directions)
    return np.tensordot(basis, scaled, axes=([-1], [0]))


# --- conventions --------------------------------------------------------------


def _odd_m_signs(order: int) -> np.ndarray:
    signs = np.ones(coefficient_count(order))
    for ell in range(order + 1):
        for m in range(-ell, ell + 1):
            if m % 2:
                signs[ell * (ell + 1) + m] = -1.0
    return signs


def _band_factors(order: int, per_band: np.ndarray) -> np.ndarray:
    bands = np.repeat(np.arange(order + 1), 2 * np.arange(order + 1) + 1)
    return per_band[bands]


def _as_is(coeffs: np.ndarray) -> np.ndarray:
    return coeffs


def _without_phase(coeffs: np.ndarray) -> np.ndarray:
    order = math.isqrt(coeffs.shape[0]) - 1
    return coeffs * _odd_m_signs(order)[:, None]


def _filament_shader(coeffs: np.ndarray) -> np.ndarray:
    """Multiply by A_l / pi and by each basis function's constant: sum c_i p_i(n) = E/pi.

    p = 1, y, z, x, yx, yz, 3z^2 - 1, xz, x^2 - y^2 for order 2.
    """
    order = math.isqrt(coeffs.shape[0]) - 1
    if order > 2:
        raise ArgumentError("the filament-shader convention is defined up to order 2")
    constants = np.array([
        0.5 * math.sqrt(1 / math.pi),
        -math.sqrt(3 / (4 * math.pi)), math.sqrt(3 / (4 * math.pi)), -math.sqrt(3 / (4 * math.pi)),
        0.5 * math.sqrt(15 / math.pi), -0.5 * math.sqrt(15 / math.pi),
        0.25 * math.sqrt(5 / math.pi), -0.5 * math.sqrt(15 / math.pi),
        0.25 * math.sqrt(15 / math.pi)])[:coefficient_count(order)]
    zonal = _band_factors(order, zonal_cosine(order))
    return coeffs * (constants * zonal)[:, None]


def _gltf(coeffs: np.ndarray) -> np.ndarray:
    order = math.isqrt(coeffs.shape[0]) - 1
    if order != 2:
        raise ArgumentError("EXT_lights_image_based holds order 2 (nine coefficients)")
    zonal = _band_factors(order, zonal_cosine(order)) * math.pi
    return _without_phase(coeffs) * zonal[:, None]


@dataclass(frozen=True)
class SHConvention:
    """One way of writing SH coefficients.

    Attributes
    ----------
    name : str
    convert : callable
        From envmap's radiance coefficients ((order + 1)^2, C) to this convention.
    description : str
    """

    name: str
    convert: Callable[[np.ndarray], np.ndarray]
    description: str


SH_CONVENTIONS: dict[str, SHConvention] = {
    entry.name: entry for entry in (
        SHConvention("condon-shortley", _as_is,
                     "radiance coefficients, orthonormal real basis with the Condon-Shortley "
                     "phase (Filament, cmft; envmap's own)"),
        SHConvention("threejs", _without_phase,
                     "radiance coefficients, orthonormal real basis without the Condon-Shortley "
                     "phase (three.js SphericalHarmonics3): odd-m signs flipped"),
        SHConvention("filament-shader", _filament_shader,
                     "Filament's pre-scaled shader form: E/pi = sum c_i p_i(n), p = 1, y, z, x, "
                     "xy, yz, 3z^2-1, xz, x^2-y^2"),
        SHConvention("gltf", _gltf,
                     "EXT_lights_image_based irradianceCoefficients: irradiance E coefficients "
                     "(radiance x A_l), basis without the Condon-Shortley phase, as Babylon's "
                     "loader reads them; 9 x 3"),
    )
}
"""Every SH export convention, by name; the first is envmap's."""


def export_sh(coeffs: np.ndarray, convention: str = "condon-shortley") -> np.ndarray:
    """Radiance coefficients (envmap's basis) written in a named convention.

    Returns
    -------
    ((order + 1)^2, C) float64
    """
    if convention not in SH_CONVENTIONS:
        raise ArgumentError(f"unknown SH convention {convention!r}; expected one of "
                            f"{', '.join(SH_CONVENTIONS)}")
    c = np.asarray(coeffs, dtype=np.float64)
    flat = c.reshape(c.shape[0], -1)
    return SH_CONVENTIONS[convention].convert(flat).reshape(c.shape)

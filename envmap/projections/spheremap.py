"""Sphere-map texture coordinates from eye-space normals (docs/conventions.md §3).

``sphere_map_uv(n) = ((1 + n_x) / 2, (1 + n_y) / 2)`` is the rule of the
original sphere-mapping method.  It is exact for an orthographic view along
-Z, where it equals OpenGL's ``GL_SPHERE_MAP``; under perspective it is an
approximation.  :func:`sphere_map_uv_reflect` is the exact form for any view:
it reflects the view ray about the normal and applies ``GL_SPHERE_MAP``.

Coordinates follow the OpenGL texture convention: ``t`` grows upwards.  The
image row of a W x H mirror ball is therefore ``(1 - t) H``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sphere_map_uv", "sphere_map_uv_reflect"]


def _unit(vectors: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    vectors = np.asarray(vectors, dtype=np.float64)
    if vectors.shape[-1:] != (3,):
        raise ValueError(f"`{name}` must have shape (..., 3); got {vectors.shape}")
    scale = np.max(np.abs(vectors), axis=-1, keepdims=True)
    valid = (scale[..., 0] > 0) & np.all(np.isfinite(vectors), axis=-1)
    usable = valid[..., None] & (scale > 0)
    scale = np.where(valid[..., None], scale, 1.0)
    safe = np.where(usable, np.where(valid[..., None], vectors, 0.0) / scale, 0.0)
    length = np.linalg.norm(safe, axis=-1, keepdims=True)
    return safe / np.where(length > 0, length, 1.0), valid


def sphere_map_uv(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ``(1 + n) / 2`` rule.

    Parameters
    ----------
    normals : (..., 3) array_like
        Eye-space normals (camera looking along -Z).  They are normalised
        first; zero or non-finite normals are invalid.  Normals facing away
        from the camera (n_z < 0) still map inside the disk.

    Returns
    -------
    st : (..., 2) float64
        Texture coordinates (s right, t up), NaN where invalid.
    valid : (...) bool
    """
    unit, valid = _unit(normals, "normals")
    st = 0.5 * (1.0 + unit[..., :2])
    st[~valid] = np.nan
    return st, valid


def sphere_map_uv_reflect(normals: np.ndarray, view: np.ndarray | None = None):
    """``GL_SPHERE_MAP`` coordinates of the view ray reflected about the normal.

    Parameters
    ----------
    normals : (..., 3) array_like
        Eye-space normals; normalised first.
    view : (..., 3) array_like, optional
        Eye-space directions from the eye to each surface point (broadcast
        against ``normals``).  The default (0, 0, -1) is the orthographic
        view, for which the result equals :func:`sphere_map_uv`.

    Returns
    -------
    st : (..., 2) float64
        Texture coordinates (s right, t up), NaN where invalid.  A reflection
        straight back along -Z lands on the top of the rim, (0.5, 1).
    valid : (...) bool
    """
    unit_n, valid_n = _unit(normals, "normals")
    if view is None:
        view = np.array([0.0, 0.0, -1.0])
    unit_v, valid_v = _unit(view, "view")
    unit_n, unit_v = np.broadcast_arrays(unit_n, unit_v)
    valid = valid_n & valid_v
    r = unit_v - 2.0 * np.sum(unit_v * unit_n, axis=-1, keepdims=True) * unit_n
    rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
    planar = rx * rx + ry * ry
    # rz + 1 loses every digit near rz = -1; use (rx^2 + ry^2) / (1 - rz) there.
    with np.errstate(divide="ignore", invalid="ignore"):
        rz_plus_one = np.where(rz < 0, planar / (1.0 - rz), rz + 1.0)
        m = 2.0 * np.sqrt(planar + rz_plus_one * rz_plus_one)
        s = np.where(m > 0, rx / np.where(m > 0, m, 1.0) + 0.5, 0.5)
        t = np.where(m > 0, ry / np.where(m > 0, m, 1.0) + 0.5, 1.0)
    st = np.stack([s, t], axis=-1)
    st[~valid] = np.nan
    return st, valid

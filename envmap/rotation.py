"""Rotations of the environment (docs/conventions.md §8).

Rotating an environment by R moves what was seen along d to ``R d``, so the
rotated map is ``out(d) = in(R^T d)``.  ``yaw, pitch, roll`` in degrees mean
``R = R_y(yaw) R_x(pitch) R_z(roll)``, each by the right-hand rule: positive
yaw moves what was at +Z (the lat-long centre) towards +X.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import RotationError

__all__ = ["rotation_matrix", "as_rotation", "RotationLike"]

RotationLike = Sequence[float] | np.ndarray | None
"""``None``, (yaw, pitch, roll) in degrees, or a (3, 3) rotation matrix."""


def rotation_matrix(yaw: float | Sequence[float] = 0.0, pitch: float = 0.0,
                    roll: float = 0.0) -> np.ndarray:
    """(3, 3) float64 matrix ``R_y(yaw) R_x(pitch) R_z(roll)``; angles in degrees.

    Parameters
    ----------
    yaw : float or (3,) sequence of float
        Degrees about +Y; or all three angles as one ``(yaw, pitch, roll)``
        tuple, the form ``convert(rotate=...)`` takes.
    pitch, roll : float
        Degrees about +X and +Z.

    Raises
    ------
    RotationError
        For angles that are not finite numbers, or a tuple together with
        ``pitch``/``roll``.
    """
    if np.ndim(yaw) != 0:
        angles = np.asarray(yaw, dtype=np.float64).reshape(-1)
        if angles.shape != (3,) or pitch != 0.0 or roll != 0.0:
            raise RotationError(f"expected yaw, pitch, roll or one (yaw, pitch, roll) tuple; "
                                f"got {yaw!r}, {pitch!r}, {roll!r}")
        yaw, pitch, roll = (float(a) for a in angles)
    try:
        angles = np.array([yaw, pitch, roll], dtype=np.float64)
    except (TypeError, ValueError):
        raise RotationError(f"rotation angles must be numbers; got {yaw!r}, {pitch!r}, "
                            f"{roll!r}") from None
    if not np.all(np.isfinite(angles)):
        raise RotationError(f"rotation angles must be finite; got {angles.tolist()}")
    y, p, r = np.radians(angles)
    cy, sy, cp, sp, cr, sr = np.cos(y), np.sin(y), np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    about_y = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    about_x = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    about_z = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
    return about_y @ about_x @ about_z


def as_rotation(rotate: RotationLike) -> np.ndarray:
    """(3, 3) float64 rotation matrix from any accepted form.

    Raises
    ------
    RotationError
        When ``rotate`` is neither three angles nor a proper rotation matrix.
    """
    if rotate is None:
        return np.eye(3)
    array = np.asarray(rotate, dtype=np.float64)
    if array.shape == (3,):
        if not np.all(np.isfinite(array)):
            raise RotationError(f"rotation angles must be finite; got {array.tolist()}")
        return rotation_matrix(*array)
    if array.shape != (3, 3):
        raise RotationError(
            f"`rotate` must be (yaw, pitch, roll) in degrees or a 3x3 matrix; got shape {array.shape}"
        )
    if not np.allclose(array @ array.T, np.eye(3), atol=1e-6) or np.linalg.det(array) < 0:
        raise RotationError("`rotate` matrix must be a proper rotation (orthonormal, det +1)")
    return array

"""Merging unwrapped balls shot from several sides: :func:`merge_views`.

Each view is an environment map in its own ball frame (its camera on +Z).  View ``k``
shot from ``yaw_k`` degrees about +Y (the camera moved from +Z towards +X, as
``rotate=(yaw, 0, 0)`` turns a map) shows the merged frame's direction ``d`` at its own
``R_y(yaw_k)^T d``.  The first view's frame is the result's.

Weights favour what a ball shows well and drop what it shows badly or should not show:

* zero within ``camera_cone`` degrees of the view's +Z, where the camera and the
  photographer are, rising to one over :data:`FEATHER` degrees;
* falling with the angle from +Z as the ball's sampling does (``cos^2`` of half the
  angle: the reflection spreads the rim's pixels over ever more of the sphere), to zero
  ``rim_cone`` degrees short of -Z, behind the ball;
* times the view's alpha (what it could not see at all).

The yaw of each view after the first can be refined by matching the overlap: the mean
absolute difference of the logarithm of the luminance, where both views have weight, is
minimised over a range of yaws around the given one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..environment import EnvironmentMap
from ..errors import PhotoError

__all__ = ["MergedViews", "merge_views", "view_weights", "CAMERA_CONE", "RIM_CONE", "FEATHER"]

CAMERA_CONE = 20.0
"""Degrees around each view's +Z (the camera and photographer) that it does not contribute."""

RIM_CONE = 30.0
"""Degrees around each view's -Z (behind the ball) that it does not contribute."""

FEATHER = 10.0
"""Degrees over which a cut-off weight rises from 0 to full."""

REFINE_RANGE = 6.0
"""Degrees either side of the given yaw that refinement searches."""

REFINE_SIZE = 128
"""Lat-long width the overlap is matched at."""


@dataclass(frozen=True, eq=False)
class MergedViews:
    """Merged views.

    Attributes
    ----------
    env : EnvironmentMap
        RGBA in the first view's frame and layout; alpha 0 where no view contributes.
    yaws : tuple of float
        The yaw of every view used (the first is 0).
    covered : float
        Share of the sphere's solid angle some view contributes to.
    """

    env: EnvironmentMap
    yaws: tuple[float, ...]
    covered: float


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def view_weights(dirs: np.ndarray, camera_cone: float = CAMERA_CONE,
                 rim_cone: float = RIM_CONE) -> np.ndarray:
    """Weight of a view's own directions (..., 3), before its alpha."""
    angle = np.degrees(np.arctan2(np.hypot(dirs[..., 0], dirs[..., 1]), dirs[..., 2]))
    rise = _smoothstep((angle - camera_cone) / FEATHER)
    fall = _smoothstep((180.0 - rim_cone - angle) / FEATHER)
    return rise * fall * np.cos(np.radians(angle) / 2.0) ** 2


def _yaw(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _contribution(env: EnvironmentMap, dirs: np.ndarray, yaw: float, camera_cone: float,
                  rim_cone: float) -> tuple[np.ndarray, np.ndarray]:
    """A view's straight colour at merged directions and its weight there."""
    from ..convert import sample

    own = dirs @ _yaw(yaw)  # R^T d as rows
    values = sample(env, own)
    alpha = values[..., env.alpha_channel] if env.alpha_channel is not None else \
        np.ones(values.shape[:-1], dtype=np.float32)
    colour = values[..., [c for c in range(env.channels) if c != env.alpha_channel][:3]]
    with np.errstate(divide="ignore", invalid="ignore"):
        straight = np.where(alpha[..., None] > 1e-6, colour / alpha[..., None], 0.0)
    # a view contributes only where it saw fully, not on its blended border
    weight = view_weights(own, camera_cone, rim_cone) * (alpha >= 0.999)
    return straight, weight


def _overlap_cost(first, other, dirs, yaw, camera_cone, rim_cone) -> float:
    c1, w1 = first
    c2, w2 = _contribution(other, dirs, yaw, camera_cone, rim_cone)
    both = np.minimum(w1, w2)
    if both.sum() <= 0:
        return math.inf
    l1 = np.log(np.maximum(c1.mean(axis=-1), 1e-6))
    l2 = np.log(np.maximum(c2.mean(axis=-1), 1e-6))
    return float((both * np.abs(l1 - l2)).sum() / both.sum())


def _refine(first_env, other, yaw, camera_cone, rim_cone) -> float:
    """The yaw near ``yaw`` that best matches the overlap with the first view."""
    from .. import texel_directions

    dirs, _ = texel_directions("latlong", REFINE_SIZE)
    dirs = dirs.astype(np.float64)
    first = _contribution(first_env, dirs, 0.0, camera_cone, rim_cone)
    cost = lambda y: _overlap_cost(first, other, dirs, y, camera_cone, rim_cone)
    step = 1.0
    candidates = np.arange(yaw - REFINE_RANGE, yaw + REFINE_RANGE + step / 2, step)
    best = float(min(candidates, key=cost))
    while step > 0.02:
        step /= 4.0
        best = float(min(np.arange(best - 3 * step, best + 3.5 * step, step), key=cost))
    return best


def merge_views(maps: Sequence[EnvironmentMap], yaws: Sequence[float], *, refine: bool = True,
                camera_cone: float = CAMERA_CONE, rim_cone: float = RIM_CONE,
                size: int | None = None) -> MergedViews:
    """Align and blend unwrapped balls shot from several sides.

    Parameters
    ----------
    maps : sequence of EnvironmentMap
        Unwrapped balls (:func:`unwrap`'s ``env``), each in its own ball frame,
        with alpha; any layouts.  The result takes the first one's layout.
    yaws : sequence of float
        Degrees about +Y each view was shot from (the first is usually 0): a
        camera moved from +Z towards +X has a positive yaw.
    refine : bool
        Refine every yaw after the first by matching the overlap (within
        :data:`REFINE_RANGE` degrees).
    camera_cone, rim_cone : float
        Degrees around each view's +Z and -Z it does not contribute.
    size : int, optional
        Size of the result (default: the first map's).

    Returns
    -------
    MergedViews
    """
    if len(maps) < 2:
        raise PhotoError(f"merging views needs at least two; got {len(maps)}")
    if len(yaws) != len(maps):
        raise PhotoError(f"expected one yaw per view ({len(maps)}); got {len(yaws)}")
    if not all(math.isfinite(float(y)) for y in yaws):
        raise PhotoError(f"yaws must be finite degrees; got {list(yaws)}")
    if not (0.0 <= camera_cone < 90.0 and 0.0 <= rim_cone < 90.0):
        raise PhotoError(f"expected cones in [0, 90) degrees; got {camera_cone}, {rim_cone}")
    from .. import solid_angles, texel_directions

    first = maps[0]
    used = [float(yaws[0])]
    for env, yaw in zip(maps[1:], yaws[1:]):
        relative = float(yaw) - float(yaws[0])
        if refine:
            relative = _refine(first, env, relative, camera_cone, rim_cone)
        used.append(float(yaws[0]) + relative)
    layout, preset = first.layout, first.preset
    size = size or first.size
    dirs, valid = texel_directions(layout, size, preset)
    dirs = dirs.astype(np.float64)
    total = np.zeros(dirs.shape[:-1])
    colour = np.zeros(dirs.shape[:-1] + (3,))
    for env, yaw in zip(maps, used):
        straight, weight = _contribution(env, dirs, yaw - used[0], camera_cone, rim_cone)
        weight = weight * valid
        channels = straight.shape[-1]
        colour[..., :channels] += weight[..., None] * straight
        total += weight
    alpha = (total > 0).astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        rgb = np.where(total[..., None] > 0, colour / total[..., None], 0.0)
    pixels = np.concatenate([rgb, alpha[..., None]], axis=-1).astype(np.float32)
    env = EnvironmentMap.from_array(pixels, layout, preset=preset, channel_names=("R", "G", "B", "A"),
                                    alpha_channel=3)
    omega = solid_angles(layout, size, preset).reshape(alpha.shape)
    covered = float((omega * alpha).sum() / (4.0 * math.pi))
    return MergedViews(env, tuple(used), covered)

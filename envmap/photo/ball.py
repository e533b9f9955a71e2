"""Finding the mirror ball in a photograph: :func:`find_ball`.

Three steps, coarse to fine:

1. a Hough transform for circles on a reduced copy (Canny edges), which gives the
   first guess: the circle with the largest share of its pixels on edges times the
   square root of its radius (a small circle fits into a corner of clutter easily);
2. radial profiles at full resolution across the guessed rim: along each of many
   spokes from the centre, the steepest change of brightness, located to a fraction
   of a pixel by a parabola through the three largest gradient samples;
3. a robust fit to those edge points: RANSAC on :class:`skimage.measure.CircleModel`
   drops the spokes that caught a reflection or the backdrop, then a least-squares fit
   on the rest.  With a pinhole camera the fit is made to the rays instead, where the
   silhouette of a sphere is exactly a cone (its image is an ellipse, not a circle).

A :class:`Circle` under a pinhole camera is the ball's circle *as a camera turned to
look at its centre would see it*: ``(cx, cy)`` is the image of the ball's centre and
``r = f tan(alpha)`` for the cone's half-angle ``alpha``.  For a ball at the image
centre, or an orthographic camera, that is the circle in the photograph.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import PhotoError
from .camera import Camera

__all__ = ["Circle", "find_ball", "check_in_frame", "MIN_SCORE", "luminance"]

MIN_SCORE = 0.15
"""Least share of the guessed circle's pixels on an edge for the search to go on."""

COARSE_EDGE = 192
"""Shorter side of the reduced copy the Hough transform runs on, in pixels."""

MIN_RADIUS_SHARE = 0.06
"""Default least radius, as a share of the photograph's shorter side."""

CANNY_LOW, CANNY_HIGH = 0.03, 0.08
"""Canny's hysteresis thresholds on the gradient of the compressed luminance (low-contrast rims)."""

PROFILE_STEP = 0.25
"""Spacing of the samples along a radial profile, in pixels."""

INLIER_PX = 0.75
"""Residual threshold of the final fit for an edge point on the rim, in pixels."""

LOOSE_PX = 2.5
"""RANSAC's residual threshold in the first pass, where a circle stands in for an ellipse."""

NARROW_PX = 3.0
"""Half-width of the second pass's window around the fitted rim, in pixels."""

MIN_INLIERS = 0.5
"""Least share of the spokes on the fitted rim for the fit to be trusted (a ball, not clutter)."""


class Circle(NamedTuple):
    """A ball's circle in a photograph, in pixels.

    Attributes
    ----------
    cx, cy : float
        Centre; ``x`` to the right, ``y`` down, pixel centres at ``i + 0.5``.
    r : float
        Radius.
    score : float
        Share of the spokes whose edge lies on the fitted circle, in [0, 1]
        (1 for a circle given by the user).
    """

    cx: float
    cy: float
    r: float
    score: float = 1.0

    def __str__(self) -> str:
        return f"centre ({self.cx:.2f}, {self.cy:.2f}), radius {self.r:.2f} px"


def luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) float64 brightness for edge finding: the mean of the colour channels, compressed.

    The values are scaled by their 99th percentile and square-rooted, so the
    edges of dark and bright parts of an HDR photograph count alike.
    """
    image = np.asarray(image, dtype=np.float64)
    grey = image if image.ndim == 2 else image[..., : min(3, image.shape[-1])].mean(axis=-1)
    grey = np.nan_to_num(grey, nan=0.0, posinf=0.0, neginf=0.0)
    top = float(np.percentile(grey, 99.0))
    if top <= 0.0:
        return np.zeros_like(grey)
    return np.sqrt(np.clip(grey / top, 0.0, 1.0))


def _reduced(grey: np.ndarray) -> tuple[np.ndarray, int]:
    """Box-filtered copy whose shorter side is about :data:`COARSE_EDGE`; and the factor."""
    factor = max(1, min(grey.shape) // COARSE_EDGE)
    height, width = (grey.shape[0] // factor) * factor, (grey.shape[1] // factor) * factor
    blocks = grey[:height, :width].reshape(height // factor, factor, width // factor, factor)
    return blocks.mean(axis=(1, 3)), factor


def _first_guess(grey: np.ndarray, min_radius: float, max_radius: float) -> Circle:
    """Hough transform on the reduced copy: the most complete circle in the radius range."""
    from skimage.feature import canny
    from skimage.transform import hough_circle

    small, factor = _reduced(grey)
    edges = canny(small, sigma=1.5, low_threshold=CANNY_LOW, high_threshold=CANNY_HIGH)
    low = max(3, int(math.floor(min_radius / factor)))
    high = max(low + 1, int(math.ceil(max_radius / factor)))
    step = max(1, (high - low) // 64)
    radii = np.arange(low, high + 1, step)
    votes = hough_circle(edges, radii, normalize=True)
    # the share of a circle on edges, ranked in favour of larger circles: a small circle
    # fits into a corner of the backdrop's clutter more easily than a large one
    rank = votes * np.sqrt(radii.astype(np.float64))[:, None, None]
    index, y, x = np.unravel_index(int(np.argmax(rank)), votes.shape)
    score = float(votes[index, y, x])
    # back to full resolution: a reduced pixel k covers [k f, (k + 1) f)
    return Circle((x + 0.5) * factor, (y + 0.5) * factor, float(radii[index] * factor), score)


def _bilinear(grey: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of an (H, W) image at continuous points (clamped at the border)."""
    height, width = grey.shape
    fx = np.clip(x - 0.5, 0.0, width - 1.000001)
    fy = np.clip(y - 0.5, 0.0, height - 1.000001)
    i, j = np.floor(fx).astype(np.intp), np.floor(fy).astype(np.intp)
    a, b = fx - i, fy - j
    top = grey[j, i] * (1 - a) + grey[j, i + 1] * a
    bottom = grey[j + 1, i] * (1 - a) + grey[j + 1, i + 1] * a
    return top * (1 - b) + bottom * b


def _spokes(guess: Circle) -> np.ndarray:
    """Angles of the spokes across a rim: one every 1.5 pixels of circumference, at least 360."""
    count = max(360, int(2.0 * math.pi * guess.r / 1.5))
    return (np.arange(count) + 0.5) * (2.0 * math.pi / count)


def _rim_points(grey: np.ndarray, cx: float, cy: float, theta: np.ndarray, radius: np.ndarray,
                half_width: float) -> np.ndarray:
    """Sub-pixel edge points along spokes from ``(cx, cy)``, near the expected ``radius`` of each.

    Returns
    -------
    (N, 2) float64
        On each spoke, the steepest change of brightness within ``half_width``
        pixels of the expected rim, refined by a parabola.
    """
    offsets = np.arange(-half_width, half_width + PROFILE_STEP / 2, PROFILE_STEP)
    along = radius[:, None] + offsets[None, :]
    x = cx + along * np.cos(theta)[:, None]
    y = cy + along * np.sin(theta)[:, None]
    profile = _bilinear(grey, x, y)
    gradient = np.abs(np.gradient(profile, PROFILE_STEP, axis=1))
    best = np.clip(np.argmax(gradient[:, 1:-1], axis=1) + 1, 1, len(offsets) - 2)
    rows = np.arange(len(theta))
    g0, g1, g2 = gradient[rows, best - 1], gradient[rows, best], gradient[rows, best + 1]
    curvature = g0 - 2.0 * g1 + g2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature < 0, 0.5 * (g0 - g2) / curvature, 0.0)
    at = radius + offsets[best] + np.clip(np.nan_to_num(shift), -0.5, 0.5) * PROFILE_STEP
    return np.stack([cx + at * np.cos(theta), cy + at * np.sin(theta)], axis=1)


def _fit_circle(points: np.ndarray, threshold: float, seed: int) -> tuple[Circle, np.ndarray]:
    """RANSAC then least squares on the inliers; the circle and the inlier mask."""
    from skimage.measure import CircleModel, ransac

    model, inliers = ransac(points, CircleModel, min_samples=3, residual_threshold=threshold,
                            max_trials=300, rng=seed)
    if model is None or inliers is None or inliers.sum() < 3:
        return Circle(0.0, 0.0, 0.0, 0.0), np.zeros(len(points), dtype=bool)
    final = CircleModel.from_estimate(points[inliers])
    if not final:  # pragma: no cover - RANSAC fitted these points once
        final = model
    (cx, cy), r = (float(v) for v in final.center), float(final.radius)
    return Circle(cx, cy, r, float(inliers.mean())), inliers


class _Cone(NamedTuple):
    """The silhouette of a sphere seen by a pinhole: rays at ``alpha`` from the axis ``b``."""

    axis: np.ndarray
    alpha: float


def _fit_cone(points: np.ndarray, camera: Camera) -> tuple[_Cone, np.ndarray]:
    """Rays tangent to a sphere through rim points, ``r . b = cos(alpha)``; robustly.

    Solved linearly for ``w = b / cos(alpha)`` (``R w = 1``), then again without
    the points more than :data:`INLIER_PX` (in pixels at the ball) from the cone,
    until none is dropped.  Returns the cone and the inlier mask.
    """
    rays = camera.rays(points[:, 0], points[:, 1])
    keep = np.ones(len(rays), dtype=bool)
    focal = float(camera.focal_px or 0.0)
    cone = _Cone(np.array([0.0, 0.0, -1.0]), 0.0)
    for _ in range(10):
        w, *_ = np.linalg.lstsq(rays[keep], np.ones(int(keep.sum())), rcond=None)
        length = float(np.linalg.norm(w))
        cone = _Cone(w / length, math.acos(min(1.0 / length, 1.0)))
        residual = focal * np.abs(np.arccos(np.clip(rays @ cone.axis, -1.0, 1.0)) - cone.alpha)
        again = residual <= INLIER_PX
        if again.sum() < 3 or np.array_equal(again, keep):
            break
        keep = again
    return cone, keep


def _cone_radius(cone: _Cone, camera: Camera, cx: float, cy: float, theta: np.ndarray,
                 reach: float) -> np.ndarray:
    """Distance along each spoke from ``(cx, cy)`` to the cone's silhouette (bisection)."""
    low = np.zeros_like(theta)
    high = np.full_like(theta, reach)
    cos_alpha = math.cos(cone.alpha)
    for _ in range(40):
        middle = 0.5 * (low + high)
        rays = camera.rays(cx + middle * np.cos(theta), cy + middle * np.sin(theta))
        inside = rays @ cone.axis > cos_alpha
        low = np.where(inside, middle, low)
        high = np.where(inside, high, middle)
    return 0.5 * (low + high)


def _cone_circle(cone: _Cone, camera: Camera, score: float) -> Circle:
    """The cone as a Circle: the image of its axis and ``f tan(alpha)``."""
    x, y = camera.project(cone.axis)
    return Circle(float(x), float(y), float(camera.focal_px or 0.0) * math.tan(cone.alpha), score)


def check_in_frame(circle: Circle, shape: tuple[int, int], source: str) -> None:
    """Refuse a ball that is not wholly inside an (H, W) photograph (a :class:`PhotoError`)."""
    height, width = shape
    margin = min(circle.cx - circle.r, circle.cy - circle.r, width - circle.cx - circle.r,
                 height - circle.cy - circle.r)
    if margin < 0.0:
        raise PhotoError(
            f"{source}: the ball ({circle}) is partly outside the {width}x{height} frame "
            f"by {-margin:.0f} px; expected the whole ball in the photograph")


def find_ball(image: np.ndarray, *, camera: Camera | None = None, min_radius: float | None = None,
              max_radius: float | None = None, source: str = "photograph", seed: int = 0) -> Circle:
    """Find the mirror ball in a photograph, to a fraction of a pixel.

    Parameters
    ----------
    image : (H, W) or (H, W, C) array_like
        The photograph, linear or display-encoded (only edges matter).
    camera : Camera, optional
        With a pinhole camera the rim is fitted as the cone a sphere's silhouette
        is, and the circle is the one a camera turned towards the ball would
        see (see the module's notes); without one, the circle in the image.
    min_radius, max_radius : float, optional
        Radius range searched, in pixels.  Default: 6 % of the shorter side to
        half of it.
    source : str
        Name of the photograph in messages.
    seed : int
        Seed of RANSAC's samples (the result is deterministic).

    Returns
    -------
    Circle

    Raises
    ------
    PhotoError
        When no circle is complete enough to be a ball, or the ball is partly
        outside the frame.
    """
    grey = luminance(image)
    height, width = grey.shape
    shorter = min(height, width)
    low = float(min_radius) if min_radius is not None else MIN_RADIUS_SHARE * shorter
    high = float(max_radius) if max_radius is not None else 0.5 * shorter
    if not (0 < low < high):
        raise PhotoError(f"{source}: expected 0 < min_radius < max_radius; got {low}, {high}")
    guess = _first_guess(grey, low, high)
    if guess.score < MIN_SCORE:
        raise PhotoError(
            f"{source}: found no ball-like circle (best: {guess.score:.0%} of a circle's edge, "
            f"expected at least {MIN_SCORE:.0%}); give it with --circle CX,CY,R")
    check_in_frame(Circle(guess.cx, guess.cy, guess.r - 2.0 * shorter / COARSE_EDGE),
                    (height, width), source)
    from skimage.filters import gaussian

    smooth = gaussian(grey, sigma=1.0)
    theta = _spokes(guess)
    # pass 1: a wide window around the guess; a loose circle (under a pinhole the rim is an ellipse)
    wide = max(6.0, 3.0 * shorter / COARSE_EDGE + 3.0)
    points = _rim_points(smooth, guess.cx, guess.cy, theta, np.full_like(theta, guess.r), wide)
    circle, inliers = _fit_circle(points, LOOSE_PX, seed)
    _check_score(circle.score, source)
    check_in_frame(circle, (height, width), source)
    # pass 2: a narrow window around the fitted rim
    if camera is None or camera.orthographic:
        points = _rim_points(smooth, circle.cx, circle.cy, theta, np.full_like(theta, circle.r),
                             NARROW_PX)
        circle, inliers = _fit_circle(points, INLIER_PX, seed)
        _check_score(circle.score, source)
        return circle
    cone, _ = _fit_cone(points[inliers], camera)
    cx, cy = camera.project(cone.axis)
    radius = _cone_radius(cone, camera, float(cx), float(cy), theta, 2.0 * circle.r + wide)
    points = _rim_points(smooth, float(cx), float(cy), theta, radius, NARROW_PX)
    cone, keep = _fit_cone(points, camera)
    _check_score(float(keep.mean()), source)
    return _cone_circle(cone, camera, float(keep.mean()))


def _check_score(score: float, source: str) -> None:
    if score < MIN_INLIERS:
        raise PhotoError(
            f"{source}: found no clean rim (only {score:.0%} of it on one circle; expected at "
            f"least {MIN_INLIERS:.0%}); give the ball with --circle CX,CY,R")

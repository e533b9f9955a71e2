"""The lights of an environment map: its compact bright regions, and the dominant one.

A **light** is a connected region of the sphere much brighter than the rest
of the map (a sun, a lamp, a window).  :func:`find_lights` finds them,
brightest first, and :func:`dominant_light` gives the one that casts a
preview's shadow, or ``None`` when the map has no compact bright region.

Method (docs/ibl.md, "The dominant light"):

1. The map is resampled to a lat-long working map (``quality="balanced"``,
   which keeps each texel's flux: a sun smaller than a texel survives as
   a texel of the same flux).  Its width is the map's own resolution
   (:func:`envmap.natural_size`) held within :data:`WORK_SIZE_RANGE`.
2. Luminance ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (Rec. 709; a one-channel
   map is its own luminance); non-finite values count as 0.
3. **Seeds**: texels whose luminance exceeds both ``threshold`` times the
   map's peak and :data:`MEDIAN_MULTIPLE` times its median (the median
   weighted by solid angle, so the poles of the lat-long do not count more
   than they cover).  A constant or smoothly varying map has no seeds.
4. **Growing**: the seeds are dilated by :data:`GROW_TEXELS` texels (a
   3 x 3 neighbourhood each step), so a light's anti-aliased rim and the
   spread of resampling are counted with it.
5. **Regions**: the grown texels are split into connected components
   (8-connected, ``skimage.measure.label``); components that meet across
   the seam (column 0 and column W-1) are joined, and so are all those that
   touch the same pole row (a pole row is one ring around the pole).
6. Per region, summed over its texels with their exact solid angles and the
   map's own colour (not thresholded): the **irradiance** ``sum L Omega``;
   the luminous flux ``sum Y Omega``; the **direction**, the normalised
   ``sum Y Omega d``; the **peak** luminance.  The **solid angle** is the
   region's luminous flux over its peak luminance: the solid angle of a
   source as bright as the peak that gives the region's light.  For a
   uniform disk (a sun) that is the disk's solid angle however the texels
   cut its rim, as long as the disk covers at least one texel wholly; for a
   light that fades towards its edge it is smaller than the area it
   touches.  The **radiance** is the irradiance over that solid angle (the
   disk's radiance, for a sun).

Lights are ordered by luminous flux, i.e. by :attr:`Light.share`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = [
    "Light",
    "find_lights",
    "dominant_light",
    "is_dominant",
    "luminance",
    "LUMINANCE_WEIGHTS",
    "THRESHOLD",
    "MEDIAN_MULTIPLE",
    "GROW_TEXELS",
    "WORK_SIZE_RANGE",
    "DOMINANT_MAX_EXTENT",
    "DOMINANT_MIN_SHARE",
]

LUMINANCE_WEIGHTS = (0.2126, 0.7152, 0.0722)
"""Rec. 709 / sRGB weights of linear R, G, B in luminance."""

THRESHOLD = 0.05
"""Default ``threshold``: a seed texel is brighter than this fraction of the map's peak."""

MEDIAN_MULTIPLE = 10.0
"""A seed texel is also brighter than this multiple of the map's median luminance."""

GROW_TEXELS = 1
"""Texels the seeds are dilated by (each step a 3 x 3 neighbourhood of the working map)."""

WORK_SIZE_RANGE = (256, 2048)
"""Smallest and largest width of the lat-long working map."""

DOMINANT_MAX_EXTENT = 0.02 * 4.0 * math.pi
"""Largest solid angle (sr) the dominant light's region may cover: 2 % of the sphere,
a cap of about 16 degrees radius."""

DOMINANT_MIN_SHARE = 0.02
"""Smallest share of the map's luminous flux the dominant light must hold."""

FULL_SPHERE = 4.0 * math.pi
"""Solid angle of the sphere, sr."""


@dataclass(frozen=True, eq=False)
class Light:
    """A bright region of an environment map.

    Attributes
    ----------
    direction : (3,) float64
        Unit vector from the scene towards the light, in envmap's frame
        (right-handed, +Y up; docs/conventions.md): the luminance- and
        solid-angle-weighted mean of the region's texel directions.
    solid_angle : float
        Steradians: the region's luminous flux over its peak luminance
        (a uniform disk's own solid angle).
    radiance : (3,) float64
        Mean linear RGB radiance over that solid angle (``irradiance / solid_angle``).
    irradiance : (3,) float64
        ``sum L Omega`` over the region's texels: what a surface facing the
        light receives from it (the cosine across a small region ignored).
    angular_radius : float
        Radians: the radius of the cap of ``solid_angle``,
        ``arccos(1 - solid_angle / (2 pi))``.
    share : float
        Fraction of the map's total luminous flux (``sum Y Omega``) the
        region holds, 0 to 1.
    peak : float
        The region's largest luminance (at the working map's resolution).
    extent : float
        Steradians: the solid angle of the region's texels (its grown rim
        included), which :func:`is_dominant` calls compact or not.  Never
        less than :attr:`solid_angle`: about it plus a texel-wide ring for
        a uniform disk, more for a light that fades towards its edge.
    """

    direction: NDArray[np.float64]
    solid_angle: float
    radiance: NDArray[np.float64]
    irradiance: NDArray[np.float64]
    angular_radius: float
    share: float
    peak: float
    extent: float

    @property
    def azimuth_deg(self) -> float:
        """Degrees from +Z towards +X, ``atan2(x, z)`` (lat-long longitude, ``--orbit`` azimuth)."""
        x, _, z = self.direction
        return math.degrees(math.atan2(x, z))

    @property
    def elevation_deg(self) -> float:
        """Degrees above the horizon, ``atan2(y, hypot(x, z))``."""
        x, y, z = self.direction
        return math.degrees(math.atan2(y, math.hypot(x, z)))

    @property
    def angular_diameter_deg(self) -> float:
        """Degrees: twice :attr:`angular_radius`."""
        return math.degrees(2.0 * self.angular_radius)

    def to_dict(self) -> dict[str, Any]:
        """The light as JSON-ready numbers (lists for vectors, degrees where named)."""
        return {
            "direction": [float(v) for v in self.direction],
            "azimuth_deg": self.azimuth_deg,
            "elevation_deg": self.elevation_deg,
            "solid_angle": float(self.solid_angle),
            "angular_radius": float(self.angular_radius),
            "angular_diameter_deg": self.angular_diameter_deg,
            "radiance": [float(v) for v in self.radiance],
            "irradiance": [float(v) for v in self.irradiance],
            "share": float(self.share),
            "peak": float(self.peak),
            "extent": float(self.extent),
        }


def luminance(colour: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance of linear RGB.

    Parameters
    ----------
    colour : (..., 3) array_like

    Returns
    -------
    (...) float64
    """
    return np.asarray(colour, dtype=np.float64) @ np.asarray(LUMINANCE_WEIGHTS)


def find_lights(env: EnvironmentMap, count: int = 4, *, threshold: float = THRESHOLD,
                size: int | None = None) -> list[Light]:
    """The brightest regions of a map, brightest (largest luminous flux) first.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout; one channel (luminance) or at least three (the first
        three that are not alpha are R, G, B).
    count : int
        At most this many lights are returned.
    threshold : float
        Seed texels are brighter than this fraction of the map's peak
        luminance (and than :data:`MEDIAN_MULTIPLE` times its median);
        0 < threshold < 1.
    size : int, optional
        Width of the lat-long working map; default the map's own resolution
        within :data:`WORK_SIZE_RANGE`.

    Returns
    -------
    list of Light
        Possibly empty (a constant, smooth or black map).
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ArgumentError(f"`count` must be a positive integer; got {count!r}")
    return _regions(env, threshold, size)[:int(count)]


def dominant_light(env: EnvironmentMap, *, threshold: float = THRESHOLD,
                   size: int | None = None) -> Light | None:
    """The light that dominates a map, or ``None`` when it has no compact bright region.

    The dominant light is the brightest region of :func:`find_lights` (its
    peak above ``threshold`` of the map's peak and :data:`MEDIAN_MULTIPLE`
    times the median), provided its region covers at most
    :data:`DOMINANT_MAX_EXTENT` of the sphere and it holds at least
    :data:`DOMINANT_MIN_SHARE` of the map's luminous flux.  A constant or
    smoothly varying map has none; nor has a map whose brightest part is
    a wide glow.

    Parameters
    ----------
    env : EnvironmentMap
    threshold, size
        As :func:`find_lights`.

    Returns
    -------
    Light or None
    """
    lights = find_lights(env, 1, threshold=threshold, size=size)
    return lights[0] if lights and is_dominant(lights[0]) else None


def is_dominant(light: Light) -> bool:
    """Whether the brightest light of a map is compact and strong enough to dominate it.

    Its region covers at most :data:`DOMINANT_MAX_EXTENT` and it holds at
    least :data:`DOMINANT_MIN_SHARE` of the map's luminous flux
    (:func:`dominant_light`).
    """
    return light.extent <= DOMINANT_MAX_EXTENT and light.share >= DOMINANT_MIN_SHARE


# --- the work -------------------------------------------------------------------


def _check_threshold(threshold: float) -> float:
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float, np.floating)) or not (
            0.0 < float(threshold) < 1.0):
        raise ArgumentError(f"`threshold` must be a number between 0 and 1 (a fraction of the "
                            f"map's peak luminance); got {threshold!r}")
    return float(threshold)


def _work_size(env: EnvironmentMap, size: int | None) -> int:
    if size is None:
        from ..convert import natural_size

        low, high = WORK_SIZE_RANGE
        width = min(max(natural_size(env, "latlong"), low), high)
        return width + (width % 2)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 4 or size % 2:
        raise ArgumentError(f"`size` must be an even integer of at least 4 (the working "
                            f"lat-long's width); got {size!r}")
    return int(size)


def _colour(env: EnvironmentMap) -> np.ndarray:
    """(H, W, 3) float64 linear RGB of a lat-long map, non-finite values 0."""
    channels = [c for c in range(env.channels) if c != env.alpha_channel]
    if len(channels) >= 3:
        rgb = env.pixels[..., channels[:3]]
    elif len(channels) >= 1:
        rgb = np.repeat(env.pixels[..., channels[:1]], 3, axis=-1)
    else:
        raise ArgumentError(f"{env.source or 'the map'}: expected colour or luminance "
                            f"channels; found only alpha")
    rgb = rgb.astype(np.float64)
    rgb[~np.isfinite(rgb)] = 0.0
    return rgb


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The value below which half of the total weight lies."""
    order = np.argsort(values, axis=None)
    cumulative = np.cumsum(weights.reshape(-1)[order])
    index = int(np.searchsorted(cumulative, 0.5 * cumulative[-1]))
    return float(values.reshape(-1)[order[min(index, order.size - 1)]])


def _pad_sphere(mask: np.ndarray) -> np.ndarray:
    """A lat-long mask with a one-texel border of its sphere neighbours.

    Columns wrap (the seam); beyond the top and bottom rows lies the same
    row on the opposite meridian (column + W/2).
    """
    width = mask.shape[1]
    rows = np.concatenate([np.roll(mask[:1], width // 2, axis=1), mask,
                           np.roll(mask[-1:], width // 2, axis=1)])
    return np.concatenate([rows[:, -1:], rows, rows[:, :1]], axis=1)


def _dilate(mask: np.ndarray, steps: int) -> np.ndarray:
    """Dilate a lat-long mask by ``steps`` 3 x 3 neighbourhoods, across the seam and poles."""
    height, width = mask.shape
    for _ in range(steps):
        padded = _pad_sphere(mask)
        grown = np.zeros_like(mask)
        for dj in range(3):
            for di in range(3):
                grown |= padded[dj:dj + height, di:di + width]
        mask = grown
    return mask


def _label_sphere(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components of a lat-long mask on the sphere.

    Returns
    -------
    labels : (H, W) int
        0 outside the mask, 1..n inside.
    n : int
    """
    from skimage.measure import label

    labels, count = label(mask, connectivity=2, background=0, return_num=True)
    if count == 0:
        return labels, 0
    parent = np.arange(count + 1)

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = int(parent[a])
        return a

    def join(a: int, b: int) -> None:
        if a and b:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)

    height = labels.shape[0]
    left, right = labels[:, 0], labels[:, -1]
    for offset in (-1, 0, 1):  # row j of column 0 touches rows j-1..j+1 of column W-1
        rows = np.arange(max(0, -offset), height - max(0, offset))
        for a, b in zip(left[rows], right[rows + offset]):
            join(int(a), int(b))
    for row in (labels[0], labels[-1]):  # a pole row is one ring
        present = np.unique(row[row > 0])
        for b in present[1:]:
            join(int(present[0]), int(b))
    roots = np.array([find(a) for a in range(count + 1)])
    _, compact = np.unique(roots, return_inverse=True)  # roots[0] = 0 stays 0
    return compact[labels], int(compact.max())


def _regions(env: EnvironmentMap, threshold: float,
             size: int | None) -> list[Light]:
    """Every light of a map, brightest first."""
    threshold = _check_threshold(threshold)
    width = _work_size(env, size)
    work = env.convert("latlong", size=width, quality="balanced", nan="zero")
    colour = _colour(work)                          # (H, W, 3)
    lum = luminance(colour)                         # (H, W)
    omega = work.solid_angles().astype(np.float64)  # (H, W)
    peak = float(lum.max(initial=0.0))
    if not peak > 0.0:
        return []
    median = _weighted_median(lum, omega)
    seeds = (lum > threshold * peak) & (lum > MEDIAN_MULTIPLE * median)
    if not seeds.any():
        return []
    labels, count = _label_sphere(_dilate(seeds, GROW_TEXELS))
    flat = labels.reshape(-1)
    inside = np.flatnonzero(flat)
    region = flat[inside]
    weights = (lum * omega).reshape(-1)[inside]
    bins = count + 1
    flux = np.bincount(region, weights, bins)
    extent = np.bincount(region, omega.reshape(-1)[inside], bins)
    irradiance = np.stack([np.bincount(region, (colour[..., c] * omega).reshape(-1)[inside],
                                       bins) for c in range(3)], axis=-1)
    peaks = np.zeros(bins)
    np.maximum.at(peaks, region, lum.reshape(-1)[inside])
    dirs, _ = work.directions()
    dirs = dirs.reshape(-1, 3)[inside].astype(np.float64)
    moment = np.stack([np.bincount(region, weights * dirs[:, c], bins) for c in range(3)],
                      axis=-1)
    total = float((lum * omega).sum())
    lights = []
    for index in range(1, bins):
        if not flux[index] > 0.0:
            continue
        direction = moment[index] / np.linalg.norm(moment[index])
        solid_angle = min(float(flux[index] / peaks[index]), FULL_SPHERE)
        lights.append(Light(
            direction=direction,
            solid_angle=solid_angle,
            radiance=irradiance[index] / solid_angle,
            irradiance=irradiance[index].copy(),
            angular_radius=math.acos(1.0 - solid_angle / (2.0 * math.pi)),
            share=float(flux[index] / total),
            peak=float(peaks[index]),
            extent=float(extent[index]),
        ))
    lights.sort(key=lambda light: -light.share)
    return lights

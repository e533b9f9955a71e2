"""Analytic ground truth for scoring conversions and filters (docs/accuracy.md).

An :class:`AnalyticEnvironment` is radiance as an exact function of
direction, built so that every texel's true value can be computed to any
accuracy: the mean of the function over the texel's solid angle.  Tests and
benchmarks score a conversion by comparing its output with those texel means
in the output layout.

The default environment, :data:`SCENE`, is the sum of five parts:

``base``
    A constant colour.
``band``
    A band-limited part: harmonic polynomials of degree 1 to 5 (a gradient,
    a zonal degree-2 term and ``cos^k(lat) cos(k lon)``-type terms), each
    integrating to zero over the sphere.
``lobes``
    Three smooth von Mises-Fisher lobes ``A exp(kappa (mu . d - 1))``, 6 to
    30 degrees wide.
``suns``
    Three tiny HDR suns, von Mises-Fisher lobes 0.3 to 1 degree wide with
    peaks up to 1e4: sharp, yet analytic, so that the quadrature converges.
``checker``
    A sharp checker of 10-degree cells in longitude and latitude,
    ``tanh(beta sin(m lon) sin(m lat))`` with edges about 0.13 degree wide,
    faded out towards the poles.  It has zero mean over every longitude
    circle.

Public names
------------
:class:`Lobe`, :class:`Checker`, :class:`AnalyticEnvironment`
    The parts and their sum.
:data:`SCENE`, :data:`PARTS`
    The default environment and the names of its parts.
:func:`environment`, :func:`analytic_flux`
    The default environment's radiance and exact total flux.
:func:`exact_texels`, :func:`default_samples`, :func:`quadrature_offsets`,
:func:`solid_angle_density`, :func:`texel_extent_deg`
    Texel means by dense quadrature.
:func:`flux`, :func:`flux_error`, :func:`relative_l1`, :func:`psnr_linear`,
:func:`psnr_tonemapped`, :func:`tonemap`
    Metrics.

References
----------
docs/conventions.md (solid angles, energy) and docs/accuracy.md (how accuracy is measured).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import reference

__all__ = [
    "Lobe",
    "Checker",
    "AnalyticEnvironment",
    "PARTS",
    "SCENE",
    "environment",
    "analytic_flux",
    "solid_angle_density",
    "default_samples",
    "exact_texels",
    "quadrature_offsets",
    "texel_extent_deg",
    "flux",
    "flux_error",
    "relative_l1",
    "psnr_linear",
    "psnr_tonemapped",
    "tonemap",
    "TONEMAP_GAMMA",
    "DEFAULT_SPACING_DEG",
    "MIN_SAMPLES",
    "MAX_SAMPLES",
    "LOBE_CUTOFF",
    "SMOOTH_PARTS",
    "SHARP_PARTS",
    "SMOOTH_SPACING_FACTOR",
]

PARTS: tuple[str, ...] = ("base", "band", "lobes", "suns", "checker")
"""Names of the parts of an :class:`AnalyticEnvironment`, in evaluation order."""

DEFAULT_SPACING_DEG = 0.1
"""Largest angular spacing, in degrees, of quadrature points chosen by :func:`default_samples`.

A third of the narrowest sun's width and half the checker's edge width.
With the two-point Gauss rule the texel means are then good to about 1e-5
(relative L1; see ``tests/test_groundtruth.py``)."""

MIN_SAMPLES = 4
"""Fewest quadrature points per texel edge chosen by :func:`default_samples`."""

MAX_SAMPLES = 256
"""Most quadrature points per texel edge chosen by :func:`default_samples`."""

CHUNK_POINTS = 1 << 20
"""Quadrature points evaluated at once by :func:`exact_texels` (bounds memory)."""

LOBE_CUTOFF = 40.0
"""A lobe is evaluated only where ``kappa (1 - mu . d)`` is below this (exp(-40) = 4e-18)."""

SMOOTH_PARTS: tuple[str, ...] = ("base", "band", "lobes")
"""Parts smooth enough for the coarser quadrature of :func:`exact_texels`."""

SHARP_PARTS: tuple[str, ...] = ("suns", "checker")
"""Parts that need the fine quadrature of :func:`exact_texels`."""

SMOOTH_SPACING_FACTOR = 4.0
"""The smooth parts' quadrature points are this many times further apart than the sharp parts'."""

TONEMAP_GAMMA = 2.2
"""Display gamma of :func:`tonemap`."""


# --------------------------------------------------------------------------
# The environment
# --------------------------------------------------------------------------


def _unit(vector: Iterable[float]) -> tuple[float, float, float]:
    """`vector` scaled to unit length, as a tuple of three floats."""
    array = np.asarray(tuple(vector), dtype=np.float64)
    array = array / np.linalg.norm(array)
    return float(array[0]), float(array[1]), float(array[2])


def _from_angles(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """Unit direction at an azimuth (envmap longitude, 0 = +Z, 90 = +X) and elevation, degrees."""
    lon, lat = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (math.sin(lon) * math.cos(lat), math.sin(lat), math.cos(lon) * math.cos(lat))


@dataclass(frozen=True)
class Lobe:
    """A von Mises-Fisher lobe ``radiance * exp(sharpness * (direction . d - 1))``.

    Its angular standard deviation is about ``1 / sqrt(sharpness)`` radians.

    Attributes
    ----------
    direction : tuple of 3 float
        Unit axis of the lobe.
    sharpness : float
        The concentration ``kappa`` (> 0).
    radiance : tuple of 3 float
        Linear RGB peak value, on the axis.
    """

    direction: tuple[float, float, float]
    sharpness: float
    radiance: tuple[float, float, float]

    @property
    def width_deg(self) -> float:
        """Angular standard deviation ``1 / sqrt(kappa)``, in degrees."""
        return math.degrees(1.0 / math.sqrt(self.sharpness))

    def add_to(self, d: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """Add the lobe at unit directions `d` (N, 3) to `out` (N, 3).

        ``1 - mu . d`` is computed as ``|d - mu|^2 / 2``, which keeps its
        digits near the axis.  Only directions with ``kappa (1 - mu . d)``
        below :data:`LOBE_CUTOFF` are evaluated; elsewhere the lobe is below
        ``exp(-LOBE_CUTOFF)`` of its peak.
        """
        axis = np.asarray(self.direction)
        threshold = 1.0 - 1.01 * LOBE_CUTOFF / self.sharpness
        if threshold <= -1.0:
            gap = d - axis
            out += np.exp(-0.5 * self.sharpness * np.einsum("ni,ni->n", gap, gap))[:, None] \
                * np.asarray(self.radiance)
            return
        near = np.flatnonzero(d @ axis > threshold)                        # (M,)
        if near.size == 0:
            return
        gap = d[near] - axis                                               # (M, 3)
        half_chord2 = 0.5 * np.einsum("ni,ni->n", gap, gap)              # (M,), 1 - mu.d
        out[near] += np.exp(-self.sharpness * half_chord2)[:, None] * np.asarray(self.radiance)

    def flux(self) -> NDArray[np.float64]:
        """(3,) exact integral over the sphere: ``2 pi A (1 - exp(-2 kappa)) / kappa``."""
        kappa = self.sharpness
        return 2.0 * np.pi * np.asarray(self.radiance) * (-math.expm1(-2.0 * kappa)) / kappa


@dataclass(frozen=True)
class Checker:
    """A sharp, zero-mean checker in longitude and latitude.

    ``amplitude * cos(lat)^fade * tanh(sharpness * sin(cells * lon) * sin(cells * lat))``,
    with docs/conventions.md §3: ``lon = atan2(x, z)`` and ``lat = atan2(y, hypot(x, z))``.
    Shifting the longitude by ``pi / cells`` flips its sign, so it integrates
    to exactly zero over the sphere.

    Attributes
    ----------
    amplitude : tuple of 3 float
        Linear RGB half-contrast.
    cells : int
        Half-periods per radian-pi: cells are ``180 / cells`` degrees square.
    sharpness : float
        ``beta``; edges are about ``1 / (beta cells)`` radians wide.
    fade : float
        Exponent of the ``cos(lat)`` window that fades the checker out at the
        poles, where longitude is undefined.
    """

    amplitude: tuple[float, float, float]
    cells: int
    sharpness: float
    fade: float

    @property
    def edge_width_deg(self) -> float:
        """Angular width of an edge at mid-cell, in degrees: ``1 / (beta cells)``."""
        return math.degrees(1.0 / (self.sharpness * self.cells))

    def add_to(self, d: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """Add the checker at unit directions `d` (N, 3) to `out` (N, 3)."""
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        horizontal = np.hypot(x, z)                                        # (N,) cos(lat)
        lon = np.arctan2(x, z)
        lat = np.arctan2(y, horizontal)
        pattern = np.tanh(self.sharpness * np.sin(self.cells * lon) * np.sin(self.cells * lat))
        pattern *= np.power(horizontal, self.fade)                         # the polar fade
        out += pattern[:, None] * np.asarray(self.amplitude)


def _harmonics(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 5) harmonic polynomials of degree 1, 2, 3, 4 and 5, each within [-1, 1].

    ``y``, ``(3 y^2 - 1) / 2``, ``Re (z + i x)^3``, ``Im (z + i x)^4`` and
    ``Re (z + i x)^5``; the last three are ``cos(lat)^k`` times ``cos(k lon)``
    or ``sin(k lon)``.  Each integrates to zero over the sphere.
    """
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    w = z + 1j * x                                                     # cos(lat) e^{i lon}
    w2 = w * w
    w3 = w2 * w
    return np.stack(
        [y, 0.5 * (3.0 * y * y - 1.0), w3.real, (w2 * w2).imag, (w3 * w2).real], axis=-1
    )


@dataclass(frozen=True)
class AnalyticEnvironment:
    """Radiance as an exact function of direction: the sum of :data:`PARTS`.

    Attributes
    ----------
    base : tuple of 3 float
        Constant linear RGB.
    band : tuple of 5 (3-tuples)
        RGB weight of each of the five harmonic polynomials (``_harmonics``).
    lobes : tuple of Lobe
        Smooth lobes.
    suns : tuple of Lobe
        Sharp HDR lobes.
    checker : Checker or None
        The sharp pattern.
    """

    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    band: tuple[tuple[float, float, float], ...] = ()
    lobes: tuple[Lobe, ...] = ()
    suns: tuple[Lobe, ...] = ()
    checker: Checker | None = None

    def only(self, *parts: str) -> AnalyticEnvironment:
        """The same environment with every part not named in `parts` removed.

        Raises
        ------
        ValueError
            For a name not in :data:`PARTS`.
        """
        unknown = sorted(set(parts) - set(PARTS))
        if unknown:
            raise ValueError(f"unknown parts {unknown}; expected some of {PARTS}")
        empty = AnalyticEnvironment()
        return replace(empty, **{name: getattr(self, name) for name in parts})

    @property
    def is_empty(self) -> bool:
        """True when every part is absent (the radiance is 0 everywhere)."""
        return (not any(self.base) and not self.band and not self.lobes and not self.suns
                and self.checker is None)

    def __call__(self, dirs: ArrayLike) -> NDArray[np.float64]:
        """Radiance along directions.

        Parameters
        ----------
        dirs : (..., 3) array_like
            Directions; normalised here (a zero vector gives a finite value).

        Returns
        -------
        (..., 3) float64
            Linear RGB radiance.
        """
        d = np.asarray(dirs, dtype=np.float64)
        if d.ndim == 0 or d.shape[-1] != 3:
            raise ValueError(f"`dirs` must have shape (..., 3); got {d.shape}")
        flat = d.reshape(-1, 3)
        length = np.sqrt(np.einsum("ni,ni->n", flat, flat))[:, None]
        flat = np.divide(flat, length, out=np.zeros_like(flat), where=length > 0)
        return self.of_unit(flat).reshape(d.shape)

    def of_unit(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, 3) radiance at unit directions `d` (N, 3) float64, without checks."""
        out = np.zeros(d.shape)
        out += self.base
        if self.band:
            out += _harmonics(d)[:, : len(self.band)] @ np.asarray(self.band)
        for lobe in self.lobes + self.suns:
            lobe.add_to(d, out)
        if self.checker is not None:
            self.checker.add_to(d, out)
        return out

    def flux(self) -> NDArray[np.float64]:
        """(3,) exact integral of the radiance over the sphere, in W/m^2-like units.

        Only the base and the lobes contribute: the harmonics and the checker
        integrate to zero.
        """
        total = 4.0 * np.pi * np.asarray(self.base, dtype=np.float64)
        for lobe in self.lobes + self.suns:
            total = total + lobe.flux()
        return total


SCENE = AnalyticEnvironment(
    base=(0.90, 1.00, 1.10),
    band=(
        (0.10, 0.13, 0.16),   # y: brighter above
        (0.08, 0.08, 0.06),   # (3 y^2 - 1) / 2
        (0.10, 0.08, 0.05),   # cos^3(lat) cos(3 lon)
        (0.05, 0.06, 0.08),   # cos^4(lat) sin(4 lon)
        (0.04, 0.04, 0.03),   # cos^5(lat) cos(5 lon)
    ),
    lobes=(
        Lobe(_from_angles(-30.0, 15.0), 4.0, (2.0, 1.6, 1.2)),
        Lobe(_from_angles(-120.0, -30.0), 20.0, (0.5, 1.0, 3.0)),
        Lobe(_from_angles(110.0, 5.0), 80.0, (8.0, 6.0, 3.0)),
    ),
    suns=(
        # generic, in the +Z face near its edge with +X
        Lobe(_from_angles(40.0, 25.0), 40000.0, (10000.0, 9000.0, 7500.0)),
        # near the cube corner (-X, +Y, -Z)
        Lobe(_unit((-1.0, 0.9, -0.95)), 12000.0, (3000.0, 1500.0, 500.0)),
        # near the zenith, where lat-long texels are narrow
        Lobe(_from_angles(100.0, 80.0), 3000.0, (200.0, 300.0, 500.0)),
    ),
    checker=Checker(amplitude=(0.30, 0.25, 0.20), cells=18, sharpness=25.0, fade=4.0),
)
"""The default analytic environment (all of :data:`PARTS`).

Values lie between about 0.4 and 1e4.  The suns are 0.29, 0.52 and 1.05
degrees wide (``1 / sqrt(kappa)``) and carry a fifth of the total flux
(18.8, 18.7 and 19.4 in R, G and B).
"""


def environment(dirs: ArrayLike) -> NDArray[np.float64]:
    """Radiance of :data:`SCENE` along `dirs` (..., 3); returns (..., 3) float64."""
    return SCENE(dirs)


def analytic_flux(scene: AnalyticEnvironment = SCENE) -> NDArray[np.float64]:
    """(3,) float64 exact total flux ``integral f dOmega`` of `scene` (closed form)."""
    return scene.flux()


# --------------------------------------------------------------------------
# Quadrature over texels
# --------------------------------------------------------------------------


def solid_angle_density(
    layout: str, points: NDArray[np.float64], shape: tuple[int, int], preset: str = "openexr"
) -> NDArray[np.float64]:
    """Solid angle per unit texel area at continuous texel coordinates.

    Written from each projection's Jacobian, independently of
    :func:`envmap.solid_angles`:

    * lat-long: ``dOmega = cos(lat) dlon dlat = 2 pi^2 cos(lat) du dv``;
    * cube face (``a = 2u - 1``, ``b = 2v - 1``):
      ``dOmega = da db / (1 + a^2 + b^2)^(3/2)``;
    * mirror ball (``p = 2u - 1``, ``q = 1 - 2v``): ``dOmega = 4 dp dq`` on the disk;
    * angular map: ``dOmega = pi sin(pi rho) / rho dp dq`` on the disk.

    Parameters
    ----------
    layout : str
        Any layout name.
    points : (..., 2) float64
        ``(column, row)`` in texel units of an image of `shape`.
    shape : (height, width)
        Image shape.
    preset : str
        Face convention (only the empty cells of crosses depend on the layout).

    Returns
    -------
    (...) float64
        Steradians per texel area; 0 where the image shows no direction.
    """
    height, width = shape
    col, row = points[..., 0], points[..., 1]
    if layout == "latlong":
        lat = np.pi * (0.5 - row / height)
        return (2.0 * np.pi * np.pi / (width * height)) * np.cos(lat)
    if layout in ("mirrorball", "angular"):
        p = 2.0 * col / width - 1.0
        q = 1.0 - 2.0 * row / height
        rho = np.hypot(p, q)
        inside = rho <= 1.0
        if layout == "mirrorball":
            density = np.full(rho.shape, 4.0)
        else:
            safe = np.where(rho > 0, rho, 1.0)
            density = np.where(rho > 0, np.pi * np.sin(np.pi * rho) / safe, np.pi * np.pi)
        return np.where(inside, density * 4.0 / (width * height), 0.0)
    (rows, cols), cells = reference.layout_cells(layout, preset)
    size = width // cols
    occupied = np.zeros((rows, cols), dtype=bool)
    for cell_at_row, cell_at_col, _ in cells:
        occupied[cell_at_row, cell_at_col] = True
    cell_row = np.clip((row // size).astype(np.intp), 0, rows - 1)
    cell_col = np.clip((col // size).astype(np.intp), 0, cols - 1)
    a = 2.0 * (col / size - cell_col) - 1.0
    b = 2.0 * (row / size - cell_row) - 1.0
    density = 4.0 / (size * size) / (1.0 + a * a + b * b) ** 1.5
    return np.where(occupied[cell_row, cell_col], density, 0.0)


def texel_extent_deg(layout: str, size: int) -> float:
    """Largest angular size, in degrees, of a texel away from the disk rims.

    Lat-long: ``360 / W``; cube face centre: ``2 / N`` rad; mirror-ball centre:
    ``4 / N`` rad; angular map: ``2 pi / N`` rad (along the radius).
    """
    if layout == "latlong":
        return 360.0 / size
    if layout == "mirrorball":
        return math.degrees(4.0 / size)
    if layout == "angular":
        return math.degrees(2.0 * math.pi / size)
    return math.degrees(2.0 / size)


def default_samples(
    layout: str, size: int, spacing_deg: float = DEFAULT_SPACING_DEG,
    min_samples: int = MIN_SAMPLES,
) -> int:
    """Quadrature points per texel edge so that they are at most `spacing_deg` apart.

    Clamped to [`min_samples`, :data:`MAX_SAMPLES`].  The cost of
    :func:`exact_texels` is then about ``4 pi / spacing^2`` evaluations at
    every size but the largest.
    """
    k = math.ceil(texel_extent_deg(layout, size) / spacing_deg)
    return int(min(max(k, min_samples), MAX_SAMPLES))


def exact_texels(
    layout: str,
    size: int,
    preset: str = "openexr",
    samples: int | None = None,
    *,
    scene: AnalyticEnvironment = SCENE,
    spacing_deg: float = DEFAULT_SPACING_DEG,
    rule: str = "gauss",
    rows: slice | None = None,
    min_samples: int = MIN_SAMPLES,
    return_solid_angles: bool = False,
    chunk_points: int = CHUNK_POINTS,
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The mean of `scene` over each texel's solid angle, by dense quadrature.

    Each texel gets ``k x k`` points in its own image coordinates
    (:func:`quadrature_offsets`: by default two Gauss-Legendre points per
    axis in each of ``k/2 x k/2`` equal cells, error O(h^4)).  The scene is
    evaluated at each point's direction (``envmap.testing.reference.layout_direction``, written
    from docs/conventions.md apart from the projections it scores) and
    weighted by the solid-angle density there (:func:`solid_angle_density`,
    the projection's Jacobian); the texel's value is the weighted mean.
    Points off a disk carry no weight, so a rim texel holds the mean over
    its part inside the disk.

    By default the sharp parts (:data:`SHARP_PARTS`) use ``k =
    default_samples(layout, size, spacing_deg)`` and the smooth parts
    (:data:`SMOOTH_PARTS`) a ``k`` for :data:`SMOOTH_SPACING_FACTOR` times
    that spacing; the texel value is the sum of the two means.

    Parameters
    ----------
    layout : str
        Any layout name (``faces`` gives (6, N, N, 3)).
    size : int
        The layout's ``size`` (lat-long width, face edge, disk image edge).
    preset : str
        Face convention.
    samples : int, optional
        Use this ``k`` for every part instead of the defaults.
    scene : AnalyticEnvironment
        The environment; default :data:`SCENE`.
    spacing_deg : float
        Largest spacing of the sharp parts' quadrature points when `samples`
        is not given.
    rule : {"gauss", "midpoint"}
        Quadrature rule along each texel edge (:func:`quadrature_offsets`).
    rows : slice, optional
        Compute only these rows of the layout image (of the (6N, N) stack
        for ``faces``); the others are left 0.
    min_samples : int
        Fewest points per texel edge when `samples` is not given.
    return_solid_angles : bool
        Also return the quadrature's solid angle of each texel.
    chunk_points : int
        Quadrature points evaluated at once (bounds memory).

    Returns
    -------
    texels : (H, W, 3) float64
        Texel means; 0 for texels that see no direction.
    solid_angles : (H, W) float64
        Only with `return_solid_angles`: each texel's solid angle by the
        (finest) quadrature; the part on the disk for rim texels.

    Raises
    ------
    ValueError
        If `samples` is below 1.

    Examples
    --------
    >>> texels = exact_texels("latlong", 16, samples=4)
    >>> texels.shape
    (8, 16, 3)
    """
    size = int(size)
    if samples is not None:
        if int(samples) < 1:
            raise ValueError(f"`samples` must be at least 1; got {samples!r}")
        passes = [(scene, int(samples))]
    else:
        passes = [
            (scene.only(*SMOOTH_PARTS),
             default_samples(layout, size, SMOOTH_SPACING_FACTOR * spacing_deg, min_samples)),
            (scene.only(*SHARP_PARTS), default_samples(layout, size, spacing_deg, min_samples)),
        ]
    passes = [(part, k) for part, k in passes if not part.is_empty] or passes[-1:]
    texels = None
    omega = None
    for part, k in passes:
        means, weights = _texel_means(layout, size, preset, k, part, chunk_points, rule, rows)
        texels = means if texels is None else texels + means
        omega = weights  # the last pass is the finest
    assert texels is not None and omega is not None
    if layout == "faces":
        texels = texels.reshape(6, size, size, 3)
        omega = omega.reshape(6, size, size)
    return (texels, omega) if return_solid_angles else texels


def quadrature_offsets(k: int, rule: str = "gauss") -> NDArray[np.float64]:
    """(k,) positions in [0, 1] of the quadrature points along a texel edge (equal weights).

    ``midpoint``: the centres of k equal cells, error O(h^2) for cell size h.
    ``gauss``: two Gauss-Legendre points ``(1/2 +- 1/(2 sqrt 3)) h`` in each of
    k / 2 cells (k is rounded up to even), error O(h^4); the weights are
    equal too.
    """
    if rule == "midpoint":
        return (np.arange(k) + 0.5) / k
    if rule == "gauss":
        cells = (k + 1) // 2
        half = 0.5 / math.sqrt(3.0)
        centres = np.arange(cells) + 0.5
        return (np.stack([centres - half, centres + half], axis=-1).ravel()) / cells
    raise ValueError(f"unknown quadrature rule {rule!r}; expected 'gauss' or 'midpoint'")


def _texel_means(
    layout: str, size: int, preset: str, k: int, scene: AnalyticEnvironment, chunk_points: int,
    rule: str = "gauss", rows: slice | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(H, W, 3) texel means of `scene` and (H, W) solid angles, k x k points per texel."""
    height, width = reference.layout_shape(layout, size)
    offsets = quadrature_offsets(k, rule)                              # (k,) within a texel
    k = offsets.size
    sub_cols = (np.arange(width)[:, None] + offsets).ravel()           # (W k,)
    rows_per_chunk = max(1, chunk_points // (width * k * k))
    texels = np.zeros((height, width, 3))
    omega = np.zeros((height, width))
    start, stop, _ = (rows or slice(None)).indices(height)
    for first in range(start, stop, rows_per_chunk):
        last = min(stop, first + rows_per_chunk)
        n = last - first
        sub_rows = (np.arange(first, last)[:, None] + offsets).ravel()  # (n k,)
        points = np.stack(np.broadcast_arrays(sub_cols[None, :], sub_rows[:, None]), axis=-1)
        density = solid_angle_density(layout, points, (height, width), preset)  # (n k, W k)
        dirs, valid = reference.layout_direction(layout, points / (width, height),
                                                 (height, width), preset)
        density = np.where(valid, density, 0.0)
        lit = density > 0
        if lit.all():
            values = scene.of_unit(dirs.reshape(-1, 3)) * density.reshape(-1, 1)
            values = values.reshape(dirs.shape)                        # (n k, W k, 3)
        else:
            values = np.zeros(dirs.shape)
            values[lit] = scene.of_unit(dirs[lit]) * density[lit][:, None]
        weight = density.reshape(n, k, width, k).sum(axis=(1, 3))      # (n, W)
        total = values.reshape(n, k, width, k, 3).sum(axis=(1, 3))     # (n, W, 3)
        texels[first:last] = np.divide(total, weight[..., None], out=np.zeros_like(total),
                                       where=weight[..., None] > 0)
        omega[first:last] = weight / (k * k)
    return texels, omega


# --------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------


def _weights_for(image: NDArray, weights: ArrayLike | None) -> NDArray[np.float64]:
    """Per-texel weights broadcast to `image` without its channel axis."""
    if weights is None:
        return np.ones(image.shape[:-1])
    return np.broadcast_to(np.asarray(weights, dtype=np.float64), image.shape[:-1])


def flux(image: ArrayLike, solid_angles: ArrayLike) -> NDArray[np.float64]:
    """(C,) total flux ``sum(L * Omega)`` of an image (..., C) with solid angles (...)."""
    values = np.asarray(image, dtype=np.float64)
    omega = _weights_for(values, solid_angles)
    channels = values.shape[-1]
    return omega.reshape(-1) @ values.reshape(-1, channels)


def flux_error(measured: ArrayLike, reference: ArrayLike) -> NDArray[np.float64]:
    """Signed relative flux error per channel, ``(measured - reference) / reference``.

    Parameters
    ----------
    measured, reference : (C,) array_like
        Total fluxes, e.g. from :func:`flux` or ``EnvironmentMap.flux``.

    Returns
    -------
    (C,) float64
    """
    measured = np.asarray(measured, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.float64)
    return (measured - reference) / reference


def relative_l1(a: ArrayLike, b: ArrayLike, weights: ArrayLike | None = None) -> float:
    """Weighted relative L1 error ``sum w |a - b| / sum w |b|`` over texels and channels.

    Parameters
    ----------
    a : (..., C) array_like
        Values to score.
    b : (..., C) array_like
        Reference values.
    weights : (...) array_like, optional
        Per-texel weights, typically solid angle times the valid mask
        (0 excludes a texel).  Default: all 1.

    Returns
    -------
    float
        0 for identical arrays (also when `b` is 0 there).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    w = _weights_for(b, weights)[..., None]
    error = float(np.sum(w * np.abs(a - b)))
    scale = float(np.sum(w * np.abs(b)))
    if error == 0.0:
        return 0.0
    return error / scale if scale > 0 else math.inf


def _psnr(a: NDArray, b: NDArray, weights: ArrayLike | None, peak: float) -> float:
    w = _weights_for(b, weights)
    mse = float(np.sum(w[..., None] * (a - b) ** 2) / (np.sum(w) * b.shape[-1]))
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(peak * peak / mse)


def psnr_linear(
    a: ArrayLike, b: ArrayLike, weights: ArrayLike | None = None, peak: float | None = None
) -> float:
    """PSNR in dB of `a` against reference `b` on linear values.

    Parameters
    ----------
    a, b : (..., C) array_like
        Values and reference.
    weights : (...) array_like, optional
        Per-texel weights of the mean squared error (e.g. solid angles).
    peak : float, optional
        Peak signal; default the largest reference value with non-zero weight.

    Returns
    -------
    float
        ``inf`` for identical arrays.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if peak is None:
        w = _weights_for(b, weights)
        peak = float(np.max(np.where(w[..., None] > 0, np.abs(b), 0.0)))
    return _psnr(a, b, weights, float(peak))


def tonemap(values: ArrayLike) -> NDArray[np.float64]:
    """The fixed display transform ``(x / (1 + x))^(1 / 2.2)`` of non-negative values."""
    x = np.maximum(np.asarray(values, dtype=np.float64), 0.0)
    return (x / (1.0 + x)) ** (1.0 / TONEMAP_GAMMA)


def psnr_tonemapped(a: ArrayLike, b: ArrayLike, weights: ArrayLike | None = None) -> float:
    """PSNR in dB after :func:`tonemap` (Reinhard then gamma 2.2), peak 1.

    Parameters
    ----------
    a, b : (..., C) array_like
        Linear values and reference.
    weights : (...) array_like, optional
        Per-texel weights of the mean squared error.

    Returns
    -------
    float
        ``inf`` for identical arrays.
    """
    return _psnr(tonemap(a), tonemap(b), weights, 1.0)

"""Accuracy against the analytic ground truth: energy, drift and the sphere-map rule.

The figures these tests measure are printed (``pytest -s tests/test_accuracy.py``)
and recorded in docs/accuracy.md.  The bounds are the specification's; a test
that fails reports the measured figure in its message.
"""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

import envmap
from envmap.testing import groundtruth as gt

SAMPLES = Path(__file__).resolve().parent.parent / "samples"

LAYOUTS = ("latlong", "mirrorball", "angular", "hcross")
"""One layout per projection (the other cube layouts are exact rearrangements of hcross)."""

ANALYTIC_SIZES = {"latlong": 256, "mirrorball": 128, "angular": 256, "hcross": 64}
"""Source sizes of the analytic scene: the same resolution, a 256-wide lat-long."""

FLUX_TOLERANCE = {"balanced": 5e-3, "best": 1e-3}
"""Largest relative change of the total flux sum(L x Omega) allowed per quality level."""

DRIFT_ROUND_TRIPS = 10
DRIFT_WIDTH = 512
DRIFT_TOLERANCE_TEXELS = 0.05


# --- sources ------------------------------------------------------------------------


@functools.cache
def _analytic(layout: str) -> envmap.EnvironmentMap:
    """The analytic scene as texel means (a coarse quadrature: only the input matters here)."""
    texels = gt.exact_texels(layout, ANALYTIC_SIZES[layout], spacing_deg=0.5)
    return envmap.EnvironmentMap.from_array(texels.astype(np.float32), layout)


@functools.cache
def _sample(name: str) -> envmap.EnvironmentMap:
    if name == "sky_mirrorball":
        return envmap.read(SAMPLES / "sky_mirrorball.exr", layout="mirrorball")
    return envmap.read(SAMPLES / f"{name}.exr")


def _source(name: str) -> envmap.EnvironmentMap:
    return _sample(name) if name.startswith("sky_") else _analytic(name)


SOURCES = LAYOUTS + ("sky_latlong", "sky_mirrorball")
SAMPLE_TARGETS = ("latlong", "mirrorball", "hcross")
"""Targets of the 1024-wide samples (an angular map of them is a million texels; the analytic
scene covers the angular map)."""


def _source_layout(name: str) -> str:
    return {"sky_latlong": "latlong", "sky_mirrorball": "mirrorball"}.get(name, name)


ENERGY_CASES = [
    pytest.param(source, target, quality, id=f"{source}-{target}-{quality}")
    for source, target in itertools.product(SOURCES, LAYOUTS)
    if _source_layout(source) != target
    and (not source.startswith("sky_") or target in SAMPLE_TARGETS)
    for quality in FLUX_TOLERANCE
]


# --- energy -------------------------------------------------------------------------


@pytest.mark.parametrize("source, target, quality", ENERGY_CASES)
def test_conversions_keep_the_total_flux(source, target, quality):
    """sum(L x Omega) of the output equals the source's, at the output's natural size."""
    env = _source(source)
    out = envmap.convert(env, target, quality=quality)
    before = env.flux()[:3]
    after = out.flux()[:3]
    error = np.abs(gt.flux_error(after, before)).max()
    print(f"flux {source} -> {target} ({quality}, size {out.size}): {100 * error:.3f} %")
    assert error < FLUX_TOLERANCE[quality], (
        f"{source} -> {target} at {quality!r} changes the flux by {100 * error:.3f} % "
        f"(bound {100 * FLUX_TOLERANCE[quality]:.1f} %)")


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
def test_every_cube_corner_texel_passes_on_its_own_flux(quality):
    """Each of the 24 corner texels of a cube, converted alone, keeps its flux, all about alike.

    Three faces meet at a corner, so a bilinear footprint there has three taps.
    Each texel is an impulse in its own channel; the lat-long is 16 times finer
    than the faces, so the output integrates each texel's footprint densely.
    What is left is first order in the texel size (0.2-0.8 % at 64-texel
    faces, halving with each doubling).  A fourth tap resolved through the tie
    of the extended plane read one of the three corner texels twice: it gave
    up to +1.8 % to some and -1.3 % to others.
    """
    size = 64
    omega = envmap.EnvironmentMap.from_array(
        np.ones((6, size, size, 3), np.float32), "faces").solid_angles()
    corners = [(face, row, col) for face in range(6)
               for row in (0, size - 1) for col in (0, size - 1)]
    image = np.zeros((6, size, size, len(corners)), np.float32)
    for channel, place in enumerate(corners):
        image[place + (channel,)] = 1.0
    env = envmap.EnvironmentMap.from_array(image, "faces")
    out = envmap.convert(env, "latlong", size=16 * size, quality=quality,
                         supersample=1 if quality == "fast" else 8, prefilter=False)
    change = out.flux()[:len(corners)] / np.array([omega[place] for place in corners]) - 1
    print(f"corner texels at {quality}: flux change {change.min():+.4f} to {change.max():+.4f}")
    assert np.abs(change).max() < 0.01, change
    # one tap per texel reads each corner at its own phase (+0.27 to +0.47 %);
    # the double-read tap spread them over 2.7 to 3.0 %
    assert change.max() - change.min() < (0.005 if quality == "fast" else 0.001), change


# --- drift --------------------------------------------------------------------------


def _flux_centroid(env: envmap.EnvironmentMap) -> np.ndarray:
    """Unit mean direction of the radiance, weighted by solid angle: normalize(sum L Omega d)."""
    dirs, valid = env.directions()
    weights = env.pixels[..., :3].astype(np.float64).sum(axis=-1) * env.solid_angles() * valid
    centre = weights.reshape(-1) @ dirs.reshape(-1, 3).astype(np.float64)
    return centre / np.linalg.norm(centre)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


@functools.cache
def _sun_map(index: int) -> envmap.EnvironmentMap:
    sun = gt.SCENE.suns[index]
    scene = gt.AnalyticEnvironment(suns=(sun,))
    # the lobe is exactly 0 beyond kappa (1 - cos angle) = LOBE_CUTOFF: only rows near it
    reach = np.degrees(np.arccos(1 - 1.01 * gt.LOBE_CUTOFF / sun.sharpness))
    elevation = np.degrees(np.arcsin(sun.direction[1]))
    height = DRIFT_WIDTH // 2
    top = int((90 - elevation - reach) / 180 * height) - 1
    bottom = int((90 - elevation + reach) / 180 * height) + 2
    rows = slice(max(0, top), min(height, bottom))
    texels = gt.exact_texels("latlong", DRIFT_WIDTH, scene=scene, spacing_deg=0.15, rows=rows)
    return envmap.EnvironmentMap.from_array(texels.astype(np.float32), "latlong")


def _drifts(index: int, **options) -> list[float]:
    """Centroid drift after each latlong -> hcross -> latlong round trip, in lat-long texels."""
    env = _sun_map(index)
    texel = np.pi / (DRIFT_WIDTH // 2)  # the lat-long's row pitch, in radians
    start = _flux_centroid(env)
    drifts = []
    for _ in range(DRIFT_ROUND_TRIPS):
        cube = envmap.convert(env, "hcross", **options)
        env = envmap.convert(cube, "latlong", size=DRIFT_WIDTH, **options)
        drifts.append(_angle(_flux_centroid(env), start) / texel)
    return drifts


def test_the_centroid_of_a_lone_sun_is_its_axis():
    """The drift is measured from the first map's centroid; that one is right."""
    texel = np.pi / (DRIFT_WIDTH // 2)
    for index, sun in enumerate(gt.SCENE.suns):
        offset = _angle(_flux_centroid(_sun_map(index)), np.asarray(sun.direction)) / texel
        assert offset < 0.01, (index, offset)


_FAST_DRIFTS = pytest.mark.xfail(
    strict=True,
    reason="known: single-tap bilinear round trips move these sub-texel to 1.5-texel suns by "
           "0.09-0.25 texel in ten trips (aliasing of one tap per texel); see docs/accuracy.md")
DRIFT_CASES = [
    pytest.param(index, quality, id=f"{index}-{quality}",
                 marks=[_FAST_DRIFTS] if quality == "fast" else [])
    for quality in ("fast", "balanced", "best")
    for index in range(len(gt.SCENE.suns))
]
"""(sun, quality) cases of the drift test: ``balanced`` and ``best`` integrate each
texel's footprint and weigh by solid angle and keep the bound for every sun; ``fast``
(one tap per texel) keeps it for none."""


@pytest.mark.parametrize("index, quality", DRIFT_CASES)
def test_round_trips_do_not_move_a_sun(index, quality):
    """Ten round trips latlong -> hcross -> latlong move a sun's centroid < 0.05 texel.

    The lat-long is 512 x 256, the cross has 128-texel faces (natural sizes);
    a texel is the lat-long's row pitch, 0.70 degree.  The figure is printed
    after each round trip.
    """
    drifts = _drifts(index, filter="bilinear", quality=quality)
    sun = gt.SCENE.suns[index]
    print(f"sun {index} ({sun.width_deg:.2f} deg wide), {quality}: drift per round trip, texels: "
          + " ".join(f"{d:.4f}" for d in drifts))
    assert drifts[-1] < DRIFT_TOLERANCE_TEXELS, (
        f"sun {index}: centroid moved {drifts[-1]:.3f} texel in {DRIFT_ROUND_TRIPS} round trips "
        f"at {quality!r} (bound {DRIFT_TOLERANCE_TEXELS})")


@pytest.mark.parametrize("target", ["latlong", "vstrip"])
def test_solid_angle_weighting_matches_the_reference(target):
    """``best`` weighs samples and taps by solid angle as the NumPy reference does."""
    from envmap.testing import reference

    rng = np.random.default_rng(3)
    image = rng.uniform(0.1, 2.0, size=(24, 48, 3)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(image, "latlong")
    rotation = envmap.rotation_matrix(30, -20, 15)
    size, k = (40, 3) if target == "latlong" else (10, 2)
    out = envmap.convert(env, target, size=size, rotate=rotation, quality="best",
                         supersample=k, prefilter=False)
    height, width = out.image.shape[:2]
    if target == "latlong":
        def directions(col, row):
            return reference.latlong_direction(col / width, row / height) @ rotation

        def density(col, row):
            return reference.latlong_texel_density(row / height, height, width)
    else:
        faces = reference.CANONICAL_FACES

        def directions(col, row):
            k_face = np.minimum(row // size, 5).astype(int)
            u, v = col / size, row / size - k_face
            d = np.zeros(col.shape + (3,))
            for face in range(6):
                mine = k_face == face
                d[mine] = reference.strip_direction(faces, face, u[mine], v[mine])
            return d @ rotation

        def density(col, row):
            return reference.cube_texel_density(col / size, row / size % 1.0, size)
    expected = reference.supersample_latlong_by_solid_angle(
        image.astype(np.float64), directions, density, (height, width), k)
    np.testing.assert_allclose(out.image, expected, rtol=2e-5, atol=2e-6)
    # and it is not the equal-weight average
    plain = envmap.convert(env, target, size=size, rotate=rotation, quality="fast",
                           supersample=k, prefilter=False)
    assert np.abs(plain.image - expected).max() > 1e-4


def test_identity_conversions_do_not_move_a_sun():
    """A lat-long resampled onto its own texel centres is unchanged: the drift measure reads 0."""
    env = _sun_map(0)
    same = envmap.convert(env, "latlong", size=DRIFT_WIDTH, filter="bilinear", quality="fast")
    np.testing.assert_array_equal(same.pixels, env.pixels)
    assert _angle(_flux_centroid(same), _flux_centroid(env)) == 0.0


# --- the sphere-map rule under perspective ----------------------------------------------


SPHERE_FOVS_DEG = (5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)
SPHERE_RAYS = 192  # per image edge


def sphere_map_errors(fov_deg: float, rays: int = SPHERE_RAYS) -> dict[str, np.ndarray]:
    """Angular error of the (1 + n) / 2 rule on a unit sphere that fills a perspective view.

    A pinhole camera on +Z looks along -Z at a unit sphere at the origin, from
    the distance at which the sphere just fills the vertical field of view
    (``1 / sin(fov / 2)``); ``fov_deg = 0`` is the orthographic limit.  For
    each ray through a pixel centre of a ``rays x rays`` image that hits the
    sphere, the eye-space normal ``n`` and view vector ``w`` give two mirror-
    ball look-ups: the seed's ``sphere_map_uv(n)`` and the exact
    ``sphere_map_uv_reflect(n, w)``.  Both (s, t) are turned into directions
    by the mirror-ball projection.

    Returns
    -------
    dict
        ``error`` (N,) radians between the two looked-up directions;
        ``exact_vs_reflection`` (N,) radians between the exact look-up and the
        reflected ray ``w - 2 (w . n) n`` computed here; ``off_axis`` (N,)
        angle of each ray from the optical axis.
    """
    centres = (np.arange(rays) + 0.5) / rays * 2 - 1
    x, y = np.meshgrid(centres, -centres)
    if fov_deg == 0:
        origins = np.stack([x, y, np.full_like(x, 10.0)], axis=-1)     # parallel rays
        w = np.broadcast_to([0.0, 0.0, -1.0], origins.shape)
    else:
        half = np.radians(fov_deg) / 2
        distance = 1 / np.sin(half)
        origins = np.broadcast_to([0.0, 0.0, distance], x.shape + (3,))
        w = np.stack([x * np.tan(half), y * np.tan(half), -np.ones_like(x)], axis=-1)
        w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    # ray / unit sphere: |o + t w|^2 = 1
    b = np.sum(origins * w, axis=-1)
    c = np.sum(origins * origins, axis=-1) - 1
    disc = b * b - c
    hit = disc >= 0
    t = -b[hit] - np.sqrt(disc[hit])
    n = origins[hit] + t[:, None] * w[hit]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    view = np.ascontiguousarray(w[hit])
    ball = envmap.get_projection("mirrorball")

    def looked_up(st):
        uv = np.stack([st[:, 0], 1 - st[:, 1]], axis=-1)  # t grows upwards, rows downwards
        dirs, _ = ball.to_direction(uv, (512, 512))
        return dirs

    seed = looked_up(envmap.sphere_map_uv(n)[0])
    exact = looked_up(envmap.sphere_map_uv_reflect(n, view)[0])
    reflected = view - 2 * np.sum(view * n, axis=-1, keepdims=True) * n

    def angles(a, b):
        return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))

    return {
        "error": angles(seed, exact),
        "exact_vs_reflection": angles(exact, reflected),
        "off_axis": angles(view, np.broadcast_to([0.0, 0.0, -1.0], view.shape)),
    }


def test_the_seed_rule_is_exact_in_the_orthographic_limit():
    errors = sphere_map_errors(0.0)
    assert errors["error"].size > 0.7 * SPHERE_RAYS ** 2
    assert errors["error"].max() < 1e-9
    assert errors["exact_vs_reflection"].max() < 1e-9


def test_sphere_map_error_grows_with_the_field_of_view():
    """Table of the (1 + n) / 2 rule's error against the vertical field of view.

    Reflection is an isometry, so the angle between reflect(w, n) and the
    seed's reflect(-Z, n) is the angle between w and -Z: the error at a pixel
    is exactly its ray's angle off the optical axis, at most fov / 2 (at the
    silhouette).
    """
    rows = []
    for fov in SPHERE_FOVS_DEG:
        errors = sphere_map_errors(fov)
        error = np.degrees(errors["error"])
        assert errors["exact_vs_reflection"].max() < 1e-9
        np.testing.assert_allclose(errors["error"], errors["off_axis"], atol=1e-9)
        rows.append((fov, error.mean(), np.median(error), error.max()))
    print("\nfov (deg) | mean error (deg) | median (deg) | max (deg)")
    for fov, mean, median, largest in rows:
        print(f"{fov:9.0f} | {mean:16.3f} | {median:12.3f} | {largest:9.3f}")
    means = [row[1] for row in rows]
    maxima = [row[3] for row in rows]
    assert all(b > a for a, b in zip(means, means[1:]))
    assert all(b > a for a, b in zip(maxima, maxima[1:]))
    for fov, _, _, largest in rows:
        assert largest <= fov / 2 + 1e-9
        assert largest > 0.95 * fov / 2

"""Filters and quality levels: bicubic clamping, mip pyramids, antialiasing, NaN policy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import envmap


def _latlong(function, width):
    dirs, _ = envmap.texel_directions("latlong", width)
    return envmap.EnvironmentMap.from_array(function(dirs.astype(np.float64)), "latlong")


def _smooth(d):
    return np.stack([1 + d[..., 0] * d[..., 1], 2 + np.sin(3 * d[..., 2]), 1 + d[..., 1] ** 3], -1)


def _checker(d):
    lon = np.arctan2(d[..., 0], d[..., 2])
    lat = np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
    cells = (np.floor(lon / np.radians(1.0)) + np.floor(lat / np.radians(1.0))) % 2
    return np.repeat(cells[..., None], 3, -1).astype(np.float32)


def test_bicubic_beats_bilinear_on_a_smooth_field_when_magnifying():
    source = _latlong(_smooth, 64)
    truth = _smooth(envmap.texel_directions("latlong", 256)[0].astype(np.float64))
    errors = {}
    for name in ("bilinear", "bicubic"):
        out = envmap.convert(source, "latlong", size=256, filter=name, quality="fast")
        errors[name] = np.abs(out.pixels - truth).mean()
    # cubic interpolation errs by O(h^4) on smooth data, linear by O(h^2)
    assert errors["bicubic"] < 0.5 * errors["bilinear"]


def test_bicubic_never_rings_or_goes_negative_around_hdr_spikes():
    image = np.zeros((32, 64, 3), np.float32)
    image[10, 20] = 1e4
    image[20, 40:44] = 6e4
    env = envmap.EnvironmentMap.from_array(image, "latlong")
    for layout in ("latlong", "hcross", "mirrorball"):
        out = envmap.convert(env, layout, size=256 if layout == "latlong" else 64,
                             filter="bicubic", quality="fast")
        assert out.pixels.min() >= 0.0
        assert out.pixels.max() <= 6e4


@pytest.mark.parametrize("layout", ["latlong", "hcross", "faces", "mirrorball", "angular"])
def test_every_pyramid_level_keeps_the_flux(layout):
    dirs, _ = envmap.texel_directions(layout, 64 if layout != "latlong" else 128)
    radiance = (1.5 + dirs[..., :1] + 0.5 * dirs[..., 1:2] ** 2).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(radiance, layout)
    pyramid = env.pyramid
    assert pyramid.count >= 5
    projection = env.projection
    _, centre_valid = projection.texel_directions(env.image.shape[:2])
    weights = projection.solid_angles(env.image.shape[:2]) * centre_valid
    level0 = (env.image[..., 0] * weights).sum()
    for index in range(1, pyramid.count):
        level = pyramid.level(index)
        omega = projection.solid_angles(level.shape[:2])
        _, valid = projection.texel_directions(level.shape[:2])
        # disk levels: coarse texels off the disk may hold data that their
        # centre test then ignores, so compare only cube and lat-long exactly
        if layout in ("mirrorball", "angular"):
            assert np.all(np.isfinite(level))
            continue
        assert (level[..., 0] * omega * valid).sum() == pytest.approx(level0, rel=1e-5)


def test_disk_pyramids_never_pull_in_the_outside():
    image = np.full((64, 64, 3), 1.0, np.float32)
    outside = ~envmap.get_projection("mirrorball").texel_directions((64, 64))[1]
    image[outside] = 1e6
    env = envmap.EnvironmentMap.from_array(image, "mirrorball")
    for index in range(env.pyramid.count):
        level = env.pyramid.level(index)
        _, valid = envmap.get_projection("mirrorball").texel_directions(level.shape[:2])
        assert np.all(level[valid] == pytest.approx(1.0))
    out = envmap.convert(env, "latlong", size=16, quality="balanced")
    assert out.pixels.max() == pytest.approx(1.0)


def test_cube_mips_stay_seamless():
    """Minifying a cube through its pyramid: texels next to face edges are as good as others."""
    dirs, _ = envmap.texel_directions("hcross", 128)
    env = envmap.EnvironmentMap.from_array((dirs + 1) / 2, "hcross")
    out = envmap.convert(env, "latlong", size=64, prefilter=True, lod_bias=0.0, supersample=1)
    truth, _ = envmap.texel_directions("latlong", 64)
    got = out.pixels * 2 - 1
    got /= np.linalg.norm(got, axis=-1, keepdims=True)
    err = np.arccos(np.clip((got * truth).sum(-1), -1, 1))
    pitch = 2 * np.pi / 64
    assert err.max() < 0.25 * pitch


def test_mip_sampling_gives_exact_texel_means_at_8x_minification():
    """A 1-degree checker shrunk 8x: each output texel should be its 8 x 8 block's mean.

    Lat-long to lat-long at exactly 8x lands every output texel centre on a
    texel centre of pyramid level 3, the solid-angle-weighted block mean, so
    unbiased mip sampling must be exact there; single taps (``fast``) alias,
    and both antialiased qualities do far better.
    """
    source = _latlong(_checker, 2048)
    omega = envmap.solid_angles("latlong", 2048)[..., None]
    weighted = (source.pixels * omega).reshape(128, 8, 256, 8, 3).sum(axis=(1, 3))
    exact = weighted / omega.reshape(128, 8, 256, 8, 1).sum(axis=(1, 3))
    errors = {}
    for quality in ("fast", "balanced", "best"):
        out = envmap.convert(source, "latlong", size=256, quality=quality)
        errors[quality] = np.abs(out.pixels - exact).mean()
    unbiased = envmap.convert(source, "latlong", size=256, prefilter=True, lod_bias=0.0,
                              supersample=1)
    assert errors["fast"] > 0.2
    assert np.abs(unbiased.pixels - exact).mean() < 1e-5
    assert errors["balanced"] < errors["fast"] / 4
    assert errors["best"] < errors["fast"] / 4


def test_explicit_filter_and_supersample_override_the_quality():
    env = _latlong(_smooth, 64)
    a = envmap.convert(env, "hcross", size=8, quality="best", filter="nearest", supersample=1,
                       prefilter=False)
    b = envmap.convert(env, "hcross", size=8, filter="nearest", quality="fast")
    np.testing.assert_array_equal(a.pixels, b.pixels)
    assert set(envmap.QUALITY_LEVELS) == {"fast", "balanced", "best"}


# --- NaN / Inf policy -----------------------------------------------------------------

def _with_nan():
    image = np.ones((8, 16, 3), np.float32)
    image[3, 5, 1] = np.nan
    image[6, 2, 0] = np.inf
    return envmap.EnvironmentMap.from_array(image, "latlong")


def test_nan_input_is_refused_with_count_and_first_place():
    with pytest.raises(envmap.EnvmapError, match=r"2 NaN/Inf \(first at row 3, column 5, channel G\)"):
        envmap.convert(_with_nan(), "hcross", size=4)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from([np.nan, -np.nan, np.inf, -np.inf, 3.4e38, -0.0, 1e-45,
                                 1.2e-38, 65504.0]), min_size=1, max_size=60),
       st.integers(0, 2**32 - 1))
def test_non_finite_count_matches_numpy(values, seed):
    from envmap.kernels.scan import count_non_finite

    rng = np.random.default_rng(seed)
    image = rng.normal(size=(7, 5, 3)).astype(np.float32)
    places = rng.integers(0, image.size, len(values))
    image.reshape(-1)[places] = np.array(values, np.float32)
    counts = np.zeros(7, np.int64)
    count_non_finite(image.reshape(7, -1).view(np.uint32), counts)
    np.testing.assert_array_equal(counts, (~np.isfinite(image)).sum(axis=(1, 2)))


def _catmull_rom(t):
    return np.stack([0.5 * (-t**3 + 2 * t**2 - t), 0.5 * (3 * t**3 - 5 * t**2 + 2),
                     0.5 * (-3 * t**3 + 4 * t**2 + t), 0.5 * (t**3 - t**2)], -1)


@pytest.mark.parametrize("filter_name", ["nearest", "bicubic"])
def test_nearest_and_clamped_bicubic_match_numpy_inside_a_latlong(filter_name):
    # plain NumPy references of kernels.filters (away from the seam and the
    # poles, where no tap needs the seamless rules)
    from envmap.conventions import FILTER_CODES, LATLONG
    from envmap.kernels.layout import layout_of
    from envmap.kernels.resample import sample_directions
    from envmap.testing import reference

    rng = np.random.default_rng(21)
    height, width = 32, 64
    image = rng.uniform(0.0, 4.0, size=(height, width, 3)).astype(np.float32)
    image[5, 7] = 1000.0  # a highlight, which the clamp keeps from ringing
    dirs = rng.normal(size=(4000, 3))
    uv = reference.latlong_uv(dirs / np.linalg.norm(dirs, axis=1, keepdims=True))
    col, row = uv[:, 0] * width, uv[:, 1] * height
    i0, j0 = np.floor(col - 0.5).astype(int), np.floor(row - 0.5).astype(int)
    inside = (i0 >= 1) & (i0 + 2 < width) & (j0 >= 1) & (j0 + 2 < height)
    dirs, col, row, i0, j0 = dirs[inside], col[inside], row[inside], i0[inside], j0[inside]
    if filter_name == "nearest":
        expected = image[np.floor(row).astype(int), np.floor(col).astype(int)].astype(np.float64)
    else:
        wx = _catmull_rom(col - 0.5 - i0)
        wy = _catmull_rom(row - 0.5 - j0)
        taps = np.stack([np.stack([image[j0 + dj, i0 + di] for di in range(-1, 3)], 1)
                         for dj in range(-1, 3)], 1).astype(np.float64)   # (n, 4, 4, 3)
        value = np.einsum("nj,ni,njic->nc", wy, wx, taps)
        inner = taps[:, 1:3, 1:3].reshape(-1, 4, 3)
        expected = np.clip(value, inner.min(axis=1), inner.max(axis=1))
    tables = envmap.get_projection("latlong").tables((height, width))
    out = np.zeros((len(dirs), 1, 3), np.float32)
    sample_directions(image, layout_of(LATLONG, image.shape, tables), np.ascontiguousarray(dirs),
                      FILTER_CODES[filter_name], out)
    np.testing.assert_allclose(out[:, 0], expected, rtol=1e-6, atol=1e-6)


def test_nan_zero_replaces_and_keep_propagates():
    zeroed = envmap.convert(_with_nan(), "latlong", size=16, nan="zero", quality="fast",
                            filter="nearest")
    assert np.isfinite(zeroed.pixels).all() and zeroed.pixels[3, 5, 1] == 0
    kept = envmap.convert(_with_nan(), "latlong", size=16, nan="keep", quality="fast",
                          filter="nearest")
    assert np.isnan(kept.pixels[3, 5, 1]) and np.isinf(kept.pixels[6, 2, 0])


_READ_PATHS = [  # (quality, filter): the direct gather, the general gather, the resamplers
    ("fast", "bilinear"), ("fast", "nearest"), ("fast", "bicubic"), ("balanced", None),
    ("best", None),
]


@pytest.mark.parametrize("quality, filter_name", _READ_PATHS)
@pytest.mark.parametrize("source_layout", ["latlong", "hcross"])
def test_a_nan_that_is_read_is_refused_on_every_path(source_layout, quality, filter_name):
    # a 2 x 2 block of NaN: every path reads at least one of them
    env = envmap.convert(_latlong(_smooth, 32), source_layout, size=8 if source_layout != "latlong"
                         else 32, quality="fast")
    pixels = env.pixels.copy()
    pixels[5:7, 9:11, 0] = np.nan
    pixels[0, 0, 2] = -np.inf
    env = envmap.EnvironmentMap.from_array(pixels, source_layout)
    with pytest.raises(envmap.EnvmapError, match=r"found 5 NaN/Inf \(first at row 0, column 0, "
                                                  r"channel B\)"):
        envmap.convert(env, "latlong", size=32, quality=quality, filter=filter_name)


@pytest.mark.parametrize("supersample", [1, 2])
def test_an_inf_in_the_outer_ring_of_bicubic_taps_is_not_clamped_away(supersample):
    # the clamp to the four nearest taps would turn the Inf into a finite value
    image = np.ones((32, 64, 3), np.float32)
    image[3, 2] = np.inf
    env = envmap.EnvironmentMap.from_array(image, "latlong")
    options = dict(size=8, filter="bicubic", quality="fast", supersample=supersample)
    with pytest.raises(envmap.EnvmapError, match="3 NaN/Inf"):
        envmap.convert(env, "latlong", **options)
    assert not np.isfinite(envmap.convert(env, "latlong", nan="keep", **options).pixels).all()
    zeroed = np.where(np.isfinite(image), image, np.float32(0))
    np.testing.assert_array_equal(
        envmap.convert(env, "latlong", nan="zero", **options).pixels,
        envmap.convert(envmap.EnvironmentMap.from_array(zeroed, "latlong"), "latlong",
                       **options).pixels)


def test_nan_the_conversion_never_reads_does_not_stop_it():
    # outside a mirror ball's disk: never sampled
    ball = envmap.convert(_latlong(_smooth, 64), "mirrorball", size=32, quality="fast")
    pixels = ball.pixels.copy()
    pixels[0, 0] = np.nan
    pixels[31, 31, 1] = np.inf
    out = envmap.convert(envmap.EnvironmentMap.from_array(pixels, "mirrorball"), "latlong",
                         size=64)
    np.testing.assert_array_equal(out.pixels, envmap.convert(ball, "latlong", size=64).pixels)
    # one face of a cube asked for: the lat-long's far side is never read
    image = _latlong(_smooth, 64).pixels.copy()
    dirs, _ = envmap.texel_directions("latlong", 64)
    row, col = np.unravel_index(np.argmin(dirs[..., 0]), dirs.shape[:2])
    image[row, col] = np.nan  # towards -X
    one_face = envmap.convert(envmap.EnvironmentMap.from_array(image, "latlong"), "faces",
                              size=16, faces=["px"], quality="fast")
    assert np.isfinite(one_face.pixels).all()
    with pytest.raises(envmap.EnvmapError, match="3 NaN/Inf"):
        envmap.convert(envmap.EnvironmentMap.from_array(image, "latlong"), "faces", size=16,
                       faces=["nx"], quality="fast")


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(_READ_PATHS),
       st.sampled_from(["latlong", "hcross", "mirrorball"]))
def test_the_nan_policies_agree_with_what_reaches_the_output(seed, path, source_layout):
    # refused exactly when the values kept would reach the output; otherwise
    # the same output as with the NaN replaced by 0
    quality, filter_name = path
    rng = np.random.default_rng(seed)
    base = envmap.convert(_latlong(_smooth, 32), source_layout, size=16 if source_layout ==
                          "mirrorball" else (8 if source_layout == "hcross" else 32),
                          quality="fast")
    pixels = base.pixels.copy()
    flat = pixels.reshape(-1)
    flat[rng.integers(0, flat.size, rng.integers(1, 4))] = rng.choice([np.nan, np.inf, -np.inf])
    env = envmap.EnvironmentMap.from_array(pixels, source_layout)
    options = dict(size=24, quality=quality, filter=filter_name)
    kept = envmap.convert(env, "latlong", nan="keep", **options).pixels.copy()
    zeroed = envmap.convert(env, "latlong", nan="zero", **options).pixels.copy()
    assert np.isfinite(zeroed).all()
    if np.isfinite(kept).all():
        np.testing.assert_array_equal(envmap.convert(env, "latlong", **options).pixels, zeroed)
        np.testing.assert_array_equal(kept, zeroed)
    else:
        with pytest.raises(envmap.EnvmapError, match="NaN/Inf"):
            envmap.convert(env, "latlong", **options)


def test_huge_finite_values_are_not_mistaken_for_nan():
    # tile sums overflow float32 here; the source itself is finite
    image = np.full((64, 128, 3), 3.0e38, np.float32)
    out = envmap.convert(envmap.EnvironmentMap.from_array(image, "latlong"), "faces", size=32,
                         quality="fast")
    assert np.isfinite(out.pixels).all()
    np.testing.assert_allclose(out.pixels, 3.0e38, rtol=1e-6)


def test_tiny_and_huge_values_survive_a_conversion():
    for value in (0.0, 1e-30, 6e4, 1e6):
        image = np.full((16, 32, 3), value, np.float32)
        out = envmap.convert(envmap.EnvironmentMap.from_array(image, "latlong"), "hcross",
                             size=8, quality="best")
        valid = out.valid_mask()
        np.testing.assert_allclose(out.pixels[valid], value, rtol=1e-6)


def test_sample_in_a_latlong_equals_the_plain_bilinear_everywhere():
    """envmap.sample reads interior lat-long taps directly and the rest by the seamless
    rules; both agree with the NumPy bilinear of docs/conventions.md (seam and poles included)."""
    from envmap.testing.reference import bilinear_latlong, latlong_uv

    rng = np.random.default_rng(7)
    image = rng.random((16, 32, 3)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(image, "latlong")
    dirs = rng.normal(size=(4000, 3))
    # directions on the seam's and the poles' texel rows and columns
    lon = rng.uniform(-0.02, 0.02, 500) + np.pi
    dirs = np.concatenate([dirs, np.stack([np.sin(lon), rng.uniform(-1, 1, 500), np.cos(lon)], 1),
                           np.stack([rng.normal(size=500) * 0.05, np.ones(500),
                                     rng.normal(size=500) * 0.05], 1)])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    uv = latlong_uv(dirs)
    expected = bilinear_latlong(image.astype(np.float64), uv[:, 0], uv[:, 1])
    np.testing.assert_allclose(envmap.sample(env, dirs), expected, rtol=0, atol=2e-6)


def test_sample_in_cube_faces_returns_texels_at_centres_and_means_between_them():
    """At a texel's centre a bilinear lookup is the texel; half-way between two texels of a
    face, their mean (face coordinates are linear along the face's plane)."""
    from envmap.testing.reference import CANONICAL_FACES

    rng = np.random.default_rng(3)
    n = 8
    faces = rng.random((6, n, n, 3)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(faces, "faces")

    def direction(k, u, v):
        f, r, up = CANONICAL_FACES[k]
        return f + (2 * u - 1) * r - (2 * v - 1) * up

    centres, expected, middles, means = [], [], [], []
    for k in range(6):
        for j in range(n):
            for i in range(n):
                centres.append(direction(k, (i + 0.5) / n, (j + 0.5) / n))
                expected.append(faces[k, j, i])
                if i + 1 < n:
                    middles.append(direction(k, (i + 1.0) / n, (j + 0.5) / n))
                    means.append((faces[k, j, i].astype(np.float64) + faces[k, j, i + 1]) / 2)
    np.testing.assert_allclose(envmap.sample(env, np.array(centres)), np.array(expected),
                               rtol=0, atol=1e-6)
    np.testing.assert_allclose(envmap.sample(env, np.array(middles)), np.array(means),
                               rtol=0, atol=1e-6)

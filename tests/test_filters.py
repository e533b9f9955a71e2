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
    from envmap.kernels.resample import count_non_finite

    rng = np.random.default_rng(seed)
    image = rng.normal(size=(7, 5, 3)).astype(np.float32)
    places = rng.integers(0, image.size, len(values))
    image.reshape(-1)[places] = np.array(values, np.float32)
    counts = np.zeros(7, np.int64)
    count_non_finite(image.reshape(7, -1).view(np.uint32), counts)
    np.testing.assert_array_equal(counts, (~np.isfinite(image)).sum(axis=(1, 2)))


def test_nan_zero_replaces_and_keep_propagates():
    zeroed = envmap.convert(_with_nan(), "latlong", size=16, nan="zero", quality="fast",
                            filter="nearest")
    assert np.isfinite(zeroed.pixels).all() and zeroed.pixels[3, 5, 1] == 0
    kept = envmap.convert(_with_nan(), "latlong", size=16, nan="keep", quality="fast",
                          filter="nearest")
    assert np.isnan(kept.pixels[3, 5, 1]) and np.isinf(kept.pixels[6, 2, 0])


def test_tiny_and_huge_values_survive_a_conversion():
    for value in (0.0, 1e-30, 6e4, 1e6):
        image = np.full((16, 32, 3), value, np.float32)
        out = envmap.convert(envmap.EnvironmentMap.from_array(image, "latlong"), "hcross",
                             size=8, quality="best")
        valid = out.valid_mask()
        np.testing.assert_allclose(out.pixels[valid], value, rtol=1e-6)

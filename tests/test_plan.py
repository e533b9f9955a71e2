"""The two-stage (plan + gather) path agrees with the one-pass kernel, cached or banded."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import envmap
import envmap.sampling.plan
from envmap.conventions import FILTER_CODES
from envmap.kernels.layout import layout_of
from envmap.kernels.resample import resample
from envmap.sampling.mipmap import single_level
from envmap.sampling.supersample import resample_supersampled

LAYOUTS = ("latlong", "mirrorball", "angular", "hcross", "vcross", "hstrip", "vstrip")


def _one_pass(env, to, size, filter_name, rotation, supersample=1, adaptive=(2.0, 2, 8),
              alpha=-1, fill=0.0, metric=False):
    source = env.projection
    target = envmap.get_projection(to)
    height, width = target.image_shape(size)
    pyramid = single_level(source, env.image)
    src = source.tables(env.image.shape[:2])
    dst = target.tables((height, width))
    out = np.zeros((height, width, env.channels), np.float32)
    resample(pyramid.levels, pyramid.offsets, pyramid.dims, pyramid.origins,
             layout_of(source.kind, env.image.shape, src), out,
             layout_of(target.kind, (height, width), dst), np.ascontiguousarray(rotation.T),
             FILTER_CODES[filter_name],
             supersample, np.array(adaptive, dtype=np.float64), False, 0.0, alpha, fill, 0,
             height, metric)
    return out


@pytest.mark.parametrize("source, target", list(itertools.product(LAYOUTS, LAYOUTS)))
def test_plan_and_gather_equal_the_one_pass_kernel(source, target):
    rng = np.random.default_rng(7)
    shape = envmap.get_projection(source).image_shape(16 if source != "latlong" else 32)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=shape + (3,)), source)
    rotation = envmap.rotation_matrix(25, -40, 10)
    size = 12 if target != "latlong" else 24
    for filter_name in ("nearest", "bilinear", "bicubic"):
        planned = envmap.convert(env, target, size=size, filter=filter_name, rotate=rotation,
                                 quality="fast")
        expected = _one_pass(env, target, size, filter_name, rotation)
        # plans hold the sample position in steps of 2^-16 texel (rounded; the
        # last step clamps): off by at most 2^-16 texel per axis; values in
        # [0, 1] change by at most ~1.5 per texel under these filters
        atol = 1.5 * 2 * 2.0**-16 + 1e-6
        np.testing.assert_allclose(planned.image, expected, atol=atol)


@pytest.mark.parametrize("source, target", list(itertools.product(LAYOUTS, LAYOUTS)))
def test_supersampled_stages_equal_the_one_pass_kernel(source, target):
    # envmap.sampling.supersample: the same k x k samples (fixed and adaptive k), the
    # disk rim rule, alpha and fill, through plan entries
    rng = np.random.default_rng(11)
    shape = envmap.get_projection(source).image_shape(16 if source != "latlong" else 32)
    pixels = rng.uniform(size=shape + (4,))
    env = envmap.EnvironmentMap.from_array(pixels, source, channel_names=("R", "G", "B", "A"))
    rotation = envmap.rotation_matrix(-35, 20, 70)
    size = 12 if target != "latlong" else 24
    projection = envmap.get_projection(target)
    shape = projection.image_shape(size)
    for supersample, adaptive, metric in ((3, (2.0, 2, 8), False), (0, (1.5, 2, 4), False),
                                          (3, (2.0, 2, 8), True), (0, (2.0, 4, 8), True)):
        # called directly: convert() keeps disk sources on the one-pass kernel
        staged = resample_supersampled(
            env.image, env.projection, projection, shape, np.ascontiguousarray(rotation.T),
            supersample, np.array(adaptive), env.alpha_channel, 0.25, [(0, shape[0])],
            lambda rows: None, 2, metric)
        expected = _one_pass(env, target, size, "bilinear", rotation, supersample, adaptive,
                             alpha=env.alpha_channel, fill=0.25, metric=metric)
        # sample positions in steps of 2^-16 texel, as for one-tap plans
        np.testing.assert_allclose(staged, expected, atol=1.5 * 2 * 2.0**-16 + 1e-6)


@pytest.mark.parametrize("supersample", [1, "adaptive"])
def test_samples_on_cube_edges_are_read_from_their_own_face(supersample):
    # a mirror ball's texels see directions with |x| = |y| exactly, on cube
    # edges; a plan entry rounded onto its cell's far edge was read from the
    # neighbouring face (values near 0 instead of the direction)
    dirs, _ = envmap.texel_directions("vstrip", 8)
    env = envmap.EnvironmentMap.from_array(dirs, "vstrip")
    out = envmap.convert(env, "mirrorball", size=32, quality="fast", supersample=supersample,
                         prefilter=False)
    expected = _one_pass(env, "mirrorball", 32, "bilinear", np.eye(3),
                         0 if supersample == "adaptive" else 1)
    np.testing.assert_allclose(out.image, expected, atol=1.5 * 2 * 2.0**-16 + 1e-6)


def test_more_samples_per_texel_than_a_batch_holds():
    # k^2 = 40000 > BATCH_SAMPLES: one texel a batch, with scratch to match
    from envmap.sampling.supersample import BATCH_SAMPLES

    assert 200**2 > BATCH_SAMPLES
    rng = np.random.default_rng(1)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=(16, 32, 3)), "latlong")
    out = envmap.convert(env, "hcross", size=2, supersample=200, quality="fast")
    expected = _one_pass(env, "hcross", 2, "bilinear", np.eye(3), 200)
    np.testing.assert_allclose(out.image, expected, atol=1.5 * 2 * 2.0**-16 + 1e-6)


def test_balanced_takes_the_staged_path_where_it_applies(monkeypatch):
    import importlib

    convert_module = importlib.import_module("envmap.convert")
    calls = []
    original = convert_module.resample_supersampled

    def spy(*args, **kwargs):
        calls.append(args[5])
        return original(*args, **kwargs)

    monkeypatch.setattr(convert_module, "resample_supersampled", spy)
    env = envmap.EnvironmentMap.from_array(np.ones((32, 64, 3), np.float32), "latlong")
    envmap.convert(env, "hcross", size=16)               # 1:1, balanced: staged
    envmap.convert(env, "hcross", size=4)                # minified: mip levels, one pass
    envmap.convert(env, "hcross", size=16, quality="best")  # solid-angle weights: staged
    envmap.convert(env, "hcross", size=16, filter="bicubic")  # bicubic: one pass
    assert calls == [0, 0]


def test_conversion_kernel_names_the_kernel_each_path_runs():
    from envmap.convert import conversion_kernel
    from envmap.kernels.plan import gather_direct, gather_general
    from envmap.kernels.resample import resample
    from envmap.kernels.supersample import average_subsamples

    env = envmap.EnvironmentMap.from_array(np.ones((32, 64, 3), np.float32), "latlong")
    assert conversion_kernel(env, "hcross", 16) is average_subsamples
    assert conversion_kernel(env, "hcross", 4) is resample          # mip levels
    assert conversion_kernel(env, "hcross", 16, quality="best") is average_subsamples
    assert conversion_kernel(env, "hcross", 4, quality="best") is resample  # mip levels
    assert conversion_kernel(env, "hcross", 16, quality="fast") is gather_direct
    assert conversion_kernel(env, "hcross", 16, "nearest", quality="fast") is gather_general
    assert conversion_kernel(env, "hcross", 16, supersample="x") is resample  # refused later
    ball = envmap.EnvironmentMap.from_array(np.ones((32, 32, 3), np.float32), "mirrorball")
    assert conversion_kernel(ball, "latlong", 64) is resample       # disk sources


def test_banded_plans_equal_cached_plans(monkeypatch):
    dirs, _ = envmap.texel_directions("latlong", 128)
    env = envmap.EnvironmentMap.from_array(dirs, "latlong")
    envmap.sampling.plan.clear_plans()
    cached = envmap.convert(env, "hcross", size=32, quality="fast")
    monkeypatch.setattr(envmap.sampling.plan, "PLAN_CACHE_BYTES", 1024)
    monkeypatch.setattr("envmap.convert.BAND_TEXELS", 100, raising=False)
    banded = envmap.convert(env, "hcross", size=32, quality="fast")
    np.testing.assert_array_equal(banded.pixels, cached.pixels)


def test_plans_are_reused_and_bounded():
    envmap.sampling.plan.clear_plans()
    env = envmap.EnvironmentMap.from_array(np.ones((16, 32, 3)), "latlong")
    envmap.convert(env, "hcross", size=8, quality="fast")
    envmap.convert(env, "hcross", size=8, quality="fast")
    assert len(envmap.sampling.plan._CACHE) == 1
    envmap.convert(env, "hcross", size=8, quality="fast", rotate=(10, 0, 0))
    assert len(envmap.sampling.plan._CACHE) == 2
    cached = sum(p.nbytes for p in envmap.sampling.plan._CACHE.values())
    assert cached <= envmap.sampling.plan.PLAN_CACHE_BYTES


def test_small_work_runs_on_one_thread_and_restores_the_count():
    import numba

    from envmap.kernels.jit import PARALLEL_MIN_NS, threads_for

    before = numba.get_num_threads()
    with threads_for(PARALLEL_MIN_NS - 1):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    with threads_for(PARALLEL_MIN_NS):
        assert numba.get_num_threads() == before
    with pytest.raises(RuntimeError):
        with threads_for(0):
            raise RuntimeError("inside")
    assert numba.get_num_threads() == before


def test_one_thread_and_all_threads_give_the_same_conversion(monkeypatch):
    """Small conversions run serially: the result must not depend on it."""
    dirs, _ = envmap.texel_directions("latlong", 256)
    env = envmap.EnvironmentMap.from_array(dirs, "latlong")
    envmap.sampling.plan.clear_plans()
    serial = envmap.convert(env, "hcross", size=64, quality="fast")
    monkeypatch.setattr("envmap.kernels.jit.PARALLEL_MIN_NS", 0)
    envmap.sampling.plan.clear_plans()
    parallel = envmap.convert(env, "hcross", size=64, quality="fast")
    np.testing.assert_array_equal(serial.pixels, parallel.pixels)


def _address(array):
    return array.__array_interface__["data"][0]


def test_output_memory_is_reused_only_once_nothing_refers_to_it():
    import envmap.sampling.buffers

    envmap.sampling.buffers.clear_buffers()
    rng = np.random.default_rng(3)
    first = envmap.EnvironmentMap.from_array(rng.uniform(size=(64, 128, 3)), "latlong")
    second = envmap.EnvironmentMap.from_array(rng.uniform(size=(64, 128, 3)), "latlong")

    kept = envmap.convert(first, "hcross", size=16, quality="fast")
    kept_copy = kept.pixels.copy()
    other = envmap.convert(second, "hcross", size=16, quality="fast")
    # a result the caller holds is never handed out again
    assert _address(other.pixels) != _address(kept.pixels)
    np.testing.assert_array_equal(kept.pixels, kept_copy)

    # nor is one that only a view of it keeps alive
    face = other.pixels[4:8]
    face_copy = face.copy()
    address = _address(other.pixels)
    del other
    third = envmap.convert(first, "hcross", size=16, quality="fast")
    assert _address(third.pixels) != address
    np.testing.assert_array_equal(face, face_copy)

    # once dropped, the memory serves the next conversion of that size
    address = _address(third.pixels)
    del third
    fourth = envmap.convert(second, "hcross", size=16, quality="fast")
    assert _address(fourth.pixels) == address
    np.testing.assert_array_equal(
        fourth.pixels, envmap.convert(second, "hcross", size=16, quality="fast").pixels)


def test_one_weighted_sample_per_texel_keeps_the_weights():
    # supersample=1 at a weighted level is not the unweighted one-tap plan
    rng = np.random.default_rng(2)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=(32, 64, 3)), "latlong")
    weighted = envmap.convert(env, "hcross", size=12, quality="balanced", supersample=1,
                              prefilter=False)
    expected = _one_pass(env, "hcross", 12, "bilinear", np.eye(3), 1, metric=True)
    np.testing.assert_allclose(weighted.image, expected, atol=1.5 * 2 * 2.0**-16 + 1e-6)
    plain = envmap.convert(env, "hcross", size=12, quality="fast")
    assert np.abs(weighted.image - plain.image).max() > 1e-4


def test_cube_copies_give_way_to_supersampling_or_a_rotation():
    from envmap.convert import conversion_kernel
    from envmap.kernels.plan import gather_general

    rng = np.random.default_rng(4)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=(6, 8, 8, 3)), "faces")
    copied = envmap.convert(env, "hcross")
    assert conversion_kernel(env, "hcross") is gather_general
    # every filter reads a texel centre as the texel itself
    for name in ("nearest", "bilinear", "bicubic"):
        assert conversion_kernel(env, "hcross", filter=name) is gather_general
        np.testing.assert_array_equal(envmap.convert(env, "hcross", filter=name).image,
                                      copied.image)
    for options in ({"supersample": 3}, {"rotate": (10, 0, 0)}):
        assert conversion_kernel(env, "hcross", **options) is not gather_general, options
        out = envmap.convert(env, "hcross", **options)
        assert np.abs(out.image - copied.image).max() > 1e-3, options

"""Supersampled conversions through texel footprints and cached stencils.

``envmap.kernels.footprints`` maps each destination texel by its corners and
stores, per texel, a window of source texels and uint16 weights (a stencil
plan, cached per geometry).  Checked here against the staged path, which
takes every sample's exact direction (itself tested against the one-pass
kernel in test_plan.py), and against plain NumPy.
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap
import envmap.sampling.supersample as supersample_module
from envmap.kernels import footprints
from envmap.sampling import plan as plan_module


def _ramp_latlong(height):
    """A lat-long whose texels hold their own (column, row) centre: bilinear reads positions."""
    j, i = np.mgrid[0:height, 0:2 * height] + 0.5
    return envmap.EnvironmentMap.from_array(np.stack([i, j, np.ones_like(i)], -1), "latlong")


def _ramp_faces(size):
    j, i = np.mgrid[0:6 * size, 0:size] + 0.5
    pixels = np.stack([i, j % size, np.ones_like(i)], -1).reshape(6, size, size, 3)
    return envmap.EnvironmentMap.from_array(pixels, "faces")


def _staged(monkeypatch, env, to, **options):
    """The conversion with every sample's own direction (footprints off)."""
    with monkeypatch.context() as patch:
        patch.setattr(supersample_module, "FOOTPRINT_TARGETS", ())
        return envmap.convert(env, to, **options).pixels


def _smooth_latlong(height, width):
    y, x = np.mgrid[0:height, 0:width] / np.array([height, width])[:, None, None]
    pixels = np.stack([np.sin(14 * np.pi * x) * np.cos(3 * np.pi * y) + 1.5,
                       np.cos(10 * np.pi * x + 2 * y) + 1.2,
                       1 + 0.5 * np.sin(11 * np.pi * y)], -1)
    return envmap.EnvironmentMap.from_array(pixels, "latlong")


@pytest.mark.parametrize("height, face", [(64, 32), (256, 128), (512, 256)])
def test_footprint_sample_positions_are_the_exact_ones(monkeypatch, height, face):
    # the ramp's value is the position a bilinear sample read: the footprints'
    # positions against the staged path's exact ones, away from the seam's jump
    env = _ramp_latlong(height)
    exact = _staged(monkeypatch, env, "faces", size=face, supersample=2)
    patch = envmap.convert(env, "faces", size=face, supersample=2).pixels
    # texels whose samples read both sides of the seam hold a blend of its jump
    # (2 * height), not a position: found by exact samples of the seam's columns
    seam = np.zeros((height, 2 * height, 3))
    seam[:, [0, -1]] = 1.0
    reads_seam = _staged(monkeypatch, envmap.EnvironmentMap.from_array(seam, "latlong"),
                         "faces", size=face, supersample=2)[..., 0] > 0
    away = (exact[..., 0] > 3) & (exact[..., 0] < 2 * height - 3) & ~reads_seam
    error = np.abs(patch - exact)[..., :2][away]
    # float32 holds positions up to 2 * height to 2^-24 relative (4 ulp allowed)
    assert error.max() <= 1e-3 + 4 * 2.0**-24 * 2 * height


@pytest.mark.parametrize("size, width", [(32, 128), (64, 256), (256, 1024)])
def test_footprint_positions_from_a_cube(monkeypatch, size, width):
    env = _ramp_faces(size)
    exact = _staged(monkeypatch, env, "latlong", size=width, supersample=2)
    patch = envmap.convert(env, "latlong", size=width, supersample=2).pixels
    # texels whose samples read two faces hold a blend of the ramp's jump between
    # them, not a position: found by exact samples of an image of face numbers
    numbers = np.broadcast_to(np.arange(6.0)[:, None, None, None], (6, size, size, 3))
    face = _staged(monkeypatch, envmap.EnvironmentMap.from_array(numbers, "faces"), "latlong",
                   size=width, supersample=2)[..., 0]
    one_face = np.abs(face - np.round(face)) < 1e-6
    inside = ((exact[..., 0] > 2) & (exact[..., 0] < size - 2)
              & (exact[..., 1] > 2) & (exact[..., 1] < size - 2) & one_face)
    assert np.abs(patch - exact)[..., :2][inside].max() <= 1e-3


@pytest.mark.parametrize("source, to, size, rotate", [
    ("latlong", "faces", 128, None),
    ("latlong", "hcross", 100, (30, 20, 10)),
    ("faces", "latlong", 512, None),
    ("faces", "vstrip", 150, (30, 20, 10)),
    ("faces", "latlong", 512, (-60, 45, 0)),
])
@pytest.mark.parametrize("quality", ["balanced", "best"])
def test_footprints_agree_with_exact_samples(monkeypatch, source, to, size, rotate, quality):
    env = _smooth_latlong(256, 512)
    if source == "faces":
        env = envmap.convert(env, "faces", size=128, quality="fast")
    exact = _staged(monkeypatch, env, to, size=size, quality=quality, rotate=rotate)
    patch = envmap.convert(env, to, size=size, quality=quality, rotate=rotate).pixels
    # the same samples and weights up to the patch's 1e-3 texel and the weights'
    # 1 / 65535 steps; the map changes by at most ~0.1 a texel
    np.testing.assert_allclose(patch, exact, atol=1e-3 * 0.1 + 64 / 65535 * 2.5e-2)
    assert np.abs(patch - exact).mean() < 2e-5


def test_stencil_weights_sum_to_one_and_constants_stay():
    env = envmap.EnvironmentMap.from_array(np.full((256, 512, 3), 3.25), "latlong")
    for to, size in (("faces", 128), ("vcross", 100)):
        out = envmap.convert(env, to, size=size)
        inside = out.pixels if to == "faces" else out.pixels[envmap.convert(
            env, to, size=size).pixels[..., 0] != 0]
        # weights k / 65535 summing to 1, each rounded to float32 and summed in
        # float32: within (cells + 1) roundings of 2^-24 of the constant
        np.testing.assert_allclose(inside, 3.25, rtol=(footprints.MAX_CELLS + 1) * 2.0**-24)
    key = [k for k in plan_module._CACHE if "stencils" in k]
    assert key
    stencils = plan_module._CACHE[key[-1]]
    cells = ((stencils.shapes & 15).astype(int) + 1) * ((stencils.shapes >> 4).astype(int) + 1)
    cells[stencils.bases < 0] = 0
    ends = np.cumsum(cells.ravel())
    sums = np.add.reduceat(stencils.weights.astype(np.int64), (ends - cells.ravel())[
        cells.ravel() > 0])
    assert np.all(sums == footprints.WEIGHT_SCALE)


def test_apply_equals_plain_numpy():
    # apply_stencils against the stencils read back and summed by NumPy
    rng = np.random.default_rng(3)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=(256, 512, 3)), "latlong")
    plan_module.clear_plans()
    out = envmap.convert(env, "faces", size=128).pixels.reshape(-1, 3)
    stencils = next(v for k, v in plan_module._CACHE.items() if "stencils" in k)
    flat = env.image.reshape(-1, 3).astype(np.float64)
    bases, shapes = stencils.bases.ravel(), stencils.shapes.ravel()
    offset = 0
    checked = 0
    for texel in range(0, bases.size):
        base = int(bases[texel])
        if base < 0:
            continue
        w, h = int(shapes[texel] & 15) + 1, int(shapes[texel] >> 4) + 1
        weights = stencils.weights[offset:offset + w * h].reshape(h, w) / 65535.0
        offset += w * h
        if texel % 97:
            continue
        taps = base + np.arange(h)[:, None] * 512 + np.arange(w)[None, :]
        expected = (weights[..., None] * flat[taps]).sum(axis=(0, 1))
        np.testing.assert_allclose(out[texel], expected, rtol=1e-5, atol=1e-6)
        checked += 1
    assert checked > 500


def test_cached_and_banded_plans_give_the_same_texels(monkeypatch):
    env = _smooth_latlong(256, 512)
    plan_module.clear_plans()
    cached = envmap.convert(env, "faces", size=128).pixels
    assert any("stencils" in k for k in plan_module._CACHE)
    again = envmap.convert(env, "faces", size=128).pixels
    np.testing.assert_array_equal(again, cached)
    monkeypatch.setattr(plan_module, "PLAN_CACHE_BYTES", 1024)
    plan_module.clear_plans()
    banded = envmap.convert(env, "faces", size=128, progress=lambda done, total: None).pixels
    np.testing.assert_array_equal(banded, cached)
    some = envmap.convert(env, "faces", size=128, faces=["py", "nz"]).pixels
    np.testing.assert_array_equal(some[[2, 5]], cached[[2, 5]])
    assert not some[[0, 1, 3, 4]].any()


def test_poles_seams_and_edges_go_to_exact_samples():
    plan_module.clear_plans()
    env = _smooth_latlong(512, 1024)
    envmap.convert(env, "faces", size=256)
    stencils = next(v for k, v in plan_module._CACHE.items() if "stencils" in k)
    face, rest = np.divmod(stencils.staged, 256 * 256)
    row, col = np.divmod(rest, 256)
    # beside the poles (the centres of faces +Y, -Y) and on the seam (-Z's
    # middle column, and its continuation from the poles across +Y and -Y)
    polar = np.isin(face, [2, 3]) & (np.hypot(row - 127.5, col - 127.5) < 40)
    seam = np.isin(face, [2, 3, 5]) & (np.abs(col - 127.5) < 2)
    assert np.all(polar | seam)
    assert 0 < stencils.staged.size < 0.01 * 6 * 256 * 256


@pytest.mark.parametrize("source, to, size", [("latlong", "faces", 128),
                                              ("faces", "latlong", 512)])
def test_sparse_stencils_equal_plain_numpy(source, to, size):
    # the texels beside the poles and across the seam of a lat-long, across the
    # edges of a cube, their taps listed one by one: weights summing to one, and
    # the blend against NumPy's sums
    rng = np.random.default_rng(5)
    env = envmap.EnvironmentMap.from_array(rng.uniform(size=(256, 512, 3)), "latlong")
    if source == "faces":
        env = envmap.EnvironmentMap.from_array(rng.uniform(size=(6, 128, 128, 3)), "faces")
    plan_module.clear_plans()
    out = envmap.convert(env, to, size=size).pixels.reshape(-1, 3)
    stencils = next(v for k, v in plan_module._CACHE.items() if "stencils" in k)
    assert stencils.sparse.size > 100
    assert np.all(stencils.bases.ravel()[stencils.sparse] == footprints.SPARSE_TEXEL)
    starts = stencils.sparse_starts
    assert starts[0] == 0 and starts[-1] == stencils.sparse_taps.size
    sums = np.add.reduceat(stencils.sparse_weights.astype(np.int64), starts[:-1])
    assert np.all(sums == footprints.WEIGHT_SCALE)
    flat = env.image.reshape(-1, 3).astype(np.float64)
    assert stencils.sparse_taps.min() >= 0 and stencils.sparse_taps.max() < flat.shape[0]
    for n, texel in enumerate(stencils.sparse):
        taps = stencils.sparse_taps[starts[n]:starts[n + 1]]
        weights = stencils.sparse_weights[starts[n]:starts[n + 1]] / 65535.0
        expected = (weights[:, None] * flat[taps]).sum(axis=0)
        np.testing.assert_allclose(out[texel], expected, rtol=1e-5, atol=1e-6)
    if source == "faces":
        # the cube edges' texels take their exact samples' taps, hardly any are staged
        assert stencils.staged.size < 0.05 * stencils.sparse.size
        return
    # where they are: beside the poles (faces +Y, -Y) and on the seam
    face, rest = np.divmod(stencils.sparse, 128 * 128)
    row, col = np.divmod(rest, 128)
    polar = np.isin(face, [2, 3]) & (np.hypot(row - 63.5, col - 63.5) < 40)
    seam = np.isin(face, [2, 3, 5]) & (np.abs(col - 63.5) < 2)
    assert np.all(polar | seam)

"""Strong minification keeps every texel's flux (envmap.sampling.flux).

From 16x on, balanced and best split each source texel's solid angle among
the output texels its footprint overlaps.  Checked with sub-texel suns up to
1e4 for every source layout into every destination, with constant maps, and
against block means computed here where the grids align.
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap

LAYOUTS = ["latlong", "faces", "hcross", "mirrorball", "angular"]
# sizes of a 16x minification from a source of equivalent lat-long width 1024
SOURCE_SIZES = {"latlong": 1024, "faces": 256, "hcross": 256, "mirrorball": 512,
                "angular": 1024}
TARGET_SIZES = {"latlong": 64, "faces": 16, "hcross": 16, "mirrorball": 32, "angular": 64}


def _sunny_latlong() -> envmap.EnvironmentMap:
    rng = np.random.default_rng(21)
    pixels = rng.uniform(0.05, 0.2, size=(512, 1024, 3))
    for _ in range(6):
        row, col = rng.integers(2, 510), rng.integers(0, 1024)
        pixels[row, col] = 10 ** rng.uniform(2, 4)          # one-texel suns, up to 1e4
    return envmap.EnvironmentMap.from_array(pixels, "latlong")


@pytest.fixture(scope="module")
def sources() -> dict[str, envmap.EnvironmentMap]:
    sky = _sunny_latlong()
    return {name: sky if name == "latlong" else
            envmap.convert(sky, name, size=SOURCE_SIZES[name], quality="fast")
            for name in LAYOUTS}


@pytest.mark.parametrize("quality", ["balanced", "best"])
@pytest.mark.parametrize("target", LAYOUTS)
@pytest.mark.parametrize("source", LAYOUTS)
def test_suns_keep_their_flux_at_16x(sources, source, target, quality):
    env = sources[source]
    out = envmap.convert(env, target, size=TARGET_SIZES[target], quality=quality,
                         rotate=(17, -8, 3))
    np.testing.assert_allclose(out.flux()[:3], env.flux()[:3], rtol=1e-4)


@pytest.mark.parametrize("target, size", [("vstrip", 8), ("mirrorball", 16), ("angular", 16),
                                          ("latlong", 16)])
def test_suns_keep_their_flux_at_64x(sources, target, size):
    env = sources["latlong"]
    out = envmap.convert(env, target, size=size)
    np.testing.assert_allclose(out.flux()[:3], env.flux()[:3], rtol=1e-4)


@pytest.mark.parametrize("target", LAYOUTS)
def test_constant_maps_stay_constant(target):
    env = envmap.EnvironmentMap.from_array(np.full((512, 1024, 3), 2.5), "latlong")
    out = envmap.convert(env, target, size=TARGET_SIZES[target], rotate=(40, 10, 0)).image
    inside = envmap.get_projection(target).support_mask(out.shape[:2])
    np.testing.assert_allclose(out[inside], 2.5, rtol=1e-6)


def test_aligned_grids_give_the_block_means():
    # lat-long 1024 -> 64: every output texel is a 16 x 16 block of source texels,
    # whose mean by solid angle (cos of each row's latitude, integrated) it must be
    rng = np.random.default_rng(4)
    pixels = rng.uniform(size=(512, 1024, 3))
    out = envmap.convert(envmap.EnvironmentMap.from_array(pixels, "latlong"), "latlong",
                         size=64).pixels
    edges = np.linspace(np.pi / 2, -np.pi / 2, 513)
    row_weight = np.sin(edges[:-1]) - np.sin(edges[1:])       # exact band areas / (2 pi / W)
    blocks = (pixels * row_weight[:, None, None]).reshape(32, 16, 64, 16, 3).sum(axis=(1, 3))
    weights = row_weight.reshape(32, 16).sum(axis=1)[:, None, None] * 16
    np.testing.assert_allclose(out, blocks / weights, rtol=1e-5)


def test_fast_and_explicit_samples_keep_sampling():
    # the flux path is the prefiltered levels' way of minifying: fast and an
    # explicit prefilter=False still take their samples
    env = _sunny_latlong()
    fast = envmap.convert(env, "vstrip", size=16, quality="fast")
    plain = envmap.convert(env, "vstrip", size=16, prefilter=False)
    flux = envmap.convert(env, "vstrip", size=16)
    assert not np.allclose(fast.pixels, flux.pixels, rtol=1e-3)
    assert not np.allclose(plain.pixels, flux.pixels, rtol=1e-3)

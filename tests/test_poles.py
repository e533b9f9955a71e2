"""Directions near the poles of a lat-long source stay where they are.

A lat-long whose texels hold their own direction, converted to a cube and
back: every texel must come back pointing where it points, to a tenth of an
output texel, over the whole sphere, poles included, at every quality. With a
mip level picked by a texel's area, the rows near a pole (texels 1/cos(lat)
times narrower than tall) were read from levels far coarser than their
latitude needed, whose solid-angle means sit towards the equator: balanced
moved them by 0.6 texel, best by 0.25 (docs/accuracy.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap
from envmap.testing import reference

SOURCE_WIDTH = 2048
BACK_WIDTH = 1024


@pytest.fixture(scope="module")
def direction_map() -> envmap.EnvironmentMap:
    height = SOURCE_WIDTH // 2
    u = (np.arange(SOURCE_WIDTH) + 0.5) / SOURCE_WIDTH
    v = (np.arange(height) + 0.5) / height
    dirs = reference.latlong_direction(*np.meshgrid(u, v))          # independent of envmap
    return envmap.EnvironmentMap.from_array(dirs.astype(np.float32), "latlong")


def round_trip_error(env, middle: str, size: int, quality: str) -> tuple[np.ndarray, np.ndarray]:
    """Angle (in output lat-long texels) between each texel and its own direction."""
    down = envmap.convert(env, middle, size=size, quality=quality)
    back = envmap.convert(down, "latlong", size=BACK_WIDTH, quality="fast").pixels
    back = back.astype(np.float64) / np.linalg.norm(back, axis=-1, keepdims=True)
    height = BACK_WIDTH // 2
    u = (np.arange(BACK_WIDTH) + 0.5) / BACK_WIDTH
    v = (np.arange(height) + 0.5) / height
    truth = reference.latlong_direction(*np.meshgrid(u, v))
    angle = np.arccos(np.clip(np.sum(back * truth, axis=-1), -1.0, 1.0))
    latitude = np.degrees(np.arcsin(np.clip(truth[..., 1], -1, 1)))
    return angle / (2 * np.pi / BACK_WIDTH), latitude


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
@pytest.mark.parametrize("middle, size", [("vstrip", 128), ("hcross", 128), ("faces", 256),
                                          ("angular", 512)])
def test_a_round_trip_keeps_every_direction_poles_included(direction_map, middle, size, quality):
    error, latitude = round_trip_error(direction_map, middle, size, quality)
    near_poles = np.abs(latitude) > 68
    assert np.percentile(error, 99) < 0.1
    assert np.percentile(error[near_poles], 99) < 0.1


def _angle_from_back() -> np.ndarray:
    """Degrees between each output texel's direction and -Z (the mirror ball's rim)."""
    height = BACK_WIDTH // 2
    u = (np.arange(BACK_WIDTH) + 0.5) / BACK_WIDTH
    v = (np.arange(height) + 0.5) / height
    truth = reference.latlong_direction(*np.meshgrid(u, v))
    return np.degrees(np.arccos(np.clip(-truth[..., 2], -1.0, 1.0)))


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
def test_a_mirror_ball_round_trip_keeps_the_directions_it_resolves(direction_map, quality):
    # a 512 ball holds the 20 degrees around -Z in its outer 4 pixels, where one
    # pixel spans 3-10 degrees (28 output texels): elsewhere, a tenth of a texel
    error, _ = round_trip_error(direction_map, "mirrorball", 512, quality)
    resolved = _angle_from_back() > 20
    assert np.percentile(error[resolved], 99) < 0.1


@pytest.mark.xfail(strict=True, reason="known: within 20 degrees of -Z (the outer 4 pixels of "
                   "a 512 ball) linear interpolation across the rim's stretch moves directions "
                   "by 1-20 output texels (p99 0.21 fast, 0.30 balanced over the sphere); "
                   "see docs/accuracy.md")
def test_a_mirror_ball_round_trip_keeps_every_direction(direction_map):
    error, _ = round_trip_error(direction_map, "mirrorball", 512, "balanced")
    assert np.percentile(error, 99) < 0.1


def test_a_latlong_to_latlong_minification_still_reads_levels_by_area(direction_map):
    """Lat-long targets are as narrow as their source near the poles: exact texel means."""
    out = envmap.convert(direction_map, "latlong", size=256, quality="balanced").pixels
    block = direction_map.pixels.reshape(128, 8, 256, 8, 3).astype(np.float64)
    # a row's solid angle is proportional to cos(latitude) = sin(pi (j + 1/2) / H)
    weight = np.sin(np.pi * (np.arange(1024) + 0.5) / 1024).reshape(128, 8, 1, 1, 1)
    means = (block * weight).sum(axis=(1, 3)) / (weight.sum(axis=1)[:, 0] * 8)
    # (the two pole rows' bilinear taps reach over the pole, by design)
    np.testing.assert_allclose(out[1:-1], means[1:-1], atol=2e-6)

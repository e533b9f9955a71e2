"""Merging exposures and views, scored against the radiance envmap.testing.photograph traced."""

from __future__ import annotations

import math

import numpy as np
import pytest

import envmap
from envmap.errors import PhotoError
from envmap.photo import (
    Circle,
    camera_from_fov,
    merge_exposures,
    merge_views,
    recover_response,
    srgb_response,
    unwrap,
    view_weights,
)
from envmap.testing.photograph import (
    SUN_RADIANCE,
    Shot,
    expose,
    sky,
    srgb_encode,
    take_photograph,
    with_photographer,
)

TIMES = tuple(4.0 ** -k for k in range(6))
"""Six exposures two stops apart, 1 s to 1/1024 s: the sun (radiance 400 x 0.8) clips in all but the last."""

WELL_EXPOSED = (0.05, 0.9)
"""A channel is well exposed in some exposure when its value there is in this range, unclipped."""


@pytest.fixture(scope="module")
def scene():
    shot = Shot(width=320, height=240, fov=40.0, centre=(160.0, 120.0), radius_px=100.0)
    return take_photograph(sky, shot, supersample=2)


def _well_exposed(radiance: np.ndarray, times=TIMES) -> np.ndarray:
    """(H, W, 3): channels in WELL_EXPOSED in at least one exposure where no channel clips."""
    low, high = WELL_EXPOSED
    well = np.zeros(radiance.shape, dtype=bool)
    for t in times:
        well |= (radiance * t >= low) & (radiance.max(axis=-1, keepdims=True) * t <= high)
    return well


def _sun(radiance: np.ndarray) -> np.ndarray:
    return radiance.max(axis=-1) > SUN_RADIANCE / 10.0


def test_linear_bracket_is_within_two_percent_and_keeps_the_sun(scene):
    truth = scene.radiance
    merged = merge_exposures([expose(scene, t) for t in TIMES], TIMES)
    well = _well_exposed(truth)
    assert well.mean() > 0.95
    relative = np.abs(merged.radiance - truth) / truth
    assert relative[well].max() <= 0.02
    sun = _sun(truth)
    assert sun.sum() > 10
    assert merged.radiance[sun].sum() / truth[sun].sum() == pytest.approx(1.0, abs=0.05)
    assert merged.saturated == 0


def test_noisy_linear_bracket(scene):
    truth = scene.radiance
    images = [expose(scene, t, noise=0.002, seed=k) for k, t in enumerate(TIMES)]
    merged = merge_exposures(images, TIMES)
    relative = np.abs(merged.radiance - truth) / truth
    assert relative[_well_exposed(truth)].mean() <= 0.02
    sun = _sun(truth)
    assert merged.radiance[sun].sum() / truth[sun].sum() == pytest.approx(1.0, abs=0.05)


def test_sixteen_bit_linear_codes_merge_like_floats(scene):
    images = [expose(scene, t, bits=16) for t in TIMES]
    merged = merge_exposures(images, TIMES)
    truth = scene.radiance
    relative = np.abs(merged.radiance - truth) / truth
    assert relative[_well_exposed(truth)].max() <= 0.02


@pytest.mark.parametrize("response", ["srgb", "recover"])
def test_eight_bit_bracket_is_within_two_percent(scene, response):
    truth = scene.radiance
    images = [expose(scene, t, bits=8) for t in TIMES]
    merged = merge_exposures(images, TIMES, response=response)
    relative = np.abs(merged.radiance - truth) / truth
    assert relative[_well_exposed(truth)].max() <= 0.02
    sun = _sun(truth)
    assert merged.radiance[sun].sum() / truth[sun].sum() == pytest.approx(1.0, abs=0.05)


def test_recovered_response_is_the_srgb_curve_the_bracket_was_encoded_with(scene):
    images = [expose(scene, t, bits=8) for t in TIMES]
    curve = recover_response(images, TIMES)
    codes = np.arange(20, 241)  # the curve's ends are bent by its smoothness term
    truth = srgb_response()[codes]
    assert np.abs(curve[codes] / truth[:, None] - 1.0).max() <= 0.02
    # the library's table against the curve written out here
    np.testing.assert_allclose(srgb_encode(truth) * 255.0, codes, atol=1e-9)


def test_noisy_eight_bit_bracket_through_the_recovered_response(scene):
    truth = scene.radiance
    images = [expose(scene, t, noise=0.002, bits=8, seed=k) for k, t in enumerate(TIMES)]
    merged = merge_exposures(images, TIMES, response="recover")
    relative = np.abs(merged.radiance - truth) / truth
    assert relative[_well_exposed(truth)].mean() <= 0.02
    sun = _sun(truth)
    assert merged.radiance[sun].sum() / truth[sun].sum() == pytest.approx(1.0, abs=0.05)


def test_pixels_clipped_in_every_exposure_are_counted(scene):
    truth = scene.radiance
    times = TIMES[:4]  # the shortest is 1/64 s: the sun clips in all of them
    merged = merge_exposures([expose(scene, t) for t in times], times)
    expected = int((truth.max(axis=-1) * min(times) >= 0.98).sum())
    assert expected > 10
    assert merged.saturated == expected
    assert "clipped in every exposure" in merged.summary()
    sun = _sun(truth)  # a lower bound: never more than the truth
    assert np.all(merged.radiance[sun] <= truth[sun] * 1.001)


def test_one_exposure_needs_no_time(scene):
    image = expose(scene, 0.5)
    merged = merge_exposures([image])
    np.testing.assert_array_equal(merged.radiance, image)


def test_bad_brackets_are_refused(scene):
    a, b = expose(scene, 1.0), expose(scene, 0.25)
    with pytest.raises(PhotoError, match="exposure times"):
        merge_exposures([a, b])
    with pytest.raises(PhotoError, match="one exposure time per image"):
        merge_exposures([a, b], [1.0])
    with pytest.raises(PhotoError, match="differ in size"):
        merge_exposures([a, b[:-1]], [1.0, 0.25])
    with pytest.raises(PhotoError, match="one kind"):
        merge_exposures([a, expose(scene, 0.25, bits=8)], [1.0, 0.25])
    with pytest.raises(PhotoError, match="seconds > 0"):
        merge_exposures([a, b], [1.0, -1.0])


# --- two views -----------------------------------------------------------------------


SIZE = 384
"""Lat-long width of the unwrapped views."""

PHOTOGRAPHER_DEG = 12.0
"""Angular radius of the dark disk each view has on its camera's axis."""


def _tone(x):
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return srgb_encode(x / (1.0 + x))


def _psnr(a, b) -> float:
    return float(10.0 * np.log10(1.0 / np.mean((a - b) ** 2)))


@pytest.fixture(scope="module")
def two_views():
    maps = []
    for yaw, centre in ((0.0, (330.0, 236.0)), (90.0, (302.0, 250.0))):
        shot = Shot(width=640, height=480, fov=40.0, centre=centre, radius_px=200.0, yaw=yaw)
        photo = take_photograph(with_photographer(sky, yaw, PHOTOGRAPHER_DEG), shot, supersample=2,
                                seed=int(yaw) + 1)
        camera = camera_from_fov(40.0, photo.radiance.shape)
        maps.append(unwrap(photo.radiance, Circle(*centre, 200.0), camera, size=SIZE,
                           reflectance=shot.reflectance).env)
    k = 3
    dirs, _ = envmap.texel_directions("latlong", SIZE * k)
    h, w = dirs.shape[:2]
    truth = sky(dirs.reshape(-1, 3).astype(np.float64)).reshape(h, w, 3)
    truth = truth.reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    return maps, truth


def test_two_views_cover_the_sphere_without_the_photographers(two_views):
    maps, truth = two_views
    merged = merge_views(maps, (0.0, 90.0), refine=False)
    assert merged.covered == pytest.approx(1.0, abs=1e-3)
    dirs, _ = envmap.texel_directions("latlong", SIZE)
    colour = merged.env.pixels[..., :3]
    for axis in ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0)):  # where the two cameras stood
        near = dirs @ np.array(axis) > math.cos(math.radians(PHOTOGRAPHER_DEG))
        assert near.sum() > 20
        np.testing.assert_allclose(colour[near].mean(axis=0), truth[near].mean(axis=0), rtol=0.02)
        assert colour[near].min() > 0.1  # nothing of the dark disk (0.02) is left
    # the single first view over its good region, for comparison
    single = maps[0].pixels
    good = (dirs[..., 2] > -math.cos(math.radians(20.0))) & (single[..., 3] > 0.999) & \
        (dirs[..., 2] < math.cos(math.radians(PHOTOGRAPHER_DEG + 2.0)))
    single_psnr = _psnr(_tone(single[..., :3])[good], _tone(truth)[good])
    whole_psnr = _psnr(_tone(colour), _tone(truth))
    assert single_psnr >= 35.0
    assert whole_psnr >= single_psnr - 3.0


def test_the_yaw_is_refined_on_the_overlap(two_views):
    maps, _ = two_views
    merged = merge_views(maps, (0.0, 85.0))
    assert merged.yaws[0] == 0.0
    assert merged.yaws[1] == pytest.approx(90.0, abs=0.5)


def test_bad_views_are_refused(two_views):
    maps, _ = two_views
    with pytest.raises(PhotoError, match="at least two"):
        merge_views(maps[:1], (0.0,))
    with pytest.raises(PhotoError, match="one yaw per view"):
        merge_views(maps, (0.0,))


def test_view_weights_drop_the_camera_and_the_rim():
    angles = np.radians(np.arange(0.0, 180.01, 0.5))
    dirs = np.stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)], axis=-1)
    weight = view_weights(dirs, camera_cone=20.0, rim_cone=30.0)
    degrees = np.degrees(angles)
    assert np.all(weight[degrees <= 20.0] == 0.0)
    assert np.all(weight[degrees >= 150.0] == 0.0)
    assert np.all(weight[(degrees > 20.0) & (degrees < 150.0)] > 0.0)
    middle = (degrees >= 30.0) & (degrees <= 140.0)  # past the feathers: falls with the angle
    assert np.all(np.diff(weight[middle]) < 0.0)

"""Finding the ball and unwrapping it through a real camera, scored against envmap.testing.photograph.

The synthetic photographs come from an independent ray tracer (a pinhole camera, a mirror
sphere, a cluttered backdrop); the environment they reflect is known in every direction,
so the unwrap is compared with the truth, not with envmap's own output.  The orthographic
limit is compared with today's ``mirrorball`` conversion.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import envmap
from envmap.errors import PhotoError
from envmap.photo import (
    Camera,
    Circle,
    ball_distance,
    camera_from_focal,
    camera_from_fov,
    camera_from_metadata,
    find_ball,
    unwrap,
)
from envmap.testing.photograph import Shot, backdrop, expose, sky, srgb_encode, take_photograph

SAMPLES = Path(__file__).resolve().parent.parent / "samples"

POSITIONS = [(400.0, 300.0), (240.0, 230.0), (555.0, 368.0)]
"""Ball centres in an 800x600 photograph: centred, and towards two corners (fully in frame)."""

GOOD_REGION_DEG = 20.0
"""The issue's well-seen region: more than this from the camera's own direction behind the ball."""


def tone(x: np.ndarray) -> np.ndarray:
    """A tone map for PSNR written here: x / (1 + x), then the sRGB curve."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return srgb_encode(x / (1.0 + x))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    return float(10.0 * np.log10(1.0 / np.mean((a - b) ** 2)))


def true_latlong(size: int, scene=sky, k: int = 4) -> np.ndarray:
    """The scene's mean over each texel of a lat-long (k x k directions a texel)."""
    dirs, _ = envmap.texel_directions("latlong", size * k)
    h, w = dirs.shape[:2]
    values = np.asarray(scene(dirs.reshape(-1, 3).astype(np.float64))).reshape(h, w, 3)
    return values.reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


@pytest.fixture(scope="module", params=POSITIONS, ids=["centre", "upper-left", "lower-right"])
def cluttered(request):
    shot = Shot(width=800, height=600, fov=40.0, centre=request.param, radius_px=205.0)
    photo = take_photograph(sky, shot, supersample=2, seed=3)
    return shot, expose(photo, 1.0, noise=0.01, seed=5)


# --- the camera -------------------------------------------------------------------


def test_fov_is_along_the_longer_side():
    camera = camera_from_fov(40.0, (600, 800, 3))
    assert camera.focal_px == pytest.approx(400.0 / math.tan(math.radians(20.0)))
    assert camera.fov == pytest.approx(40.0)
    assert camera_from_fov(40.0, (800, 600, 3)).focal_px == pytest.approx(camera.focal_px)


def test_focal_length_and_sensor_give_the_same_camera_as_the_fov():
    fov = 2.0 * math.degrees(math.atan(18.0 / 50.0))
    by_mm = camera_from_focal(50.0, 36.0, (600, 800, 3))
    assert by_mm.focal_px == pytest.approx(camera_from_fov(fov, (600, 800)).focal_px)
    exif = camera_from_metadata({"Exif:FocalLengthIn35mmFilm": 50}, (600, 800, 3))
    assert exif is not None and exif.focal_px == pytest.approx(by_mm.focal_px)
    assert camera_from_metadata({}, (600, 800)) is None


@pytest.mark.parametrize("fov", [0.0, -5.0, 180.0, math.nan])
def test_impossible_fields_of_view_are_refused(fov):
    with pytest.raises(PhotoError, match="field of view"):
        camera_from_fov(fov, (10, 10))


def test_rays_point_where_the_pixels_are():
    camera = camera_from_fov(90.0, (100, 200))
    centre = camera.rays(np.array(100.0), np.array(50.0))
    np.testing.assert_allclose(centre, [0.0, 0.0, -1.0])
    right_edge = camera.rays(np.array(200.0), np.array(50.0))  # 45 degrees to the right
    np.testing.assert_allclose(right_edge, [math.sqrt(0.5), 0.0, -math.sqrt(0.5)])
    top = camera.rays(np.array(100.0), np.array(0.0))
    assert top[1] > 0  # row 0 is up


def test_distance_in_ball_radii():
    shot = Shot()
    camera = camera_from_fov(shot.fov, (shot.height, shot.width))
    circle = Circle(*shot.centre, shot.radius_px)
    assert ball_distance(circle, camera) == pytest.approx(shot.distance)
    assert math.isinf(ball_distance(circle, Camera(shot.width, shot.height)))


# --- finding the ball ----------------------------------------------------------------


def test_ball_is_found_within_half_a_pixel(cluttered):
    shot, image = cluttered
    camera = camera_from_fov(shot.fov, image.shape)
    circle = find_ball(image, camera=camera)
    assert abs(circle.cx - shot.centre[0]) < 0.5
    assert abs(circle.cy - shot.centre[1]) < 0.5
    assert abs(circle.r - shot.radius_px) < 0.5
    assert 0.5 < circle.score <= 1.0


def test_a_centred_ball_is_found_without_a_camera():
    shot = Shot(width=640, height=480, centre=(320.0, 240.0), radius_px=200.0)
    image = expose(take_photograph(sky, shot, supersample=2), 1.0, noise=0.01)
    circle = find_ball(image)
    assert abs(circle.cx - 320.0) < 0.5 and abs(circle.cy - 240.0) < 0.5
    assert abs(circle.r - 200.0) < 0.5


def test_no_ball_is_an_error():
    clutter = backdrop(300, 400, seed=7).astype(np.float32)
    with pytest.raises(PhotoError, match=r"clutter.jpg: found no (ball-like circle|clean rim)"):
        find_ball(clutter, source="clutter.jpg")


def test_a_ball_partly_outside_the_frame_is_refused():
    shot = Shot(width=640, height=480, fov=40.0, centre=(150.0, 240.0), radius_px=200.0)
    image = expose(take_photograph(sky, shot, supersample=1), 1.0)
    with pytest.raises(PhotoError, match="partly outside"):
        find_ball(image, camera=camera_from_fov(40.0, image.shape), source="cut.jpg")


# --- unwrapping ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def off_centre():
    shot = Shot(width=640, height=480, fov=40.0, centre=(262.0, 262.0), radius_px=200.0)
    return shot, take_photograph(sky, shot, supersample=3, clutter=True).radiance.astype(np.float32)


def _well_seen(size: int, env) -> np.ndarray:
    dirs, _ = envmap.texel_directions("latlong", size)
    away = dirs[..., 2] > -math.cos(math.radians(GOOD_REGION_DEG))
    return away & (env.pixels[..., 3] > 0.999)


def test_unwrap_at_fov_40_matches_the_environment(off_centre):
    shot, photo = off_centre
    camera = camera_from_fov(40.0, photo.shape)
    size = 512
    truth = tone(true_latlong(size))
    found = find_ball(np.clip(photo, 0, 1), camera=camera)
    result = unwrap(photo, found, camera, size=size, reflectance=shot.reflectance)
    good = _well_seen(size, result.env)
    assert good.mean() > 0.85
    assert psnr(tone(result.env.pixels[..., :3])[good], truth[good]) >= 35.0
    assert result.distance == pytest.approx(shot.distance, rel=2e-3)
    # the orthographic model of the same photograph is measurably worse
    flat = unwrap(photo, found, None, size=size, reflectance=shot.reflectance)
    both = good & (flat.env.pixels[..., 3] > 0.999)
    assert psnr(tone(flat.env.pixels[..., :3])[both], truth[both]) < \
        psnr(tone(result.env.pixels[..., :3])[both], truth[both]) - 5.0


def test_what_the_ball_hides_is_alpha_zero(off_centre):
    shot, photo = off_centre
    camera = camera_from_fov(40.0, photo.shape)
    result = unwrap(photo, Circle(*shot.centre, shot.radius_px), camera, size=256)
    dirs, _ = envmap.texel_directions("latlong", 256)
    behind = dirs[..., 2] < -math.cos(math.asin(1.0 / shot.distance))  # the ball's own shadow cone
    assert np.all(result.env.pixels[behind] == 0.0)
    front = dirs[..., 2] > -math.cos(math.radians(result.unseen_angle + 2.0))
    assert np.all(result.env.pixels[..., 3][front] == 1.0)
    assert result.seen == pytest.approx(
        (1.0 + math.cos(math.radians(result.unseen_angle))) / 2.0, abs=0.01)


@pytest.fixture(scope="module")
def embedded_mirrorball():
    """The sample mirror ball in a larger dark photograph, away from its centre."""
    ball = envmap.read(SAMPLES / "sky_mirrorball.exr", layout="mirrorball")
    n = ball.pixels.shape[0]
    photo = np.zeros((n + 90, n + 200, ball.channels), dtype=np.float32)
    photo[37:37 + n, 151:151 + n] = ball.pixels
    return ball, photo, Circle(151 + n / 2.0, 37 + n / 2.0, n / 2.0)


def test_orthographic_limit_equals_the_mirrorball_conversion(embedded_mirrorball):
    ball, photo, circle = embedded_mirrorball
    size = 256
    ours = unwrap(photo, circle, None, size=size, supersample=1).env.pixels
    theirs = envmap.convert(ball, "latlong", size=size, filter="bilinear", quality="fast").pixels
    dirs, _ = envmap.texel_directions("latlong", size)
    inner = (dirs[..., 2] > -math.cos(math.radians(30.0))) & (ours[..., 3] == 1.0)
    assert inner.mean() > 0.9
    np.testing.assert_allclose(ours[..., :3][inner], theirs[..., :3][inner], rtol=2e-3, atol=2e-4)


def test_a_distant_pinhole_tends_to_the_orthographic_unwrap(embedded_mirrorball):
    _, photo, circle = embedded_mirrorball
    size = 256
    flat = unwrap(photo, circle, None, size=size, supersample=1).env.pixels
    far = Camera(photo.shape[1], photo.shape[0], circle.r * 1e5)  # 100000 radii away
    centred = Circle(photo.shape[1] / 2.0, photo.shape[0] / 2.0, circle.r)
    shifted = np.roll(photo, (round(centred.cy - circle.cy), round(centred.cx - circle.cx)), (0, 1))
    near_flat = unwrap(shifted, centred, far, size=size, supersample=1).env.pixels
    both = (flat[..., 3] == 1.0) & (near_flat[..., 3] == 1.0)
    dirs, _ = envmap.texel_directions("latlong", size)
    both &= dirs[..., 2] > -math.cos(math.radians(30.0))
    np.testing.assert_allclose(near_flat[..., :3][both], flat[..., :3][both], rtol=1e-2, atol=1e-3)


def test_rotate_turns_the_result_as_convert_does(off_centre):
    shot, photo = off_centre
    camera = camera_from_fov(40.0, photo.shape)
    circle = Circle(*shot.centre, shot.radius_px)
    plain = unwrap(photo, circle, camera, size=128, supersample=1).env
    turned = unwrap(photo, circle, camera, size=128, supersample=1, rotate=(90.0, 0.0, 0.0)).env
    # out(d) = in(R^T d): with a 90 degree yaw, what was at +Z is now at +X
    at_x = envmap.sample(turned, np.array([[1.0, 0.0, 0.0]]))
    at_z = envmap.sample(plain, np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(at_x, at_z, rtol=1e-3, atol=1e-4)


def test_bad_unwrap_arguments_are_refused(off_centre):
    _, photo = off_centre
    with pytest.raises(PhotoError, match="radius"):
        unwrap(photo, Circle(10.0, 10.0, 0.5))
    with pytest.raises(PhotoError, match="camera"):
        unwrap(photo, Circle(300.0, 200.0, 100.0), camera_from_fov(40.0, (10, 10)))


def _direction_scene(d: np.ndarray) -> np.ndarray:
    """Colour = the direction itself, (d + 1) / 2: the unwrap must give back each texel's own."""
    return (d + 1.0) / 2.0


@pytest.mark.parametrize("centre", [(320.0, 240.0), (250.0, 215.0)], ids=["centre", "off-centre"])
def test_every_texel_shows_its_own_direction(centre):
    # the frame: camera on +Z, photograph right +X and up +Y, turned with the least roll
    shot = Shot(width=640, height=480, fov=40.0, centre=centre, radius_px=200.0, reflectance=1.0)
    photo = take_photograph(_direction_scene, shot, supersample=1, clutter=False)
    camera = camera_from_fov(40.0, photo.radiance.shape)
    env = unwrap(photo.radiance, Circle(*centre, 200.0), camera, size=256, supersample=1).env
    dirs, _ = envmap.texel_directions("latlong", 256)
    seen = (env.pixels[..., 3] == 1.0) & (dirs[..., 2] > -math.cos(math.radians(GOOD_REGION_DEG)))
    decoded = 2.0 * env.pixels[..., :3][seen] - 1.0
    decoded /= np.linalg.norm(decoded, axis=-1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip(np.sum(decoded * dirs[seen], axis=-1), -1.0, 1.0)))
    assert np.median(angle) < 0.05
    assert np.percentile(angle, 99) < 0.5


def test_unwrap_reports_progress_by_bands_of_rows(off_centre):
    shot, photo = off_centre
    calls = []
    unwrap(photo, Circle(*shot.centre, shot.radius_px), camera_from_fov(40.0, photo.shape),
           size=512, progress=lambda done, total: calls.append((done, total)))
    assert len(calls) > 1 and calls[-1] == (256, 256)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)


def test_exif_focal_plane_resolution_gives_the_focal_length_in_pixels():
    # a 36 mm wide sensor imaged onto 800 pixels: 800 / 36 pixels per mm
    metadata = {"Exif:FocalLength": 50.0, "Exif:FocalPlaneXResolution": 800 / 36.0,
                "Exif:FocalPlaneResolutionUnit": 4}
    camera = camera_from_metadata(metadata, (600, 800, 3))
    assert camera is not None
    assert camera.focal_px == pytest.approx(camera_from_focal(50.0, 36.0, (600, 800)).focal_px)


@pytest.fixture(scope="module")
def sunless():
    shot = Shot(width=320, height=240, fov=40.0, centre=(150.0, 125.0), radius_px=100.0)
    photo = take_photograph(lambda d: sky(d, sun=False), shot, supersample=2, clutter=False)
    return shot, photo.radiance.astype(np.float32)


@pytest.mark.parametrize("layout", ["faces", "hcross", "angular"])
def test_unwrap_into_other_layouts_agrees_with_the_lat_long(sunless, layout):
    shot, photo = sunless
    camera = camera_from_fov(40.0, photo.shape)
    circle = Circle(*shot.centre, shot.radius_px)
    env = unwrap(photo, circle, camera, layout=layout, size=48, supersample=1).env
    dirs, valid = envmap.texel_directions(layout, 48)
    latlong = unwrap(photo, circle, camera, size=1024, supersample=1).env
    looked_up = envmap.sample(latlong, dirs.reshape(-1, 3)).reshape(env.pixels.shape)
    seen = valid & (env.pixels[..., 3] == 1.0) & (looked_up[..., 3] == 1.0)
    assert seen.sum() > 0.6 * valid.sum()  # an angular map gives the unseen back a wide ring
    np.testing.assert_allclose(env.pixels[seen], looked_up[seen], rtol=0.02, atol=1e-3)

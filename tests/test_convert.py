"""Conversions: rotation, constants, an independent mirror-sphere ray trace, references."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import envmap
from envmap.kernels import resample as kernels
from envmap.kernels.layout import layout_of
from envmap.testing import reference
from envmap.testing.raytrace import render_mirror_sphere

LAYOUTS = ("latlong", "mirrorball", "angular", "faces", "hcross", "vcross", "hstrip", "vstrip")


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _direction_map(layout="latlong", size=128):
    dirs, _ = envmap.texel_directions(layout, size)
    return envmap.EnvironmentMap.from_array((dirs + 1) / 2, layout)


# --- rotation -------------------------------------------------------------------------

def test_positive_yaw_moves_plus_z_towards_plus_x():
    env = _direction_map()
    out = envmap.convert(env, "latlong", size=128, rotate=(90, 0, 0), filter="nearest")
    # the lat-long texel looking at +X (u = 0.25) now shows what was at +Z
    row, col = 32, 32
    seen = out.pixels[row, col] * 2 - 1
    np.testing.assert_allclose(seen, [0, 0, 1], atol=0.05)


def test_pitch_and_roll_follow_the_right_hand_rule():
    r = envmap.rotation_matrix(0, 90, 0)
    np.testing.assert_allclose(r @ [0, 0, 1], [0, -1, 0], atol=1e-12)  # about +X: Z -> -Y
    r = envmap.rotation_matrix(0, 0, 90)
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)  # about +Z: X -> Y
    r = envmap.rotation_matrix(30, 40, 50)
    expected = envmap.rotation_matrix(30, 0, 0) @ envmap.rotation_matrix(0, 40, 0) @ \
        envmap.rotation_matrix(0, 0, 50)
    np.testing.assert_allclose(r, expected, atol=1e-12)


def test_rotation_matrix_and_angles_agree_and_invert():
    env = _direction_map()
    matrix = envmap.rotation_matrix(20, -35, 10)
    by_angles = envmap.convert(env, "hcross", size=32, rotate=(20, -35, 10))
    by_matrix = envmap.convert(env, "hcross", size=32, rotate=matrix)
    np.testing.assert_array_equal(by_angles.pixels, by_matrix.pixels)
    dirs, valid = by_matrix.directions()
    seen = by_matrix.pixels[valid] * 2 - 1
    expected = dirs[valid] @ matrix  # out(d) = in(R^T d); the input shows its direction
    seen /= np.linalg.norm(seen, axis=-1, keepdims=True)
    assert _angle(seen, expected).max() < 0.02


@pytest.mark.parametrize("bad", [(1, 2), np.eye(4), np.diag([1.0, 1.0, -1.0]), 2 * np.eye(3),
                                 (np.nan, 0, 0)])
def test_bad_rotations_are_refused(bad):
    with pytest.raises(envmap.EnvmapError, match="rotat"):
        envmap.convert(_direction_map(size=16), "latlong", rotate=bad)


# --- constants, alpha, fill -----------------------------------------------------------------

@pytest.mark.parametrize("source, target", list(itertools.product(LAYOUTS, LAYOUTS)))
def test_constant_map_stays_constant_with_no_holes(source, target):
    n = {"latlong": 32, "mirrorball": 16, "angular": 16}.get(source, 8)
    shape = envmap.get_projection(source).image_shape(n)
    array = np.full(shape + (4,), 0.25, dtype=np.float32)
    array[..., 3] = 1.0
    if source == "faces":
        array = np.full((6, n, n, 4), 0.25, dtype=np.float32)
        array[..., 3] = 1
    env = envmap.EnvironmentMap.from_array(array, source)
    out = envmap.convert(env, target, size=16, filter="bilinear", fill=-1.0)
    valid = out.valid_mask()
    assert np.all(out.pixels[valid][:, :3] == pytest.approx(0.25, abs=1e-6))
    assert np.all(out.pixels[valid][:, 3] == pytest.approx(1.0, abs=1e-6))
    assert np.all(out.pixels[~valid][:, :3] == -1.0) and np.all(out.pixels[~valid][:, 3] == 0)


def test_flux_of_a_smooth_map_is_kept():
    dirs, _ = envmap.texel_directions("latlong", 256)
    radiance = 1 + 0.5 * dirs[..., 1:2] + 0.3 * dirs[..., 0:1] ** 2
    env = envmap.EnvironmentMap.from_array(np.repeat(radiance, 3, -1), "latlong")
    exact = 4 * np.pi * (1 + 0.3 / 3)
    assert env.flux()[0] == pytest.approx(exact, rel=1e-4)
    for layout in LAYOUTS:
        out = envmap.convert(env, layout, filter="bilinear", supersample=2)
        # A smooth field resampled at comparable resolution keeps its flux to
        # O(h^2).  Disk layouts also lose the sliver of the disk that lies in
        # rim texels whose centre is off the disk (they hold the fill value):
        # exactly the solid angle of the invalid texels.
        omega = out.solid_angles()
        sliver = omega[~out.valid_mask()].sum() / (4 * np.pi)
        assert out.flux()[0] == pytest.approx(exact, rel=1e-3 + 1.5 * sliver), layout


# --- independent check: a ray-traced mirror sphere -------------------------------------------------

def test_mirrorball_conversion_matches_a_ray_traced_mirror_sphere():
    """latlong -> mirrorball equals the image of a real mirror sphere.

    The scene is the direction itself, so the ray trace gives the exact
    direction each ball pixel reflects.  Away from the rim, the converted ball
    must show the same direction to within the lat-long's bilinear error and
    the float32 noise (1e-3 rad is ~ 1/6 of a 1024-wide lat-long texel).
    """
    size = 64
    traced, coverage = render_mirror_sphere(lambda d: d, size, supersample=1)
    env = _direction_map("latlong", 1024)
    ball = envmap.convert(env, "mirrorball", size=size, filter="bilinear", quality="fast")
    p = (np.arange(size) + 0.5) / size * 2 - 1
    radius = np.hypot(p[None, :], p[:, None])
    inner = radius < 0.9
    got = ball.pixels[inner].astype(np.float64) * 2 - 1
    got /= np.linalg.norm(got, axis=-1, keepdims=True)
    assert np.all(coverage[inner] == 1)
    assert _angle(got, traced[inner].astype(np.float64)).max() < 1e-3
    # texel centres on the disk are exactly where the centre rays hit ...
    assert np.array_equal(ball.directions()[1], coverage > 0)
    # ... and texels holding part of the sphere are where any ray can hit
    _, fine_coverage = render_mirror_sphere(lambda d: d, size, supersample=16)
    touched = ball.valid_mask()
    assert np.all(touched[fine_coverage > 0])
    assert not np.any(touched & (fine_coverage == 0) & (radius > 1 + 1.5 * 2 / size))


def test_something_on_the_right_appears_on_the_right_of_the_ball():
    """Physics: a light to the camera's right (+X) shows on the ball's right half."""
    dirs, _ = envmap.texel_directions("latlong", 256)
    light = (dirs @ np.array([1.0, 0.2, 0.3]) / np.linalg.norm([1, 0.2, 0.3]) > 0.99)
    env = envmap.EnvironmentMap.from_array(light[..., None].astype(np.float32), "latlong")
    ball = envmap.convert(env, "mirrorball", size=64)
    cols = np.nonzero(ball.pixels[..., 0] > 0.5)[1]
    assert cols.size and cols.min() > 32
    axis = np.array([1.0, 0.2, 0.3]) / np.linalg.norm([1, 0.2, 0.3])
    traced, _ = render_mirror_sphere(
        lambda d: np.repeat((d @ axis > 0.99)[:, None], 3, axis=1).astype(float), 64)
    overlap = ((ball.pixels[..., 0] > 0.5) & (traced[..., 0] > 0.5)).sum()
    assert overlap >= 0.7 * (traced[..., 0] > 0.5).sum()


# --- kernel against the plain NumPy reference ----------------------------------------

def test_latlong_bilinear_sampling_matches_the_padded_reference():
    rng = np.random.default_rng(4)
    image = rng.uniform(size=(16, 32, 2)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(image, "latlong")
    rotation = envmap.rotation_matrix(17, 33, -12)
    out = envmap.convert(env, "latlong", size=64, rotate=rotation, quality="fast")
    dirs, _ = envmap.texel_directions("latlong", 64)
    uv = reference.latlong_uv(dirs.astype(np.float64) @ rotation)  # R^T d, row vectors
    expected = reference.bilinear_latlong(image.astype(np.float64), uv[..., 0], uv[..., 1])
    # the plan's 2^-16-texel positions: values in [0, 1] move by at most
    # 2 x 2^-16 (one step per axis, slope <= 1 per texel)
    np.testing.assert_allclose(out.pixels, expected, atol=2 * 2.0**-16 + 1e-6)


def test_sampling_across_the_poles_continues_on_the_opposite_meridian():
    # A field that is smooth on the sphere (the y-rotated direction) must stay
    # smooth over the pole; clamping there would show as a kink.
    env = _direction_map("latlong", 64)
    out = envmap.convert(env, "latlong", size=64, rotate=(0, 90, 0))
    truth, _ = envmap.texel_directions("latlong", 64)
    expected = truth.astype(np.float64) @ envmap.rotation_matrix(0, 90, 0)
    got = out.pixels * 2 - 1
    got /= np.linalg.norm(got, axis=-1, keepdims=True)
    assert _angle(got, expected).max() < 0.25 * (2 * np.pi / 64)


def test_resample_kernel_matches_its_python_source_on_a_small_case():
    from envmap.sampling.mipmap import build_pyramid

    env = _direction_map("hcross", 8)
    pyramid = build_pyramid(env.projection, env.image)
    tables = env.projection.tables(env.image.shape[:2])
    target = envmap.get_projection("mirrorball")
    t_tables = target.tables((6, 6))
    head = (pyramid.levels, pyramid.offsets, pyramid.dims, pyramid.origins,
            layout_of(3, env.image.shape, tables))
    for filter_code, use_mip in ((0, False), (1, True), (2, True), (2, False)):
        rest = (layout_of(target.kind, (6, 6), t_tables), np.eye(3), filter_code, 2,
                np.array([2.0, 2, 8]), use_mip, 0.0, -1, 0.0, 0, 6)
        compiled = np.zeros((6, 6, 3), np.float32)
        python = np.zeros((6, 6, 3), np.float32)
        kernels.resample(*head, compiled, *rest)
        kernels.resample.py_func(*head, python, *rest)
        np.testing.assert_allclose(compiled, python, atol=1e-6)


# --- sizes ------------------------------------------------------------------------------

@pytest.mark.parametrize("layout, size, shape", [
    ("latlong", 64, (32, 64)), ("mirrorball", 40, (40, 40)), ("angular", 40, (40, 40)),
    ("faces", 8, (6, 8, 8)), ("hcross", 8, (24, 32)), ("vcross", 8, (32, 24)),
    ("hstrip", 8, (8, 48)), ("vstrip", 8, (48, 8)),
])
def test_size_means_width_face_edge_or_image_edge(layout, size, shape):
    out = envmap.convert(_direction_map(size=32), layout, size=size)
    assert out.pixels.shape[:-1] == shape and out.size == size


def test_default_size_keeps_the_resolution():
    env = _direction_map(size=256)
    assert envmap.convert(env, "hcross").size == 64
    assert envmap.convert(env, "mirrorball").size == 128
    assert envmap.convert(envmap.convert(env, "hcross"), "latlong").size == 256


@pytest.mark.parametrize("kwargs, match", [
    ({"to": "cubee"}, "unknown layout"), ({"to": "latlong", "size": 33}, "even"),
    ({"to": "hcross", "size": 0}, "positive"), ({"to": "hcross", "filter": "lanczos"}, "filter"),
    ({"to": "hcross", "preset": "dx"}, "preset"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises(envmap.EnvmapError, match=match):
        envmap.convert(_direction_map(size=16), **kwargs)


def test_from_array_checks_the_shape():
    with pytest.raises(envmap.LayoutError, match="2:1"):
        envmap.EnvironmentMap.from_array(np.zeros((10, 30, 3)), "latlong")
    with pytest.raises(envmap.LayoutError, match=r"\(6, N, N, C\)"):
        envmap.EnvironmentMap.from_array(np.zeros((5, 8, 8, 3)), "faces")


@pytest.mark.parametrize("layout", LAYOUTS)
def test_sample_along_directions_matches_conversion(layout):
    env = envmap.convert(_direction_map(size=256), layout)
    dirs, _ = envmap.texel_directions("latlong", 64)
    direct = envmap.sample(env, dirs)
    converted = envmap.convert(env, "latlong", size=64, quality="fast")
    # conversions go through a plan that holds sample positions to 2^-16
    # texel per axis; colours in [0, 1] change by at most 1 per texel
    np.testing.assert_allclose(direct, converted.pixels, atol=2 * 2.0**-16 + 1e-6)
    assert np.all(envmap.sample(env, np.zeros((2, 3))) == 0)


def test_gl_faces_written_and_read_back_keep_their_preset(tmp_path):
    env = _direction_map(size=64)
    faces = envmap.convert(env, "faces", size=16, preset="gl")
    faces.write(tmp_path / "sky_{face}.exr")
    back = envmap.read(tmp_path / "sky_{face}.exr")
    assert back.preset == "gl" and back.file_dtype == "half"
    np.testing.assert_allclose(back.pixels, faces.pixels, atol=2e-3)


def test_a_face_pattern_with_another_layout_is_refused(tmp_path):
    with pytest.raises(envmap.LayoutError, match="six face files"):
        envmap.read(tmp_path / "sky_{face}.exr", layout="hcross")


def test_progress_is_reported_in_bands_and_gives_the_same_result():
    env = _direction_map(size=64)
    calls = []
    banded = envmap.convert(env, "hcross", size=32, progress=lambda done, total: calls.append(
        (done, total)))
    whole = envmap.convert(env, "hcross", size=32)
    np.testing.assert_array_equal(banded.pixels, whole.pixels)
    assert calls[-1] == (96, 96) and len(calls) > 1
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))


@pytest.mark.parametrize("quality", ["fast", "best"])
def test_a_subset_of_faces_is_computed_alone_and_written_alone(tmp_path, quality):
    env = _direction_map(size=128)
    whole = envmap.convert(env, "faces", size=16, quality=quality)
    part = envmap.convert(env, "faces", size=16, quality=quality, faces=["px", "nz"])
    np.testing.assert_array_equal(part.pixels[[0, 5]], whole.pixels[[0, 5]])
    assert np.all(part.pixels[1:5] == 0)
    written = part.write(tmp_path / "sky_{face}.exr")
    assert sorted(p.name for p in written) == ["sky_nz.exr", "sky_px.exr"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sky_nz.exr", "sky_px.exr"]
    with pytest.raises(envmap.EnvmapError, match="unknown face"):
        envmap.convert(env, "faces", size=16, faces=["front"])
    with pytest.raises(envmap.EnvmapError, match="'faces' layout"):
        envmap.convert(env, "hcross", size=16, faces=["px"])

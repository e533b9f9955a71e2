"""Tests for the analytic scenes (envmap.data.scenes), the mirror-sphere ray tracer
(envmap.testing.raytrace) and the shipped samples (samples/make_samples.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import envmap
from envmap.data.scenes import (
    AXIS_LABELS,
    LABEL_CELL,
    LABEL_MARGIN,
    SUNS,
    direction_colours,
    orientation_pattern,
    sky_scene,
    text_bitmap,
)
from envmap.testing.raytrace import (
    VIEW_DIRECTION,
    intersect_unit_sphere,
    reflect,
    render_mirror_sphere,
    trace_orthographic_rays,
)

INK_THRESHOLD = 0.05
"""Below this in every channel a pattern value is label ink. Grid lines stay above it:
on a major line one coordinate is 0, so one channel is 0.5 x 0.15; elsewhere some channel
of the base colour is at least 0.5 - 0.4 / sqrt(3), times 0.45 on a minor line."""

PLATE_THRESHOLD = 0.85
"""Above this in every channel a value is label plate; the base colour never is (that
would need every coordinate above 0.875)."""

MIRRORS = {
    "x": np.diag([-1.0, 1.0, 1.0]),
    "y": np.diag([1.0, -1.0, 1.0]),
    "z": np.diag([1.0, 1.0, -1.0]),
}


def random_directions(count: int, seed: int) -> np.ndarray:
    """(count, 3) float64 unit directions, uniform on the sphere."""
    dirs = np.random.default_rng(seed).normal(size=(count, 3))
    return dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)


def direction_at(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """envmap direction for longitude ``atan2(x, z)`` and latitude, in degrees."""
    lon, lat = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.sin(lon) * np.cos(lat), np.sin(lat), np.cos(lon) * np.cos(lat)])


# --------------------------------------------------------------------------
# direction_colours
# --------------------------------------------------------------------------


def test_direction_colours_is_exactly_half_d_plus_one():
    dirs = random_directions(10_000, seed=1)
    expected = ((dirs + 1.0) / 2.0).astype(np.float32)
    assert np.array_equal(direction_colours(dirs), expected)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float32, (7, 3), elements=st.floats(-1, 1, width=32)))
def test_direction_colours_matches_float32_arithmetic(dirs):
    expected = (dirs + np.float32(1)) / np.float32(2)
    assert np.array_equal(direction_colours(dirs), expected)


def test_direction_colours_of_the_axes():
    axes = np.vstack([np.eye(3), -np.eye(3)])
    expected = np.array(
        [[1, 0.5, 0.5], [0.5, 1, 0.5], [0.5, 0.5, 1], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]],
        dtype=np.float32,
    )
    assert np.array_equal(direction_colours(axes), expected)


# --------------------------------------------------------------------------
# Shape and value contracts shared by the scenes
# --------------------------------------------------------------------------

SCENES = [sky_scene, orientation_pattern, direction_colours]


@pytest.mark.parametrize("scene", SCENES, ids=lambda f: f.__name__)
@pytest.mark.parametrize("shape", [(3,), (5, 3), (4, 6, 3)])
def test_scene_keeps_the_leading_shape_and_returns_float32(scene, shape):
    dirs = random_directions(int(np.prod(shape[:-1])), seed=2).reshape(shape)
    out = scene(dirs)
    assert out.shape == shape
    assert out.dtype == np.float32


@pytest.mark.parametrize("scene", SCENES, ids=lambda f: f.__name__)
@pytest.mark.parametrize("shape", [(), (4,), (5, 2)])
def test_scene_rejects_arrays_without_a_last_axis_of_three(scene, shape):
    with pytest.raises(ValueError, match=r"`dirs` must have shape \(\.\.\., 3\)"):
        scene(np.zeros(shape))


@pytest.mark.parametrize("scene", [sky_scene, orientation_pattern], ids=lambda f: f.__name__)
def test_scene_depends_on_direction_only(scene):
    dirs = random_directions(2_000, seed=3)
    # float32 arithmetic: a rounding of the direction moves antialiased edges a little.
    np.testing.assert_allclose(scene(3.5 * dirs), scene(dirs), rtol=1e-3, atol=1e-3)


def test_orientation_pattern_is_ldr():
    values = orientation_pattern(random_directions(200_000, seed=4))
    assert np.all(np.isfinite(values))
    assert values.min() >= 0.0
    assert values.max() <= 1.0


def test_sky_scene_is_finite_non_negative_and_fits_half_float():
    values = sky_scene(random_directions(200_000, seed=5))
    assert np.all(np.isfinite(values))
    assert values.min() >= 0.0
    assert values.max() < 65504.0  # largest float16


# --------------------------------------------------------------------------
# Asymmetry: mirrors must be visible
# --------------------------------------------------------------------------


@pytest.mark.parametrize("axis", sorted(MIRRORS))
def test_orientation_pattern_changes_under_every_axis_mirror(axis):
    dirs = random_directions(50_000, seed=6)
    mirrored = dirs @ MIRRORS[axis]
    difference = np.abs(orientation_pattern(dirs) - orientation_pattern(mirrored)).max(axis=-1)
    # Only directions near the mirror plane (and on symmetric glyph parts) may agree.
    assert np.mean(difference > 0.01) > 0.9


@pytest.mark.parametrize("axis", sorted(MIRRORS))
def test_sky_scene_changes_under_every_axis_mirror(axis):
    dirs = random_directions(50_000, seed=7)
    original, mirrored = sky_scene(dirs), sky_scene(dirs @ MIRRORS[axis])
    relative = np.abs(original - mirrored).max(axis=-1) / (original.max(axis=-1) + 1e-3)
    # The sky gradient is symmetric about x and z; the ground texture, the road
    # and the suns' glow are not.
    assert np.mean(relative > 0.05) > 0.1


# --------------------------------------------------------------------------
# Font and labels
# --------------------------------------------------------------------------


def test_text_bitmap_draws_plus_x_left_to_right_top_to_bottom():
    expected = np.array(
        [
            [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1],
            [0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
            [0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0],
            [1, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0],
            [0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 0],
            [0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
            [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1],
        ],
        dtype=bool,
    )
    assert np.array_equal(text_bitmap("+X"), expected)


def test_text_bitmap_z_runs_from_top_right_to_bottom_left():
    z = text_bitmap("Z")
    assert z[0].all() and z[6].all()
    assert [int(np.flatnonzero(row)[0]) for row in z[1:6]] == [4, 3, 2, 1, 0]


def test_text_bitmap_rejects_unknown_characters():
    with pytest.raises(ValueError, match="lacks"):
        text_bitmap("+W")
    with pytest.raises(ValueError, match="at least one"):
        text_bitmap("")


def test_axis_labels_cover_the_six_axes_with_right_handed_frames():
    assert sorted(label.text for label in AXIS_LABELS) == ["+X", "+Y", "+Z", "-X", "-Y", "-Z"]
    for label in AXIS_LABELS:
        forward, up, right = map(np.asarray, (label.forward, label.up, label.right))
        axis = "XYZ".index(label.text[1])
        sign = 1.0 if label.text[0] == "+" else -1.0
        assert np.array_equal(forward, sign * np.eye(3)[axis])
        assert forward @ up == 0.0
        # A viewer looking along `forward` with `up` overhead has `forward x up` on the right.
        assert np.array_equal(right, np.cross(forward, up))
        if axis != 1:
            assert np.array_equal(up, [0.0, 1.0, 0.0])


def read_label(
    forward: np.ndarray, right: np.ndarray, up: np.ndarray, shape: tuple[int, int]
) -> np.ndarray:
    """Sample the pattern at the centre of each font pixel of a plate; return the ink mask."""
    rows, cols = shape
    col_centres = (np.arange(cols) + 0.5 - 0.5 * cols) * LABEL_CELL           # (cols,)
    row_centres = -(np.arange(rows) + 0.5 - 0.5 * rows) * LABEL_CELL          # (rows,), up positive
    dirs = (
        forward
        + col_centres[None, :, None] * right
        + row_centres[:, None, None] * up
    )                                                                          # (rows, cols, 3)
    values = orientation_pattern(dirs)
    ink = np.all(values < INK_THRESHOLD, axis=-1)
    plate = np.all(values > PLATE_THRESHOLD, axis=-1)
    assert np.all(ink | plate), "every font pixel of a plate is either ink or plate"
    return ink


@pytest.mark.parametrize("label", AXIS_LABELS, ids=lambda label: label.text)
def test_label_is_written_upright_around_its_axis(label):
    expected = np.pad(text_bitmap(label.text), LABEL_MARGIN, constant_values=False)
    forward, right, up = map(np.asarray, (label.forward, label.right, label.up))
    assert np.array_equal(read_label(forward, right, up, expected.shape), expected)


@pytest.mark.parametrize("label", AXIS_LABELS, ids=lambda label: label.text)
def test_label_reads_wrong_in_a_mirror(label):
    expected = np.pad(text_bitmap(label.text), LABEL_MARGIN, constant_values=False)
    forward, right, up = map(np.asarray, (label.forward, label.right, label.up))
    # Reading with right and left swapped is what a mirrored image shows.
    mirrored = read_label(forward, -right, up, expected.shape)
    assert not np.array_equal(mirrored, expected)
    assert np.array_equal(mirrored, expected[:, ::-1])


def test_plus_x_label_is_found_only_near_plus_x():
    dirs = random_directions(400_000, seed=8)
    values = orientation_pattern(dirs)
    ink = np.all(values < INK_THRESHOLD, axis=-1)
    ink_dirs = dirs[ink]
    nearest_axis = np.argmax(np.abs(ink_dirs), axis=-1)
    on_plus_x = (nearest_axis == 0) & (ink_dirs[:, 0] > 0)
    assert on_plus_x.sum() > 50
    # All ink near +X lies within the label's extent (about 10 degrees).
    angle = np.degrees(np.arccos(np.clip(ink_dirs[on_plus_x, 0], -1, 1)))
    assert angle.max() < 11.0
    # And ink lies only around the six axes.
    assert np.degrees(np.arccos(np.abs(ink_dirs).max(axis=-1))).max() < 11.0


# --------------------------------------------------------------------------
# Graticule
# --------------------------------------------------------------------------


def test_graticule_darkens_lines_and_leaves_cells_alone():
    between = direction_at(37.5, 22.5)  # midway between meridians and parallels
    np.testing.assert_allclose(orientation_pattern(between), 0.5 + 0.4 * between, atol=1e-6)
    on_parallel = direction_at(37.5, 30.0)
    on_meridian = direction_at(30.0, 22.5)
    on_equator = direction_at(37.5, 0.0)
    for point, shade in ((on_parallel, 0.45), (on_meridian, 0.45), (on_equator, 0.15)):
        expected = shade * (0.5 + 0.4 * point)
        np.testing.assert_allclose(orientation_pattern(point), expected, atol=1e-5)


# --------------------------------------------------------------------------
# Sky scene
# --------------------------------------------------------------------------


@pytest.mark.parametrize("sun", SUNS, ids=lambda sun: f"az{sun.azimuth_deg:+.0f}")
def test_sun_is_bright_at_its_centre_and_ends_at_its_radius(sun):
    centre = np.asarray(sun.direction)
    assert np.linalg.norm(centre) == pytest.approx(1.0)
    assert np.all(sky_scene(centre) > 100.0)
    np.testing.assert_allclose(sky_scene(centre), sun.radiance, rtol=0.01)

    # Directions at 0.9 and 1.1 of the radius, on a ring around the centre.
    side = np.cross(centre, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    other = np.cross(centre, side)
    ring = np.linspace(0, 2 * np.pi, 16, endpoint=False)[:, None]
    offsets = np.cos(ring) * side + np.sin(ring) * other                     # (16, 3)
    inside = np.cos(0.9 * sun.angular_radius) * centre + np.sin(0.9 * sun.angular_radius) * offsets
    outside = np.cos(1.1 * sun.angular_radius) * centre + np.sin(1.1 * sun.angular_radius) * offsets
    assert np.all(sky_scene(inside) >= 0.99 * np.asarray(sun.radiance, dtype=np.float32))
    assert np.all(sky_scene(outside) < 50.0)


def test_suns_are_distinct_and_above_the_horizon():
    centres = np.array([sun.direction for sun in SUNS])
    assert np.all(centres[:, 1] > 0)
    separation = np.degrees(np.arccos(np.clip(centres @ centres.T, -1, 1)))
    assert separation[~np.eye(len(SUNS), dtype=bool)].min() > 30.0


def test_sky_is_blue_and_brighter_at_the_horizon():
    zenith = sky_scene([0.0, 1.0, 0.0])
    assert zenith[2] > zenith[1] > zenith[0]
    # Away from the suns' glow (azimuth +160 is opposite the brightest sun).
    low_sky = sky_scene(direction_at(160.0, 3.0))
    assert low_sky.sum() > 2.0 * zenith.sum()


def test_ground_is_darker_than_sky_and_textured():
    below = random_directions(20_000, seed=9)
    below = below[below[:, 1] < -0.3]
    ground = sky_scene(below)
    assert ground.max() < 0.5
    # Checker squares and the road make the nearby ground far from uniform.
    assert np.ptp(ground[:, 0]) > 0.05


# --------------------------------------------------------------------------
# Ray tracer
# --------------------------------------------------------------------------


def show_direction(dirs: np.ndarray) -> np.ndarray:
    """A scene whose radiance is its direction: the traced image is the reflected directions."""
    return dirs


def test_ball_centre_reflects_the_camera_direction():
    traced = render_mirror_sphere(show_direction, 65)
    np.testing.assert_allclose(traced.image[32, 32], [0.0, 0.0, 1.0], atol=1e-12)
    assert traced.valid[32, 32]


def test_even_ball_centre_pixels_look_almost_at_plus_z():
    size = 64
    traced = render_mirror_sphere(show_direction, size)
    centre = traced.image[31:33, 31:33].reshape(-1, 3)
    assert np.all(centre[:, 2] > 0.99)
    # Up-left of centre reflects towards -X, +Y, and so on.
    np.testing.assert_array_equal(np.sign(centre[:, :2]), [[-1, 1], [1, 1], [-1, -1], [1, -1]])


@pytest.mark.parametrize("size", [64, 65])
def test_ball_edges_show_directions_near_minus_z(size):
    traced = render_mirror_sphere(show_direction, size)
    middle = size // 2
    right = int(np.flatnonzero(traced.valid[middle])[-1])
    left = int(np.flatnonzero(traced.valid[middle])[0])
    top = int(np.flatnonzero(traced.valid[:, middle])[0])
    assert right == size - 1 and left == 0 and top == 0
    right_dir, left_dir = traced.image[middle, right], traced.image[middle, left]
    top_dir = traced.image[top, middle]
    # Near the rim the mirror reflects the scene behind the ball; the right
    # rim leans towards +X, the left towards -X, the top towards +Y.
    for rim_dir in (right_dir, left_dir, top_dir):
        assert rim_dir[2] < -0.9
    assert right_dir[0] > 0 and left_dir[0] < 0 and top_dir[1] > 0


def test_pixel_corners_miss_and_are_zero():
    traced = render_mirror_sphere(lambda d: np.ones_like(d), 32, supersample=2)
    for row, col in ((0, 0), (0, 31), (31, 0), (31, 31)):
        assert traced.coverage[row, col] == 0.0
        assert not traced.valid[row, col]
        assert np.all(traced.image[row, col] == 0.0)


@pytest.mark.parametrize("size", [64, 257, 512])
def test_disk_fraction_of_valid_pixels_is_pi_over_four(size):
    traced = render_mirror_sphere(lambda d: np.zeros_like(d), size)
    # Pixels whose centre is inside the disk cover a union of squares that
    # contains the disk shrunk by half a pixel diagonal and lies inside it
    # grown by as much, so (in pixels, radius R = size / 2, h = sqrt(2) / 2)
    # |count - pi R^2| <= pi ((R + h)^2 - (R - h)^2) = 4 pi R h,
    # i.e. |fraction - pi / 4| <= sqrt(2) pi / size.
    bound = np.sqrt(2.0) * np.pi / size
    assert abs(traced.valid.mean() - np.pi / 4) <= bound
    # Same argument for the mean coverage, on the finer grid of sub-pixel rays.
    supersampled = render_mirror_sphere(lambda d: np.zeros_like(d), size, supersample=3)
    assert abs(supersampled.coverage.mean() - np.pi / 4) <= bound / 3


def test_supersampled_image_is_premultiplied_by_coverage():
    traced = render_mirror_sphere(lambda d: np.full_like(d, 2.0), 40, supersample=4)
    expected = np.repeat(2.0 * traced.coverage[..., None], 3, axis=-1)
    np.testing.assert_allclose(traced.image, expected, rtol=1e-6)
    steps = traced.coverage * 16
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    assert ((traced.coverage > 0) & (traced.coverage < 1)).any()


def test_supersampled_image_is_the_mean_of_its_sub_pixel_rays():
    size, k = 8, 2
    traced = render_mirror_sphere(show_direction, size, supersample=k)
    fine = render_mirror_sphere(show_direction, size * k)
    # A k x k block of the fine image holds exactly the sub-pixel rays.
    blocks = fine.image.reshape(size, k, size, k, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(traced.image, blocks, atol=1e-6)


def random_disk_points(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Image-plane points uniform in the unit disk, including ones close to the rim."""
    rng = np.random.default_rng(seed)
    radius = np.sqrt(rng.uniform(0.0, 1.0, count))
    radius[:50] = 1.0 - 10.0 ** -rng.uniform(3, 12, 50)
    angle = rng.uniform(0.0, 2 * np.pi, count)
    return radius * np.cos(angle), radius * np.sin(angle)


def test_reflection_law_on_random_hits():
    x, y = random_disk_points(5_000, seed=10)
    rays = trace_orthographic_rays(x, y)
    assert rays.hit.all()
    w = np.asarray(VIEW_DIRECTION)
    # The hit lies on the visible hemisphere, under the image-plane point.
    np.testing.assert_allclose(np.linalg.norm(rays.point, axis=-1), 1.0, atol=1e-12)
    assert np.all(rays.point[:, 2] >= 0.0)
    np.testing.assert_allclose(rays.point[:, :2], np.stack([x, y], axis=-1), atol=1e-12)
    np.testing.assert_allclose(rays.normal, rays.point, atol=1e-12)
    # |r| = 1; angle in equals angle out; r lies in the plane of w and n, on the other side of n.
    r, n = rays.reflected, rays.normal
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", r, n), -(n @ w), atol=1e-12)
    coplanar = np.einsum("ij,ij->i", np.cross(np.broadcast_to(w, n.shape), n), r)
    np.testing.assert_allclose(coplanar, 0.0, atol=1e-12)
    tangent_in = w - (n @ w)[:, None] * n
    tangent_out = r - np.einsum("ij,ij->i", r, n)[:, None] * n
    np.testing.assert_allclose(tangent_out, tangent_in, atol=1e-12)


def test_misses_outside_the_disk():
    rays = trace_orthographic_rays([1.0001, 0.0, -0.8, 2.0], [0.0, -1.01, 0.8, 2.0])
    assert not rays.hit.any()
    assert np.all(rays.reflected == 0.0)


def test_intersection_is_the_near_root():
    origins = np.array([[0.0, 0.0, 10.0], [0.6, 0.0, 10.0]])
    t, hit = intersect_unit_sphere(origins, np.array([0.0, 0.0, -1.0]))
    assert hit.all()
    np.testing.assert_allclose(t, [9.0, 9.2], atol=1e-12)


def test_reflect_flips_the_normal_component():
    incident = np.array([0.6, 0.0, -0.8])
    normal = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_allclose(reflect(incident, normal), [[0.6, 0.0, 0.8]])


def test_tracer_agrees_with_the_closed_form_mirror_ball():
    # The closed form from docs/conventions.md, written here only to cross-check the tracer.
    x, y = random_disk_points(2_000, seed=11)
    n_z = np.sqrt(1.0 - x * x - y * y)
    closed_form = np.stack([2 * n_z * x, 2 * n_z * y, 2 * n_z * n_z - 1], axis=-1)
    np.testing.assert_allclose(trace_orthographic_rays(x, y).reflected, closed_form, atol=1e-9)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_render_rejects_bad_sizes(bad):
    with pytest.raises(ValueError, match="positive integer"):
        render_mirror_sphere(show_direction, bad)
    with pytest.raises(ValueError, match="positive integer"):
        render_mirror_sphere(show_direction, 8, supersample=bad)


def test_render_rejects_a_scene_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        render_mirror_sphere(lambda d: d[:, :2], 8)


def test_sky_suns_appear_in_the_traced_ball():
    traced = render_mirror_sphere(sky_scene, 256, supersample=2)
    brightest = traced.image.max(axis=-1)
    assert brightest.max() > 100.0
    # The first sun sits towards +X and up: right of centre, above the middle.
    row, col = np.unravel_index(np.argmax(traced.image[..., 0]), brightest.shape)
    assert col > 128 and row < 128


# --------------------------------------------------------------------------
# Shipped samples (samples/make_samples.py)
# --------------------------------------------------------------------------

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
SAMPLE_NAMES = [
    "sky_latlong.exr", "sky_mirrorball.exr", "sky_hcross.png", "orientation_latlong.png",
]


def latlong_sub_texel_mean(
    scene, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int], k: int
) -> np.ndarray:
    """Mean of `scene` over k x k stratified points of chosen texels (docs/conventions.md)."""
    height, width = shape
    offsets = (np.arange(k) + 0.5) / k
    u = (cols[:, None, None] + offsets[None, None, :]) / width                # (N, 1, k)
    v = (rows[:, None, None] + offsets[None, :, None]) / height               # (N, k, 1)
    lon, lat = np.pi * (1 - 2 * u), np.pi * (0.5 - v)
    lon, lat = np.broadcast_arrays(lon, lat)
    dirs = np.stack([np.sin(lon) * np.cos(lat), np.sin(lat), np.cos(lon) * np.cos(lat)], axis=-1)
    return scene(dirs).mean(axis=(1, 2))


@pytest.mark.parametrize("name", SAMPLE_NAMES)
def test_sample_ships_and_is_small(name):
    path = SAMPLES / name
    assert path.is_file(), f"run samples/make_samples.py to create {name}"
    assert path.stat().st_size < 2 * 1024 * 1024


def test_sky_latlong_sample_holds_texel_means_of_the_scene():
    env = envmap.read(SAMPLES / "sky_latlong.exr")
    assert env.pixels.shape == (512, 1024, 3)
    rng = np.random.default_rng(12)
    rows, cols = rng.integers(0, 512, 300), rng.integers(0, 1024, 300)
    expected = latlong_sub_texel_mean(sky_scene, rows, cols, (512, 1024), 4)
    np.testing.assert_allclose(env.pixels[rows, cols], expected, rtol=2e-3, atol=1e-4)  # half float


def test_sky_mirrorball_sample_is_the_traced_ball_with_coverage_alpha():
    env = envmap.read(SAMPLES / "sky_mirrorball.exr")
    assert env.pixels.shape == (512, 512, 4)
    alpha = env.pixels[..., 3]
    assert abs(alpha.mean() - np.pi / 4) < np.sqrt(2) * np.pi / (4 * 512)
    assert np.all(env.pixels[alpha == 0] == 0)
    # Pixels at the centre of the ball and to its right, re-traced with the same 4 x 4 rays.
    size, k = 512, 4
    for row, col in ((255, 256), (256, 255), (256, 400), (100, 300)):
        sub = (np.arange(k) + 0.5) / k
        x = 2 * (col + sub[None, :]) / size - 1
        y = 1 - 2 * (row + sub[:, None]) / size
        rays = trace_orthographic_rays(*np.broadcast_arrays(x, y))
        assert rays.hit.all()
        expected = sky_scene(rays.reflected).mean(axis=(0, 1))
        np.testing.assert_allclose(env.pixels[row, col, :3], expected, rtol=2e-3)


def test_orientation_sample_reads_back_as_the_pattern():
    env = envmap.read(SAMPLES / "orientation_latlong.png")
    assert env.pixels.shape == (512, 1024, 3)
    rng = np.random.default_rng(13)
    rows, cols = rng.integers(0, 512, 500), rng.integers(0, 1024, 500)
    expected = latlong_sub_texel_mean(orientation_pattern, rows, cols, (512, 1024), 2)
    # 8-bit sRGB: half a code is at most about 0.005 in linear value.
    np.testing.assert_allclose(env.pixels[rows, cols], expected, atol=0.006)


def test_sky_hcross_sample_is_a_cross_with_empty_corners():
    env = envmap.read(SAMPLES / "sky_hcross.png")
    assert env.pixels.shape == (768, 1024, 3)
    assert np.all(env.pixels[:256, :256] == 0) and np.all(env.pixels[512:, 512:] == 0)
    front = env.pixels[256:512, 256:512]
    assert front.min() > 0 and front.max() < 1

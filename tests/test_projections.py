"""Projections: known answers, round trips, extremes, solid angles, kernel references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings

import envmap
from envmap.kernels import geometry
from envmap.projections import get_projection
from envmap.testing import reference

from .strategies import unit_directions, unit_interval

SPHERICAL = ("latlong", "mirrorball", "angular")
CUBES = ("hcross", "vcross", "hstrip", "vstrip", "faces")


def angle_between(a, b):
    """Angle in radians between direction arrays, stable for tiny angles."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


# --- known answers (docs/conventions.md §3) ------------------------------------------------

@pytest.mark.parametrize(
    "direction, uv",
    [
        ((0, 0, 1), (0.5, 0.5)),
        ((1, 0, 0), (0.25, 0.5)),
        ((-1, 0, 0), (0.75, 0.5)),
        ((0, 1, 0), (0.5, 0.0)),
        ((0, -1, 0), (0.5, 1.0)),
        ((0, 0.5**0.5, 0.5**0.5), (0.5, 0.25)),
    ],
)
def test_latlong_known_points(direction, uv):
    got, valid = get_projection("latlong").to_uv(np.array(direction, float))
    assert valid
    np.testing.assert_allclose(got, uv, atol=1e-12)


def test_latlong_seam_is_minus_z():
    got, _ = get_projection("latlong").to_uv(np.array([0.0, 0.0, -1.0]))
    assert got[0] in (0.0, 1.0)
    dirs, _ = get_projection("latlong").to_direction(np.array([[0.0, 0.5], [1.0, 0.5]]))
    np.testing.assert_allclose(dirs, [[0, 0, -1], [0, 0, -1]], atol=1e-12)


@pytest.mark.parametrize("name", ["mirrorball", "angular"])
@pytest.mark.parametrize(
    "direction, uv",
    [((0, 0, 1), (0.5, 0.5)), ((0, 0, -1), (0.5, 0.0))],
)
def test_disk_centre_and_rim(name, direction, uv):
    got, valid = get_projection(name).to_uv(np.array(direction, float))
    assert valid
    np.testing.assert_allclose(got, uv, atol=1e-12)


@pytest.mark.parametrize("name", ["mirrorball", "angular"])
def test_disk_right_is_plus_x_and_up_is_plus_y(name):
    proj = get_projection(name)
    (right, up), _ = proj.to_uv(np.array([[1.0, 0, 0.3], [0, 1.0, 0.3]]))
    assert right[0] > 0.5 and abs(right[1] - 0.5) < 1e-12
    assert up[1] < 0.5 and abs(up[0] - 0.5) < 1e-12


def test_mirrorball_side_directions_sit_at_radius_sqrt_half():
    # A direction at 90 degrees from the camera reflects off the 45-degree normal.
    (uv,), _ = get_projection("mirrorball").to_uv(np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(2 * uv[0] - 1, math.sqrt(0.5), atol=1e-12)


def test_angular_side_directions_sit_at_half_radius():
    (uv,), _ = get_projection("angular").to_uv(np.array([[0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(uv, (0.5, 0.75), atol=1e-12)


def test_disk_texels_off_the_disk_are_invalid():
    proj = get_projection("mirrorball")
    dirs, valid = proj.to_direction(np.array([[0.01, 0.01], [0.5, 0.5], [0.99, 0.5]]))
    assert valid.tolist() == [False, True, True]
    assert np.all(dirs[0] == 0)


# --- round trips (hypothesis) -------------------------------------------------

def _roundtrip_tolerance(name, d):
    """Angle error allowed for direction -> uv -> direction in float64.

    uv carries ~1e-16 relative error; the map uv -> direction stretches it by
    its derivative: 2 pi for the lat-long (times 1/cos(lat) in longitude),
    pi for the angular map and 2 / cos(theta / 2) for the mirror ball, which
    is unbounded only at -Z.
    """
    eps = 4e-16
    if name == "mirrorball":
        half = math.sqrt(max((1 + d[2]) / 2, 0.0))
        return eps * 8 / max(half, 1e-300) + 1e-15
    return eps * 16


@pytest.mark.parametrize("name", SPHERICAL)
@given(d=unit_directions())
@settings(max_examples=300, deadline=None)
@example(d=np.array([0.0, 0.0, -1.0]))
@example(d=np.array([1e-30, 1.0, 0.0]))
@example(d=np.array([0.0, 1.50758915e-156, -1.0]))  # x^2 + y^2 underflows near -Z
def test_direction_uv_direction(name, d):
    proj = get_projection(name)
    uv, valid = proj.to_uv(d)
    assert valid and np.all(np.isfinite(uv))
    assert np.all((uv >= 0) & (uv <= 1))
    back, valid = proj.to_direction(uv)
    assert valid
    if name != "latlong" and d[2] == -1.0 and d[0] == 0 and d[1] == 0:
        np.testing.assert_allclose(back, d, atol=1e-12)
        return
    assert angle_between(back, d) <= _roundtrip_tolerance(name, d) + 1e-15


@pytest.mark.parametrize("name", SPHERICAL)
@given(u=unit_interval, v=unit_interval)
@settings(max_examples=200, deadline=None)
def test_uv_direction_uv(name, u, v):
    proj = get_projection(name)
    d, valid = proj.to_direction(np.array([u, v]))
    if not valid:
        assert name != "latlong"
        assert (2 * u - 1) ** 2 + (1 - 2 * v) ** 2 > 1
        return
    np.testing.assert_allclose(np.linalg.norm(d), 1.0, atol=1e-14)
    back, _ = proj.to_uv(d)
    if name == "latlong":
        # longitude is undefined at the poles, and u = 0 and u = 1 are the same meridian
        if abs(math.cos(math.pi * (0.5 - v))) < 1e-9:
            assert abs(back[1] - v) < 1e-9
            return
        du = abs(back[0] - u)
        du = min(du, 1 - du)
        assert du < 1e-12 / max(math.cos(math.pi * (0.5 - v)), 1e-3) and abs(back[1] - v) < 1e-12
    else:
        radius = math.hypot(2 * u - 1, 1 - 2 * v)
        if radius > 1 - 1e-9:
            return  # the whole rim is the single direction -Z
        # near the rim uv -> direction is ill-conditioned: allow its condition number
        cond = 1.0 / max(1 - radius, 1e-12) if name == "mirrorball" else 1.0
        np.testing.assert_allclose(back, (u, v), atol=1e-12 * cond)


@pytest.mark.parametrize("name", CUBES)
@pytest.mark.parametrize("preset", ["openexr", "gl"])
@given(d=unit_directions())
@settings(max_examples=150, deadline=None)
def test_cube_direction_uv_direction(name, preset, d):
    proj = get_projection(name, preset)
    shape = proj.image_shape(16)
    uv, valid = proj.to_uv(d, shape)
    assert valid and np.all(np.isfinite(uv)) and np.all((uv >= 0) & (uv <= 1))
    back, valid = proj.to_direction(uv, shape)
    assert valid
    # points on a face's far edge are pulled 1e-12 inside their cell (FACE_EDGE_INSIDE)
    assert angle_between(back, d) < 2e-12


# --- extremes ------------------------------------------------------------------

@pytest.mark.parametrize("name", SPHERICAL + CUBES)
def test_extreme_directions_are_finite(name):
    proj = get_projection(name)
    shape = proj.image_shape(8)
    dirs = np.array(
        [
            [1e-30, 1, 0], [5e-324, 0, -1], [0, 0, -1], [0, -1, 0], [1e-300, -1e-300, -1],
            [1, 1, 1], [-1, -1, -1], [1, -1, 0], [0, 1, 1], [1e300, 1e300, 0],
            [1e-310, 2e-310, 0],
        ]
    )
    uv, valid = proj.to_uv(dirs, shape)
    assert valid.all() and np.all(np.isfinite(uv))
    assert np.all((uv >= 0) & (uv <= 1))


@pytest.mark.parametrize("bad", [[0, 0, 0], [np.nan, 0, 1], [np.inf, 0, 0]])
def test_zero_and_non_finite_directions_are_invalid(bad):
    uv, valid = get_projection("latlong").to_uv(np.array(bad, float))
    assert not valid and np.all(np.isnan(uv))


def test_pole_with_tiny_longitude_component():
    (uv,), _ = get_projection("latlong").to_uv(np.array([[1e-30, 1.0, 0.0]]))
    assert uv[1] == 0.0 and uv[0] == pytest.approx(0.25)


def test_mirrorball_near_minus_z_has_no_cancellation():
    # 1 + z would round to 0 for these; the stable form keeps the rim angle.
    for eps in (1e-9, 1e-12, 1e-150):
        d = np.array([eps, 0.0, -1.0])
        (u, v), _ = get_projection("mirrorball").to_uv(d)
        assert u == pytest.approx(1.0) and v == pytest.approx(0.5)


def test_cube_ties_follow_x_then_y_then_z():
    assert geometry.major_axis(1.0, 1.0, 1.0) == 0
    assert geometry.major_axis(0.0, -1.0, 1.0) == 3
    assert geometry.major_axis(-1.0, 0.0, -1.0) == 1
    assert geometry.major_axis(0.0, 0.0, -1.0) == 5
    assert geometry.major_axis(-0.0, 0.0, 0.0) == 0


# --- independent references --------------------------------------------------------

def _random_directions(n, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize(
    "name, forward, inverse",
    [
        ("latlong", reference.latlong_uv, reference.latlong_direction),
        ("mirrorball", reference.mirrorball_uv, reference.mirrorball_direction),
        ("angular", reference.angular_uv, reference.angular_direction),
    ],
)
def test_projections_match_reference(name, forward, inverse):
    d = _random_directions(2000)
    uv, _ = get_projection(name).to_uv(d)
    np.testing.assert_allclose(uv, forward(d), atol=1e-12)
    rng = np.random.default_rng(1)
    points = rng.uniform(size=(2000, 2))
    got, valid = get_projection(name).to_direction(points)
    expected = inverse(points[:, 0], points[:, 1])
    if isinstance(expected, tuple):
        expected, inside = expected
        assert np.array_equal(valid, inside)
        got, expected = got[inside], expected[inside]
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_openexr_vstrip_matches_the_spec_face_table():
    n = 8
    dirs, valid = envmap.texel_directions("vstrip", n)
    centres = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(centres, centres)
    for k in range(6):
        expected = reference.strip_direction(reference.CANONICAL_FACES, k, u, v)
        np.testing.assert_allclose(dirs[k * n:(k + 1) * n], expected, atol=1e-6)
    assert valid.all()


def test_gl_faces_follow_the_gl_table_through_the_mirror():
    """A GL face labelled L at (s, t) holds envmap's direction M d_gl (docs/conventions.md §3)."""
    n = 8
    dirs, _ = envmap.texel_directions("faces", n, preset="gl")
    d_gl = dirs.reshape(-1, 3).astype(np.float64) @ reference.GL_MIRROR.T
    face, s, t = reference.gl_face_st(d_gl)
    k, j, i = np.unravel_index(np.arange(6 * n * n), (6, n, n))
    assert np.array_equal(face, k)
    np.testing.assert_allclose(s, (i + 0.5) / n, atol=1e-6)
    np.testing.assert_allclose(t, (j + 0.5) / n, atol=1e-6)


def test_gl_front_face_shows_the_latlong_centre_and_right_of_centre_is_gl_plus_x():
    # cmft / py360convert crosses: the lat-long centre lands in GL +Z, and the
    # panorama right of centre (u = 0.7, past the 45-degree face edge) lands in GL +X.
    latlong = get_projection("latlong")
    dirs, _ = latlong.to_direction(np.array([[0.5, 0.5], [0.7, 0.5]]))
    faces = get_projection("faces", "gl")
    uv, _ = faces.to_uv(dirs, faces.image_shape(4))
    face_index = np.floor(uv[:, 1] * 6).astype(int)
    assert face_index.tolist() == [4, 0]


def test_kernel_scalars_match_their_plain_python_source():
    d = _random_directions(200, seed=3)
    for x, y, z in d:
        for kernel in (geometry.latlong_uv, geometry.mirrorball_uv, geometry.angular_uv):
            assert kernel(x, y, z) == pytest.approx(kernel.py_func(x, y, z), abs=1e-15)
        assert geometry.normalize(x, y, z) == pytest.approx(geometry.normalize.py_func(x, y, z))
        assert geometry.major_axis(x, y, z) == geometry.major_axis.py_func(x, y, z)


# --- solid angles ------------------------------------------------------------------

@pytest.mark.parametrize("name", SPHERICAL + CUBES)
@pytest.mark.parametrize("size", [16, 64])
def test_solid_angles_sum_to_four_pi(name, size):
    omega = envmap.solid_angles(name, size)
    assert np.all(omega >= 0)
    # cube and lat-long are exact; the disk quadrature (8 x 8 per texel) errs
    # only on rim texels: a band of ~4 size texels each off by < 1/64 of a texel.
    bound = 1e-12 if name not in ("mirrorball", "angular") else 4 * size * (1 / 64) / (
        size * size / 4) / math.pi
    assert abs(omega.sum() / (4 * math.pi) - 1) < max(bound, 1e-12)


def test_latlong_solid_angle_matches_direct_integration():
    omega = envmap.solid_angles("latlong", 64)
    h = 32
    lat_edges = np.pi * (0.5 - np.arange(h + 1) / h)
    fine = np.linspace(0, 1, 2001)
    for j in (0, 7, 16, 31):
        lat = lat_edges[j + 1] + (lat_edges[j] - lat_edges[j + 1]) * fine
        integral = np.trapezoid(np.cos(lat), lat) * 2 * np.pi / 64
        assert omega[j, 5] == pytest.approx(integral, rel=1e-6)


def test_cube_texel_solid_angle_matches_projected_area():
    from envmap.projections import cube_texel_solid_angles

    n = 16
    omega = cube_texel_solid_angles(n)
    # dOmega = da db / (1 + a^2 + b^2)^(3/2) on the face plane at distance 1.
    k = 64
    sub = (np.arange(n * k) + 0.5) / (n * k) * 2 - 1
    a, b = np.meshgrid(sub, sub)
    density = (2 / (n * k)) ** 2 / (1 + a * a + b * b) ** 1.5
    numeric = density.reshape(n, k, n, k).sum(axis=(1, 3))
    np.testing.assert_allclose(omega, numeric, rtol=1e-4)


@pytest.mark.parametrize("size", [1, 2, 3, 7, 16, 64])
def test_mirror_ball_texels_hold_their_exact_share_of_the_disk(size):
    # a mirror ball's solid angle is 4 x the disk area a texel covers: checked
    # against a fine midpoint count of each texel (independent of the
    # closed form), and the whole sphere to rounding
    omega = envmap.get_projection("mirrorball").solid_angles((size, size))
    assert abs(omega.sum() - 4 * np.pi) < 1e-12 * 4 * np.pi
    fine = 64
    centres = (np.arange(size * fine) + 0.5) / (size * fine)
    p, q = np.meshgrid(2 * centres - 1, 1 - 2 * centres)
    inside = (p * p + q * q <= 1.0).reshape(size, fine, size, fine).mean(axis=(1, 3))
    texel_area = (2.0 / size) ** 2
    # the midpoint count errs by about a fine cell's share of the rim per texel
    np.testing.assert_allclose(omega, 4 * texel_area * inside, atol=4 * texel_area * 2.5 / fine)

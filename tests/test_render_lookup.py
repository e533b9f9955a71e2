"""The shading kernel's own lat-long lookup, against pure-Python and NumPy references.

The renderer filters bilinear lat-long maps itself (``envmap.kernels.arctan``
and the lookup pass of ``render_bands``) instead of calling the generic
sampler; these tests hold it to a reference written here: the arc tangent
against :func:`math.atan2`, texel points against ``latlong_uv``'s formulas,
and whole renders (background and mirror, across the seam and over a pole,
with and without an alpha channel) against a NumPy bilinear lookup with
the seamless lat-long tap rules. Speed is never asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import envmap
import envmap.render as R
from envmap.data.shapes import icosphere, torus_knot
from envmap.kernels.arctan import atan2, latlong_points
from envmap.render.analysis import surface_rays
from envmap.render.camera import Camera
from envmap.render.mesh import Mesh
from envmap.render.renderer import resolve_camera


def test_atan2_is_within_two_ulp_of_math_atan2():
    rng = np.random.default_rng(5)
    angles = rng.uniform(-math.pi, math.pi, 20000)
    radii = 10.0 ** rng.uniform(-300, 300, 20000)
    ys = np.concatenate([radii * np.sin(angles), rng.normal(size=2000) * 1e-12,
                         rng.normal(size=2000)])
    xs = np.concatenate([radii * np.cos(angles), rng.normal(size=2000),
                         rng.normal(size=2000) * 1e-12])
    for y, x in zip(ys.tolist(), xs.tolist()):
        expected = math.atan2(y, x)
        assert abs(atan2(y, x) - expected) <= 2 * math.ulp(expected) + 1e-300, (y, x)


@pytest.mark.parametrize("y, x", [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0),
                                  (1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (-0.0, 0.0),
                                  (0.0, -0.0), (-0.0, -0.0), (1.0, 1.0), (-1.0, -1.0),
                                  (3.0, -3.0), (1e-300, 1.0), (1.0, 1e-300), (5e-324, -1.0)])
def test_atan2_on_the_axes_diagonals_and_signed_zeros(y, x):
    expected = math.atan2(y, x)
    got = atan2(y, x)
    assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)


def reference_points(dirs, height, width):
    """(column, row) of unit directions by latlong_uv's formulas (atan2, hypot)."""
    x, y, z = dirs.T
    u = 0.5 - np.arctan2(x, z) / (2 * np.pi)
    v = 0.5 - np.arctan2(y, np.hypot(x, z)) / np.pi
    return u * width, v * height


def test_latlong_points_match_latlong_uv():
    rng = np.random.default_rng(7)
    dirs = rng.normal(size=(5000, 3))
    dirs[:8] = [[0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1], [1, 0, 0], [-1, 0, 0],
                [1e-9, 1, -1e-9], [-1e-17, 0.3, -1]]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    cols = np.zeros(len(dirs) + 3)
    rows = np.full(len(dirs) + 3, -7.0)
    latlong_points(*np.ascontiguousarray(dirs.T), len(dirs), 512, 1024, cols, rows)
    expected_cols, expected_rows = reference_points(dirs, 512, 1024)
    np.testing.assert_allclose(cols[:len(dirs)], expected_cols, rtol=0, atol=1e-11)
    np.testing.assert_allclose(rows[:len(dirs)], expected_rows, rtol=0, atol=1e-11)
    assert np.all(rows[len(dirs):] == -7.0)                # only `count` entries written


def reference_lookup(image, dirs, alpha=None):
    """Bilinear lat-long lookup with the seamless tap rules, in NumPy.

    Columns wrap; a tap row past a pole continues on the opposite meridian.
    With an alpha channel the colour is divided by the filtered alpha (above
    1e-6), as the renderer does.
    """
    height, width = image.shape[:2]
    dirs = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    cols, rows = reference_points(dirs.reshape(-1, 3), height, width)
    fx, fy = cols - 0.5, rows - 0.5
    i0, j0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
    tx, ty = fx - i0, fy - j0
    total = np.zeros((len(cols), image.shape[2]))
    for dj in (0, 1):
        for di in (0, 1):
            i, j = i0 + di, j0 + dj
            over = j < 0
            under = j >= height
            j = np.where(over, -1 - j, np.where(under, 2 * height - 1 - j, j))
            i = np.where(over | under, i + width // 2, i) % width
            j = np.clip(j, 0, height - 1)
            weight = (tx if di else 1 - tx) * (ty if dj else 1 - ty)
            total += weight[:, None] * image[j, i]
    colour = total[:, :3]
    if alpha is not None:
        filtered = total[:, alpha]
        colour = np.where(filtered[:, None] > 1e-6, colour / np.maximum(filtered, 1e-30)[:, None],
                          colour)
    return colour.reshape(dirs.shape[:-1] + (3,))


def varied_map(alpha):
    """A 32 x 64 lat-long of distinct values (and an alpha channel in (0.3, 1])."""
    rng = np.random.default_rng(3)
    rgb = rng.uniform(0.05, 4.0, (32, 64, 3))
    if not alpha:
        return envmap.EnvironmentMap.from_array(rgb, "latlong")
    a = rng.uniform(0.3, 1.0, (32, 64, 1))
    return envmap.EnvironmentMap.from_array(np.concatenate([rgb * a, a], axis=2), "latlong")


@pytest.mark.parametrize("alpha", [False, True])
def test_background_over_the_seam_and_a_pole_matches_the_reference(alpha):
    env = varied_map(alpha)
    # looking at -Z (the seam) and up past the north pole
    camera = Camera.look_at((0.0, 0.0, 2.5), (0.0, 2.5, 0.0), (0.0, 1.0, 0.0), resolution=(192, 160),
                            fov=110)
    sphere = Mesh.from_arrays(*icosphere(3))
    result = R.render(sphere, env, camera=camera)
    empty = result.coverage == 0
    _, directions = camera.rays(*np.meshgrid(np.arange(192) + 0.5, np.arange(160) + 0.5))
    # many samples take taps across the seam (wrapping columns) and past the pole
    cols, rows = reference_points(directions[empty], 32, 64)
    assert np.sum((cols < 0.5) | (cols > 63.5)) > 10 and np.sum(rows < 0.5) > 10
    assert empty.mean() > 0.5
    expected = reference_lookup(env.image.astype(np.float64), directions,
                                alpha=3 if alpha else None)
    np.testing.assert_allclose(result.image[empty], expected[empty], rtol=2e-6, atol=1e-7)


@pytest.mark.parametrize("alpha", [False, True])
def test_mirror_lookups_match_the_reference(alpha):
    env = varied_map(alpha)
    knot = Mesh.from_arrays(*torus_knot(segments=120, sides=16))
    unit, world, _ = resolve_camera(knot, resolution=(64, 56), orbit=(160, 30), fov=45)
    result = R.render(knot, env, camera=world)
    ids, _ = R.visibility(knot, world)
    rows, cols, _, reflected, _ = surface_rays(knot, unit, ids)
    assert len(rows) > 600
    expected = reference_lookup(env.image.astype(np.float64), reflected,
                                alpha=3 if alpha else None)
    np.testing.assert_allclose(result.image[rows, cols], expected, rtol=1e-5, atol=1e-7)

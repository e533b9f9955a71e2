"""Sphere-map coordinates: the (1 + n) / 2 rule and the reflection-vector form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import envmap

from .strategies import unit_directions


def test_the_rule_on_known_normals():
    st, ok = envmap.sphere_map_uv(np.array([[0, 0, 1.0], [1, 0, 0], [0, -1, 0]]))
    assert ok.all()
    np.testing.assert_allclose(st, [[0.5, 0.5], [1.0, 0.5], [0.5, 0.0]])


def test_non_unit_normals_are_normalised_and_zero_normals_are_invalid():
    st, ok = envmap.sphere_map_uv(np.array([[0, 0, 5.0], [3e-300, 0, 3e-300], [0, 0, 0],
                                            [np.nan, 0, 1]]))
    np.testing.assert_allclose(st[0], [0.5, 0.5])
    np.testing.assert_allclose(st[1], [0.5 + 0.5 * np.sqrt(0.5), 0.5])
    assert ok.tolist() == [True, True, False, False] and np.isnan(st[2:]).all()


def test_normals_facing_away_still_land_on_the_disk():
    st, ok = envmap.sphere_map_uv(np.array([[0.6, 0.0, -0.8]]))
    assert ok.all() and 0 <= st[0, 0] <= 1
    radius = np.hypot(*(2 * st[0] - 1))
    assert radius <= 1 + 1e-12


@given(n=unit_directions())
@settings(max_examples=200, deadline=None)
def test_the_rule_equals_gl_sphere_map_for_an_orthographic_view(n):
    if n[2] <= 1e-6:
        return  # a normal the orthographic camera cannot see
    rule, _ = envmap.sphere_map_uv(n)
    exact, _ = envmap.sphere_map_uv_reflect(n)
    np.testing.assert_allclose(rule, exact, atol=1e-9)


def test_reflection_form_matches_the_mirror_ball_projection():
    """GL_SPHERE_MAP of a reflected ray is the mirror ball's (u, 1 - v) of that ray."""
    rng = np.random.default_rng(3)
    n = rng.normal(size=(500, 3))
    view = rng.normal(size=(500, 3))
    view[:, 2] = -np.abs(view[:, 2]) - 0.5
    st, _ = envmap.sphere_map_uv_reflect(n, view)
    v = view / np.linalg.norm(view, axis=1, keepdims=True)
    nn = n / np.linalg.norm(n, axis=1, keepdims=True)
    r = v - 2 * np.sum(v * nn, axis=1, keepdims=True) * nn
    uv, _ = envmap.get_projection("mirrorball").to_uv(r)
    np.testing.assert_allclose(st[:, 0], uv[:, 0], atol=1e-9)
    np.testing.assert_allclose(st[:, 1], 1 - uv[:, 1], atol=1e-9)


def test_a_reflection_straight_back_lands_on_the_rim_top():
    st, ok = envmap.sphere_map_uv_reflect(np.array([0, 0, 1.0]), np.array([0, 0, 1.0]))
    assert ok and st.tolist() == [0.5, 1.0]


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([np.inf, 0, 0])])
def test_bad_view_vectors_are_invalid(bad):
    st, ok = envmap.sphere_map_uv_reflect(np.array([0, 0, 1.0]), bad)
    assert not ok and np.isnan(st).all()

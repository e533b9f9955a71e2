"""Work buffers kept with a mesh between renders change nothing in the images.

``envmap.render.renderer.draw`` keeps its per-vertex, per-triangle and
per-worker buffers with the mesh (``raster.Scratch``), so that turntables and
loops over views do not allocate them per frame. These tests check that a
render does not depend on what the buffers held before, that the result
shares no memory with them, and that overlapping renders never share one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import envmap
import envmap.render as R
from envmap.data.shapes import grid_patch, torus_knot
from envmap.render.mesh import Mesh
from envmap.render.raster import Scratch, prepare
from envmap.render.renderer import _POOLS, _scratch_for, resolve_camera

SKY = Path(__file__).resolve().parent.parent / "samples" / "sky_latlong.exr"


def test_renders_reusing_buffers_match_fresh_ones():
    sky = envmap.read(SKY)
    knot = Mesh.from_arrays(*torus_knot(segments=80, sides=12))
    views = [dict(orbit=(30, 20), resolution=(48, 40), supersample=2),
             dict(orbit=(200, -10), resolution=(64, 24), supersample=1, background="transparent"),
             dict(orbit=(90, 60), resolution=(40, 40), supersample=3, fresnel=0.1, mode="spheremap")]
    first = [R.render(knot, sky, **view) for view in views]
    assert _POOLS.get(knot)                                   # kept with the mesh
    again = [R.render(knot, sky, **view) for view in reversed(views)][::-1]
    for view, a, b in zip(views, first, again):
        fresh = R.render(Mesh.from_arrays(knot.vertices, knot.faces, knot.normals), sky, **view)
        np.testing.assert_array_equal(a.image, b.image)
        np.testing.assert_array_equal(a.image, fresh.image)
        np.testing.assert_array_equal(a.coverage, fresh.coverage)
    # the results own their memory
    image = first[0].image.copy()
    R.render(knot, sky, orbit=(30, 20), resolution=(48, 40), supersample=2, tint=(0, 0, 0))
    np.testing.assert_array_equal(first[0].image, image)


def test_a_smaller_mesh_after_a_larger_view_and_clipping():
    # a plane through the near plane needs clipping (extra raster triangles)
    sky = envmap.read(SKY)
    ground = Mesh.from_arrays(*grid_patch(6, 6, size=40.0))
    camera = dict(eye=(0.0, 0.5, 3.0), target=(0.0, 0.0, -5.0), resolution=(40, 30), fov=70)
    wide = R.render(ground, sky, supersample=2, **camera)
    narrow = R.render(ground, sky, supersample=1, **camera)
    assert wide.clipped > 0 and narrow.clipped > 0
    fresh = R.render(Mesh.from_arrays(ground.vertices, ground.faces, ground.normals), sky, supersample=1,
                     **camera)
    np.testing.assert_array_equal(narrow.image, fresh.image)


def test_overlapping_renders_get_their_own_buffers():
    mesh = Mesh.from_arrays(*grid_patch(2, 2))
    with _scratch_for(mesh) as outer:
        with _scratch_for(mesh) as inner:
            assert inner is not outer
    with _scratch_for(mesh) as later:
        assert later in (outer, inner)


def test_scratch_buffers_are_reused_only_when_they_fit():
    scratch = Scratch()
    a = scratch.take("x", (4, 3))
    assert scratch.take("x", (2, 6)).base is a.base                 # same memory, new shape
    assert scratch.take("x", (5, 3)).base is not a.base              # larger: new
    assert scratch.take("x", (5, 3), np.int32).dtype == np.int32     # other dtype: new
    knot = Mesh.from_arrays(*torus_knot(segments=40, sides=8))
    unit, _, _ = resolve_camera(knot, resolution=(32, 32))
    shared = prepare(knot, unit, 2, scratch=scratch)
    own = prepare(knot, unit, 2)
    for name in ("tri_fixed", "tri_q", "tri_src", "tri_box"):
        drawn = own.tri_box[:, 0] <= own.tri_box[:, 1]
        np.testing.assert_array_equal(getattr(shared, name)[drawn], getattr(own, name)[drawn])
    np.testing.assert_array_equal(shared.bins, own.bins)
    np.testing.assert_array_equal(shared.tri_box, own.tri_box)

"""The preview renderer: cameras, meshes, rasterizer properties, mirror accuracy, CLI.

Accuracy is checked against constructions written here, independent of the
renderer: a ray-traced mirror sphere, the planar-mirror construction, and
pure-Python versions of the rasterizer's fill rule and of the any-hit ray
caster. Speed is never asserted (see benchmarks/render.py).
"""

from __future__ import annotations

import inspect
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import envmap
import envmap.render as R
from envmap.data.shapes import bumpy_sphere, grid_patch, icosphere, torus_knot
from envmap.errors import EnvmapError, EnvmapWarning
from envmap.render import raster
from envmap.render.analysis import build_grid, surface_rays
from envmap.render.camera import Camera, orbit_direction
from envmap.render.mesh import Mesh, MeshError, load_mesh, smooth_normals
from envmap.render.output import animation_path, frame_paths
from envmap.render.renderer import RenderError, resolve_camera
from envmap.render.tonemap import KNEE, display, roll_off

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


# --- shared scenes ------------------------------------------------------------------


def angle_deg(a, b):
    """Angle between direction arrays (..., 3), in degrees."""
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.sum(a * b, axis=-1)))


def decode(image):
    """Directions from a render of the direction-coded map ((d + 1) / 2)."""
    d = image[..., :3].astype(np.float64) * 2 - 1
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def direction_env():
    """A lat-long whose texels hold (d + 1) / 2 of their direction."""
    dirs, _ = envmap.texel_directions("latlong", 256)
    return envmap.EnvironmentMap.from_array((dirs + 1) / 2, "latlong")


@pytest.fixture(scope="module")
def sky():
    return envmap.read(SAMPLES / "sky_latlong.exr")


@pytest.fixture(scope="module")
def sphere():
    """A finely tessellated unit sphere (20 480 triangles)."""
    return Mesh.from_arrays(*icosphere(5))


def square_mirror(rows=4, cols=4, size=2.0):
    """A flat square in the plane z = 0, reflecting side +Z."""
    return Mesh.from_arrays(*grid_patch(rows, cols, size=size))


def ortho_sphere_camera(n):
    """An orthographic camera on +Z looking at the unit sphere, framing it exactly."""
    return dict(resolution=(n, n), eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), ortho=1.0)


# --- cameras -----------------------------------------------------------------------


def test_image_right_is_forward_cross_up_and_row_zero_is_the_top():
    camera = Camera.look_at((0, 0, 5), (0, 0, 0), (0, 1, 0), resolution=(64, 48), fov=40)
    np.testing.assert_allclose(camera.right, np.cross(camera.forward, [0, 1, 0]))
    np.testing.assert_allclose(camera.right, [1, 0, 0], atol=1e-15)
    (x, y), _ = camera.project([1.0, 0.0, 0.0])
    assert x > 32 and y == pytest.approx(24)
    (x, y), _ = camera.project([0.0, 1.0, 0.0])
    assert y < 24 and x == pytest.approx(32)


def test_fov_is_vertical():
    camera = Camera.look_at((0, 0, 0), (0, 0, -1), resolution=(200, 100), fov=60)
    top = [0.0, math.tan(math.radians(30)), -1.0]          # on the upper edge of the view
    side = [math.tan(math.radians(30)), 0.0, -1.0]          # 30 degrees right: inside, not at the edge
    (x, y), _ = camera.project(top)
    assert y == pytest.approx(0.0, abs=1e-9) and x == pytest.approx(100)
    (x, y), _ = camera.project(side)
    assert x == pytest.approx(150) and y == pytest.approx(50)


def test_camera_rays_go_through_pixel_centres():
    camera = Camera.look_at((1, 2, 3), (0, 0, 0), resolution=(33, 17), fov=50)
    origins, directions = camera.rays(np.array([0.5, 16.5]), np.array([0.5, 8.5]))
    points = origins + 7.0 * directions
    xy, _ = camera.project(points)
    np.testing.assert_allclose(xy, [[0.5, 0.5], [16.5, 8.5]], atol=1e-9)


def test_orbit_azimuth_turns_from_plus_z_towards_plus_x():
    np.testing.assert_allclose(orbit_direction(0, 0), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(orbit_direction(90, 0), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(orbit_direction(0, 90), [0, 1, 0], atol=1e-15)
    top = Camera.orbit((0, 0, 0), 0, 90, 2.0)               # straight above: still defined
    np.testing.assert_allclose(top.forward, [0, -1, 0], atol=1e-15)
    assert np.all(np.isfinite(top.right))


def test_automatic_camera_frames_the_mesh(sphere):
    # a sphere far from the origin: the camera looks at it and it fills the view
    moved = Mesh.from_arrays(sphere.vertices * 3 + [10, -4, 7], sphere.faces)
    result = R.render(moved, np.ones((8, 16, 3), np.float32), resolution=(64, 64),
                      background=(0, 0, 0))
    rows, cols = np.nonzero(result.coverage)
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < 63 and cols.max() < 63
    assert 0.25 < result.coverage.mean() < 0.6
    assert abs(rows.mean() - 31.5) < 1 and abs(cols.mean() - 31.5) < 1


@pytest.mark.parametrize("kwargs, message", [
    (dict(eye=(0, 0, 5)), "target"),
    (dict(eye=(0, 0, 5), target=(0, 0, 0), orbit=(0, 0)), "orbit"),
    (dict(up=(0, 1, 0)), "eye"),
    (dict(eye=(0, 5, 0), target=(0, 0, 0), up=(0, 1, 0)), "parallel"),
    (dict(fov=30, ortho=1.0), "not both"),
    (dict(fov=180), "between 0 and 180"),
])
def test_contradictory_camera_options_are_refused(sphere, kwargs, message):
    with pytest.raises(EnvmapError, match=message):
        resolve_camera(sphere, **kwargs)


def test_the_package_is_callable_and_render_mesh_is_render(sky):
    grey = np.full((8, 16, 3), 0.25, np.float32)
    mesh = (icosphere(1)[0], icosphere(1)[1])
    called = envmap.render(mesh, grey, resolution=(16, 16))
    assert R.render is R.render_mesh and callable(R)
    np.testing.assert_array_equal(called.image, R.render_mesh(mesh, grey, resolution=(16, 16)).image)


# --- meshes ------------------------------------------------------------------------


def _export(mesh_arrays, path, normals=True):
    import trimesh

    vertices, faces, vertex_normals = mesh_arrays
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if normals and vertex_normals is not None:
        mesh._cache["vertex_normals"] = np.asarray(vertex_normals, np.float64)
    kwargs = {}
    suffix = Path(path).suffix
    if suffix == ".obj":
        kwargs = {"include_normals": normals}
    elif suffix == ".ply":
        kwargs = {"vertex_normal": normals}
    elif suffix in (".glb", ".gltf"):
        kwargs = {"include_normals": normals}
    mesh.export(path, **kwargs)
    return path


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_file_normals_are_used(tmp_path, suffix):
    vertices, faces, normals = icosphere(2)
    # tilted normals no smoothing would produce: they must come back unchanged
    tilted = normals + [0.3, 0.0, 0.0]
    tilted /= np.linalg.norm(tilted, axis=1, keepdims=True)
    path = _export((vertices, faces, tilted), tmp_path / f"ball{suffix}")
    mesh = load_mesh(path)
    assert mesh.normals_from_file
    # match loaded vertices to the originals by position (files may reorder them)
    distance = np.linalg.norm(mesh.vertices[:, None] - vertices[None], axis=-1)
    nearest = distance.argmin(axis=1)
    assert distance.min(axis=1).max() < 1e-6
    np.testing.assert_allclose(mesh.normals, tilted[nearest], atol=1e-6)


@pytest.mark.parametrize("suffix", [".stl", ".obj"])
def test_missing_normals_are_computed_smooth(tmp_path, suffix):
    vertices, faces, _ = icosphere(3)
    path = _export((vertices, faces, None), tmp_path / f"ball{suffix}", normals=False)
    mesh = load_mesh(path)  # STL stores a triangle soup: vertices are merged for smoothing
    assert not mesh.normals_from_file
    position = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    assert angle_deg(mesh.normals, position).max() < 0.5


def test_angle_weighted_normals_ignore_how_a_face_is_split():
    # a cube corner: splitting one face into many slivers must not tilt the normal
    corner = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2]])
    base = smooth_normals(corner, faces)[0]
    split = np.vstack([corner, [[0.5, 0.5, 0]], [[0.75, 0.25, 0]]])
    faces_split = np.array([[0, 2, 4], [0, 4, 5], [0, 5, 1], [0, 1, 3], [0, 3, 2]])
    np.testing.assert_allclose(smooth_normals(split, faces_split)[0], base, atol=1e-12)
    np.testing.assert_allclose(base, -np.ones(3) / math.sqrt(3), atol=1e-12)


def test_missing_and_unparsable_meshes_are_clear_errors(tmp_path):
    with pytest.raises(MeshError, match="no such mesh file"):
        load_mesh(tmp_path / "nothing.obj")
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"not a mesh at all\n")
    with pytest.raises(MeshError, match="cannot read mesh"):
        load_mesh(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("# no geometry\n")
    with pytest.raises(MeshError, match="no triangles"):
        load_mesh(empty)
    with pytest.raises(MeshError, match="unsupported mesh type"):
        load_mesh(Path(__file__))


def test_degenerate_triangles_do_not_change_the_image(direction_env):
    vertices, faces, normals = icosphere(3)
    extra_vertices = np.vstack([vertices, vertices[:3] * 0.5 + vertices[3:6] * 0.5])
    extra_normals = np.vstack([normals, normals[:3]])
    v = len(vertices)
    extra_faces = np.vstack([faces, [[0, 0, 1], [v, v + 1, v + 2], [5, 6, 5]],
                             [[0, 1, 0]]])
    # a collinear triangle: (0, 0, 0), (1, 0, 0), (2, 0, 0) scaled into the sphere
    collinear = np.array([[0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]])
    extra_vertices = np.vstack([extra_vertices, collinear])
    extra_normals = np.vstack([extra_normals, np.tile([0, 0, 1.0], (3, 1))])
    w = len(extra_vertices) - 3
    extra_faces = np.vstack([extra_faces, [[w, w + 1, w + 2]]])
    camera = ortho_sphere_camera(48)
    clean = R.render((vertices, faces, normals), direction_env, **camera)
    dirty = R.render((extra_vertices, extra_faces, extra_normals), direction_env, **camera)
    np.testing.assert_array_equal(clean.image, dirty.image)


def test_zero_length_file_normals_are_replaced_with_a_warning(direction_env):
    vertices, faces, normals = icosphere(3)
    broken = normals.copy()
    broken[:10] = 0.0
    broken[10] = np.nan
    with pytest.warns(EnvmapWarning, match="11 vertex normal"):
        mesh = Mesh.from_arrays(vertices, faces, broken)
    assert angle_deg(mesh.normals[:11], vertices[:11]).max() < 2.0


def test_non_finite_vertices_drop_their_triangles_with_a_warning():
    vertices, faces, normals = icosphere(2)
    vertices = vertices.copy()
    vertices[0] = np.inf
    with pytest.warns(EnvmapWarning, match="non-finite"):
        mesh = Mesh.from_arrays(vertices, faces, normals)
    assert len(mesh.faces) == len(faces) - int(np.any(faces == 0, axis=1).sum())
    assert np.all(np.isfinite(mesh.unit_vertices))


def test_non_manifold_mesh_renders(direction_env):
    # three fins sharing one edge, and a bow tie sharing one vertex
    vertices = np.array([[0, -1, 0], [0, 1, 0], [1, 0, 0.2], [-1, 0, 0.2], [0, 0, 1],
                         [2, 2, 0], [2.5, 2.5, 0], [1.5, 2.5, 0], [2.5, 1.5, 0.0],
                         [1.5, 1.5, 0]], float)
    faces = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [5, 6, 7], [5, 8, 9]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EnvmapWarning)  # the fins cannot agree on a winding
        result = R.render((vertices, faces), direction_env, resolution=(48, 48), orbit=(10, 30))
    assert result.coverage.sum() > 20
    assert np.all(np.isfinite(result.image))


def test_inconsistent_winding_is_repaired_before_computing_normals(direction_env):
    vertices, faces, _ = icosphere(3)
    flipped = faces.copy()
    flipped[::3] = flipped[::3, ::-1]
    with pytest.warns(EnvmapWarning, match="winding"):
        mesh = Mesh.from_arrays(vertices, flipped)
    assert angle_deg(mesh.normals, vertices).max() < 1.0


@pytest.mark.parametrize("scale, offset", [(1e150, 3e150), (1e-150, -2e-150), (1e-3, 5.0)])
def test_huge_and_tiny_coordinates_render_like_unit_ones(direction_env, scale, offset):
    vertices, faces, normals = icosphere(3)
    unit = R.render((vertices, faces, normals), direction_env, resolution=(40, 40))
    moved = R.render((vertices * scale + offset, faces, normals), direction_env, resolution=(40, 40))
    np.testing.assert_allclose(moved.image, unit.image, atol=1e-5)
    np.testing.assert_allclose(moved.coverage, unit.coverage, atol=1e-6)


def test_coordinates_far_from_the_origin_warn_that_precision_is_lost():
    vertices, faces, normals = icosphere(1)
    with pytest.warns(EnvmapWarning, match="significant digits"):
        Mesh.from_arrays(vertices * 1e-6 + 1e6, faces, normals)


def test_sample_meshes_load_and_stay_small():
    knot = load_mesh(SAMPLES / "torus_knot.ply")
    detail = load_mesh(SAMPLES / "sphere_detail.obj")
    assert knot.normals_from_file and not detail.normals_from_file
    assert len(knot.faces) > 10_000 and len(detail.faces) > 10_000
    total = sum((SAMPLES / name).stat().st_size for name in ("torus_knot.ply", "sphere_detail.obj"))
    assert total < 5_000_000


# --- rasterizer: a pure-Python reference of the fill rule ---------------------------


def reference_counts(setup):
    """Coverage counts from the snapped triangles, in plain Python integers.

    A sample is covered when it is inside all three edges, or on an edge whose
    inside lies to its right (left edge) or, for horizontal edges, below (top
    edge), with rows growing downwards.
    """
    counts = np.zeros((setup.height, setup.width), np.int32)
    for t in range(len(setup.tri_src)):
        c0, c1, r0, r1 = (int(v) for v in setup.tri_box[t])
        if c0 > c1:
            continue
        x0, y0, x1, y1, x2, y2 = (int(v) for v in setup.tri_fixed[t])
        corners = [(x0, y0), (x1, y1), (x2, y2)]
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                px, py = 256 * col + 128, 256 * row + 128
                inside = True
                for i in range(3):
                    (ax, ay), (bx, by) = corners[(i + 1) % 3], corners[(i + 2) % 3]
                    e = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
                    gx, gy = ay - by, bx - ax          # gradient of e
                    owns_edge = gx > 0 or (gx == 0 and gy > 0)
                    if e < 0 or (e == 0 and not owns_edge):
                        inside = False
                        break
                if inside:
                    counts[row, col] += 1
    return counts


@pytest.mark.parametrize("case", ["oblique", "on sample centres"])
def test_kernel_coverage_matches_the_python_fill_rule(case):
    if case == "oblique":
        mesh = Mesh.from_arrays(*grid_patch(5, 6, jitter=0.3, seed=3))
        camera = Camera.look_at((0.3, -0.4, 1.3), (0, 0, 0), resolution=(40, 30), fov=45)
    else:  # every vertex and many edges pass exactly through sample centres
        mesh = Mesh.from_arrays(*grid_patch(6, 6, jitter=0.0, seed=4))
        camera = Camera.look_at((-1 / 24, 1 / 24, 5), (-1 / 24, 1 / 24, 0), resolution=(24, 24),
                                ortho=1.0)
    setup = raster.prepare(mesh, raster.unit_camera(mesh, camera), 1)
    reference = reference_counts(setup)
    np.testing.assert_array_equal(R.coverage_counts(mesh, camera), reference)
    assert reference.max() == 1


def _inside_quad(points, quad):
    """Signed distance-like test: positive inside a convex quad (pixel units)."""
    n = len(quad)
    worst = np.full(points.shape[:-1], np.inf)
    for i in range(n):
        a, b = quad[i], quad[(i + 1) % n]
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        worst = np.minimum(worst, (points - a) @ normal)
    return worst


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_adjacent_triangles_leave_no_cracks_and_no_double_coverage(seed):
    rng = np.random.default_rng(seed)
    vertices, faces, normals = grid_patch(9, 7, jitter=0.3, seed=seed)
    corners = vertices[faces]
    area = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])[:, 2]
    assert area.min() > 0                                # no folds: the patch is a tiling
    mesh = Mesh.from_arrays(vertices, faces, normals)
    eye = rng.uniform([-0.6, -0.6, 0.8], [0.6, 0.6, 1.6])
    camera = Camera.look_at(eye, rng.uniform(-0.1, 0.1, 3), resolution=(71, 53), fov=55)
    for k in (1, 3):
        counts = R.coverage_counts(mesh, camera, supersample=k)
        corners = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]])
        quad, _ = camera.project(corners, scale=k)
        turn = quad[1] - quad[0], quad[2] - quad[1]
        if turn[0][0] * turn[1][1] - turn[0][1] * turn[1][0] < 0:
            quad = quad[::-1]
        rows, cols = np.mgrid[0:counts.shape[0], 0:counts.shape[1]]
        centres = np.stack([cols + 0.5, rows + 0.5], -1)
        inside = _inside_quad(centres, quad)
        assert counts.max() == 1
        assert np.all(counts[inside > 0.01] == 1)          # no cracks
        assert np.all(counts[inside < -0.01] == 0)
        assert (inside > 0.01).sum() > 100


def test_vertices_and_edges_exactly_on_sample_centres():
    # an orthographic view that puts every vertex (and every diagonal) on sample centres
    mesh = Mesh.from_arrays(*grid_patch(8, 8, size=1.0, jitter=0.0, seed=5))
    camera = Camera.look_at((-1 / 16, 1 / 16, 5), (-1 / 16, 1 / 16, 0), resolution=(16, 16), ortho=1.0)
    counts = R.coverage_counts(mesh, camera)
    expected = np.zeros((16, 16), np.int32)
    expected[4:12, 4:12] = 1      # the left and top edges are in, the right and bottom out
    np.testing.assert_array_equal(counts, expected)


def test_a_fan_around_a_vertex_on_a_sample_centre_covers_it_once():
    angles = np.radians(np.arange(0, 360, 30) + 7.0)
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], -1)
    vertices = np.vstack([[0, 0, 0], ring])
    faces = np.array([[0, 1 + i, 1 + (i + 1) % 12] for i in range(12)])
    mesh = Mesh.from_arrays(vertices, faces, np.tile([0, 0, 1.0], (13, 1)))
    camera = Camera.look_at((0, 0, 3), (0, 0, 0), resolution=(9, 9), ortho=1.2)  # centre on (4.5, 4.5)
    counts = R.coverage_counts(mesh, camera)
    assert counts[4, 4] == 1 and counts.max() == 1


def test_depth_order_does_not_depend_on_drawing_order():
    near = grid_patch(1, 1, size=1.0)
    far = grid_patch(1, 1, size=2.0)
    vertices = np.vstack([near[0] + [0.2, 0.1, 0.5], far[0]])
    faces = np.vstack([near[1], far[1] + 4])
    camera = Camera.look_at((0, 0, 4), (0, 0, 0), resolution=(40, 40), fov=40)
    for order in (np.arange(4), np.array([3, 2, 1, 0])):
        mesh = Mesh.from_arrays(vertices, faces[order], np.tile([0, 0, 1.0], (8, 1)))
        ids, depth = R.visibility(mesh, camera)
        original = np.where(ids >= 0, order[np.maximum(ids, 0)], -1)
        origins, directions = camera.rays(*np.meshgrid(np.arange(40) + 0.5, np.arange(40) + 0.5))
        t_near = (0.5 - origins[..., 2]) / directions[..., 2]
        hit = origins + t_near[..., None] * directions
        on_near = (np.abs(hit[..., 0] - 0.2) < 0.49) & (np.abs(hit[..., 1] - 0.1) < 0.49)
        assert np.all(original[on_near] < 2)                      # the near square wins
        assert np.all(original[(ids >= 0) & ~on_near & (np.abs(hit[..., 0] - 0.2) > 0.51)
                               ] >= 0)
        np.testing.assert_allclose(depth[on_near], 3.5, rtol=1e-9)


def test_intersecting_triangles_split_where_their_planes_cross():
    # two large triangles through the origin, tilted opposite ways about the y axis
    a = np.array([[-2, -2, -1], [2, -2, 1], [0, 3, 0]], float)
    b = np.array([[-2, -2, 1], [2, -2, -1], [0, 3, 0]], float)
    mesh = Mesh.from_arrays(np.vstack([a, b]), np.array([[0, 1, 2], [3, 4, 5]]))
    camera = Camera.look_at((0.1, 0.2, 5), (0, 0, 0), resolution=(50, 50), fov=30)
    ids, _ = R.visibility(mesh, camera)
    origins, directions = camera.rays(*np.meshgrid(np.arange(50) + 0.5, np.arange(50) + 0.5))
    # plane a: z = x/2 ... rays meet it at t_a; plane b: z = -x/2 at t_b
    t_a = (origins[..., 0] / 2 - origins[..., 2]) / (directions[..., 2] - directions[..., 0] / 2)
    t_b = (-origins[..., 0] / 2 - origins[..., 2]) / (directions[..., 2] + directions[..., 0] / 2)
    clear = (ids >= 0) & (np.abs(t_a - t_b) > 1e-3)
    expected = np.where(t_a < t_b, 0, 1)
    np.testing.assert_array_equal(ids[clear], expected[clear])
    assert 0 < (ids[clear] == 0).mean() < 1


def test_visibility_matches_an_independent_ray_cast():
    rng = np.random.default_rng(7)
    centres = rng.uniform(-1, 1, (30, 3))
    vertices = (centres[:, None, :] + rng.normal(scale=0.4, size=(30, 3, 3))).reshape(-1, 3)
    faces = np.arange(90).reshape(30, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EnvmapWarning)
        mesh = Mesh.from_arrays(vertices, faces)
    camera = Camera.look_at((0.5, 0.8, 4.5), (0, 0, 0), resolution=(48, 40), fov=50)
    ids, depth = R.visibility(mesh, camera)
    origins, directions = camera.rays(*np.meshgrid(np.arange(48) + 0.5, np.arange(40) + 0.5))
    best = np.full(ids.shape, np.inf)
    winner = np.full(ids.shape, -1)
    for f, (i0, i1, i2) in enumerate(mesh.faces):
        p0, p1, p2 = mesh.vertices[[i0, i1, i2]]
        e1, e2 = p1 - p0, p2 - p0
        pvec = np.cross(directions, e2)
        det = pvec @ e1
        tvec = origins - p0
        u = np.sum(tvec * pvec, -1) / det
        qvec = np.cross(tvec, e1)
        v = np.sum(directions * qvec, -1) / det
        t = (qvec @ e2) / det
        hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < best)
        best[hit] = t[hit]
        winner[hit] = f
    agree = (ids == winner).mean()
    assert agree > 0.97                                  # disagreements only along edges
    both = (ids >= 0) & (ids == winner)
    forward = np.sum(directions * camera.forward, -1)
    np.testing.assert_allclose(depth[both], (best * forward)[both], rtol=1e-6)


# --- rasterizer: clipping -------------------------------------------------------------


def test_a_ground_plane_through_the_near_plane_is_clipped_at_the_horizon():
    big = 1000.0
    vertices = np.array([[-big, -1, -big], [big, -1, -big], [big, -1, big], [-big, -1, big]])
    faces = np.array([[0, 2, 1], [0, 3, 2]])
    mesh = Mesh.from_arrays(vertices, faces, np.tile([0, 1.0, 0], (4, 1)))
    camera = Camera.look_at((0, 0, 0), (0, 0, -1), resolution=(64, 48), fov=60)
    counts = R.coverage_counts(mesh, camera)
    assert counts.max() == 1
    focal = camera.focal()
    horizon_gap = focal * 1.0 / big                       # the far edge lies just below the horizon
    rows = np.arange(48) + 0.5
    below = rows > 24 + horizon_gap + 1e-6
    np.testing.assert_array_equal(counts[below], 1)
    np.testing.assert_array_equal(counts[rows < 24], 0)
    setup = raster.prepare(mesh, raster.unit_camera(mesh, camera), 1)
    assert setup.clipped == 2


def test_triangles_behind_the_eye_draw_nothing():
    vertices = np.array([[-1, -1, 1], [1, -1, 1], [0, 1, 2]], float)
    mesh = Mesh.from_arrays(vertices, np.array([[0, 1, 2]]))
    camera = Camera.look_at((0, 0, 0), (0, 0, -1), resolution=(32, 32), fov=90)
    assert R.coverage_counts(mesh, camera).sum() == 0
    # and one that passes through the eye plane shows only its front part
    crossing = np.array([[-1, -1, -2], [1, -1, -2], [0, -1, 3]], float)
    mesh = Mesh.from_arrays(crossing, np.array([[0, 1, 2]]))
    counts = R.coverage_counts(mesh, camera)
    origins, directions = camera.rays(*np.meshgrid(np.arange(32) + 0.5, np.arange(32) + 0.5))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-1 - origins[..., 1]) / directions[..., 1]
    ground = origins + t[..., None] * directions               # on the plane y = -1
    # inside the triangle: z <= -2 ... 3 and |x| <= (3 - z) / 5
    margin = np.minimum(ground[..., 2] + 2, (3 - ground[..., 2]) / 5 - np.abs(ground[..., 0]))
    margin = np.where(t > 0, margin, -1.0)
    assert counts.max() == 1 and not counts[:16].any()
    np.testing.assert_array_equal(counts[margin > 0.02], 1)
    np.testing.assert_array_equal(counts[margin < -0.02], 0)
    assert (margin > 0.02).sum() > 100


def test_a_camera_inside_a_box_sees_every_sample_exactly_once():
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EnvmapWarning)
        mesh = Mesh.from_arrays(corners * 3.0, faces)
    for eye, target in [((0.2, 0.1, 0.3), (1, 0.3, -2)), ((2.9, 2.9, 2.9), (0, 0, 0))]:
        camera = Camera.look_at(eye, target, resolution=(37, 29), fov=120)
        counts = R.coverage_counts(mesh, camera)
        np.testing.assert_array_equal(counts, 1)


def test_guard_band_clipping_keeps_a_huge_triangle_watertight():
    vertices = np.array([[-1e4, -1e4, -5], [1e4, -1e4, -5], [0, 1e4, -5], [3e4, 2e4, -5]])
    faces = np.array([[0, 1, 2], [1, 3, 2]])
    mesh = Mesh.from_arrays(vertices, faces, np.tile([0, 0, 1.0], (4, 1)))
    camera = Camera.look_at((0.3, 0.2, 0), (0.31, 0.2, -1), resolution=(40, 30), fov=70)
    counts = R.coverage_counts(mesh, camera, supersample=2)
    assert counts.max() == 1 and counts.sum() > 0.5 * counts.size


# --- mirror accuracy --------------------------------------------------------------------


def traced_mirror_sphere(n):
    """Reflected directions of an orthographic mirror sphere, by ray/sphere intersection.

    Rays start at (x, y, 5) and travel along -Z; the sphere is the unit sphere.
    Returns (n, n, 3) directions and the mask of rays that hit.
    """
    x = 2 * (np.arange(n) + 0.5) / n - 1
    px, py = np.meshgrid(x, -x)
    origins = np.stack([px, py, np.full_like(px, 5.0)], -1)
    w = np.array([0.0, 0.0, -1.0])
    b = origins @ w
    c = np.sum(origins * origins, -1) - 1
    disc = b * b - c
    hit = disc >= 0
    t = -b - np.sqrt(np.where(hit, disc, 0))
    points = origins + t[..., None] * w
    normals = points / np.linalg.norm(points, axis=-1, keepdims=True)
    reflected = w - 2 * (normals @ w)[..., None] * normals
    return reflected, hit, np.hypot(px, py)


def test_reflect_mode_reproduces_the_mirror_ball_except_at_the_silhouette(sphere, direction_env,
                                                                          sky):
    n = 96
    traced, _hit, radius = traced_mirror_sphere(n)
    interior = radius < 1 - 2.5 / n
    result = R.render(sphere, direction_env, **ortho_sphere_camera(n))
    error = angle_deg(decode(result.image), traced)
    assert error[interior].max() < 0.2 and error[interior].mean() < 0.05
    np.testing.assert_array_equal(result.coverage[radius < 1 - 1.5 / n], 1)
    np.testing.assert_array_equal(result.coverage[radius > 1 + 1.5 / n], 0)
    # the mirror-ball conversion of the same map shows the same directions
    ball = envmap.convert(direction_env, "mirrorball", size=n, quality="fast")
    assert angle_deg(decode(result.image), decode(ball.pixels))[interior].max() < 0.2
    # and with an HDR sky: the environment along the traced directions
    shaded = R.render(sphere, sky, **ortho_sphere_camera(n))
    expected = envmap.sample(sky, traced.reshape(-1, 3)).reshape(n, n, 3)
    relative = np.abs(shaded.image - expected) / (expected + 0.01)
    assert np.median(relative[interior]) < 1e-3


def test_normals_are_interpolated_perspective_correctly(direction_env):
    # one large triangle seen at a grazing angle, with very different vertex normals
    corners = np.array([[-2.0, -1.0, 0.0], [2.0, -1.0, -6.0], [0.0, 1.5, -1.0]])
    normals = np.array([[0.0, 0.3, 1.0], [0.8, 0.0, 0.6], [-0.5, 0.8, 0.3]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    mesh = Mesh.from_arrays(corners, np.array([[0, 1, 2]]), normals)
    camera = Camera.look_at((0.3, 0.1, 1.2), (0.0, 0.0, -2.0), resolution=(96, 72), fov=90)
    result = R.render(mesh, direction_env, camera=camera)
    full = result.coverage == 1
    origins, directions = camera.rays(*np.meshgrid(np.arange(96) + 0.5, np.arange(72) + 0.5))
    # the exact point on the plane, and its barycentric coordinates from sub-areas
    plane = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    t = ((corners[0] - origins) @ plane) / (directions @ plane)
    points = origins + t[..., None] * directions
    area = np.linalg.norm(plane)
    weights = np.stack([np.linalg.norm(np.cross(corners[(i + 1) % 3] - points,
                                                corners[(i + 2) % 3] - points), axis=-1) / area
                        for i in range(3)], -1)
    normal = weights @ normals
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    facing = np.sign(np.sum(directions * plane, -1))[..., None]
    normal *= -facing * np.sign(np.sum(normal * plane, -1))[..., None]
    expected = directions - 2 * np.sum(directions * normal, -1)[..., None] * normal
    error = angle_deg(decode(result.image), expected)[full]
    assert full.sum() > 800 and np.percentile(error, 99) < 0.05
    # screen-space (affine) interpolation would be visibly wrong here
    xy, _depth = camera.project(corners)
    screen = np.stack(np.meshgrid(np.arange(96) + 0.5, np.arange(72) + 0.5), -1)
    m = np.array([[xy[1, 0] - xy[0, 0], xy[2, 0] - xy[0, 0]],
                  [xy[1, 1] - xy[0, 1], xy[2, 1] - xy[0, 1]]])
    uv = (screen - xy[0]) @ np.linalg.inv(m).T
    affine = np.stack([1 - uv[..., 0] - uv[..., 1], uv[..., 0], uv[..., 1]], -1) @ normals
    affine /= np.linalg.norm(affine, axis=-1, keepdims=True)
    affine *= np.sign(np.sum(affine * normal, -1))[..., None]
    wrong = directions - 2 * np.sum(directions * affine, -1)[..., None] * affine
    assert np.median(angle_deg(wrong, expected)[full]) > 1.0


def test_supersample_is_a_box_filter_of_a_regular_subpixel_grid(sphere, sky):
    camera = dict(eye=(0.5, 0.4, 3.0), target=(0, 0, 0), fov=50)
    fine = R.render(sphere, sky, resolution=(48, 36), supersample=1, **camera).image
    coarse = R.render(sphere, sky, resolution=(16, 12), supersample=3, **camera).image
    pooled = fine.reshape(12, 3, 16, 3, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(coarse, pooled, rtol=2e-5, atol=1e-6)


def test_spp_must_be_a_perfect_square(sphere, sky):
    with pytest.raises(RenderError, match="perfect square"), pytest.warns(DeprecationWarning):
        R.render(sphere, sky, resolution=(8, 8), spp=2)


def test_a_flat_mirror_shows_the_view_from_the_mirrored_eye(sky):
    mirror = square_mirror(size=3.0)                  # plane z = 0, facing +Z
    eye, target, up = np.array([0.4, 0.7, 2.2]), np.array([-0.1, 0.2, 0.0]), np.array([0, 1, 0.3])
    flip = np.array([1.0, 1.0, -1.0])                 # the mirror's reflection
    resolution = (64, 48)
    seen = R.render(mirror, sky, resolution=resolution, eye=eye, target=target, up=up, fov=55)
    # from the mirrored eye the mirror faces away (culled): only the environment shows
    mirrored = R.render(mirror, sky, resolution=resolution, eye=eye * flip, target=target * flip,
                        up=up * flip, fov=55, backfaces="cull")
    assert mirrored.coverage.sum() == 0
    # the mirrored camera's image is left-right reversed (reflection flips handedness)
    construction = mirrored.image[:, ::-1]
    on_mirror = seen.coverage == 1
    assert on_mirror.mean() > 0.3
    np.testing.assert_allclose(seen.image[on_mirror], construction[on_mirror], rtol=1e-4,
                               atol=1e-6)
    assert not np.allclose(seen.image[on_mirror], mirrored.image[on_mirror], rtol=1e-2)


def test_spheremap_error_grows_with_the_field_of_view(sphere, direction_env):
    errors = []
    for view in (dict(ortho=1.3), dict(fov=10), dict(fov=30), dict(fov=60)):
        reflect = R.render(sphere, direction_env, resolution=(64, 64), orbit=(0, 0), **view)
        spheremap = R.render(sphere, direction_env, resolution=(64, 64), orbit=(0, 0),
                             mode="spheremap", **view)
        covered = reflect.coverage == 1
        errors.append(np.median(angle_deg(decode(reflect.image), decode(spheremap.image))[covered]))
    assert errors[0] < 0.3                      # exact for orthographic views (up to the ball)
    assert errors == sorted(errors) and errors[-1] > 5 * errors[1] > 5 * errors[0]
    assert 5 < errors[-1] < 30


def test_spheremap_uses_a_ball_only_as_large_as_the_view_needs(sphere, sky):
    small = R.render(sphere, sky, resolution=(32, 32), orbit=(0, 0, 20), mode="spheremap")
    large = R.render(sphere, sky, resolution=(128, 128), orbit=(0, 0, 3), mode="spheremap")
    assert small.ball_size < 16 * 2 and large.ball_size > 64 and large.ball_size <= 128


def test_kernel_shading_matches_the_numpy_reconstruction(direction_env):
    knot = Mesh.from_arrays(*torus_knot(segments=96, sides=12))
    unit, world, _ = resolve_camera(knot, resolution=(48, 40), orbit=(25, 35), fov=45)
    result = R.render(knot, direction_env, camera=world)
    ids, _ = R.visibility(knot, world)
    rows, cols, _, reflected, _ = surface_rays(knot, unit, ids)
    full = result.coverage[rows, cols] == 1
    error = angle_deg(decode(result.image)[rows, cols][full], reflected[full])
    assert np.percentile(error, 99) < 0.1


# --- shading options ------------------------------------------------------------------


def test_transparent_background_gives_premultiplied_alpha(sphere, sky):
    camera = dict(resolution=(40, 40), eye=(0, 0, 4), target=(0, 0, 0), fov=40, supersample=2)
    result = R.render(sphere, sky, background="transparent", **camera)
    assert result.has_alpha and result.image.shape == (40, 40, 4)
    np.testing.assert_array_equal(result.image[..., 3], result.coverage)
    assert np.all(result.image[result.coverage == 0, :3] == 0)
    opaque = R.render(sphere, sky, background=(0, 0, 0), **camera)
    np.testing.assert_allclose(result.image[..., :3], opaque.image, rtol=1e-6, atol=1e-7)


def test_colour_background_tint_and_fresnel(sphere, sky):
    camera = ortho_sphere_camera(33)
    plain = R.render(sphere, sky, background=(0.25, 0.5, 1.0), **camera)
    np.testing.assert_allclose(plain.image[0, 0], [0.25, 0.5, 1.0])
    tinted = R.render(sphere, sky, tint=(0.5, 1.0, 2.0), **camera)
    full = plain.coverage == 1
    np.testing.assert_allclose(tinted.image[full], plain.image[full] * [0.5, 1.0, 2.0],
                               rtol=1e-6)
    fresnel = R.render(sphere, sky, fresnel=0.04, **camera)
    # facing the camera (the ball's centre) Schlick's term is F0
    np.testing.assert_allclose(fresnel.image[16, 16], 0.04 * plain.image[16, 16], rtol=1e-3)
    # towards the rim it rises towards 1: 0.04 + 0.96 (1 - cos)^5 with cos = n_z there
    radius = abs(2 * 1.5 / 33 - 1)
    cosine = math.sqrt(1 - radius * radius)
    expected = 0.04 + 0.96 * (1 - cosine) ** 5
    np.testing.assert_allclose(fresnel.image[16, 1] / plain.image[16, 1], expected, rtol=0.02)


def test_back_faces_are_the_inside_of_the_mirror_or_skipped(sky):
    mirror = square_mirror(size=2.0)
    camera = dict(resolution=(32, 32), eye=(0.2, 0.1, -3.0), target=(0, 0, 0), fov=40)
    shaded = R.render(mirror, sky, **camera)
    culled = R.render(mirror, sky, backfaces="cull", **camera)
    assert shaded.coverage.mean() > 0.2 and culled.coverage.sum() == 0
    # the inside of the mirror reflects as the outside would from that side
    front = R.render(Mesh.from_arrays(mirror.vertices, mirror.faces[:, ::-1],
                                      -mirror.normals), sky, **camera)
    np.testing.assert_allclose(shaded.image, front.image, rtol=1e-6, atol=1e-7)


def test_every_layout_renders_the_same_mirror(sphere, sky):
    camera = dict(resolution=(40, 40), orbit=(20, 10), fov=35)
    reference = R.render(sphere, sky, **camera).image
    for layout in ("hcross", "vstrip", "angular"):
        other = envmap.convert(sky, layout, quality="fast")
        image = R.render(sphere, other, **camera).image
        assert np.median(np.abs(image - reference) / (reference + 0.05)) < 0.02


def test_environment_with_nan_is_refused(sphere):
    bad = np.ones((16, 32, 3), np.float32)
    bad[3, 4, 1] = np.nan
    with pytest.raises(RenderError, match="NaN"):
        R.render(sphere, bad, resolution=(8, 8))


def test_environments_from_arrays_and_paths(sphere):
    grey = np.full((16, 32, 3), 0.5, np.float32)
    result = R.render(sphere, grey, resolution=(12, 12))
    np.testing.assert_allclose(result.image, 0.5, rtol=1e-6)
    ball = R.render(sphere, SAMPLES / "sky_mirrorball.exr", layout="mirrorball", resolution=(12, 12))
    assert np.all(np.isfinite(ball.image)) and ball.image.mean() > 0


# --- self-reflection: environment mapping's limitation ----------------------------------


def reference_any_hit(origins, directions, skip, vertices, faces, t_min):
    hits = np.zeros(len(origins), bool)
    for f, (i0, i1, i2) in enumerate(faces):
        p0, p1, p2 = vertices[[i0, i1, i2]]
        e1, e2 = p1 - p0, p2 - p0
        pvec = np.cross(directions, e2)
        det = pvec @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            tvec = origins - p0
            u = np.sum(tvec * pvec, -1) / det
            qvec = np.cross(tvec, e1)
            v = np.sum(directions * qvec, -1) / det
            t = (qvec @ e2) / det
        hits |= (u >= 0) & (v >= 0) & (u + v <= 1) & (t > t_min) & (skip != f)
    return hits


def test_grid_ray_caster_matches_brute_force():
    from envmap.render._trace_kernels import any_hit

    vertices, faces, _ = bumpy_sphere(2, depth=0.2)
    rng = np.random.default_rng(11)
    origins = rng.uniform(-1.5, 1.5, (2000, 3))
    directions = rng.normal(size=(2000, 3))
    skip = rng.integers(-1, len(faces), 2000)
    grid = build_grid(vertices, faces)
    hits = np.zeros(2000, bool)
    any_hit(origins, directions, skip, 1e-9, vertices, faces, grid.low, grid.cell_size,
            grid.dims, grid.cell_start, grid.cell_items, hits)
    expected = reference_any_hit(origins, directions, skip, vertices, faces, 1e-9)
    assert 0.2 < expected.mean() < 0.9
    assert (hits != expected).sum() <= 2                  # rays grazing an edge may differ


def test_self_reflections_are_found_in_concave_parts_only(sphere):
    convex = R.self_reflection_mask(sphere, resolution=(48, 48), orbit=(10, 20))
    assert convex.mask.sum() == 0 and convex.covered.sum() > 500
    # an open box seen from above: its walls reflect each other
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [4, 6, 7], [4, 7, 5]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EnvmapWarning)
        box = Mesh.from_arrays(corners, faces)
    inside = R.self_reflection_mask(box, resolution=(48, 48), eye=(0.3, 4, 0.2), target=(0, 0, 0))
    assert 0.2 < inside.fraction < 1.0


# --- display, files and the command line -----------------------------------------------


def test_display_keeps_ldr_values_and_rolls_off_highlights():
    x = np.array([0.0, 0.1, 0.5, KNEE, 0.9, 1.0, 1.5, 2.0], np.float32)
    y = roll_off(x)
    np.testing.assert_array_equal(y[:4], x[:4])
    assert np.all(np.diff(y) > 0) and y[-1] < 1.0
    assert roll_off([1e4, np.inf])[0] == 1.0 and roll_off([-1.0])[0] == 0.0
    rgba = np.array([[[2.0, 0.5, 0.0, 0.5]]], np.float32)
    shown = display(rgba)
    np.testing.assert_allclose(shown[0, 0, :3], roll_off([4.0, 1.0, 0.0]) * 0.5, rtol=1e-6)
    np.testing.assert_allclose(display(np.full((1, 1, 3), 0.25, np.float32), exposure=1), 0.5)


def test_frame_patterns():
    assert [p.name for p in frame_paths("t_{frame}.png", 3)] == ["t_000.png", "t_001.png",
                                                                  "t_002.png"]
    assert frame_paths("a/t.##.exr", 120)[-1] == Path("a/t.119.exr")
    assert animation_path("out/knot_{frame}.exr") == Path("out/knot.gif")
    assert animation_path("{frame}.png") == Path("turntable.gif")
    with pytest.raises(RenderError, match="frame-number token"):
        frame_paths("plain.png", 3)


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def _cli():
    from envmap_cli.main import cli

    return cli


def test_cli_writes_a_preview_and_a_linear_exr(runner, tmp_path):
    knot = str(SAMPLES / "torus_knot.ply")
    sky_path = str(SAMPLES / "sky_latlong.exr")
    png = tmp_path / "preview.png"
    result = runner.invoke(_cli(), ["render", knot, sky_path, "-o", str(png), "--resolution", "48x32"])
    assert result.exit_code == 0, result.stderr
    data = envmap.io.read_image(png)
    assert data.pixels.shape == (32, 48, 3) and data.source_dtype == "uint8"
    exr = tmp_path / "preview.exr"
    result = runner.invoke(_cli(), ["render", knot, sky_path, "-o", str(exr), "--resolution", "48x32",
                                    "--supersample", "2", "--fresnel", "0.5"])
    assert result.exit_code == 0, result.stderr
    expected = R.render(knot, sky_path, resolution=(48, 32), supersample=2, fresnel=0.5).image
    np.testing.assert_allclose(envmap.io.read_image(exr).pixels, expected, rtol=1e-3,
                               atol=1e-4)   # half floats


def test_cli_refuses_to_overwrite_and_reports_bad_meshes(runner, tmp_path):
    sky_path = str(SAMPLES / "sky_latlong.exr")
    out = tmp_path / "out.png"
    out.write_bytes(b"keep")
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "torus_knot.ply"), sky_path,
                                    "-o", str(out)])
    assert result.exit_code == 2 and "--overwrite" in result.stderr
    assert out.read_bytes() == b"keep"
    result = runner.invoke(_cli(), ["render", str(tmp_path / "missing.obj"), sky_path,
                                    "-o", str(tmp_path / "a.png")])
    assert result.exit_code == 2
    assert result.stderr.startswith("envmap: error:") and "no such mesh" in result.stderr
    bad = tmp_path / "bad.obj"
    bad.write_text("f 1 2 3\nthis is not obj\n")
    result = runner.invoke(_cli(), ["render", str(bad), sky_path, "-o", str(tmp_path / "b.png")])
    assert result.exit_code == 2 and result.stderr.startswith("envmap: error:")
    assert len(result.stderr.strip().splitlines()) == 1
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "torus_knot.ply"), sky_path,
                                    "-o", str(tmp_path / "c.png"), "--fov", "30",
                                    "--ortho", "1"])
    assert result.exit_code == 2 and "--fov" in result.stderr and "--ortho" in result.stderr
    assert not list(tmp_path.glob("*.png"))[1:]  # only the file that was there


def test_cli_turntable_writes_frames_and_an_animation(runner, tmp_path):
    from PIL import Image

    pattern = tmp_path / "turn_{frame}.png"
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "sphere_detail.obj"),
                                    str(SAMPLES / "sky_mirrorball.exr"), "--from", "mirrorball",
                                    "-o", str(pattern), "--turntable", "4", "--resolution", "24x24",
                                    "--mode", "spheremap"])
    assert result.exit_code == 0, result.stderr
    frames = sorted(tmp_path.glob("turn_*.png"))
    assert [f.name for f in frames] == [f"turn_{i:03d}.png" for i in range(4)]
    with Image.open(tmp_path / "turn.gif") as gif:
        assert gif.n_frames == 4
    first, second = (envmap.io.read_image(f).pixels for f in frames[:2])
    assert not np.array_equal(first, second)


def test_cli_help_does_not_import_numba():
    code = ("import sys; from envmap_cli.main import cli\n"
            "try:\n    cli(['render', '--help'])\nexcept SystemExit:\n    pass\n"
            "assert 'numba' not in sys.modules, 'numba imported'\n"
            "assert 'trimesh' not in sys.modules, 'trimesh imported'\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "--turntable" in done.stdout and "--supersample" in done.stdout
    assert "--resolution" in done.stdout


# --- transparent files, names, limits, signals, encodings ------------------------------


@pytest.mark.parametrize("suffix", [".exr", ".tif"])
def test_cli_transparent_background_writes_alpha(runner, tmp_path, suffix):
    out = tmp_path / f"clear{suffix}"
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "sphere_detail.obj"),
                                    str(SAMPLES / "sky_latlong.exr"), "-o", str(out),
                                    "--resolution", "24x16", "--background", "transparent"])
    assert result.exit_code == 0, result.stderr
    data = envmap.io.read_image(out)
    assert data.pixels.shape == (16, 24, 4)
    alpha = data.pixels[..., 3]
    assert alpha.min() == 0 and alpha.max() > 0.99      # background clear, the mesh opaque


def test_deprecated_spp_and_size_give_the_same_image(sphere, sky):
    camera = dict(eye=(0.5, 0.4, 3.0), target=(0, 0, 0), fov=50)
    new = R.render(sphere, sky, resolution=(20, 12), supersample=2, **camera)
    assert new.supersample == 2
    with pytest.warns(DeprecationWarning) as caught:
        old = R.render(sphere, sky, size=(20, 12), spp=4, **camera)
    assert sorted(str(w.message).split()[0] for w in caught) == ["`size`", "`spp`"]
    assert all(w.filename == __file__ for w in caught)          # pointing at the caller
    np.testing.assert_array_equal(old.image, new.image)
    with pytest.warns(DeprecationWarning, match="supersample"):
        assert new.spp == 4
    with pytest.raises(RenderError, match="not both"):
        R.render(sphere, sky, supersample=2, spp=4)
    with pytest.warns(DeprecationWarning, match="resolution"):
        camera = Camera.look_at((0, 0, 5), (0, 0, 0), size=(30, 20))
    assert camera.resolution == (30, 20)
    with pytest.warns(DeprecationWarning):
        counts = R.coverage_counts(sphere, camera, spp=9)
    np.testing.assert_array_equal(counts, R.coverage_counts(sphere, camera, supersample=3))


@pytest.mark.parametrize("spp", [2, 8, 15])
def test_deprecated_spp_refuses_non_squares(sphere, sky, spp):
    with pytest.raises(RenderError, match="perfect square"), pytest.warns(DeprecationWarning):
        R.render(sphere, sky, resolution=(8, 8), spp=spp)


def test_cli_deprecated_spp_and_size_print_one_notice_each(runner, tmp_path):
    args = ["render", str(SAMPLES / "sphere_detail.obj"), str(SAMPLES / "sky_latlong.exr")]
    old, new = tmp_path / "old.exr", tmp_path / "new.exr"
    result = runner.invoke(_cli(), args + ["-o", str(old), "--size", "20x12", "--spp", "9"])
    assert result.exit_code == 0, result.stderr
    notices = [line for line in result.stderr.splitlines() if "is deprecated" in line]
    assert len(notices) == 2
    assert any("--supersample 3" in line for line in notices)
    assert any("--resolution 20x12" in line for line in notices)
    result = runner.invoke(_cli(), args + ["-o", str(new), "--resolution", "20x12",
                                           "--supersample", "3"])
    assert result.exit_code == 0 and "is deprecated" not in result.stderr
    np.testing.assert_array_equal(envmap.io.read_image(old).pixels,
                                  envmap.io.read_image(new).pixels)
    result = runner.invoke(_cli(), args + ["-o", str(tmp_path / "x.exr"), "--spp", "8"])
    assert result.exit_code == 2 and "perfect square" in result.stderr


def test_turntable_progress_reports_done_and_total(sphere, sky, tmp_path):
    calls = []
    R.render_turntable(sphere, sky, tmp_path / "t_{frame}.exr", 3, gif=False,
                       resolution=(8, 8), progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 3), (2, 3), (3, 3)]


def test_supersample_is_bounded(sphere, sky):
    from envmap.errors import ArgumentError

    with pytest.raises(ArgumentError, match="at most 16"):
        R.render(sphere, sky, resolution=(8, 8), supersample=17)
    for bad in (0, 2.5, True, "4"):
        with pytest.raises(ArgumentError, match="supersample"):
            R.render(sphere, sky, resolution=(8, 8), supersample=bad)


@pytest.mark.parametrize("option", [["--supersample", "17"], ["--spp", "289"]])
def test_cli_bounds_supersampling_at_parse_time(runner, tmp_path, option):
    out = tmp_path / "big.png"
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "sphere_detail.obj"),
                                    str(SAMPLES / "sky_latlong.exr"), "-o", str(out)] + option)
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not list(tmp_path.iterdir())


def test_memory_is_estimated_before_anything_is_allocated(sphere, sky, monkeypatch):
    from envmap import limits
    from envmap.errors import ResourceError
    from envmap.render.options import render_memory

    # the estimate counts the image, its coverage and the workers' band buffers
    small = render_memory((512, 512), 2, channels=3, workers=2)
    assert 512 * 512 * 4 * 4 < small < 64 * 2**20
    assert render_memory((1024, 512), 2, channels=3, workers=2) > 1.9 * small * 0.9
    monkeypatch.setattr(limits, "available_memory", lambda: 256 * 2**20)
    with pytest.raises(ResourceError) as caught:
        R.render(sphere, sky, resolution=(8000, 6000), supersample=2)
    message = str(caught.value)
    assert "8000x6000" in message and "256.0 MiB is available" in message and "needs" in message
    R.render(sphere, sky, resolution=(64, 48), supersample=2)            # small: fine


def test_cli_refuses_a_render_beyond_memory_in_one_line(runner, tmp_path):
    out = tmp_path / "huge.png"
    result = runner.invoke(_cli(), ["render", str(SAMPLES / "sphere_detail.obj"),
                                    str(SAMPLES / "sky_latlong.exr"), "-o", str(out),
                                    "--resolution", "100000x100000"])
    assert result.exit_code == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "100000x100000" in lines[0] and "available" in lines[0]
    assert not list(tmp_path.iterdir())


def test_a_latin1_comment_does_not_need_charset_normalizer(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "charset_normalizer", None)    # as if not installed
    obj = tmp_path / "tri.obj"
    obj.write_bytes("# caf\xe9 mesh, \xa9 someone\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
                    .encode("latin-1"))
    mesh = load_mesh(obj)
    assert len(mesh.faces) == 1 and mesh.vertices.shape == (3, 3)
    ply = tmp_path / "tri.ply"
    ply.write_bytes(("ply\nformat ascii 1.0\ncomment caf\xe9\nelement vertex 3\n"
                     "property float x\nproperty float y\nproperty float z\nelement face 1\n"
                     "property list uchar int vertex_indices\nend_header\n"
                     "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").encode("latin-1"))
    assert len(load_mesh(ply).faces) == 1


_INTERRUPTED_RUN = """
import sys
from envmap_cli.main import cli
print("ready", flush=True)
cli(sys.argv[1:], prog_name="envmap")
"""


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.05, 0.2, 0.4, 0.7, 1.0])
def test_ctrl_c_during_start_up_ends_the_command(tmp_path, delay):
    import signal
    import time

    out = tmp_path / "frame.png"
    child = subprocess.Popen(
        [sys.executable, "-c", _INTERRUPTED_RUN, "render", str(SAMPLES / "torus_knot.ply"),
         str(SAMPLES / "sky_latlong.exr"), "-o", str(out), "--resolution", "256x256"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"   # the command is starting
    time.sleep(delay)
    sent = time.perf_counter()
    child.send_signal(signal.SIGINT)
    _, stderr = child.communicate(timeout=60)
    if child.returncode == 0:
        pytest.skip("the render finished before the signal")
    assert child.returncode == 130, stderr
    assert time.perf_counter() - sent < 10.0, "the signal was held too long"
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert "interrupted" in stderr
    assert not list(tmp_path.iterdir())                  # no partial or temporary file

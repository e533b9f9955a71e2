"""Cube layouts: exact rearrangements, seam continuity on every shared edge."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import envmap
from envmap.projections import get_projection
from envmap.projections.layouts import GRID_SHAPES, cells_of

CUBE_LAYOUTS = ("faces", "hcross", "vcross", "hstrip", "vstrip", "grid2x3", "grid3x2")
PRESETS = ("openexr", "gl")


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _random_faces(n, channels=3, seed=0):
    return np.random.default_rng(seed).uniform(size=(6, n, n, channels)).astype(np.float32)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("source, target", list(itertools.permutations(CUBE_LAYOUTS, 2)))
def test_cube_layouts_are_exact_rearrangements(source, target, preset):
    """Nearest sampling at the same face size copies every texel exactly, and back."""
    n = 8
    faces = envmap.EnvironmentMap.from_array(_random_faces(n), "faces", preset=preset)
    start = faces.convert(source, size=n, filter="nearest", preset=preset)
    there = start.convert(target, size=n, filter="nearest", preset=preset)
    back = there.convert(source, size=n, filter="nearest", preset=preset)
    assert np.array_equal(back.pixels, start.pixels)
    # every face texel appears exactly once in the target (crosses add empty cells)
    valid = there.valid_mask().reshape(-1)
    assert np.array_equal(np.sort(there.pixels.reshape(-1, 3)[valid], axis=0),
                          np.sort(start.pixels.reshape(-1, 3)[start.valid_mask().reshape(-1)],
                                  axis=0))


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("layout", ["hcross", "vcross", "hstrip", "vstrip", "grid2x3", "grid3x2"])
def test_every_shared_edge_in_the_image_is_continuous_where_the_cross_says_so(layout, preset):
    """Texels touching across a cell edge inside a cross show neighbouring directions.

    On a shared cube edge, the two texel centres either side are one texel
    apart on the sphere: at most the pitch of an edge texel, 2/n rad at the
    face centre and less towards the corners.  Any wrong rotation or mirror
    puts them a face apart.
    """
    n = 16
    proj = get_projection(layout, preset)
    shape = proj.image_shape(n)
    dirs, _ = proj.texel_directions(shape)
    grid = proj.tables(shape).grid
    rows, cols = grid.shape
    crosses = layout in ("hcross", "vcross")
    shared = 0
    for r, c in itertools.product(range(rows), range(cols)):
        for dr, dc in ((0, 1), (1, 0)):
            r2, c2 = r + dr, c + dc
            if r2 >= rows or c2 >= cols or grid[r, c] < 0 or grid[r2, c2] < 0:
                continue
            if dc:
                a = dirs[r * n:(r + 1) * n, (c + 1) * n - 1]
                b = dirs[r * n:(r + 1) * n, (c + 1) * n]
            else:
                a = dirs[(r + 1) * n - 1, c * n:(c + 1) * n]
                b = dirs[(r + 1) * n, c * n:(c + 1) * n]
            gap = _angle(a, b)
            continuous = gap.max() < 2.0 / n
            if crosses:
                assert continuous, f"{layout} cells {(r, c)}-{(r2, c2)}: gap {gap.max():.3f} rad"
            shared += continuous
    if crosses:
        assert shared == 5  # a cross unfolds the cube along 5 of its 12 edges


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("layout", CUBE_LAYOUTS)
def test_all_twelve_cube_edges_are_seamless_under_bilinear_sampling(layout, preset):
    """Walk every face edge on the sphere: bilinear samples along it are continuous.

    A smooth field (the direction itself) is stored in the layout, then
    sampled with bilinear filtering along great-circle arcs that cross each of
    the 12 cube edges and pass the 8 corners.  Bilinear interpolation of a
    smooth field errs by O(h^2) (here < 0.2 texel); a seam would err by about
    a texel or more.
    """
    n = 16
    dirs, _ = envmap.texel_directions(layout, n, preset=preset)
    env = envmap.EnvironmentMap.from_array(dirs, layout, preset=preset)
    # a lat-long output fine enough to put many samples on every edge
    out = env.convert("latlong", size=512, filter="bilinear", quality="fast")
    truth, _ = envmap.texel_directions("latlong", 512)
    got = out.pixels / np.linalg.norm(out.pixels, axis=-1, keepdims=True)
    err = _angle(got.reshape(-1, 3), truth.reshape(-1, 3))
    texel = 2.0 / n  # angular pitch of a face-centre texel
    assert np.isfinite(err).all()
    assert err.max() < 0.2 * texel, f"max error {err.max() / texel:.3f} texels"


@pytest.mark.parametrize("layout", ["hcross", "vcross"])
def test_cross_front_face_shows_the_latlong_centre_and_up_is_above(layout):
    n = 8
    proj = get_projection(layout)
    shape = proj.image_shape(n)
    dirs, valid = proj.texel_directions(shape)
    # front cell is grid (1, 1) in both crosses; up is (0, 1).  The texel just
    # off a face centre is within one texel pitch (2 / n rad) of the face axis.
    pitch = 2.0 / n
    front = dirs[n + n // 2, n + n // 2]
    assert _angle(front, np.array([0, 0, 1.0])) < pitch
    up = dirs[n // 2, n + n // 2]
    assert _angle(up, np.array([0, 1.0, 0])) < pitch
    # left of front is +X (what the lat-long shows at u = 0.25, left of centre)
    left = dirs[n + n // 2, n // 2]
    assert _angle(left, np.array([1.0, 0, 0])) < pitch
    assert not valid[0, 0]


def test_vcross_back_face_is_rotated_half_a_turn():
    n = 8
    dirs, _ = envmap.texel_directions("vcross", n)
    back_top = dirs[3 * n, n + n // 2]
    # the back cell's top edge touches the down face: it looks towards -Y
    assert back_top[1] < -0.5 and back_top[2] < 0


def test_grid_shapes_match_aspect_ratios():
    for name, (rows, cols) in GRID_SHAPES.items():
        cells = cells_of(name)
        assert len(cells) == 6
        assert sorted(c.axis for c in cells) == list(range(6))
        assert all(c.row < rows and c.col < cols for c in cells)


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
@pytest.mark.parametrize("layout, preset", list(itertools.product(CUBE_LAYOUTS, PRESETS)))
def test_cube_layouts_convert_by_copying_texels(layout, preset, quality):
    """Between cube layouts of one face size, every texel is copied, never resampled.

    Each output texel must hold exactly the source texel that looks the same
    way (found here by the largest dot product of the texels' directions),
    at every quality: a filter would blur the faces and move their flux.
    """
    size = 6
    rng = np.random.default_rng(5)
    pixels = rng.uniform(0.0, 10.0, size=(6, size, size, 3)).astype(np.float32)
    source = envmap.EnvironmentMap.from_array(pixels, "faces")
    out = envmap.convert(source, layout, preset=preset, quality=quality)
    assert out.size == size
    source_dirs, _ = source.directions()
    out_dirs, valid = out.directions()
    nearest = np.argmax(out_dirs[valid].reshape(-1, 3) @ source_dirs.reshape(-1, 3).T, axis=1)
    expected = source.pixels.reshape(-1, 3)[nearest]
    np.testing.assert_array_equal(out.pixels[valid].reshape(-1, 3), expected)
    # and back, bit for bit (the faces' preset named: by default a cube keeps its own)
    back = envmap.convert(out, "faces", preset="openexr", quality=quality)
    np.testing.assert_array_equal(back.pixels, source.pixels)


# Godot 4, editor/import/resource_importer_layered_texture.cpp: CUBEMAP_FORMAT_2X3 is
# hslices = 2, vslices = 3 (3X2: 3 and 2); slices are cut row by row
# (`for i < vslices: for j < hslices: get_region(slice_w * j, slice_h * i, ...)`) and
# become the layers X+, X-, Y+, Y-, Z+, Z- with no turn.
GODOT_SLICES = {"grid2x3": (2, 3), "grid3x2": (3, 2), "hstrip": (6, 1), "vstrip": (1, 6)}

# The GL / KTX cube-map table (KTX 2.0 specification, "Cubemap Orientation"): face axis,
# then the directions of image right (+s) and image down (+t).
GL_FACES = ((+0, (1, 0, 0), (0, 0, -1), (0, -1, 0)), (1, (-1, 0, 0), (0, 0, 1), (0, -1, 0)),
            (2, (0, 1, 0), (1, 0, 0), (0, 0, 1)), (3, (0, -1, 0), (1, 0, 0), (0, 0, -1)),
            (4, (0, 0, 1), (1, 0, 0), (0, -1, 0)), (5, (0, 0, -1), (-1, 0, 0), (0, -1, 0)))


@pytest.mark.parametrize("layout", sorted(GODOT_SLICES))
def test_godot_slices_of_a_grid_are_its_gl_faces(layout):
    """Cut an image the way Godot's cube import does; each slice is the GL face Godot samples.

    Godot's frame is envmap's (the godot preset's M is I), so the slice for layer k,
    texel (i, j), must hold the direction the GL table gives there: F + a S + b T with
    a, b the texel centre's coordinates in [-1, 1] (right and down).
    """
    n = 8
    dirs, _ = envmap.texel_directions("faces", n, preset="godot")
    source = envmap.EnvironmentMap.from_array(dirs.astype(np.float32), "faces", preset="godot")
    image = source.convert(layout, preset="godot").pixels
    hslices, vslices = GODOT_SLICES[layout]
    assert image.shape[:2] == (vslices * n, hslices * n)
    slices = [image[n * i:n * (i + 1), n * j:n * (j + 1)]
              for i in range(vslices) for j in range(hslices)]
    centres = (np.arange(n) + 0.5) / n * 2 - 1
    b, a = np.meshgrid(centres, centres, indexing="ij")
    for k, axis, right, down in GL_FACES:
        expected = (np.asarray(axis) + a[..., None] * np.asarray(right)
                    + b[..., None] * np.asarray(down))
        expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
        np.testing.assert_allclose(slices[k], expected, atol=1e-6, err_msg=f"layer {k}")


@pytest.mark.parametrize("layout, aspect", [("grid2x3", (2, 3)), ("grid3x2", (3, 2))])
def test_grids_are_found_by_their_aspect_and_read_back(layout, aspect, tmp_path):
    from envmap.projections.registry import layout_for_aspect

    assert layout_for_aspect(8 * aspect[0], 8 * aspect[1]) == layout
    n = 4
    pixels = _random_faces(n)
    env = envmap.EnvironmentMap.from_array(pixels, "faces").convert(layout, preset="godot")
    path = tmp_path / "grid.exr"
    env.write(path, dtype="float")
    back = envmap.read(path)
    assert (back.layout, back.preset) == (layout, "godot")
    np.testing.assert_array_equal(back.pixels, env.pixels)
    import OpenImageIO as oiio

    plain = tmp_path / "plain.exr"              # no envmap attributes: the aspect decides
    assert oiio.ImageBuf(np.ascontiguousarray(env.pixels)).write(str(plain))
    assert envmap.read(plain).layout == layout

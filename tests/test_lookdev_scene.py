"""Scene files, the command line of look-development renders, and the ground's geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli
from hypothesis import given, settings
from hypothesis import strategies as st

from envmap.errors import RenderError
from envmap.lookdev import GROUND_MODES, Ground, load_scene, transform_matrix
from envmap.lookdev.geometry import Part, clip_above, mirrored
from envmap.lookdev.ground import light_disk, shadow_map

REPO = Path(__file__).resolve().parent.parent

SKY = "samples/sky_latlong.exr"
KNOT = "samples/torus_knot.ply"


def _write(tmp_path, text: str):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


@pytest.fixture
def repo_root() -> Path:
    return REPO


# --- scene files ------------------------------------------------------------------------


def test_a_scene_file_reads_with_paths_relative_to_it(tmp_path, repo_root):
    path = _write(tmp_path, f"""
environment = "{repo_root / SKY}"
[camera]
orbit = [10, 25]
resolution = [64, 48]
supersample = 2
[ground]
mode = "shadow+mirror"
reflectance = 0.25
colour = 0.3
[light]
direction = [0, 1, 0]
[[mesh]]
path = "knot.ply"
material = "metal"
roughness = 0.4
translate = [1, 2, 3]
rotate = [0, 90, 0]
scale = 2
[[billboard]]
image = "tree.png"
position = [2, 0, 0]
height = 1.5
""")
    scene = load_scene(path)
    assert scene.camera == {"orbit": (10.0, 25.0), "resolution": (64, 48), "supersample": 2}
    assert scene.ground.mode == "shadow+mirror" and scene.ground.reflectance == 0.25
    assert scene.ground.colour == (0.3, 0.3, 0.3)
    assert scene.light == (0.0, 1.0, 0.0)
    (item,) = scene.objects
    assert item.mesh == str(tmp_path.resolve() / "knot.ply")
    assert item.material.kind == "metal" and item.material.roughness == 0.4
    # T R S: +X goes to -Z under a 90 degree turn about +Y, doubled, then moved
    np.testing.assert_allclose(item.transform @ [1, 0, 0, 1], [1, 2, 1, 1], atol=1e-12)
    (board,) = scene.billboards
    assert board.image == str(tmp_path.resolve() / "tree.png") and board.height == 1.5


@pytest.mark.parametrize(("text", "message"), [
    ('[[mesh]]\npath = "k.ply"', "needs `environment`"),
    ('environment = "s.exr"', "nothing to show"),
    ('environment = "s.exr"\ncolour = 1\n[[mesh]]\npath = "k.ply"', "unknown key(s) 'colour'"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\nroughnes = 0.3', "'roughnes'"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\nmaterial = "metal"\nroughness = 2',
     "roughness"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\nmaterial = "wood"', "wood"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\n[ground]\nmode = "lava"', "lava"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\nscale = 0', "determinant 0"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\ntranslate = [1, 2]', "`translate`"),
    ('environment = "s.exr"\n[[billboard]]\nimage = "t.png"\nposition = [0, 0, 0]', "height"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\n[camera]\nzoom = 2', "'zoom'"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\n[light]\ndirection = [0, 0, 0]',
     "must not be zero"),
    ("environment = ", "not a TOML scene file"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\n[camera]\nsupersample = 2.5', "whole number"),
    ('environment = "s.exr"\n[[mesh]]\npath = "k.ply"\n[camera]\nresolution = [64.5, 48]',
     "whole pixels"),
])
def test_a_bad_scene_file_is_one_line_naming_the_file(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(RenderError) as error:
        load_scene(path)
    assert message in str(error.value)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_a_missing_scene_file_is_named(tmp_path):
    with pytest.raises(RenderError, match="no such scene file"):
        load_scene(tmp_path / "none.toml")


def test_transform_matrix_composes_scale_rotation_translation():
    m = transform_matrix((1, 2, 3), (90, 0, 0), (2, 3, 4))
    # scale (0, 1, 0) -> (0, 3, 0); 90 degrees about +X takes +Y to +Z; then translate
    np.testing.assert_allclose(m @ [0, 1, 0, 1], [1, 2, 6, 1], atol=1e-12)
    r = transform_matrix(rotate=(0, 0, 90))
    np.testing.assert_allclose(r @ [1, 0, 0, 1], [0, 1, 0, 1], atol=1e-12)


# --- ground geometry ---------------------------------------------------------------------


def _triangle_area(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=9, max_size=9), st.floats(-1.5, 1.5))
def test_clipping_keeps_exactly_the_area_above_the_plane(coords, height):
    v = np.array(coords, dtype=np.float64).reshape(3, 3)
    f = np.array([[0, 1, 2]])
    area = _triangle_area(v, f)[0]
    if area < 1e-6:
        return
    n = np.tile(np.cross(v[1] - v[0], v[2] - v[0]) / (2 * area), (3, 1))
    part = Part(v, f, n, np.zeros((3, 2)))
    cut = clip_above(part, height)
    # reference: the area above the plane by dense barycentric sampling of the triangle
    g = (np.arange(400) + 0.5) / 400
    a, b = np.meshgrid(g, g)
    keep = a + b < 1
    points = v[0] + a[keep, None] * (v[1] - v[0]) + b[keep, None] * (v[2] - v[0])
    expected = area * np.mean(points[:, 1] >= height)
    got = 0.0 if cut is None else _triangle_area(cut.vertices, cut.faces).sum()
    assert got == pytest.approx(expected, abs=area * 0.01 + 1e-9)
    if cut is not None:
        assert np.all(cut.vertices[np.unique(cut.faces), 1] >= height - 1e-9)
        # windings keep the side of the original face
        normal = np.cross(v[1] - v[0], v[2] - v[0])
        cv, cf = cut.vertices, cut.faces
        sides = np.cross(cv[cf[:, 1]] - cv[cf[:, 0]], cv[cf[:, 2]] - cv[cf[:, 0]]) @ normal
        assert np.all(sides >= -1e-12)


def test_mirroring_reflects_positions_and_normals_and_keeps_outward_windings():
    v = np.array([[0, 1, 0], [1, 1, 0], [0, 2, 0]], float)
    n = np.tile([0.0, 0.0, 1.0], (3, 1))
    part = Part(v, np.array([[0, 1, 2]]), n, None)
    m = mirrored(part, 0.5)
    np.testing.assert_allclose(m.vertices[:, 1], [0.0, 0.0, -1.0])
    geometric = np.cross(m.vertices[m.faces[0, 1]] - m.vertices[m.faces[0, 0]],
                         m.vertices[m.faces[0, 2]] - m.vertices[m.faces[0, 0]])
    assert geometric @ m.normals[0] > 0          # still on the side of the normals


def test_the_light_disk_spreads_evenly_over_the_cap():
    direction = np.array([0.3, 0.8, 0.2]) / np.linalg.norm([0.3, 0.8, 0.2])
    radius = math.radians(5.0)
    dirs = light_disk(direction, radius, 64)
    cos = dirs @ direction
    assert np.all(cos >= math.cos(radius) - 1e-12)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0)
    # uniform over the cap: the mean of 1 - cos is half the cap's 1 - cos(radius)
    assert np.mean(1 - cos) == pytest.approx((1 - math.cos(radius)) / 2, rel=0.02)
    # and centred on the light
    mean = dirs.mean(axis=0)
    assert np.degrees(np.arccos(mean @ direction / np.linalg.norm(mean))) < 0.2


def _plate(y: float, half: float = 0.5) -> Part:
    v = np.array([[-half, y, -half], [half, y, -half], [half, y, half], [-half, y, half]], float)
    return Part(v, np.array([[0, 2, 1], [0, 3, 2]]), np.tile([0.0, 1.0, 0.0], (4, 1)), None)


@pytest.mark.parametrize("elevation", [90.0, 45.0, 30.0])
def test_a_plate_casts_its_own_area_displaced_along_the_light(elevation):
    e = math.radians(elevation)
    light = np.array([math.cos(e), math.sin(e), 0.0])
    shadow = shadow_map([_plate(1.0)], 0.0, light[None, :], size=256)
    area = float(shadow.occlusion.sum()) * shadow.texel ** 2
    assert area == pytest.approx(1.0, rel=0.02)
    shift = -1.0 / math.tan(e)                    # the plate's centre carried down the light
    assert shadow.lookup(np.array([shift]), np.array([0.0]))[0] == pytest.approx(1.0)
    assert shadow.lookup(np.array([shift + 0.8]), np.array([0.0]))[0] == 0.0
    assert shadow.lookup(np.array([shift]), np.array([0.8]))[0] == 0.0


def test_nothing_below_the_ground_and_no_low_light_casts():
    assert shadow_map([], 0.0, np.array([[0.0, 1.0, 0.0]])) is None
    assert shadow_map([_plate(1.0)], 0.0, np.array([[1.0, 0.01, 0.0]])) is None
    assert clip_above(_plate(-1.0), 0.0) is None


def test_ground_modes_are_a_table():
    assert set(GROUND_MODES) == {"none", "shadow", "mirror", "shadow+mirror"}
    assert Ground("shadow+mirror").shadow and Ground("shadow+mirror").mirror
    assert not Ground("none").visible
    with pytest.raises(RenderError, match="reflectance"):
        Ground("mirror", reflectance=1.5)


# --- the command line --------------------------------------------------------------------


def _run(args, cwd):
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(cwd)
        return CliRunner().invoke(cli, args)


@pytest.mark.parametrize(("extra", "message"), [
    (["--material", "metal", "--mode", "spheremap"], "--mode belongs to the mirror renderer"),
    (["--roughness", "0.3"], "--roughness and --metalness are for --material metal"),
    (["--material", "metal", "--roughness", "1.5"], "between 0 and 1"),
    (["--texture", "colour=wood.png", "--material", "plastic"], "unknown slot 'colour'"),
    (["--ground", "lava"], "lava"),
    (["--material", "diffuse", "--texture", "base=nowhere.png"], "nowhere.png"),
    (["--tint", "1,1,1", "--base-colour", "1,1,1"], "not both"),
])
def test_bad_look_development_options_are_one_line_and_status_2(repo_root, tmp_path, extra,
                                                                  message):
    result = _run(["render", KNOT, SKY, "-o", str(tmp_path / "out.png"), *extra], repo_root)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "out.png").exists()


def test_a_scene_takes_no_mesh_argument(repo_root, tmp_path):
    scene = _write(tmp_path, f'environment = "{repo_root / SKY}"\n[[mesh]]\npath = "{repo_root / KNOT}"')
    result = _run(["render", KNOT, "--scene", str(scene), "-o", str(tmp_path / "o.png")], repo_root)
    assert result.exit_code == 2 and "give no MESH or ENV" in result.output


def test_a_metal_knot_on_a_shadow_and_mirror_ground_renders_from_the_command_line(repo_root,
                                                                                  tmp_path):
    out = tmp_path / "metal.exr"
    result = _run(["render", KNOT, SKY, "-o", str(out), "--material", "metal", "--roughness",
                   "0.3", "--ground", "shadow+mirror", "--resolution", "48x40"], repo_root)
    assert result.exit_code == 0, result.output
    from envmap.io import read_image

    image = read_image(out).pixels
    assert image.shape == (40, 48, 3) and np.all(np.isfinite(image)) and image.min() >= 0


def test_a_transparent_shadow_catcher_keeps_the_shadow_as_alpha(repo_root):
    from envmap.lookdev import Material, Scene, SceneObject, render_scene
    from envmap.render.camera import Camera

    plate = _plate(1.0, 0.3)
    scene = Scene(str(repo_root / SKY),
                  (SceneObject((plate.vertices, plate.faces, plate.normals),
                               Material.parse("diffuse")),),
                  ground=Ground("shadow", height=0.0, shadow_strength=0.6), light=(0.0, 1.0, 0.0))
    camera = Camera.look_at((0.0, 4.0, 0.01), (0.0, 0.0, 0.0), (0.0, 0.0, -1.0),
                            resolution=(32, 32), ortho=1.0)
    image = render_scene(scene, camera=camera, background="transparent").image
    alpha = image[..., 3]
    # seen from straight above, the plate hides its own shadow: its outline is opaque, and the
    # ground around it is clear (no shadow outside, no colour: a catcher adds only darkness)
    centre, corner = alpha[16, 16], alpha[1, 1]
    assert centre == pytest.approx(1.0) and corner == pytest.approx(0.0, abs=1e-6)
    assert np.all(image[1, 1, :3] == 0)
    # a light from the side moves the shadow out from under the plate: alpha 0.6 there
    side = Scene(scene.environment, scene.objects, ground=scene.ground, light=(1.0, 1.0, 0.0))
    shadowed = render_scene(side, camera=camera, background="transparent").image
    x = 16 - int(round(1.0 / (2.0 / 32)))         # one unit towards -X, in pixels
    assert shadowed[16, x, 3] == pytest.approx(0.6, abs=0.02)
    assert np.all(shadowed[16, x, :3] == 0)


def test_a_gltf_file_brings_its_texture_coordinates_and_material(tmp_path):
    import trimesh
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    from envmap.lookdev.assets import load_asset

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    uv = v[:, :2].copy()
    texels = np.zeros((4, 4, 3), np.uint8)
    texels[..., 0] = 255
    material = PBRMaterial(baseColorTexture=Image.fromarray(texels), metallicFactor=0.0,
                           roughnessFactor=0.25, baseColorFactor=[255, 255, 255, 255])
    quad = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], visual=TextureVisuals(uv=uv, material=material),
                           process=False)
    path = tmp_path / "quad.glb"
    quad.export(path)
    asset = load_asset(path)
    assert asset.material is not None and asset.material.kind == "plastic"
    assert asset.material.roughness == pytest.approx(0.25)
    assert set(asset.textures) == {"base"} and asset.textures["base"].colour
    # texture coordinates travel with their vertices (u = x, v = y on this quad)
    np.testing.assert_allclose(asset.texcoords, asset.vertices[:, :2], atol=1e-6)
    # an sRGB 255 red decodes to linear 1
    assert asset.textures["base"].levels[0][..., 0].min() == pytest.approx(1.0)


@pytest.mark.parametrize("cut", [False, True])
def test_a_billboard_casts_its_cut_out_shape_facing_the_light(cut):
    from envmap.lookdev.ground import Card

    # a unit card standing on the ground at x = 0, facing a light 45 degrees up from +X
    light = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)

    def opaque(uv):
        return uv[:, 0] >= 0.5 if cut else np.ones(len(uv), bool)

    card = Card(np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]),
                np.array([1.0, 0.0, 0.0]), opaque)
    shadow = shadow_map([], 0.0, light[None, :], size=256, cards=[card])
    area = float(shadow.occlusion.sum()) * shadow.texel ** 2
    # the card's shadow lies along -X from its foot: x in [-1, 0], z over the card's width
    assert area == pytest.approx(0.5 if cut else 1.0, rel=0.03)
    inside = shadow.lookup(np.array([-0.5]), np.array([-0.25]))[0]
    other = shadow.lookup(np.array([-0.5]), np.array([0.25]))[0]
    assert inside == pytest.approx(1.0)
    assert other == pytest.approx(0.0 if cut else 1.0)
    assert shadow.lookup(np.array([0.5]), np.array([0.0]))[0] == 0.0


def test_material_options_are_refused_with_a_scene(repo_root, tmp_path):
    scene = _write(tmp_path, f'environment = "{repo_root / SKY}"\n[[mesh]]\npath = "{repo_root / KNOT}"')
    result = _run(["render", "--scene", str(scene), "-o", str(tmp_path / "o.png"), "--roughness",
                   "0.2", "--material", "metal"], repo_root)
    assert result.exit_code == 2
    assert "--material, --roughness describe(s) MESH" in result.output


def test_an_obj_without_a_material_library_has_no_material(repo_root):
    from envmap.lookdev.assets import load_asset

    asset = load_asset(repo_root / "samples" / "textured_sphere.obj")
    assert asset.texcoords is not None
    assert asset.material is None and asset.textures == {}


def test_a_scene_sets_its_preview_exposure_and_the_command_line_overrides_it(repo_root, tmp_path):
    from envmap.io import read_image

    scene = _write(tmp_path, f"""environment = "{repo_root / SKY}"
[camera]
resolution = [24, 24]
exposure = -3
[[mesh]]
path = "{repo_root / KNOT}"
material = "diffuse"
""")
    images = {}
    for name, extra in (("file", []), ("zero", ["--exposure", "0"])):
        out = tmp_path / f"{name}.png"
        result = _run(["render", "--scene", str(scene), "-o", str(out), *extra], repo_root)
        assert result.exit_code == 0, result.output
        images[name] = read_image(out).pixels
    # three stops down: darker everywhere the zero-exposure preview is not black
    lit = images["zero"] > 0.01
    assert np.all(images["file"][lit] < images["zero"][lit])


@pytest.mark.parametrize("ortho", [None, 1.2])
def test_the_surface_kernel_equals_its_numpy_reference(repo_root, ortho):
    from envmap.lookdev.geometry import merge, sample_rays, surface_hits, surface_hits_reference
    from envmap.render.camera import Camera
    from envmap.render.mesh import load_mesh

    mesh = load_mesh(repo_root / KNOT)
    uv = np.random.default_rng(1).random((len(mesh.vertices), 2))
    geometry = merge([Part(mesh.vertices, mesh.faces, mesh.normals, uv)], tangents=True)
    camera = Camera.look_at((0.5, 1.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                            resolution=(64, 48), ortho=ortho)
    got = surface_hits(geometry, camera, 2)
    expected = surface_hits_reference(geometry, camera, 2, sample_rays(camera, 2))
    assert len(got.index) > 500
    for name in ("index", "obj", "sign"):
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name))
    for name in ("t", "position", "normal", "geometric", "uv", "duv_dx", "duv_dy", "tangent",
                 "view", "origin_y"):
        np.testing.assert_allclose(getattr(got, name), getattr(expected, name), rtol=0, atol=1e-9)
    # the view vectors lead back to where the rays start: the eye, or the orthographic plane
    back = got.position + got.t[:, None] * got.view
    if ortho is None:
        np.testing.assert_allclose(back, np.broadcast_to(camera.eye, back.shape), atol=1e-9)
    else:
        np.testing.assert_allclose((back - camera.eye) @ np.asarray(camera.forward), 0.0, atol=1e-9)
    np.testing.assert_allclose(got.origin_y, back[:, 1], atol=1e-9)


def test_the_surface_points_keep_only_the_samples_asked_for(repo_root):
    from envmap.lookdev.geometry import merge, surface_hits
    from envmap.render.camera import Camera
    from envmap.render.mesh import load_mesh

    mesh = load_mesh(repo_root / KNOT)
    geometry = merge([Part(mesh.vertices, mesh.faces, mesh.normals,
                           np.zeros((len(mesh.vertices), 2)))], tangents=False)
    camera = Camera.look_at((0.5, 1.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                            resolution=(64, 48))
    every = surface_hits(geometry, camera, 2)
    keep = np.random.default_rng(3).random(64 * 48 * 4) < 0.5
    some = surface_hits(geometry, camera, 2, keep=keep)
    chosen = keep[every.index]
    assert 0 < len(some.index) < len(every.index)
    np.testing.assert_array_equal(some.index, every.index[chosen])
    np.testing.assert_array_equal(some.position, every.position[chosen])


@pytest.mark.parametrize("background", ["env", "transparent", "0.2,0.3,0.4"])
@pytest.mark.parametrize("scene_file", ["knot", "samples"])
def test_the_frame_kernel_equals_its_numpy_reference(repo_root, tmp_path, background, scene_file):
    from envmap.lookdev.frame import draw, draw_reference, prepared_scene, scene_camera

    if scene_file == "knot":
        path = _write(tmp_path, f"""environment = "{repo_root / SKY}"
[ground]
mode = "shadow+mirror"
reflectance = 0.4
texture = "{repo_root / 'samples/textures/checker.png'}"
[[mesh]]
path = "{repo_root / KNOT}"
material = "metal"
roughness = 0.3
""")
    else:
        path = repo_root / "samples" / "scene.toml"
    prepared = prepared_scene(load_scene(path))
    for orbit in ((30.0, 20.0), (200.0, 50.0), (10.0, -20.0)):
        camera, _ = scene_camera(prepared, resolution=(48, 36), orbit=orbit)
        got = draw(prepared, camera, 2, background)
        expected = draw_reference(prepared, camera, 2, background)
        scale = max(float(expected.image.max()), 1.0)
        np.testing.assert_allclose(got.image, expected.image, rtol=0, atol=2e-6 * scale)
        np.testing.assert_array_equal(got.coverage, expected.coverage)


def test_a_scene_turntable_writes_every_frame_and_a_gif_that_looks_like_them(repo_root, tmp_path):
    from PIL import Image

    from envmap.lookdev import render_scene_turntable

    scene = _write(tmp_path, f"""environment = "{repo_root / SKY}"
[ground]
mode = "shadow+mirror"
[[mesh]]
path = "{repo_root / KNOT}"
material = "metal"
""")
    report = render_scene_turntable(scene, tmp_path / "t_{frame}.png", 3, resolution=(48, 40))
    assert [p.name for p in report["frames"]] == ["t_000.png", "t_001.png", "t_002.png"]
    with Image.open(report["gif"]) as gif:
        assert gif.n_frames == 3
        gif.seek(1)
        animated = np.asarray(gif.convert("RGB"), np.float64)
    with Image.open(report["frames"][1]) as png:
        still = np.asarray(png.convert("RGB"), np.float64)
    # the GIF's 256-colour palette keeps each frame close to its PNG
    assert np.mean(np.abs(animated - still)) < 3.0
    assert not np.array_equal(np.asarray(Image.open(report["frames"][0])), still)


def test_the_command_line_choices_are_the_librarys_tables():
    # cli/render.py keeps copies so that `envmap render --help` imports no look-development code
    from envmap_cli import render as command

    from envmap.lookdev import MATERIALS, WRAPS
    from envmap.lookdev.texture import TEXTURE_SLOTS

    assert command.MATERIAL_NAMES == tuple(MATERIALS)
    assert command.GROUND_NAMES == tuple(GROUND_MODES)
    assert command.WRAP_NAMES == tuple(WRAPS)
    assert command.TEXTURE_SLOT_NAMES == tuple(TEXTURE_SLOTS)


def test_a_frame_too_big_for_memory_is_refused_before_the_scene_is_prepared(repo_root, tmp_path,
                                                                            monkeypatch):
    from envmap.errors import ResourceError
    from envmap.lookdev import frame

    scene = load_scene(_write(tmp_path, f'environment = "{repo_root / SKY}"\n'
                                        f'[[mesh]]\npath = "{repo_root / KNOT}"'))

    def prepare(_scene):
        raise AssertionError("the scene was prepared before the memory check")

    monkeypatch.setattr(frame, "prepare", prepare)
    with pytest.raises(ResourceError, match="60000x60000"):
        frame.render_scene(scene, resolution=(60000, 60000), supersample=4)


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_shadow_texel_coverage_is_the_mean_of_its_raster_samples(k):
    from envmap.lookdev.ground import _coverage

    size = 7
    ids = np.where(np.random.default_rng(k).random((size * k, size * k)) < 0.4, 3, -1)
    expected = np.zeros((size, size))
    for i in range(size):
        for j in range(size):
            expected[i, j] = np.mean(ids[i * k:(i + 1) * k, j * k:(j + 1) * k] >= 0)
    np.testing.assert_array_equal(_coverage(ids.astype(np.int32), size, k), expected)

"""Engine presets, proven with each engine's own published formulas.

For every engine that reads lat-longs, its shader's or importer's ``uv(d)``
is transcribed below from the cited source (through
../shared/research/ENGINES.md, which quotes them). The preset's matrix M must
satisfy ``uv_engine(d) = uv_openexr(M d)``: the engine shows an OpenEXR
lat-long as envmap's frame seen through M. Then a cube written with the preset
and looked up the engine's way (the GL / KTX face table of the specification,
in the engine's frame) must show, at every direction, the colour envmap puts
at M d. The face tables used here are the reference's (from the KTX and
OpenEXR specifications), not envmap.projections'.
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap
from envmap.projections.presets import PRESETS
from envmap.testing import reference

TAU = 2 * np.pi


def openexr_uv(d):
    """OpenEXR ImfEnvmap.cpp: longitude = -2 pi (u - 1/2), latitude = -pi (v - 1/2)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([0.5 - np.arctan2(x, z) / TAU, np.arccos(np.clip(y, -1, 1)) / np.pi], -1)


# image v counts rows from the top in every formula below (flip-Y engines converted)
ENGINE_UV = {
    # Skybox-Panoramic.shader: u = 0.5 - atan2(z, x) / 2pi, v_up = 1 - acos(y) / pi
    "unity": lambda x, y, z: (0.5 - np.arctan2(z, x) / TAU, np.arccos(y) / np.pi),
    # TextureCompressorModule.cpp (LookupLongLat on the UE world, Z up): u = 0.5 +
    # atan2(X, -Y) / 2pi, v = acos(Z) / pi
    "unreal": lambda x, y, z: (0.5 + np.arctan2(x, -y) / TAU, np.arccos(z) / np.pi),
    # sky.glsl: (atan(x, -z) wrapped to [0, 2pi), acos(y)) / (2pi, pi)
    "godot": lambda x, y, z: (np.mod(np.arctan2(x, -z), TAU) / TAU, np.arccos(y) / np.pi),
    # common.glsl.js equirectUv: u = atan(z, x) / 2pi + 0.5, v_up = asin(y) / pi + 0.5
    "threejs": lambda x, y, z: (np.arctan2(z, x) / TAU + 0.5, 0.5 - np.arcsin(y) / np.pi),
    # glTF-IBL-Sampler filter.frag dirToUV with its two y flips cancelled
    "gltf": lambda x, y, z: (0.5 + np.arctan2(z, x) / TAU, np.arccos(y) / np.pi),
    # cmgen, after its default mirror: u = 0.5 - atan2(x, z) / 2pi (OpenEXR's)
    "filament": lambda x, y, z: (0.5 - np.arctan2(x, z) / TAU, np.arccos(y) / np.pi),
    # Cycles direction_to_equirectangular (Z up): u = 0.5 - atan2(y, x) / 2pi,
    # v_up = 1 - acos(z) / pi
    "blender": lambda x, y, z: (0.5 - np.arctan2(y, x) / TAU, np.arccos(z) / np.pi),
    # cmft latLongFromVec: u = (pi + atan2(x, z)) / 2pi, v = acos(y) / pi
    "cmft": lambda x, y, z: ((np.pi + np.arctan2(x, z)) / TAU, np.arccos(y) / np.pi),
    # py360convert utils.xyz2uv: u = atan2(x, z) from the centre, v = -asin(y)
    "py360convert": lambda x, y, z: (0.5 + np.arctan2(x, z) / TAU, 0.5 - np.arcsin(y) / np.pi),
    # skylibs world2latlong: u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi
    "skylibs": lambda x, y, z: (0.5 + np.arctan2(x, -z) / TAU, np.arccos(y) / np.pi),
    # Mitsuba 3 envmap.cpp direction_to_uv: (atan2(x, -z) / 2pi, acos(y) / pi), wrapped
    "mitsuba": lambda x, y, z: (np.mod(np.arctan2(x, -z) / TAU, 1.0), np.arccos(y) / np.pi),
}


def random_directions(count: int, seed: int = 0) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def wrapped_difference(a, b):
    du = np.mod(a[..., 0] - b[..., 0] + 0.5, 1.0) - 0.5
    return np.hypot(du, a[..., 1] - b[..., 1])


@pytest.mark.parametrize("name", sorted(ENGINE_UV))
def test_the_preset_matrix_is_how_the_engine_shows_an_openexr_latlong(name):
    d_engine = random_directions(4000)
    x, y, z = d_engine.T
    engine = np.stack(ENGINE_UV[name](x, np.clip(y, -1, 1), np.clip(z, -1, 1)), -1)
    through_m = openexr_uv(d_engine @ PRESETS[name].matrix.T)
    assert wrapped_difference(engine, through_m).max() < 1e-9


def gl_table_in_engine_frame() -> np.ndarray:
    """(6, 3, 3) F, R, U of the GL faces in the engine's own frame (the KTX table, unmirrored)."""
    faces = np.zeros((6, 3, 3))
    for axis, (sc, tc) in reference.GL_TABLE.items():
        faces[axis] = [reference.AXES[axis], np.array(sc, float), -np.array(tc, float)]
    return faces


OPENEXR_PRESETS = ("openexr", "usd", "mitsuba")


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_stored_texel_holds_what_the_engines_look_up_finds_there(name):
    """At each texel centre of each stored face, the engine's look-up direction d (its
    face table) must be where envmap put the colour of M d."""
    size = 8
    stored, _ = envmap.texel_directions("faces", size, preset=name)     # envmap's directions
    table = reference.CANONICAL_FACES if name in OPENEXR_PRESETS else gl_table_in_engine_frame()
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres)
    for face in range(6):
        d_engine = reference.strip_direction(table, face, u, v)
        expected = d_engine @ PRESETS[name].matrix.T
        np.testing.assert_allclose(stored[face], expected, atol=1e-6)


@pytest.mark.parametrize("name", sorted(set(ENGINE_UV) - set(OPENEXR_PRESETS)))
def test_a_cube_written_for_an_engine_shows_what_it_shows_for_the_latlong(name):
    """A direction-encoded lat-long converted to faces with the preset: at each texel the
    engine's cube look-up reads (the GL table in its frame), the cube holds what the
    engine's own lat-long formula reads from the source there (not M: the formula), to a
    tenth of a face texel."""
    size = 32
    dirs, _ = envmap.texel_directions("latlong", 2048)
    source = envmap.EnvironmentMap.from_array(dirs.astype(np.float32), "latlong")
    faces = envmap.convert(source, "faces", size=size, preset=name, quality="fast").pixels
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres)
    table = gl_table_in_engine_frame()
    worst = 0.0
    for face in range(6):
        d_engine = reference.strip_direction(table, face, u, v)
        x, y, z = np.moveaxis(d_engine, -1, 0)
        uv = np.stack(ENGINE_UV[name](x, np.clip(y, -1, 1), np.clip(z, -1, 1)), -1)
        shown = reference.latlong_direction(np.mod(uv[..., 0], 1.0), uv[..., 1])
        found = faces[face].astype(np.float64)
        found /= np.linalg.norm(found, axis=-1, keepdims=True)
        worst = max(worst, float(np.arccos(np.clip(np.sum(found * shown, -1), -1, 1)).max()))
    assert worst < 0.1 * (2.0 / size)             # a face texel spans 2 / size at the centre


def test_presets_that_share_a_frame_say_so():
    assert np.array_equal(PRESETS["gltf"].matrix, PRESETS["threejs"].matrix)
    for alias in ("cmft", "py360convert"):
        assert PRESETS[alias].face_axes().tolist() == PRESETS["gl"].face_axes().tolist()
    for alias in ("usd", "mitsuba"):
        assert PRESETS[alias].face_axes().tolist() == PRESETS["openexr"].face_axes().tolist()
    assert {name for name, p in PRESETS.items() if p.mirrored} == {
        "gl", "unity", "unreal", "threejs-cubetexture", "cmft", "py360convert"}


@pytest.mark.parametrize("name", list(PRESETS))
def test_preset_then_from_preset_gives_the_source_back_texel_for_texel(name):
    source = envmap.convert(envmap.read("samples/sky_latlong.exr"), "hcross", size=16)
    faces = envmap.convert(source, "faces", preset=name)
    back = envmap.convert(faces, "hcross", preset="openexr")
    np.testing.assert_array_equal(back.pixels, source.pixels)
    # and through the preset's own cross (its cells, its turns) and back
    cross = envmap.convert(faces, "hcross")
    assert cross.preset == name
    np.testing.assert_array_equal(envmap.convert(cross, "vcross", preset="openexr").pixels,
                                  envmap.convert(source, "vcross").pixels)


def test_the_presets_command_lists_every_preset_and_shows_one(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    result = CliRunner().invoke(cli, ["presets"])
    assert result.exit_code == 0, result.output
    for name, preset in PRESETS.items():
        assert name in result.output and preset.source in result.output
    assert result.output.count("det -1 (mirrored)") == sum(p.mirrored for p in PRESETS.values())
    picture = tmp_path / "unity.png"
    result = CliRunner().invoke(cli, ["presets", "unity", "--picture", str(picture)])
    assert result.exit_code == 0, result.output
    assert "[[0, 0, 1], [0, 1, 0], [1, 0, 0]]" in result.output
    # the stored px face of Unity shows envmap's +Z (its +X is envmap's +Z)
    assert "|   px   |" in result.output and "|   +Z   |" in result.output
    strip = envmap.read(picture, layout="hstrip", preset="unity")
    assert strip.pixels.shape == (128, 768, 3)
    result = CliRunner().invoke(cli, ["presets", "nosuch"])
    assert result.exit_code == 2


STUDIO = """
name = "studio"
description = "in-house cubes: the GL table, Z up"
faces = "gl"
matrix = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]
face_names = ["right", "left", "top", "bottom", "front", "back"]
"""


def test_a_studio_preset_from_a_toml_file_works_like_a_built_in_one(tmp_path):
    plain, turned = tmp_path / "studio.toml", tmp_path / "turned.toml"
    plain.write_text(STUDIO)
    turned.write_text(STUDIO + "rotate = { top = 90 }\nflip = { back = 'horizontal' }\n")
    source = envmap.convert(envmap.read("samples/sky_latlong.exr"), "hcross", size=16)
    faces = envmap.convert(source, "faces", preset=str(plain))
    np.testing.assert_array_equal(envmap.convert(faces, "hcross", preset="openexr").pixels,
                                  source.pixels)
    other = envmap.convert(source, "faces", preset=str(turned))
    # rotate: the stored image turned a quarter clockwise; flip: mirrored left to right
    np.testing.assert_array_equal(other.pixels[2], np.rot90(faces.pixels[2], k=-1))
    np.testing.assert_array_equal(other.pixels[5], faces.pixels[5][:, ::-1])
    np.testing.assert_array_equal(other.pixels[0], faces.pixels[0])
    # the matrix is the frame: the "top" face looks along the studio's +Y, which M takes
    # to envmap's -Z (M's second column)
    stored, _ = envmap.texel_directions("faces", 4, preset=str(plain))
    centre = stored[2].mean(axis=(0, 1))
    np.testing.assert_allclose(centre / np.linalg.norm(centre), [0, 0, -1], atol=1e-9)


@pytest.mark.parametrize("text, key", [
    ("matrix = [[1, 0, 0], [0, 2, 1], [0, -1, 0]]", "matrix"),
    ("faces = 'dx'", "faces"),
    ("face_names = ['a', 'a', 'b', 'c', 'd', 'e']", "face_names"),
    ("rotate = { px = 45 }", "rotate.px"),
    ("pixel_centres = 'middle'", "pixel_centres"),
    ("crosses = 'unity'", "crosses"),
    ("colour = 'red'", "colour"),
])
def test_a_bad_studio_preset_names_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(envmap.LayoutError, match=f"bad.toml: key '{key}'"):
        envmap.convert(envmap.read("samples/sky_latlong.exr"), "vstrip", size=4,
                       preset=str(path))


def test_every_preset_records_its_programs_pixel_centre_rule():
    """The rule is data (conversions apply it when asked); the listing shows it for each preset."""
    from click.testing import CliRunner
    from envmap_cli.main import cli

    from envmap.projections.presets import PIXEL_RULES

    assert {preset.pixel_centres for preset in PRESETS.values()} <= set(PIXEL_RULES)
    # ENGINES.md: OpenEXR's ImfEnvmap, cmft's imageLatLongFromCubemap and cmgen's
    # equirectangularToCubemap are edge-inclusive; Unreal's importer reads texel i at i / W;
    # Mitsuba 3 shifts half a texel across and puts rows on the poles; Blender measured centres.
    expected = {"openexr": "edge", "cmft": "edge", "filament": "edge", "unreal": "corner",
                "mitsuba": "centre-edge", "blender": "centre", "threejs": "centre"}
    assert {name: PRESETS[name].pixel_centres for name in expected} == expected
    assert PIXEL_RULES["edge"].across == "i / (N - 1)"
    assert PIXEL_RULES["centre"].across == "(i + 0.5) / N"
    listing = CliRunner().invoke(cli, ["presets"]).output
    assert listing.count("pixel centres: ") == len(PRESETS)
    shown = CliRunner().invoke(cli, ["presets", "openexr"]).output
    assert "pixel centres: edge, texel i of N at i / (N - 1)" in shown
    assert "applied with --pixel-centres preset" in shown
    assert "face pixel centres: edge" in shown


def test_a_studio_preset_names_its_pixel_rule(tmp_path):
    from envmap.projections.presets import load_preset

    path = tmp_path / "studio.toml"
    path.write_text(STUDIO + "pixel_centres = 'edge'\n")
    assert load_preset(str(path)).pixel_centres == "edge"
    path.write_text(STUDIO)
    assert load_preset(str(path)).pixel_centres == "centre"

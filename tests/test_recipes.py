"""The engine recipes of samples/recipes/: each runs on the samples and writes what its engine imports.

The quick tests run every shipped recipe on the sample maps at small sizes (the
recipe's own layouts, formats, presets, mips and names) and read every file back:
its layout and preset, its pixel type, its mip levels.  ``test_every_recipe_runs_as_is``
(slow) runs each through ``envmap batch`` exactly as shipped.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

import envmap
from envmap import pipeline
from envmap.io.dds import read_dds
from envmap.io.ktx2 import read_ktx2
from envmap.pipeline import RecipeError, load_recipe
from envmap.pipeline.recipe import FORMATS, NAN_POLICIES, QUALITIES, Recipe

REPO = Path(__file__).resolve().parent.parent
SAMPLES = REPO / "samples"
RECIPES = sorted((SAMPLES / "recipes").glob("*.toml"))
ENGINES = ("blender", "filament", "gltf", "godot", "threejs", "unity", "unreal", "usd")
SAMPLE_INPUTS = ("orientation_latlong", "sky_hcross", "sky_latlong", "sky_mirrorball")

ENVMAP = [sys.executable, "-c", "from envmap_cli.main import cli; cli(prog_name='envmap')"]
"""The installed command, run from this interpreter."""

SMALL_FACE = 16
"""Face edge of the cube outputs in the quick runs (a power of two, for the mips)."""

SMALL_WIDTH = 64
"""Lat-long width of the quick runs."""


def test_there_is_a_recipe_per_engine():
    assert tuple(path.stem for path in RECIPES) == ENGINES


def _small(recipe: Recipe) -> Recipe:
    outputs = tuple(replace(output, size=SMALL_WIDTH if output.layout == "latlong"
                            else SMALL_FACE) for output in recipe.outputs)
    return replace(recipe, outputs=outputs)


def _mip_levels(path: Path) -> list[tuple[int, int]]:
    """(height, width) of every mip level of a file, as OpenImageIO reads it."""
    image = oiio.ImageInput.open(str(path))
    assert image is not None, oiio.geterror()
    try:
        shapes, level = [], 0
        while image.seek_subimage(0, level):
            shapes.append((image.spec().height, image.spec().width))
            level += 1
    finally:
        image.close()
    return shapes


@pytest.mark.parametrize("path", RECIPES, ids=[path.stem for path in RECIPES])
def test_each_recipe_runs_on_the_samples(path, tmp_path):
    recipe = load_recipe(path)
    assert any(output.layout == "latlong" for output in recipe.outputs)       # a skybox
    small = _small(recipe)
    result = pipeline.run(small, [SAMPLES], tmp_path)
    assert not result.failed, [record.reason for record in result.failed]
    converted = [record for record in result.records if record.status == "converted"]
    assert {Path(record.path).stem for record in converted} >= set(SAMPLE_INPUTS)
    for record in converted:
        assert len(record.outputs) == len(small.outputs)
        for output, spec in zip(record.outputs, small.outputs):
            assert output.status == "written"
            files = [tmp_path / name for name in output.files]
            assert all(file.is_file() for file in files)
            _check_output(files, spec)


def _check_output(files, spec) -> None:
    """One output's files hold the layout, preset, size and mip levels the recipe asked for."""
    first = files[0]
    if spec.container:
        cube = (read_dds if spec.format == "dds" else read_ktx2)(first)
        assert cube.levels[0].shape[:3] == (6, SMALL_FACE, SMALL_FACE)
        expected_levels = SMALL_FACE.bit_length() if spec.mips else 1
        assert [level.shape[1] for level in cube.levels] == [
            SMALL_FACE >> k for k in range(expected_levels)]
        env = envmap.read(first)
        assert env.layout == "faces" and env.size == SMALL_FACE
        return
    if spec.layout == "faces":
        assert len(files) == 6
        env = envmap.read(str(first).replace("_px.", "_{face}."), preset=spec.preset)
    else:
        assert len(files) == 1
        env = envmap.read(first)
    assert env.layout == spec.layout
    size = SMALL_WIDTH if spec.layout == "latlong" else SMALL_FACE
    assert env.size == size
    if envmap.LAYOUTS[spec.layout].is_cube and spec.format == "exr":
        assert env.preset == spec.preset
    if spec.format == "exr":
        shapes = _mip_levels(first)
        height, width = env.pixels.shape[:2]
        if spec.mips:
            assert shapes[0] == (height, width) and shapes[-1] == (1, 1)
            assert len(shapes) == max(height, width).bit_length()
        else:
            assert shapes == [(height, width)]


def test_the_godot_recipe_makes_the_slices_godot_cuts(tmp_path):
    """Godot's default cube import (2x3): 2 columns x 3 rows of faces in the godot preset."""
    recipe = _small(load_recipe(SAMPLES / "recipes" / "godot.toml"))
    pipeline.run(recipe, [SAMPLES / "sky_latlong.exr"], tmp_path)
    grid = envmap.read(tmp_path / "godot" / "sky_latlong_cube_2x3.exr")
    assert (grid.layout, grid.preset, grid.pixels.shape[:2]) == (
        "grid2x3", "godot", (3 * SMALL_FACE, 2 * SMALL_FACE))
    faces = envmap.read(SAMPLES / "sky_latlong.exr").convert(
        "faces", size=SMALL_FACE, preset="godot", quality="balanced")
    n = SMALL_FACE
    for k in range(6):                    # row by row: X+ X- / Y+ Y- / Z+ Z-
        row, col = divmod(k, 2)
        np.testing.assert_allclose(grid.pixels[row * n:(row + 1) * n, col * n:(col + 1) * n],
                                   faces.pixels[k], rtol=1e-3, atol=1e-3)   # half floats


@pytest.mark.slow
@pytest.mark.parametrize("path", RECIPES, ids=[path.stem for path in RECIPES])
def test_every_recipe_runs_as_is(path, tmp_path):
    """``envmap batch samples/ -o OUT --recipe samples/recipes/ENGINE.toml``, as shipped."""
    done = subprocess.run([*ENVMAP, "batch", str(SAMPLES), "-o", str(tmp_path), "--recipe",
                           str(path)],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert "0 failed" in done.stderr


# --- the parser reads the registries -------------------------------------------------------


def test_recipe_choices_come_from_the_registries():
    from envmap.io import FILE_FORMATS
    from envmap.sampling.quality import NAN_POLICIES as NAN_REGISTRY
    from envmap.sampling.quality import QUALITY_LEVELS

    assert set(FORMATS) == {extension.lstrip(".") for extension in FILE_FORMATS}
    assert FORMATS["jpeg"] == "jpg" and FORMATS["tiff"] == "tif" and FORMATS["ktx2"] == "ktx2"
    assert QUALITIES == tuple(QUALITY_LEVELS)
    assert NAN_POLICIES == tuple(NAN_REGISTRY)


def test_containers_take_any_cube_layout_in_one_file_and_mips():
    recipe = Recipe.from_toml(
        "[[outputs]]\nlayout = 'faces'\nformat = 'ktx2'\nmips = true\nsize = 64\n"
        "[[outputs]]\nlayout = 'hcross'\nname = '{stem}.dds'\nmips = true\n"
        "[[outputs]]\nlayout = 'latlong'\nformat = 'exr'\nmips = true\n", source="r.toml")
    ktx2, dds, exr = recipe.outputs
    assert (ktx2.format, ktx2.container, ktx2.mips) == ("ktx2", True, True)
    assert (dds.format, dds.container, dds.mips) == ("dds", True, True)
    assert (exr.format, exr.container, exr.mips) == ("exr", False, True)
    assert ktx2.settings()["mips"] is True
    # an output without mips hashes as it did before the key existed
    plain = Recipe.from_toml("[[outputs]]\nlayout = 'hcross'\n").outputs[0]
    assert "mips" not in plain.settings() and "drop_alpha" not in plain.settings()


@pytest.mark.parametrize("text, line, key, fragment", [
    ("[[outputs]]\nlayout = 'hcross'\nformat = 'png'\nmips = true\n", 4, "outputs.1.mips",
     "exr, dds, ktx2"),
    ("[[outputs]]\nlayout = 'mirrorball'\nformat = 'exr'\nmips = true\n", 4, "outputs.1.mips",
     "lat-longs and cube layouts"),
    ("[[outputs]]\nlayout = 'faces'\nname = '{stem}_{face}.exr'\nmips = true\n", 4,
     "outputs.1.mips", "cube container"),
    ("[[outputs]]\nlayout = 'hcross'\nformat = 'dds'\nsize = 48\nmips = true\n", 4,
     "outputs.1.size", "power of two"),
    ("[[outputs]]\nlayout = 'hcross'\nmips = 'yes'\n", 3, "outputs.1.mips", "true or false"),
    ("[[outputs]]\nlayout = 'latlong'\nformat = 'ktx2'\n", 3, "outputs.1.format",
     "holds a cube map"),
    ("[[outputs]]\nlayout = 'faces'\nname = '{stem}_{face}.dds'\n", 3, "outputs.1.name",
     "all six faces"),
    ("[[outputs]]\nlayout = 'faces'\nformat = 'ktx2'\ndtype = 'uint8'\n", 4, "outputs.1.dtype",
     "rgb9e5"),
    ("[[outputs]]\nlayout = 'hcross'\ndrop_alpha = 1\n", 3, "outputs.1.drop_alpha",
     "true or false"),
    ("[defaults]\nmips = true\n[[outputs]]\nlayout = 'latlong'\nformat = 'hdr'\n", 2,
     "defaults.mips", "exr"),
    ("[[outputs]]\nlayout = 'grid2x3'\nnan = 'ignore'\n", 3, "outputs.1.nan", "zero"),
])
def test_recipe_mistakes_name_the_key(text, line, key, fragment):
    with pytest.raises(RecipeError) as caught:
        Recipe.from_toml(text, source="r.toml")
    error = caught.value
    assert (error.line, error.key) == (line, key), str(error)
    assert fragment in str(error) and str(error).startswith(f"r.toml:{line}: ")


def test_batch_without_a_recipe_writes_containers_and_mips(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    result = CliRunner().invoke(cli, ["batch", str(SAMPLES / "sky_latlong.exr"), "-o",
                                      str(tmp_path), "--to", "faces", "--size", "8",
                                      "--format", "ktx2", "--mips", "--preset", "gltf"])
    assert result.exit_code == 0, result.output
    cube = read_ktx2(tmp_path / "sky_latlong_faces.ktx2")
    assert [level.shape[1] for level in cube.levels] == [8, 4, 2, 1]
    result = CliRunner().invoke(cli, ["batch", str(SAMPLES / "sky_latlong.exr"), "-o",
                                      str(tmp_path / "png"), "--to", "latlong", "--format",
                                      "png", "--mips"])
    assert result.exit_code == 2 and "--mips needs a format that holds mip levels" in result.output


# --- the three.js recipe's KTX2, through three.js's own formulas --------------------------


def _openexr_latlong_direction(u, v):
    """OpenEXR's ImfEnvmap LatLong direction at image point (u across, v down) in [0, 1]."""
    longitude, latitude = -2 * np.pi * (u - 0.5), -np.pi * (v - 0.5)
    return np.stack([np.sin(longitude) * np.cos(latitude), np.sin(latitude),
                     np.cos(longitude) * np.cos(latitude)], axis=-1)


def _gl_cube_texel(faces, r):
    """The texel a GL cube sampler reads for direction r (OpenGL 4.6, table 8.19), nearest."""
    n = faces.shape[1]
    axis = np.argmax(np.abs(r), axis=-1)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    positive = np.take_along_axis(r, axis[..., None], -1)[..., 0] > 0
    face = 2 * axis + (~positive)
    # (sc, tc, ma) per face: +X (-z, -y, x), -X (z, -y, x), +Y (x, z, y), -Y (x, -z, y),
    # +Z (x, -y, z), -Z (-x, -y, z)
    sc = np.choose(face, [-z, z, x, x, x, -x])
    tc = np.choose(face, [-y, -y, z, -z, -y, -y])
    ma = np.abs(np.choose(face, [x, x, y, y, z, z]))
    s, t = (sc / ma + 1) / 2, (tc / ma + 1) / 2
    column = np.clip(np.floor(s * n).astype(int), 0, n - 1)
    row = np.clip(np.floor(t * n).astype(int), 0, n - 1)        # KTX2 rows from the top ("rd")
    return faces[face, row, column]


def _threejs(w):
    # equirectUv (common.glsl.js), measured in r187; flipEnvMap = -1 for cube textures that
    # are not render targets (WebGLMaterials.js), KTX2Loader's CompressedCubeTexture included
    return (0.5 + np.arctan2(w[:, 2], w[:, 0]) / (2 * np.pi), 0.5 - np.arcsin(w[:, 1]) / np.pi,
            w * np.array([-1.0, 1.0, 1.0]))


def _unity(w):
    # Skybox-Panoramic.shader: u = 0.5 - atan2(z, x) / 2 pi, v (up) = 1 - acos(y) / pi
    return 0.5 - np.arctan2(w[:, 2], w[:, 0]) / (2 * np.pi), np.arccos(w[:, 1]) / np.pi, w


def _unreal(w):
    # TextureCompressorModule.cpp LookupLongLat: u = 0.5 + atan2(X, -Y) / 2 pi, v = acos(Z) / pi
    return (0.5 + np.arctan2(w[:, 0], -w[:, 1]) / (2 * np.pi), np.arccos(w[:, 2]) / np.pi, w)


def _godot(w):
    # sky.glsl: uv = (atan(x, -z) / 2 pi wrapped, acos(y) / pi)
    return np.arctan2(w[:, 0], -w[:, 2]) / (2 * np.pi), np.arccos(w[:, 1]) / np.pi, w


def _gltf(w):
    # glTF-IBL-Sampler filter.frag dirToUV with its y-flipped face table: centre +X, top +Y
    return 0.5 + np.arctan2(w[:, 2], w[:, 0]) / (2 * np.pi), np.arccos(w[:, 1]) / np.pi, w


def _cells(image, columns):
    """Six square cells of an image, read row by row."""
    n = image.shape[1] // columns
    return np.stack([image[(k // columns) * n:(k // columns + 1) * n,
                           (k % columns) * n:(k % columns + 1) * n] for k in range(6)])


SHOWN = [("threejs", "ktx2", _threejs), ("unity", "dds", _unity), ("unity", "hstrip", _unity),
         ("unreal", "dds", _unreal), ("godot", "grid2x3", _godot), ("gltf", "ktx2", _gltf)]


@pytest.mark.parametrize("engine, output, display", SHOWN,
                         ids=[f"{engine}-{output}" for engine, output, _ in SHOWN])
def test_each_recipes_cube_shows_what_its_engine_shows_for_the_latlong(tmp_path, engine, output,
                                                                      display):
    """Read a recipe's cube file as its engine does and compare with the engine's lat-long.

    For random world directions w, ``display(w)`` gives where the engine shows the source
    lat-long (u, v from the top, transcribed from the cited source) and the vector its cube
    sampler is given; the GL look-up (OpenGL 4.6, table 8.19) finds the texel in the file's
    faces, cut as the engine cuts them (DDS / KTX2 faces in order, a 6:1 strip left to
    right, Godot's 2x3 row by row).  The source lat-long encodes its own directions
    (OpenEXR's formula), so both must show the same direction, within a face texel.
    """
    size = 64
    dirs, _ = envmap.texel_directions("latlong", 512)
    sky = tmp_path / "maps" / "sky.exr"
    sky.parent.mkdir()
    envmap.EnvironmentMap.from_array(dirs.astype(np.float32), "latlong").write(sky,
                                                                               dtype="float")
    recipe = load_recipe(SAMPLES / "recipes" / f"{engine}.toml")
    spec = next(o for o in recipe.outputs if output in (o.format, o.layout))
    small = replace(recipe, outputs=(replace(spec, size=size, dtype="float"),))
    result = pipeline.run(small, [sky], tmp_path / "out")
    assert not result.failed
    (path,) = [tmp_path / "out" / name for name in result.records[0].outputs[0].files]
    if spec.container:
        faces = (read_dds if spec.format == "dds" else read_ktx2)(path).levels[0][..., :3]
    else:
        from envmap.io import read_image

        faces = _cells(read_image(path).pixels, {"hstrip": 6, "grid2x3": 2}[spec.layout])
    world = np.random.default_rng(1).normal(size=(4000, 3))
    world /= np.linalg.norm(world, axis=-1, keepdims=True)
    u, v, sampled = display(world)
    shown_by_latlong = _openexr_latlong_direction(u % 1.0, v)
    shown_by_cube = _gl_cube_texel(faces, sampled)
    shown_by_cube /= np.linalg.norm(shown_by_cube, axis=-1, keepdims=True)
    angle = np.arccos(np.clip(np.sum(shown_by_cube * shown_by_latlong, axis=-1), -1, 1))
    assert angle.max() < 2.0 / size, f"{angle.max() * size / 2:.2f} face texels"   # one texel

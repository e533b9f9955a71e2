"""envmap.pipeline: recipes, names, inputs, hashes, reruns, manifests, local and Dask workers."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import textwrap
from pathlib import Path

import numpy as np
import pytest

import envmap
import envmap.io
from envmap import pipeline
from envmap.pipeline import (
    BatchInterrupted,
    ManifestError,
    PipelineError,
    Recipe,
    RecipeError,
    expand_inputs,
    hash_file,
    load_manifest,
    load_recipe,
)
from envmap.pipeline.hashing import hash_files
from envmap.pipeline.naming import TemplateError, input_stem, render_name, safe_target
from envmap.pipeline.runner import TEMPORARY_FILE
from envmap.pipeline.worker import Job, process

REPO = Path(__file__).resolve().parent.parent
SAMPLES = REPO / "samples"

WIDTH = 64
"""Lat-long width of the test inputs: small, so conversions take milliseconds."""


# --- helpers -------------------------------------------------------------------------


def smooth_map(layout: str = "latlong", size: int = WIDTH, seed: int = 0, alpha: bool = False):
    """A smooth, seeded, positive map whose texels depend on their direction."""
    dirs, _ = envmap.texel_directions(layout, size)
    rng = np.random.default_rng(seed)
    weights = rng.uniform(0.2, 1.0, (3, 3))
    values = 0.5 + 0.5 * np.tanh(dirs @ weights)
    if alpha:
        values = np.concatenate([values, np.ones(values.shape[:-1] + (1,))], axis=-1)
    return envmap.EnvironmentMap.from_array(values.astype(np.float32), layout)


def write_latlong(path: Path, seed: int = 0, size: int = WIDTH) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    smooth_map("latlong", size, seed).write(path, overwrite=True)
    return path


def write_square_without_layout(path: Path, size: int = 32) -> Path:
    """A mirror ball written without envmap's layout record: its layout cannot be told."""
    path.parent.mkdir(parents=True, exist_ok=True)
    envmap.io.write_image(path, smooth_map("mirrorball", size).pixels)
    return path


def hidden_temporaries(folder: Path) -> list[Path]:
    return [Path(root) / name for root, _, names in os.walk(folder) for name in names
            if TEMPORARY_FILE.match(name)]


def visible_files(folder: Path) -> list[Path]:
    return sorted(Path(root) / name for root, _, names in os.walk(folder) for name in names
                  if not name.startswith("."))


RECIPE = """\
[defaults]
quality = "fast"

[[inputs]]
glob = "*ball*"
from = "mirrorball"

[[outputs]]
layout = "vstrip"
size = 8
format = "exr"
dtype = "float"
name = "engine/{stem}_cube.{ext}"

[[outputs]]
layout = "hcross"
size = 8
format = "png"
name = "preview/{stem}_cross.png"

[[outputs]]
layout = "latlong"
size = 32
name = "tool/{stem}_{layout}_{size}.{ext}"
"""


@pytest.fixture
def recipe_file(tmp_path: Path) -> Path:
    path = tmp_path / "recipe.toml"
    path.write_text(RECIPE)
    return path


@pytest.fixture
def maps(tmp_path: Path) -> Path:
    """A folder with two lat-longs, a square ball the recipe names, a bare square and a script."""
    folder = tmp_path / "maps"
    write_latlong(folder / "alpha.exr", seed=1)
    write_latlong(folder / "beta.exr", seed=2)
    write_square_without_layout(folder / "probe_ball.exr")
    write_square_without_layout(folder / "square.exr")
    (folder / "notes.py").write_text("print('not a map')\n")
    (folder / ".hidden.exr").write_bytes(b"")
    return folder


def statuses(result) -> dict[str, str]:
    return {Path(record.path).name: record.status for record in result.records}


# --- recipes ------------------------------------------------------------------------


def test_sample_recipe_parses():
    recipe = load_recipe(SAMPLES / "recipe.toml")
    assert [(o.layout, o.size, o.format) for o in recipe.outputs] == [
        ("vstrip", 256, "exr"), ("hcross", 512, "png"), ("mirrorball", 256, "png"),
        ("latlong", 128, "exr")]
    assert recipe.outputs[0].dtype == "float"
    assert recipe.outputs[2].convert["quality"] == "best"
    assert recipe.outputs[1].convert["quality"] == "balanced"  # from [defaults]
    assert recipe.options_for("samples/sky_mirrorball.exr").from_layout == "mirrorball"
    assert recipe.options_for("samples/sky_latlong.exr").from_layout is None


def test_recipe_defaults_and_rules_merge_in_order():
    recipe = Recipe.from_toml(textwrap.dedent("""\
        [defaults]
        format = "png"
        name = "{stem}.{layout}.{ext}"
        [[inputs]]
        glob = "*"
        from = "angular"
        [[inputs]]
        glob = "balls/*.exr"
        from = "mirrorball"
        [[inputs]]
        glob = "*_skip*"
        skip = true
        [[outputs]]
        layout = "latlong"
        [[outputs]]
        layout = "faces"
        name = "{stem}/{face}.exr"
    """))
    latlong, faces = recipe.outputs
    assert (latlong.format, latlong.name, faces.format) == ("png", "{stem}.{layout}.{ext}", "exr")
    assert recipe.options_for("x/probe.exr").from_layout == "angular"
    assert recipe.options_for("balls/one.exr").from_layout == "mirrorball"
    assert recipe.options_for("one.exr").skip is False
    assert recipe.options_for("deep/two_skip.exr").skip is True


def _recipe_error(text: str) -> RecipeError:
    with pytest.raises(RecipeError) as caught:
        Recipe.from_toml(textwrap.dedent(text), source="r.toml")
    return caught.value


@pytest.mark.parametrize("text, line, key, fragment", [
    ("[[outputs]]\nlayout = 'latlong'\n\n[[outputs]]\nlayout = 'hcross'\nsise = 4\n",
     6, "outputs.2.sise", "did you mean 'size'"),
    ("[[outputs]]\nlayout = 'hcross'\nsize = -5\n", 3, "outputs.1.size", "positive integer"),
    ("[[outputs]]\nlayout = 'latlong'\nsize = 33\n", 3, "outputs.1.size", "even"),
    ("[[outputs]]\nlayout = 'cubemap'\n", 2, "outputs.1.layout", "hcross"),
    ("[[outputs]]\nsize = 4\n", 1, "outputs.1", "`layout` is required"),
    ("[[outputs]]\nlayout = 'hcross'\nformat = 'png'\ndtype = 'float'\n", 4, "outputs.1.dtype",
     "uint8"),
    ("[[outputs]]\nlayout = 'hcross'\nformat = 'png'\ncompression = 'zip'\n", 4,
     "outputs.1.compression", "no compression"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '../{stem}.exr'\n", 3, "outputs.1.name",
     "inside OUTDIR"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '/tmp/{stem}.exr'\n", 3, "outputs.1.name",
     "absolute"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '{stem}_{colour}.exr'\n", 3, "outputs.1.name",
     "unknown token {colour}"),
    ("[[outputs]]\nlayout = 'faces'\nname = '{stem}.exr'\n", 3, "outputs.1.name",
     "{face}"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '{stem}_{face}.exr'\n", 3, "outputs.1.name",
     "only for 'faces'"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '{stem}.png'\nformat = 'exr'\n", 4,
     "outputs.1.format", "ends with .png"),
    ("[[outputs]]\nlayout = 'hcross'\nname = '{stem}.txt'\n", 3, "outputs.1.name",
     "image extension"),
    ("[[outputs]]\nlayout = 'hcross'\nrotate = [90, 0]\n", 3, "outputs.1.rotate", "three"),
    ("[[outputs]]\nlayout = 'hcross'\nquality = 'great'\n", 3, "outputs.1.quality", "best"),
    ("[[outputs]]\nlayout = 'hcross'\nfilter = 'lanczos'\n", 3, "outputs.1.filter", "bilinear"),
    ("[[outputs]]\nlayout = 'hcross'\nlinear = 'yes'\n", 3, "outputs.1.linear", "true or false"),
    ("[defaults]\nlayout = 'hcross'\n[[outputs]]\nlayout = 'hcross'\n", 2, "defaults.layout",
     "per output"),
    ("[defaults]\nsize = 0\n[[outputs]]\nlayout = 'hcross'\n", 2, "defaults.size",
     "positive integer"),
    ("[[inputs]]\nfrom = 'mirrorball'\n[[outputs]]\nlayout = 'hcross'\n", 1, "inputs.1", "`glob`"),
    ("[[inputs]]\nglob = '*'\nfrom = 'ball'\n[[outputs]]\nlayout = 'hcross'\n", 3,
     "inputs.1.from", "mirrorball"),
    ("[[outputs]]\nlayout = 'hcross'\n[[outputs]]\nlayout = 'hcross'\n", 3, "outputs.2.name",
     "same name"),
    ("outputs = 3\n", 1, "outputs", "[[outputs]] tables"),
    ("[output]\nlayout = 'hcross'\n", 1, "output", "did you mean 'outputs'"),
    ("version = 2\n[[outputs]]\nlayout = 'hcross'\n", 1, "version", "must be 1"),
    ("[[outputs]]\nlayout = 'hcross'\nsize = \n", 3, None, "not valid TOML"),
])
def test_bad_recipes_name_the_key_and_line(text, line, key, fragment):
    error = _recipe_error(text)
    assert error.line == line, str(error)
    assert error.key == key
    assert str(error).startswith(f"r.toml:{line}: ")
    assert fragment in str(error)
    assert "\n" not in str(error)


def test_recipe_without_outputs_and_unreadable_file(tmp_path):
    assert "at least one [[outputs]]" in str(_recipe_error("[defaults]\nquality = 'fast'\n"))
    with pytest.raises(RecipeError, match=r"missing\.toml: cannot read the recipe"):
        load_recipe(tmp_path / "missing.toml")


def test_single_recipe_and_default_name():
    recipe = Recipe.single("hcross", size=16, format="png", from_layout="mirrorball")
    (output,) = recipe.outputs
    assert (output.layout, output.size, output.format, output.name) == (
        "hcross", 16, "png", pipeline.DEFAULT_NAME)
    assert recipe.options_for("anything.exr").from_layout == "mirrorball"
    renamed = recipe.with_default_name("{layout}/{stem}.{ext}")
    assert renamed.outputs[0].name == "{layout}/{stem}.{ext}"
    with pytest.raises(RecipeError, match="inside OUTDIR"):
        recipe.with_default_name("../{stem}.{ext}")


# --- names --------------------------------------------------------------------------


def test_render_name_fills_tokens():
    assert render_name("{dir}/{stem}_{layout}_{size:04d}.{ext}", stem="sky", layout="vstrip",
                       size=64, ext="exr", dir="a/b") == "a/b/sky_vstrip_0064.exr"
    assert render_name("./{dir}/{stem}_{face}.{ext}", stem="sky", layout="faces", size=8,
                       ext="png") == "sky_{face}.png"
    assert render_name("{stem}_{size}.exr", stem="s", layout="latlong", size=None,
                       ext="exr") == "s_{size}.exr"


@pytest.mark.parametrize("template, fragment", [
    ("../{stem}.exr", "inside OUTDIR"),
    ("a/../../{stem}.exr", "inside OUTDIR"),
    ("/etc/{stem}.exr", "absolute"),
    ("C:/x/{stem}.exr", "absolute"),
    ("a\\{stem}.exr", "backslashes"),
    ("{stem}/", "file name"),
    ("{stem!r}.exr", "conversions"),
    ("{stem.upper}.exr", "unknown token"),
    ("{{stem}}.exr", "braces"),
    ("{size:q}.exr", "{size:q}"),
])
def test_names_that_leave_outdir_are_refused(template, fragment):
    with pytest.raises(TemplateError, match=fragment.replace("{", r"\{").replace("}", r"\}")):
        render_name(template, stem="sky", layout="latlong", size=8, ext="exr")


def test_a_stem_cannot_climb_out_and_symlinks_are_followed(tmp_path):
    with pytest.raises(TemplateError, match="inside OUTDIR"):
        render_name("{stem}/x.exr", stem="..", layout="latlong", size=8, ext="exr")
    outdir = tmp_path / "out"
    outdir.mkdir()
    (outdir / "escape").symlink_to(tmp_path)
    with pytest.raises(TemplateError, match="outside OUTDIR"):
        safe_target(outdir, "escape/sky.exr")
    assert safe_target(outdir, "inside/sky.exr") == outdir / "inside/sky.exr"


def test_input_stems():
    assert input_stem("maps/sky.hdr") == "sky"
    assert input_stem("maps/sky_{face}.exr") == "sky"
    assert input_stem("maps/{face}.exr") == "cube"


# --- inputs and hashes ------------------------------------------------------------------


def test_expand_folder_skips_non_images_ignores_hidden_and_groups_faces(maps, tmp_path):
    faces = smooth_map("faces", 8)
    faces.write(maps / "cube_{face}.exr")
    items = expand_inputs([maps])
    by_name = {Path(item.path).name: item for item in items}
    assert set(by_name) == {"alpha.exr", "beta.exr", "probe_ball.exr", "square.exr", "notes.py",
                            "cube_{face}.exr"}
    assert "not an image file" in by_name["notes.py"].skip_reason
    assert len(by_name["cube_{face}.exr"].files) == 6
    assert all(item.skip_reason is None for name, item in by_name.items() if name != "notes.py")
    # A file named directly is an input even if it is not an image: it fails, with a reason.
    (explicit,) = expand_inputs([maps / "notes.py"])
    assert explicit.error.startswith("not an image file (extension '.py')")
    # The same file twice is one input; excluded files are left out.
    assert len(expand_inputs([maps / "alpha.exr", maps, str(maps / "*.exr")])) == 6
    excluded = expand_inputs([maps], exclude=[str(maps / "alpha.exr")])
    assert "alpha.exr" not in {Path(item.path).name for item in excluded}


def test_expand_globs_recurse_and_give_relative_folders(tmp_path):
    write_latlong(tmp_path / "tree/a/sky.exr")
    write_latlong(tmp_path / "tree/b/c/sky.exr")
    items = expand_inputs([str(tmp_path / "tree/**/*.exr")])
    assert sorted(item.dir for item in items) == ["a", "b/c"]


@pytest.mark.parametrize("given, fragment", [
    ("missing.exr", "no such file or folder"),
    ("nothing/*.exr", "no file matches"),
    ("cube_{face}.exr", "missing"),
    ("", "empty"),
])
def test_inputs_that_do_not_exist_stop_the_batch(tmp_path, given, fragment):
    with pytest.raises(PipelineError, match=fragment):
        expand_inputs([str(tmp_path / given) if given else ""])


def test_hashes_are_streamed_sha256(tmp_path):
    path = tmp_path / "big.bin"
    data = np.random.default_rng(3).bytes(3 * (1 << 20) + 17)  # several blocks
    path.write_bytes(data)
    assert hash_file(path) == ("sha256:" + hashlib.sha256(data).hexdigest(), len(data))
    faces = [tmp_path / f"f{n}" for n in range(6)]
    for n, face in enumerate(faces):
        face.write_bytes(bytes([n]))
    first, _ = hash_files(faces)
    faces[3].write_bytes(b"changed")
    assert hash_files(faces)[0] != first


# --- running -----------------------------------------------------------------------------


def test_run_converts_reports_failures_and_records_everything(maps, recipe_file, tmp_path):
    out = tmp_path / "out"
    events = []
    result = pipeline.run(recipe_file, [maps], out, progress=events.append)
    assert statuses(result) == {"alpha.exr": "converted", "beta.exr": "converted",
                                "probe_ball.exr": "converted", "square.exr": "failed",
                                "notes.py": "skipped"}
    assert not result.ok and len(result.failed) == 1 and result.outputs_written == 9
    square = next(r for r in result.records if r.path.endswith("square.exr"))
    assert "mirror ball or an angular map" in square.reason and "from = " in square.reason
    notes = next(r for r in result.records if r.path.endswith("notes.py"))
    assert "not an image file" in notes.reason

    # The outputs are complete images of the layouts and sizes asked for.
    cube = envmap.read(out / "engine/alpha_cube.exr")
    assert (cube.layout, cube.size, cube.pixels.dtype) == ("vstrip", 8, np.float32)
    assert envmap.read(out / "preview/alpha_cross.png").layout == "hcross"
    tool = envmap.read(out / "tool/probe_ball_latlong_32.exr")
    assert (tool.layout, tool.pixels.shape[:2]) == ("latlong", (16, 32))
    assert not hidden_temporaries(out)

    # The manifest records the hash, settings, each output's path and size, timings, errors.
    manifest = load_manifest(out / "manifest.json")
    assert manifest.outdir == str(out)
    alpha = manifest[maps / "alpha.exr"]
    assert alpha.hash == hash_file(maps / "alpha.exr")[0]
    assert (alpha.layout, alpha.width, alpha.height) == ("latlong", WIDTH, WIDTH // 2)
    assert set(alpha.timings) >= {"hash", "read", "convert", "write", "total"}
    assert [o.name for o in alpha.outputs] == ["engine/alpha_cube.exr",
                                               "preview/alpha_cross.png",
                                               "tool/alpha_latlong_32.exr"]
    for output in alpha.outputs:
        assert output.bytes == (out / output.name).stat().st_size
        assert output.settings["output"]["layout"] == output.layout
        assert output.status == "written" and output.error is None
    assert alpha.outputs[0].settings["output"]["dtype"] == "float"
    assert manifest[maps / "square.exr"].reason == square.reason
    assert manifest.last_run["failed"] == 1 and manifest.last_run["converted"] == 3
    raw = json.loads((out / "manifest.json").read_text())
    assert raw["format"] == "envmap-batch-manifest" and len(raw["inputs"]) == 5

    # Progress: a start and a done per input, counts that add up, an ETA.
    done = [event for event in events if event.event == "done"]
    assert [event.done for event in done] == [1, 2, 3, 4, 5]
    assert {event.total for event in events} == {5}
    assert len([event for event in events if event.event == "start"]) == 5
    assert (done[-1].converted, done[-1].skipped, done[-1].failed) == (3, 1, 1)
    assert done[-1].eta == 0.0 and done[0].record is not None
    assert "3 converted, 1 skipped (1 not converted), 1 failed" in result.summary()


def test_rerun_skips_what_is_up_to_date_and_redoes_what_changed(maps, recipe_file, tmp_path):
    out = tmp_path / "out"
    pipeline.run(recipe_file, [maps / "alpha.exr", maps / "beta.exr"], out)
    stamps = {path: path.stat().st_mtime_ns for path in visible_files(out)}

    again = pipeline.run(recipe_file, [maps / "alpha.exr", maps / "beta.exr"], out)
    assert statuses(again) == {"alpha.exr": "up-to-date", "beta.exr": "up-to-date"}
    assert again.outputs_written == 0 and again.ok
    assert all(path.stat().st_mtime_ns == stamp for path, stamp in stamps.items()
               if path.name != "manifest.json")

    # New content in one input: only its outputs are redone.
    write_latlong(maps / "beta.exr", seed=9)
    changed = pipeline.run(recipe_file, [maps / "alpha.exr", maps / "beta.exr"], out)
    assert statuses(changed) == {"alpha.exr": "up-to-date", "beta.exr": "converted"}
    beta = load_manifest(out / "manifest.json")[maps / "beta.exr"]
    assert beta.hash == hash_file(maps / "beta.exr")[0]

    # A removed or truncated output is made again; the others are kept.
    (out / "tool/alpha_latlong_32.exr").unlink()
    with open(out / "engine/alpha_cube.exr", "r+b") as stream:
        stream.truncate(100)
    repaired = pipeline.run(recipe_file, [maps / "alpha.exr"], out)
    (alpha,) = repaired.records
    assert [o.status for o in alpha.outputs] == ["written", "up-to-date", "written"]
    assert envmap.read(out / "engine/alpha_cube.exr").size == 8

    # A changed setting redoes that output only.
    recipe_file.write_text(RECIPE.replace("size = 32", "size = 16").replace(
        "{stem}_{layout}_{size}", "{stem}_{layout}"))
    resized = pipeline.run(recipe_file, [maps / "alpha.exr"], out)
    assert [o.status for o in resized.records[0].outputs] == ["up-to-date", "up-to-date",
                                                              "written"]
    assert envmap.read(out / "tool/alpha_latlong.exr").pixels.shape[:2] == (8, 16)

    # force redoes everything.
    forced = pipeline.run(recipe_file, [maps / "alpha.exr"], out, force=True)
    assert [o.status for o in forced.records[0].outputs] == ["written"] * 3

    # Records of inputs left out of a run stay in the manifest.
    assert maps / "beta.exr" in load_manifest(out / "manifest.json")


def test_a_failing_output_is_retried_alone(tmp_path):
    ball = tmp_path / "in/ball.exr"
    ball.parent.mkdir()
    smooth_map("mirrorball", 32, alpha=True).write(ball)  # RGBA: JPEG cannot hold it
    recipe = {"outputs": [{"layout": "latlong", "size": 16, "format": "jpg"},
                          {"layout": "latlong", "size": 16, "format": "exr"}]}
    out = tmp_path / "out"
    first = pipeline.run(recipe, [ball], out)
    (record,) = first.records
    assert record.status == "failed"
    assert [o.status for o in record.outputs] == ["failed", "written"]
    assert "JPEG" in record.outputs[0].error and "1 of 2 outputs failed" in record.reason
    second = pipeline.run(recipe, [ball], out)
    assert [o.status for o in second.records[0].outputs] == ["failed", "up-to-date"]


def test_corrupt_and_truncated_inputs_fail_and_the_batch_goes_on(tmp_path):
    folder = tmp_path / "in"
    good = write_latlong(folder / "good.exr")
    (folder / "garbage.exr").write_bytes(b"this is not an OpenEXR file")
    truncated = folder / "truncated.exr"
    truncated.write_bytes(good.read_bytes()[:300])
    result = pipeline.run({"outputs": [{"layout": "hcross", "size": 8}]}, [folder],
                          tmp_path / "out")
    assert statuses(result) == {"good.exr": "converted", "garbage.exr": "failed",
                                "truncated.exr": "failed"}
    assert all(record.reason for record in result.failed)


def test_colliding_names_and_overwriting_inputs_are_refused_before_any_work(tmp_path):
    write_latlong(tmp_path / "tree/a/sky.exr")
    write_latlong(tmp_path / "tree/b/sky.exr")
    recipe = {"outputs": [{"layout": "hcross", "size": 8}]}
    with pytest.raises(PipelineError, match=r"would both write 'sky_hcross.exr'.*\{dir\}"):
        pipeline.run(recipe, [str(tmp_path / "tree/**/*.exr")], tmp_path / "out")
    assert not (tmp_path / "out/sky_hcross.exr").exists()
    mirrored = {"outputs": [{"layout": "hcross", "size": 8, "name": "{dir}/{stem}.{ext}"}]}
    result = pipeline.run(mirrored, [str(tmp_path / "tree/**/*.exr")], tmp_path / "out")
    assert result.ok
    assert (tmp_path / "out/a/sky.exr").exists() and (tmp_path / "out/b/sky.exr").exists()

    same = {"outputs": [{"layout": "latlong", "name": "{stem}.{ext}"}]}
    with pytest.raises(PipelineError, match="would overwrite the input"):
        pipeline.run(same, [tmp_path / "tree/a"], tmp_path / "tree/a")


def test_outputs_found_again_are_not_inputs(tmp_path):
    write_latlong(tmp_path / "maps/sky.exr")
    recipe = {"outputs": [{"layout": "latlong", "size": 32, "name": "{stem}_small.{ext}"}]}
    pipeline.run(recipe, [tmp_path / "maps"], tmp_path / "maps", manifest=tmp_path / "m.json")
    again = pipeline.run(recipe, [tmp_path / "maps"], tmp_path / "maps",
                         manifest=tmp_path / "m.json")
    assert statuses(again) == {"sky.exr": "up-to-date"}  # not sky_small.exr as a new input


def test_dry_run_writes_nothing(maps, recipe_file, tmp_path):
    out = tmp_path / "out"
    result = pipeline.run(recipe_file, [maps], out, dry_run=True)
    assert not out.exists()
    alpha = next(r for r in result.records if r.path.endswith("alpha.exr"))
    assert alpha.status == "planned"
    assert [o.name for o in alpha.outputs][0] == "engine/alpha_cube.exr"
    assert "to convert" in result.summary() and result.manifest_path is None


def test_faces_in_and_out(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    smooth_map("faces", 8).write(folder / "box_{face}.exr")
    recipe = {"outputs": [{"layout": "faces", "size": 4, "name": "{stem}/{face}.{ext}",
                           "preset": "gl"},
                          {"layout": "latlong", "size": 16}]}
    result = pipeline.run(recipe, [folder], tmp_path / "out")
    (record,) = result.records
    assert record.path.endswith("box_{face}.exr") and record.status == "converted"
    faces = record.outputs[0]
    assert faces.name == "box/{face}.exr" and len(faces.files) == 6
    assert faces.bytes == sum((tmp_path / "out" / name).stat().st_size for name in faces.files)
    assert envmap.read(tmp_path / "out/box/{face}.exr", preset="gl").size == 4


def test_leftover_temporaries_are_removed_and_a_locked_outdir_is_refused(maps, recipe_file,
                                                                          tmp_path):
    out = tmp_path / "out"
    (out / "engine").mkdir(parents=True)
    leftover = out / "engine/.alpha_cube.tmp-0123456789abcdef.exr"
    leftover.write_bytes(b"partial")
    keep = out / "engine/.not-ours.exr"
    keep.write_bytes(b"")
    pipeline.run(recipe_file, [maps / "alpha.exr"], out)
    assert not leftover.exists() and keep.exists()

    fcntl = pytest.importorskip("fcntl")
    descriptor = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(PipelineError, match="another envmap batch"):
            pipeline.run(recipe_file, [maps / "alpha.exr"], out)
    finally:
        os.close(descriptor)


def test_bad_manifests(maps, recipe_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").write_text("{not json")
    with pytest.raises(ManifestError, match=r"manifest.json:1: the manifest is not valid JSON"
                       r".*; or pass force=True, or --force on the command line, to replace it"):
        pipeline.run(recipe_file, [maps / "alpha.exr"], out)
    with pytest.raises(ManifestError, match="not valid JSON"):
        load_manifest(out / "manifest.json")
    assert pipeline.run(recipe_file, [maps / "alpha.exr"], out, force=True).ok
    assert len(load_manifest(out / "manifest.json")) == 1
    (tmp_path / "other.json").write_text('{"format": "something else"}')
    with pytest.raises(ManifestError, match="not an envmap batch manifest"):
        load_manifest(tmp_path / "other.json")
    with pytest.raises(ManifestError, match="records the outputs of"):
        pipeline.run(recipe_file, [maps / "alpha.exr"], tmp_path / "elsewhere",
                     manifest=out / "manifest.json")


def test_bad_arguments(maps, recipe_file, tmp_path):
    with pytest.raises(PipelineError, match="`jobs`"):
        pipeline.run(recipe_file, [maps], tmp_path / "o", jobs=-1)
    with pytest.raises(PipelineError, match="`jobs` sets local"):
        pipeline.run(recipe_file, [maps], tmp_path / "o", jobs=2, scheduler="tcp://x:1")
    with pytest.raises(PipelineError, match="`threads`"):
        pipeline.run(recipe_file, [maps], tmp_path / "o", threads=0)
    (tmp_path / "file").write_text("")
    with pytest.raises(PipelineError, match="must be a folder"):
        pipeline.run(recipe_file, [maps], tmp_path / "file")
    with pytest.raises(PipelineError, match="`recipe` must be"):
        pipeline.run(42, [maps], tmp_path / "o")


def test_interrupt_saves_the_manifest_and_says_what_was_done(maps, recipe_file, tmp_path):
    out = tmp_path / "out"

    def interrupt_after_first(progress):
        if progress.event == "done":
            raise KeyboardInterrupt

    with pytest.raises(BatchInterrupted) as caught:
        pipeline.run(recipe_file, [maps / "alpha.exr", maps / "beta.exr"], out,
                     progress=interrupt_after_first)
    result = caught.value.result
    assert result.interrupted and len(result.records) == 1 and result.total == 2
    assert "interrupted with 1 inputs left" in result.summary()
    assert len(load_manifest(out / "manifest.json")) == 1
    rest = pipeline.run(recipe_file, [maps / "alpha.exr", maps / "beta.exr"], out)
    assert statuses(rest) == {"alpha.exr": "up-to-date", "beta.exr": "converted"}


def test_jobs_and_records_are_small(maps, recipe_file, tmp_path):
    """What travels between processes is paths and settings, never pixels."""
    recipe = load_recipe(recipe_file)
    (item,) = expand_inputs([maps / "alpha.exr"])
    job = Job(item, str(tmp_path / "out"), recipe.outputs, recipe.options_for(item.path))
    record = process(job)
    assert record.status == "converted"
    assert len(pickle.dumps(job)) < 4096 and len(pickle.dumps(record)) < 8192


def _pixels(folder: Path) -> dict[str, np.ndarray]:
    return {str(path.relative_to(folder)): envmap.io.read_image(path).pixels
            for path in visible_files(folder) if path.suffix != ".json"}


def test_local_workers_and_dask_give_the_same_outputs(maps, recipe_file, tmp_path):
    inputs = [maps / "alpha.exr", maps / "beta.exr", maps / "probe_ball.exr"]
    serial = pipeline.run(recipe_file, inputs, tmp_path / "serial")
    local = pipeline.run(recipe_file, inputs, tmp_path / "local", jobs=2)
    assert statuses(local) == statuses(serial)
    # Local workers are other processes than this one.
    assert all(record.worker != serial.records[0].worker for record in local.records)

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        on_dask = pipeline.run(recipe_file, inputs, tmp_path / "dask", scheduler=client)
        assert statuses(on_dask) == statuses(serial)
        rerun = pipeline.run(recipe_file, inputs, tmp_path / "dask", scheduler=client)
        assert {record.status for record in rerun.records} == {"up-to-date"}
    expected = _pixels(tmp_path / "serial")
    for folder in ("local", "dask"):
        found = _pixels(tmp_path / folder)
        assert found.keys() == expected.keys()
        for name, pixels in expected.items():
            np.testing.assert_array_equal(found[name], pixels, err_msg=f"{folder}/{name}")
    manifest = load_manifest(tmp_path / "dask/manifest.json")
    assert manifest.last_run["scheduler"] is not None and manifest.last_run["jobs"] is None


def test_write_warnings_are_recorded_once_per_file_without_the_outdir(tmp_path):
    source = tmp_path / "bright.exr"
    pixels = np.full((8, 16, 3), 0.5, np.float32)
    pixels[2:6, 4:12] = 5.0  # HDR values an 8-bit output clips
    envmap.io.write_image(source, pixels, envmap_attribute="latlong", dtype="float")
    out = tmp_path / "out"
    result = pipeline.run({"outputs": [{"layout": "hcross", "size": 4, "format": "png",
                                        "name": "{stem}.{ext}"}]}, [source], out)
    (output,) = result.records[0].outputs
    assert output.status == "written"
    (note,) = output.warnings
    assert note.startswith("values above 1 were clipped", note.index(" ") + 1), note
    assert str(out) not in note and not note.startswith("bright.png")
    assert "stores display values in [0, 1]" in note

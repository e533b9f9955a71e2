"""Image-based lighting in batch recipes: ``[[ibl]]`` tables.

The files a batch writes hold what ``envmap.ibl`` computes for the same map and
options (read back and compared as arrays), and what ``envmap ibl`` writes; a
bad table is one line naming the file, the line and the key; only what is asked
is computed (by the files, and by spies on the library's functions); the DFG
table is made once per batch; reruns skip what is up to date; the shipped engine
recipes run through the command on a small map.
"""

from __future__ import annotations

import importlib
import inspect
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli

import envmap
import envmap.ibl as ibl
from envmap import pipeline
from envmap.data.scenes import sky_scene
from envmap.io.dds import read_dds
from envmap.io.ktx2 import read_ktx2
from envmap.pipeline import RecipeError, load_manifest
from envmap.pipeline.recipe import Recipe

REPO = Path(__file__).resolve().parent.parent
RECIPES = REPO / "samples" / "recipes"

WIDTH = 64
"""Width of the small lat-long inputs (a sky with three suns)."""


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def _write_sky(path: Path, width: int = WIDTH, turn: float = 0.0) -> Path:
    """A float lat-long of the analytic sky (``turn``: degrees of yaw, for distinct maps)."""
    dirs, _ = envmap.texel_directions("latlong", width)
    if turn:
        angle = np.radians(turn)
        c, s = np.cos(angle), np.sin(angle)
        dirs = dirs @ np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]], dtype=dirs.dtype)
    envmap.EnvironmentMap.from_array(sky_scene(dirs), "latlong").write(path, dtype="float")
    return path


@pytest.fixture
def maps(tmp_path) -> Path:
    folder = tmp_path / "maps"
    folder.mkdir()
    _write_sky(folder / "sky.exr")
    _write_sky(folder / "turned.exr", turn=70.0)
    return folder


def _recipe(text: str, tmp_path: Path) -> Path:
    path = tmp_path / "r.toml"
    path.write_text(text)
    return path


# --- the files hold what envmap.ibl computes ---------------------------------------


def test_exr_files_hold_the_library_outputs(maps, tmp_path):
    recipe = _recipe("""
[[ibl]]
format = "exr"
size = 16
roughness = [0, 0.4, 1]
irradiance_size = 8
sh_order = 3
dfg_size = 8
quality = "fast"
name = "{stem}/{output}.{ext}"
""", tmp_path)
    out = tmp_path / "out"
    result = pipeline.run(recipe, [maps], out)
    assert result.ok, [r.reason for r in result.failed]
    for stem in ("sky", "turned"):
        env = envmap.read(maps / f"{stem}.exr")
        chain = ibl.specular(env, 16, roughness=[0, 0.4, 1], quality="fast")
        for k, level in enumerate(chain):
            written = envmap.read(out / stem / f"specular_{k}.exr")
            assert written.layout == "vstrip"
            np.testing.assert_array_equal(written.convert("faces").pixels, level.pixels)
        cube = ibl.irradiance(env, 8, quality="fast")
        written = envmap.read(out / stem / "irradiance.exr")
        np.testing.assert_array_equal(written.convert("faces").pixels, cube.pixels)
        record = json.loads((out / stem / "ibl.json").read_text())
        # openexr: envmap's own frame and basis (condon-shortley), so the coefficients as computed
        assert record["sh"]["convention"] == "condon-shortley"
        np.testing.assert_allclose(record["sh"]["coefficients"], ibl.sh_coefficients(env, 3),
                                   rtol=1e-12, atol=0)
        assert [lv["roughness"] for lv in record["specular"]["levels"]] == [0.0, 0.4, 1.0]
        assert record["specular"]["files"] == [f"specular_{k}.exr" for k in range(3)]
        assert record["dfg"]["file"] == "../dfg.exr"
        assert record["input"].endswith(f"{stem}.exr")
    table = envmap.io.read_image(out / "dfg.exr")
    np.testing.assert_array_equal(table.pixels[..., :2], ibl.dfg_table(8))


def test_container_files_equal_those_of_envmap_ibl(maps, tmp_path, runner):
    """KTX2 and DDS through a batch and through the command: the same arrays, level by level."""
    recipe = _recipe("""
[[ibl]]
preset = "gltf"
format = "ktx2"
size = 16
irradiance_size = 8
dfg_size = 8
quality = "fast"
name = "gltf/{stem}_{output}.{ext}"
dfg_name = "gltf/brdf_{size}.{ext}"

[[ibl]]
preset = "filament"
format = "dds"
size = 16
levels = 3
irradiance_size = 4
dfg_size = 8
quality = "fast"
only = ["specular", "irradiance", "dfg"]
name = "filament/{stem}_{output}.{ext}"
dfg_name = "filament/dfg.exr"
""", tmp_path)
    out = tmp_path / "out"
    result = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert result.ok, [r.reason for r in result.failed]
    for preset, ext, extra in (("gltf", "ktx2", []),
                               ("filament", "dds", ["--levels", "3", "--irradiance-size", "4",
                                                    "--only", "specular,irradiance,dfg"])):
        cli_out = tmp_path / f"cli_{preset}"
        args = ["ibl", str(maps / "sky.exr"), "-o", str(cli_out), "--preset", preset,
                "--format", ext, "--size", "16", "--dfg-size", "8", "--quality", "fast"]
        if preset == "gltf":
            args += ["--irradiance-size", "8"]
        done = runner.invoke(cli, args + extra, catch_exceptions=False)
        assert done.exit_code == 0, done.output + done.stderr
        read = read_ktx2 if ext == "ktx2" else read_dds
        for kind in ("specular", "irradiance"):
            mine = read(out / preset / f"sky_{kind}.{ext}").levels
            theirs = read(cli_out / f"{kind}.{ext}").levels
            assert len(mine) == len(theirs) >= 1
            for a, b in zip(mine, theirs):
                np.testing.assert_array_equal(a, b)
        mine_record = json.loads((out / preset / "sky_ibl.json").read_text())
        their_record = json.loads((cli_out / "ibl.json").read_text())
        for key in ("specular", "irradiance", "sh", "preset", "quality", "format"):
            if key in their_record:
                mine_value, their_value = mine_record[key], their_record[key]
                if isinstance(mine_value, dict):
                    mine_value = {k: v for k, v in mine_value.items() if k not in ("file", "files")}
                    their_value = {k: v for k, v in their_value.items()
                                   if k not in ("file", "files")}
                assert mine_value == their_value, key
    # the DFG tables: gltf top to bottom, filament (GL order) bottom to top, both float32
    gltf = envmap.io.read_image(out / "gltf" / "brdf_8.exr").pixels[..., :2]
    filament = envmap.io.read_image(out / "filament" / "dfg.exr").pixels[..., :2]
    np.testing.assert_array_equal(gltf, ibl.dfg_table(8))
    np.testing.assert_array_equal(filament, ibl.dfg_table(8)[::-1])
    np.testing.assert_array_equal(
        filament, envmap.io.read_image(tmp_path / "cli_filament" / "dfg.exr").pixels[..., :2])


# --- recipe errors -------------------------------------------------------------------------


@pytest.mark.parametrize("body, line, key, words", [
    ("[[ibl]]\nsise = 64\n", 2, "ibl.1.sise", "did you mean 'size'"),
    ("[[ibl]]\nonly = ['glossy']\n", 2, "ibl.1.only", "unknown output 'glossy'"),
    ("[[ibl]]\nonly = 3\n", 2, "ibl.1.only", "must be an array"),
    ("[[ibl]]\nformat = 'png'\n", 2, "ibl.1.format", "exr, dds, ktx2, hdr"),
    ("[[ibl]]\nformat = 'ktx2'\nsize = 48\n", 3, "ibl.1.size", "power of two"),
    ("[[ibl]]\nsize = 32\nlevels = 9\n", 3, "ibl.1.levels", "at most 6 levels"),
    ("[[ibl]]\nlevels = 3\nroughness = [0, 1]\n", 2, "ibl.1.levels", "gives 2 values"),
    ("[[ibl]]\nroughness = [0, 1.5]\n", 2, "ibl.1.roughness", "in [0, 1]"),
    ("[[ibl]]\nsize = 0\n", 2, "ibl.1.size", "from 1 to 8192"),
    ("[[ibl]]\nsh_order = 9\n", 2, "ibl.1.sh_order", "from 0 to 8"),
    ("[[ibl]]\ndfg_size = true\n", 2, "ibl.1.dfg_size", "integer"),
    ("[[ibl]]\nmultiscatter = 'yes'\n", 2, "ibl.1.multiscatter", "true or false"),
    ("[[ibl]]\nquality = 'perfect'\n", 2, "ibl.1.quality", "fast, balanced, best, exact"),
    ("[[ibl]]\nmapping = 'cubic'\n", 2, "ibl.1.mapping", "filament"),
    ("[[ibl]]\npreset = 'maya'\n", 2, "ibl.1.preset", "gltf"),
    ("[defaults]\nquality = 'perfect'\n[[ibl]]\n", 2, "defaults.quality", "balanced"),
    ("[[ibl]]\nname = '{stem}.{ext}'\n", 2, "ibl.1.name", "{output}"),
    ("[[ibl]]\nname = '{stem}_{output}.exr'\n", 2, "ibl.1.name", ".{ext}"),
    ("[[ibl]]\nname = '{layout}/{output}.{ext}'\n", 2, "ibl.1.name", "{layout}"),
    ("[[ibl]]\ndfg_name = '{stem}_dfg.exr'\n", 2, "ibl.1.dfg_name", "once for every input"),
    ("[[ibl]]\ndfg_name = 'dfg.png'\n", 2, "ibl.1.dfg_name", "OpenEXR"),
    ("[[ibl]]\n[[ibl]]\nsize = 64\n", 2, "ibl.2.name", "same name as [[ibl]] #1"),
    ("[[ibl]]\nname = 'a/{output}.{ext}'\n[[ibl]]\nname = 'b/{output}.{ext}'\ndfg_size = 64\n",
     3, "ibl.2.dfg_name", "differs from [[ibl]] #1"),    # no dfg_name key: the table's line
    ("[[outputs]]\nlayout = 'latlong'\nname = '{output}.{ext}'\n", 3, "outputs.1.name",
     "[[ibl]]"),
    ("ibl = 3\n", 1, "ibl", "[[ibl]] tables"),
])
def test_bad_ibl_tables_name_the_file_line_and_key(tmp_path, body, line, key, words):
    path = _recipe(body, tmp_path)
    with pytest.raises(RecipeError) as caught:
        pipeline.load_recipe(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}: "), message
    assert caught.value.key == key
    assert words in message, message


def test_a_recipe_of_ibl_alone_is_a_recipe(tmp_path):
    recipe = Recipe.from_toml("[[ibl]]\nonly = 'sh,irradiance'\n")
    assert recipe.outputs == () and recipe.ibl[0].options.only == ("irradiance", "sh")
    with pytest.raises(RecipeError, match=r"\[\[ibl\]\] table"):
        Recipe.from_toml("[defaults]\nquality = 'fast'\n")


def test_defaults_give_ibl_tables_their_preset_and_quality(tmp_path):
    recipe = Recipe.from_toml("[defaults]\npreset = 'unity'\nquality = 'fast'\nformat = 'png'\n"
                              "[[outputs]]\nlayout = 'hcross'\n[[ibl]]\n[[ibl]]\nquality = 'best'"
                              "\nname = 'b/{output}.{ext}'\ndfg_name = 'b/dfg.exr'\n")
    first, second = recipe.ibl
    assert (first.options.preset, first.options.quality, first.options.format) == (
        "unity", "fast", "exr")
    assert second.options.quality == "best"


def test_a_bad_table_through_the_command_is_one_line_and_status_2(runner, maps, tmp_path):
    path = _recipe("[[ibl]]\nformat = 'dds'\nsize = 100\n", tmp_path)
    result = runner.invoke(cli, ["batch", str(maps), "-o", str(tmp_path / "out"),
                                 "--recipe", str(path)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith(f"envmap: error: {path}:3: [[ibl]] #1: "), lines
    assert "power of two" in lines[0]
    assert not (tmp_path / "out").exists()


def test_ibl_names_that_collide_across_inputs_stop_the_batch(maps, tmp_path):
    (maps / "deep").mkdir()
    shutil.copy(maps / "sky.exr", maps / "deep" / "sky.exr")
    recipe = {"ibl": [{"only": ["sh"], "name": "{stem}_{output}.{ext}"}]}
    with pytest.raises(pipeline.PipelineError, match=r"would both write 'sky_ibl\.json'"):
        pipeline.run(recipe, [maps, maps / "deep"], tmp_path / "out")
    recipe = {"ibl": [{"only": ["dfg"], "dfg_name": "sky.exr", "dfg_size": 4}]}
    with pytest.raises(pipeline.PipelineError, match="would overwrite the input"):
        pipeline.run(recipe, [maps], maps)


# --- only what is asked is computed --------------------------------------------------------


class _Spy:
    """Counts calls to a library function, optionally refusing them."""

    def __init__(self, function, refuse: bool = False) -> None:
        self.function = function
        self.refuse = refuse
        self.calls: list[tuple] = []

    def __call__(self, *args, **kwargs):
        self.calls.append(args)
        if self.refuse:
            raise AssertionError(f"{self.function.__name__} was not asked for")
        return self.function(*args, **kwargs)


@pytest.fixture
def spies(monkeypatch):
    """Spies on the four computations, where the writers look them up."""
    # envmap.ibl's names `specular` and `irradiance` are the functions: reach the modules
    modules = {name: importlib.import_module(f"envmap.ibl.{name}")
               for name in ("specular", "irradiance", "sh", "dfg")}
    functions = {"specular": "specular", "irradiance": "irradiance", "sh": "sh_coefficients",
                 "dfg": "dfg_table"}
    found = {}
    for name, function in functions.items():
        found[name] = _Spy(getattr(modules[name], function))
        monkeypatch.setattr(modules[name], function, found[name])
    monkeypatch.setattr(ibl, "dfg_table", found["dfg"])
    return found


@pytest.mark.parametrize("only", [["irradiance"], ["sh"], ["specular"], ["dfg"],
                                  ["sh", "dfg"]])
def test_only_what_is_asked_is_computed_and_written(maps, tmp_path, spies, only):
    for name, spy in spies.items():
        spy.refuse = name not in only
    recipe = {"ibl": [{"only": only, "format": "exr", "size": 8, "irradiance_size": 4,
                       "dfg_size": 4, "quality": "fast"}]}
    out = tmp_path / "out"
    result = pipeline.run(recipe, [maps], out)
    assert result.ok, [r.reason for r in result.failed] + [s.error for s in result.shared]
    for name, spy in spies.items():
        expected = 0 if name not in only else (1 if name == "dfg" else 2)
        assert len(spy.calls) == expected, (name, spy.calls)
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    expected_files = ["manifest.json"]
    if "dfg" in only:
        expected_files.append("dfg.exr")
    per_map = [name for name in only if name != "dfg"]
    for stem in ("sky", "turned"):
        if per_map:
            expected_files.append(f"{stem}_ibl/ibl.json")
        if "specular" in only:
            expected_files += [f"{stem}_ibl/specular_{k}.exr" for k in range(1)]
        if "irradiance" in only:
            expected_files.append(f"{stem}_ibl/irradiance.exr")
    assert files == sorted(expected_files)
    if per_map:
        record = json.loads((out / "sky_ibl" / "ibl.json").read_text())
        assert set(record) & set(ibl.output.OUTPUTS) == set(only)
    else:  # nothing of each input: the maps are not even read
        assert all(r.status == "skipped" and not r.ibl for r in result.records)


# --- the DFG table: once per batch ----------------------------------------------------------


def test_the_dfg_table_is_made_once_per_batch(maps, tmp_path, spies):
    for k in range(3):
        _write_sky(maps / f"more_{k}.exr", width=32, turn=20.0 * k)
    recipe = {"ibl": [
        {"only": ["sh", "dfg"], "dfg_size": 8, "name": "a/{stem}_{output}.{ext}",
         "dfg_name": "brdf.exr"},
        {"only": ["sh", "dfg"], "dfg_size": 8, "name": "b/{stem}_{output}.{ext}",
         "dfg_name": "brdf.exr"},                        # the same table: one file
        {"only": ["dfg"], "dfg_size": 8, "preset": "filament", "dfg_name": "gl/brdf.exr"},
    ]}
    events = []
    out = tmp_path / "out"
    result = pipeline.run(recipe, [maps], out, progress=events.append)
    assert result.ok
    assert len(spies["dfg"].calls) == 1                     # five maps, two files, one table
    assert [s.name for s in result.shared] == ["brdf.exr", "gl/brdf.exr"]
    assert all(s.status == "written" for s in result.shared)
    assert len(spies["sh"].calls) == 2 * 5
    np.testing.assert_array_equal(envmap.io.read_image(out / "gl" / "brdf.exr").pixels[..., :2],
                                  ibl.dfg_table(8)[::-1])
    # progress: the tables count as steps before the inputs, with their records
    done = [e for e in events if e.event == "done"]
    assert [e.done for e in done] == list(range(1, 8)) and done[-1].total == 7
    assert [e.shared.name for e in done[:2]] == ["brdf.exr", "gl/brdf.exr"]
    assert all(e.record is None for e in done[:2]) and all(e.record for e in done[2:])
    book = load_manifest(out / "manifest.json")
    assert sorted(book.shared) == ["brdf.exr", "gl/brdf.exr"]
    assert book.shared["brdf.exr"].bytes == (out / "brdf.exr").stat().st_size
    assert json.loads((out / "a" / "sky_ibl.json").read_text())["dfg"]["file"] == "../brdf.exr"

    # a rerun computes nothing: the tables and the coefficients are up to date
    spies["dfg"].calls.clear()
    spies["sh"].calls.clear()
    again = pipeline.run(recipe, [maps], out)
    assert not spies["dfg"].calls and not spies["sh"].calls
    assert [s.status for s in again.shared] == ["up-to-date", "up-to-date"]
    assert all(r.status == "up-to-date" for r in again.records)
    # a deleted table is made again, alone
    (out / "gl" / "brdf.exr").unlink()
    third = pipeline.run(recipe, [maps], out)
    assert [s.status for s in third.shared] == ["up-to-date", "written"]
    assert len(spies["dfg"].calls) == 1 and not spies["sh"].calls


# --- reruns, the manifest, dry runs -----------------------------------------------------------


def test_ibl_outputs_are_recorded_and_skipped_when_up_to_date(maps, tmp_path, spies):
    recipe = {"outputs": [{"layout": "hcross", "size": 8, "format": "png"}],
              "ibl": [{"format": "ktx2", "size": 8, "irradiance_size": 4, "dfg_size": 4,
                       "quality": "fast", "name": "{stem}/{output}.{ext}"}]}
    out = tmp_path / "out"
    first = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert first.ok and first.outputs_written == 3         # the cross, the IBL set, the table
    (record,) = first.records
    (made,) = record.ibl
    assert made.status == "written" and made.layout == "ibl" and made.name == "sky/ibl.json"
    assert made.files == ("sky/specular.ktx2", "sky/irradiance.ktx2", "sky/ibl.json")
    assert made.bytes == sum((out / name).stat().st_size for name in made.files)
    assert "ibl" in record.timings
    book = load_manifest(out / "manifest.json")
    assert book[str(maps / "sky.exr")].ibl[0].settings_hash == made.settings_hash
    assert book.recipe["ibl"][0]["options"]["format"] == "ktx2"

    spies["specular"].calls.clear()
    again = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert again.records[0].status == "up-to-date" and not spies["specular"].calls
    # a changed table redoes its files only; the conversion stays
    recipe["ibl"][0]["irradiance_size"] = 2
    third = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert [o.status for o in third.records[0].outputs] == ["up-to-date"]
    assert [o.status for o in third.records[0].ibl] == ["written"]
    assert read_ktx2(out / "sky" / "irradiance.ktx2").levels[0].shape[1] == 2
    # a damaged file is redone; --force redoes everything
    (out / "sky" / "specular.ktx2").write_bytes(b"")
    assert pipeline.run(recipe, [maps / "sky.exr"], out).records[0].ibl[0].status == "written"
    forced = pipeline.run(recipe, [maps / "sky.exr"], out, force=True)
    assert forced.records[0].ibl[0].status == "written"
    assert forced.shared[0].status == "written"


def test_options_of_outputs_not_asked_for_redo_nothing(maps, tmp_path, spies):
    recipe = {"ibl": [{"only": ["irradiance"], "irradiance_size": 4, "quality": "fast"}]}
    out = tmp_path / "out"
    assert pipeline.run(recipe, [maps / "sky.exr"], out).ok
    assert len(spies["irradiance"].calls) == 1
    recipe["ibl"][0].update(sh_order=4, dfg_size=16, levels=2, dfg_name="other.exr")
    again = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert again.records[0].status == "up-to-date" and len(spies["irradiance"].calls) == 1
    recipe["ibl"][0]["only"] = ["irradiance", "sh"]           # asking for more redoes the set
    third = pipeline.run(recipe, [maps / "sky.exr"], out)
    assert third.records[0].ibl[0].status == "written" and len(spies["sh"].calls) == 1


def test_a_dry_run_plans_the_ibl_files_and_writes_nothing(maps, tmp_path, runner, spies):
    for spy in spies.values():
        spy.refuse = True
    path = _recipe("[[ibl]]\nformat = 'dds'\nsize = 8\ndfg_size = 4\n", tmp_path)
    out = tmp_path / "out"
    result = runner.invoke(cli, ["batch", str(maps / "sky.exr"), "-o", str(out),
                                 "--recipe", str(path), "--dry-run"], catch_exceptions=False)
    assert result.exit_code == 0, result.output + result.stderr
    assert "batch: write      dfg.exr  (dfg, size 4)" in result.output
    assert "write      sky_ibl/ibl.json  (ibl, size 8)" in result.output
    assert not out.exists() or not any(out.iterdir())


def test_a_failing_ibl_set_fails_its_input_only(maps, tmp_path):
    """Radiance HDR holds no alpha: a map with alpha fails, the batch goes on."""
    rgb = envmap.read(maps / "sky.exr").pixels
    alpha = np.ones(rgb.shape[:2] + (1,), np.float32)
    envmap.EnvironmentMap.from_array(np.concatenate([rgb, alpha], axis=-1), "latlong").write(
        tmp_path / "alpha.exr", dtype="float")
    recipe = {"ibl": [{"only": ["irradiance", "sh"], "irradiance_size": 4, "format": "hdr",
                       "quality": "fast"}]}
    result = pipeline.run(recipe, [tmp_path / "alpha.exr", maps / "sky.exr"], tmp_path / "out")
    statuses = {Path(r.path).stem: r.status for r in result.records}
    assert statuses == {"alpha": "failed", "sky": "converted"}
    failed = next(r for r in result.records if r.status == "failed")
    assert failed.ibl[0].status == "failed" and "4 channels" in failed.ibl[0].error
    assert "\n" not in failed.reason and not result.ok
    assert (tmp_path / "out" / "sky_ibl" / "irradiance.hdr").is_file()


# --- the shipped recipes --------------------------------------------------------------------


@pytest.mark.parametrize("engine, container, read", [("gltf", "ktx2", read_ktx2),
                                                      ("unity", "dds", read_dds)])
def test_the_shipped_recipes_make_ibl_files_through_the_command(runner, tmp_path, engine,
                                                                container, read):
    maps = tmp_path / "maps"
    maps.mkdir()
    _write_sky(maps / "sky.exr", width=128)
    recipe = load_shipped = RECIPES / f"{engine}.toml"
    out = tmp_path / "out"
    result = runner.invoke(cli, ["batch", str(maps), "-o", str(out), "--recipe", str(recipe)],
                           catch_exceptions=False)
    assert result.exit_code == 0, result.output + result.stderr
    (spec,) = pipeline.load_recipe(load_shipped).ibl
    options = spec.options
    assert options.preset == engine and options.format == container
    folder = out / engine
    files = {p.name for p in folder.rglob("*") if p.is_file()}
    assert {f"sky_specular.{container}", f"sky_irradiance.{container}", "sky_ibl.json",
            "dfg.exr"} <= files
    chain = read(folder / f"sky_specular.{container}").levels
    assert [level.shape[1] for level in chain] == [options.size >> k
                                                   for k in range(options.level_count)]
    record = json.loads((folder / "sky_ibl.json").read_text())
    assert record["preset"] == engine
    assert record["specular"]["mapping"] == ibl.mapping_for_preset(engine)
    assert record["dfg"]["file"] == "dfg.exr"
    book = load_manifest(out / "manifest.json")
    assert book[str(maps / "sky.exr")].ibl[0].status == "written"
    assert list(book.shared) == [f"{engine}/dfg.exr"]

"""``envmap ibl``: outputs for engines end to end, what ibl.json records, one-line errors."""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli

import envmap
import envmap.ibl as ibl
from envmap.io.dds import read_dds
from envmap.io.ktx2 import read_ktx2

SKY = Path(__file__).resolve().parent.parent / "samples" / "sky_latlong.exr"


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def run(runner: CliRunner, *args: str):
    return runner.invoke(cli, ["ibl", *args], catch_exceptions=False)


def test_gltf_ktx2_outputs(runner, tmp_path):
    out = tmp_path / "ibl"
    result = run(runner, str(SKY), "-o", str(out), "--preset", "gltf", "--format", "ktx2",
                 "--size", "32", "--quality", "fast", "--dfg-size", "16")
    assert result.exit_code == 0, result.output + result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["dfg.exr", "ibl.json", "irradiance.ktx2",
                                                    "specular.ktx2"]
    cube = read_ktx2(out / "specular.ktx2")
    assert [level.shape[1] for level in cube.levels] == [32, 16, 8]
    record = json.loads((out / "ibl.json").read_text())
    assert record["preset"] == "gltf" and record["envmap_version"] == envmap.__version__
    assert record["specular"]["mapping"] == "linear"
    assert [lv["roughness"] for lv in record["specular"]["levels"]] == [0.0, 0.5, 1.0]
    assert record["sh"]["convention"] == "gltf"
    assert np.shape(record["sh"]["coefficients"]) == (9, 3)
    dfg = envmap.io.read_image(out / "dfg.exr")
    np.testing.assert_allclose(dfg.pixels[..., :2], ibl.dfg_table(16), atol=1e-6)


def test_unity_dds_outputs(runner, tmp_path):
    out = tmp_path / "ibl"
    result = run(runner, str(SKY), "-o", str(out), "--preset", "unity", "--format", "dds",
                 "--size", "32", "--levels", "3", "--quality", "fast", "--only",
                 "specular,irradiance")
    assert result.exit_code == 0, result.output + result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["ibl.json", "irradiance.dds",
                                                    "specular.dds"]
    cube = read_dds(out / "specular.dds")
    assert [level.shape[1] for level in cube.levels] == [32, 16, 8]
    record = json.loads((out / "ibl.json").read_text())
    assert record["specular"]["mapping"] == "unity"
    rho = [lv["roughness"] for lv in record["specular"]["levels"]]
    np.testing.assert_allclose(rho, ibl.level_roughness("unity", 3, 32))
    assert "sh" not in record and "dfg" not in record


def test_the_files_hold_what_the_library_makes(runner, tmp_path):
    out = tmp_path / "ibl"
    result = run(runner, str(SKY), "-o", str(out), "--format", "exr", "--size", "16",
                 "--roughness", "0,0.5,1", "--quality", "fast", "--only", "specular")
    assert result.exit_code == 0, result.output + result.stderr
    chain = ibl.specular(envmap.read(SKY), 16, roughness=[0, 0.5, 1], quality="fast")
    for k, level in enumerate(chain):
        written = envmap.read(out / f"specular_{k}.exr")
        assert written.layout == "vstrip"
        np.testing.assert_allclose(written.convert("faces").pixels, level.pixels, rtol=1e-6)
    record = json.loads((out / "ibl.json").read_text())
    assert record["specular"]["mapping"] == "given"


def test_only_sh_computes_nothing_else(runner, tmp_path):
    out = tmp_path / "ibl"
    result = run(runner, str(SKY), "-o", str(out), "--only", "sh", "--sh-order", "3")
    assert result.exit_code == 0, result.output + result.stderr
    assert [p.name for p in out.iterdir()] == ["ibl.json"]
    record = json.loads((out / "ibl.json").read_text())
    assert np.shape(record["sh"]["coefficients"]) == (16, 3)
    want = ibl.sh_coefficients(envmap.read(SKY), 3)
    np.testing.assert_allclose(record["sh"]["coefficients"], want, rtol=1e-9)


@pytest.mark.parametrize("args, message", [
    (["--roughness", "0,2"], "roughness"),
    (["--only", "glossy"], "glossy"),
    (["--format", "ktx2", "--size", "48"], "power of two"),
    (["--levels", "9", "--size", "32"], "at most"),
])
def test_bad_options_are_one_line_and_status_2(runner, tmp_path, args, message):
    result = run(runner, str(SKY), "-o", str(tmp_path / "out"), *args)
    assert result.exit_code == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_existing_outputs_are_kept_without_overwrite(runner, tmp_path):
    out = tmp_path / "ibl"
    args = [str(SKY), "-o", str(out), "--only", "sh"]
    assert run(runner, *args).exit_code == 0
    before = (out / "ibl.json").read_text()
    result = run(runner, *args)
    assert result.exit_code == 2 and "--overwrite" in result.stderr
    assert (out / "ibl.json").read_text() == before
    assert run(runner, *args, "--overwrite").exit_code == 0

"""``envmap batch`` end to end: options, exit codes, the sample recipe, kills and reruns, Dask.

The kill tests run the batch in a real subprocess, stop it with SIGKILL,
SIGINT or SIGTERM in the middle of its work, check that every output on disk
is complete and right, then rerun it and check that it completes the rest.
"""

from __future__ import annotations

import errno
import inspect
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli

import envmap
import envmap.io
import envmap.pipeline.runner as runner_module
from envmap import pipeline
from envmap.pipeline import hash_file, load_manifest

from .test_pipeline import (
    SAMPLES,
    hidden_temporaries,
    visible_files,
    write_latlong,
    write_square_without_layout,
)

ENVMAP = [sys.executable, "-c", "from envmap_cli.main import cli; cli(prog_name='envmap')"]
"""The command line in a fresh interpreter (as the installed ``envmap`` script runs it)."""


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    maps = tmp_path / "maps"
    write_latlong(maps / "one.exr", seed=1)
    write_latlong(maps / "two.exr", seed=2)
    (maps / "readme.txt").write_text("not a map")
    return maps


# --- options and exit codes ---------------------------------------------------------------


def test_help_imports_neither_numba_nor_dask():
    code = ("import sys\nfrom envmap_cli.main import cli\n"
            "for args in (['--help'], ['batch', '--help']):\n"
            "    try:\n        cli(args, prog_name='envmap')\n"
            "    except SystemExit:\n        pass\n"
            "print(sorted(m for m in ('numba', 'dask', 'distributed') if m in sys.modules),"
            " file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0
    assert done.stderr.strip() == "[]"
    assert "envmap batch [OPTIONS] INPUTS..." in done.stdout


def test_batch_without_a_recipe(runner, folder, tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(cli, ["batch", str(folder), "-o", str(out), "--to", "hcross",
                                 "--size", "8", "--format", "png", "--name",
                                 "{layout}/{stem}_{size}.{ext}"])
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in (out / "hcross").iterdir()) == ["one_8.png", "two_8.png"]
    assert "2 converted, 1 skipped (1 not converted), 0 failed" in result.stderr
    again = runner.invoke(cli, ["batch", str(folder), "-o", str(out), "--to", "hcross",
                                "--size", "8", "--format", "png", "--name",
                                "{layout}/{stem}_{size}.{ext}"])
    assert "0 converted, 3 skipped (2 up to date, 1 not converted)" in again.stderr


@pytest.mark.parametrize("args, fragment", [
    (["--recipe", "r.toml", "--size", "8", "--quality", "best"],
     "--recipe and --size, --quality conflict"),
    ([], "give the outputs: --recipe RECIPE.toml, or --to LAYOUT"),
    (["--to", "latlong", "--size", "33"], "must be even"),
    (["--to", "hcross", "--format", "png", "--dtype", "half"],
     "--dtype must be one of uint8, uint16 for png files"),
    (["--to", "hcross", "--name", "../{stem}.{ext}"], "inside OUTDIR"),
    (["--to", "hcross", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "--jobs and --scheduler conflict"),
    (["--recipe", "bad.toml"], "bad.toml:2: [[outputs]] #1: `layout` must be one of"),
    (["--recipe", "missing.toml"], "cannot read the recipe"),
])
def test_usage_errors_are_one_line_and_exit_2(runner, folder, tmp_path, args, fragment):
    (tmp_path / "r.toml").write_text("[[outputs]]\nlayout = 'hcross'\n")
    (tmp_path / "bad.toml").write_text("[[outputs]]\nlayout = 'cross'\n")
    args = [str(tmp_path / a) if a.endswith(".toml") else a for a in args]
    result = runner.invoke(cli, ["batch", str(folder), "-o", str(tmp_path / "out"), *args])
    assert result.exit_code == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envmap: error: ")
    assert fragment in lines[0]
    assert not (tmp_path / "out").exists() or not visible_files(tmp_path / "out")


def test_missing_inputs_exit_2(runner, tmp_path):
    result = runner.invoke(cli, ["batch", str(tmp_path / "nope"), "-o", str(tmp_path / "out"),
                                 "--to", "hcross"])
    assert result.exit_code == 2
    assert result.stderr.strip() == f"envmap: error: {tmp_path / 'nope'}: no such file or folder"


def _one_error_line(result) -> str:
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envmap: error: "), result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def _tree(root: Path) -> list[str]:
    return sorted(str(path.relative_to(root)) for path in root.rglob("*"))


def test_outdir_inside_a_file_is_one_line_and_creates_nothing(runner, folder, tmp_path):
    (tmp_path / "f").write_text("a file")
    before = _tree(tmp_path)
    result = runner.invoke(cli, ["batch", str(folder / "one.exr"), "-o", str(tmp_path / "f/sub"),
                                 "--to", "hcross"])
    assert result.exit_code == 2
    assert _one_error_line(result) == (f"envmap: error: {tmp_path / 'f/sub'}: cannot create "
                                       f"OUTDIR: expected a folder at '{tmp_path / 'f'}', found a "
                                       "file")
    assert _tree(tmp_path) == before


def test_outdir_that_is_a_file_is_one_line(runner, folder, tmp_path):
    (tmp_path / "f").write_text("a file")
    result = runner.invoke(cli, ["batch", str(folder / "one.exr"), "-o", str(tmp_path / "f"),
                                 "--to", "hcross"])
    assert result.exit_code == 2
    assert _one_error_line(result) == (f"envmap: error: {tmp_path / 'f'}: OUTDIR must be a "
                                       "folder; found a file")


def test_outdir_in_a_read_only_folder_is_one_line_and_creates_nothing(runner, folder, tmp_path,
                                                                      monkeypatch):
    """os.access says what the system would; root passes it, so it is asked here."""
    readonly = tmp_path / "ro"
    readonly.mkdir()
    real_access = os.access
    monkeypatch.setattr(runner_module.os, "access", lambda path, mode: (
        False if Path(path) == readonly else real_access(path, mode)))
    before = _tree(tmp_path)
    result = runner.invoke(cli, ["batch", str(folder / "one.exr"), "-o",
                                 str(readonly / "batch/deeper"), "--to", "hcross"])
    assert result.exit_code == 2
    assert _one_error_line(result) == (
        f"envmap: error: {readonly / 'batch/deeper'}: cannot create OUTDIR: expected a folder "
        f"this user can write in at '{readonly}', found a read-only folder")
    assert _tree(tmp_path) == before


def test_a_read_only_outdir_is_one_line(runner, folder, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    real_access = os.access
    monkeypatch.setattr(runner_module.os, "access", lambda path, mode: (
        False if Path(path) == out else real_access(path, mode)))
    result = runner.invoke(cli, ["batch", str(folder / "one.exr"), "-o", str(out), "--to",
                                 "hcross"])
    assert result.exit_code == 2
    assert _one_error_line(result) == (
        f"envmap: error: {out}: OUTDIR is not writable: expected a folder this user can write "
        "in, found a read-only folder")
    assert _tree(out) == []


@pytest.mark.parametrize("code, found", [(errno.EACCES, "a read-only folder"),
                                         (errno.EROFS, "a read-only file system")])
def test_a_mkdir_refused_by_the_system_is_one_line_and_creates_nothing(runner, folder, tmp_path,
                                                                       monkeypatch, code, found):
    """What the checks cannot see (ACLs, a read-only mount): mkdir's own refusal."""
    real_mkdir = os.mkdir
    made: list = []

    def mkdir(path, *args, **kwargs):
        if made:
            raise OSError(code, os.strerror(code), str(path))
        made.append(path)
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", mkdir)
    before = _tree(tmp_path)
    result = runner.invoke(cli, ["batch", str(folder / "one.exr"), "-o", str(tmp_path / "a/b"),
                                 "--to", "hcross"])
    assert result.exit_code == 2
    assert _one_error_line(result) == (
        f"envmap: error: {tmp_path / 'a/b'}: cannot create OUTDIR: expected a folder this user "
        f"can write in at '{tmp_path / 'a'}', found {found}")
    assert _tree(tmp_path) == before


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes into read-only folders; the mocked tests above cover it")
def test_outdir_in_a_really_read_only_folder(folder, tmp_path):
    readonly = tmp_path / "ro"
    readonly.mkdir()
    readonly.chmod(0o555)
    try:
        done = subprocess.run([*ENVMAP, "batch", str(folder / "one.exr"), "-o",
                               str(readonly / "batch"), "--to", "hcross"],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 2
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "found a read-only folder" in lines[0], done.stderr
        assert list(readonly.iterdir()) == []
    finally:
        readonly.chmod(0o755)


def test_a_batch_that_stops_before_its_work_leaves_no_new_folder(runner, tmp_path):
    result = runner.invoke(cli, ["batch", str(tmp_path / "nope"), "-o", str(tmp_path / "new/out"),
                                 "--to", "hcross"])
    assert result.exit_code == 2
    assert not (tmp_path / "new").exists()


def test_failed_inputs_are_reported_and_exit_1(runner, folder, tmp_path):
    write_square_without_layout(folder / "square.exr")
    result = runner.invoke(cli, ["batch", str(folder), str(folder / "readme.txt"), "-o",
                                 str(tmp_path / "out"), "--to", "latlong", "--size", "16"])
    assert result.exit_code == 1
    errors = [line for line in result.stderr.splitlines() if line.startswith("envmap: error:")]
    assert any("square.exr: " in line and "--from" in line for line in errors)
    assert any("readme.txt: not an image file" in line for line in errors)
    assert "2 converted, 0 skipped, 2 failed" in result.stderr
    assert (tmp_path / "out/one_latlong.exr").exists()
    # --from names the layout of every input.
    fixed = runner.invoke(cli, ["batch", str(folder / "square.exr"), "-o", str(tmp_path / "out"),
                                "--to", "latlong", "--size", "16", "--from", "mirrorball"])
    assert fixed.exit_code == 0, fixed.stderr


def test_dry_run_prints_the_plan(runner, folder, tmp_path):
    result = runner.invoke(cli, ["batch", str(folder), "-o", str(tmp_path / "out"), "--to",
                                 "vstrip", "--size", "4", "--dry-run"])
    assert result.exit_code == 0, result.stderr
    assert "one.exr: planned (latlong 64x32)" in result.stdout
    assert "write      one_vstrip.exr  (vstrip, size 4)" in result.stdout
    assert "readme.txt: skipped: not an image file" in result.stdout
    assert not (tmp_path / "out").exists()


# --- the sample recipe, as the README runs it ------------------------------------------------


def test_sample_recipe_with_two_workers(tmp_path):
    out = tmp_path / "out"
    command = [*ENVMAP, "batch", "samples/", "-o", str(out), "--recipe", "samples/recipe.toml",
               "--jobs", "2"]
    done = subprocess.run(command, cwd=SAMPLES.parent, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    images = {"sky_latlong.exr", "sky_mirrorball.exr", "sky_hcross.png",
              "orientation_latlong.png"}
    manifest = load_manifest(out / "manifest.json")
    records = {Path(record.path).name: record for record in manifest}
    others = set(records) - images  # make_samples.py, recipe.toml, ...
    assert {"make_samples.py", "recipe.toml"} <= others
    assert all(records[name].status == "converted" for name in images)
    assert all(records[name].status == "skipped" and "not an image file" in records[name].reason
               for name in others)
    assert f"4 converted, {len(others)} skipped ({len(others)} not converted), 0 failed" in \
        done.stderr
    ball = records["sky_mirrorball.exr"]
    assert ball.layout == "mirrorball" and ball.hash == hash_file(SAMPLES / "sky_mirrorball.exr")[0]
    assert [o.name for o in ball.outputs] == [
        "engine/sky_mirrorball_cube.exr", "preview/sky_mirrorball_cross.png",
        "thumbs/sky_mirrorball_ball_256.png", "tool/sky_mirrorball_latlong_128.exr"]
    for output in ball.outputs:
        assert (out / output.name).stat().st_size == output.bytes
    assert (ball.outputs[0].width, ball.outputs[0].height) == (256, 1536)
    assert envmap.io.read_image(out / "engine/sky_mirrorball_cube.exr").source_dtype == "float"
    assert not hidden_temporaries(out)
    again = subprocess.run(command, cwd=SAMPLES.parent, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert (f"0 converted, {4 + len(others)} skipped (4 up to date, {len(others)} not "
            "converted)") in again.stderr


# --- killing and rerunning ------------------------------------------------------------------

KILL_RECIPE = """\
[[outputs]]
layout = "latlong"
size = 1024
format = "exr"
dtype = "float"
compression = "none"
name = "big/{stem}.{ext}"

[[outputs]]
layout = "vstrip"
size = 64
name = "cube/{stem}.{ext}"

[[outputs]]
layout = "hcross"
size = 16
name = "cross/{stem}.png"
"""
"""Each input gives a large uncompressed float EXR, so writes take long enough to be caught."""

KILL_INPUTS = 8


@pytest.fixture(scope="module")
def kill_setup(tmp_path_factory):
    """Inputs, recipe, and the reference outputs of an uninterrupted batch."""
    root = tmp_path_factory.mktemp("kill")
    for number in range(KILL_INPUTS):
        write_latlong(root / "maps" / f"map{number}.exr", seed=number, size=256)
    recipe = root / "recipe.toml"
    recipe.write_text(KILL_RECIPE)
    reference = root / "reference"
    assert pipeline.run(recipe, [root / "maps"], reference).ok
    pixels = {str(p.relative_to(reference)): envmap.io.read_image(p).pixels
              for p in visible_files(reference) if p.suffix != ".json"}
    return root, recipe, pixels


def _start(root: Path, recipe: Path, out: Path, jobs: int, log: Path) -> subprocess.Popen:
    # Output goes to a file, not a pipe: a pipe would also wait for the workers.
    with open(log, "w") as stream:
        return subprocess.Popen([*ENVMAP, "-q", "batch", str(root / "maps"), "-o", str(out),
                                 "--recipe", str(recipe), "--jobs", str(jobs)],
                                stdout=stream, stderr=stream)


def _descendants(process: subprocess.Popen) -> list:
    psutil = pytest.importorskip("psutil")
    try:
        return psutil.Process(process.pid).children(recursive=True)
    except psutil.NoSuchProcess:  # pragma: no cover
        return []


def _wait_for_descendants(children, timeout: float = 30.0) -> None:
    """Every worker and helper process of a killed batch goes away by itself."""
    psutil = pytest.importorskip("psutil")
    _, alive = psutil.wait_procs(children, timeout=timeout)
    assert not alive, f"processes left behind: {alive}"


def _wait_for_work(process: subprocess.Popen, out: Path, timeout: float = 120.0) -> None:
    """Return once an output is complete and another is being written (or soon after)."""
    deadline = time.monotonic() + timeout
    complete_since = None
    while time.monotonic() < deadline and process.poll() is None:
        if out.exists():
            visible = [p for p in visible_files(out) if p.suffix != ".json"]
            if visible and complete_since is None:
                complete_since = time.monotonic()
            if visible and hidden_temporaries(out):
                return
            if complete_since is not None and time.monotonic() - complete_since > 0.5:
                return
        time.sleep(0.001)
    assert process.poll() is None, "the batch finished before it could be interrupted"


def _check_outputs(out: Path, reference: dict[str, np.ndarray]) -> set[str]:
    """Every output on disk is complete and equals the reference; return their names."""
    found = set()
    for path in visible_files(out):
        if path.suffix == ".json":
            continue
        name = str(path.relative_to(out))
        assert name in reference, name
        np.testing.assert_array_equal(envmap.io.read_image(path).pixels, reference[name],
                                      err_msg=name)
        found.add(name)
    return found


def _rerun_and_check(root, recipe, out, reference, previously_done: set[str]) -> None:
    done = subprocess.run([*ENVMAP, "batch", str(root / "maps"), "-o", str(out),
                           "--recipe", str(recipe)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert _check_outputs(out, reference) == set(reference)
    assert not hidden_temporaries(out)
    manifest = load_manifest(out / "manifest.json")
    assert len(manifest) == KILL_INPUTS
    for record in manifest:
        assert record.status in ("converted", "up-to-date")
        assert record.hash == hash_file(record.key)[0]
        for output in record.outputs:
            assert (out / output.name).stat().st_size == output.bytes
    up_to_date = {record.path for record in manifest if record.status == "up-to-date"}
    for path in up_to_date:
        stem = Path(path).stem
        assert f"big/{stem}.exr" in previously_done


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigkill_leaves_no_partial_outputs_and_a_rerun_completes(kill_setup, tmp_path, jobs):
    root, recipe, reference = kill_setup
    out = tmp_path / "out"
    process = _start(root, recipe, out, jobs, tmp_path / "log")
    _wait_for_work(process, out)
    children = _descendants(process)
    process.send_signal(signal.SIGKILL)
    assert process.wait(timeout=60) == -signal.SIGKILL
    _wait_for_descendants(children)
    done = _check_outputs(out, reference)
    assert done != set(reference)  # it was stopped part way
    if (out / "manifest.json").exists():
        json.loads((out / "manifest.json").read_text())  # never half written
    _rerun_and_check(root, recipe, out, reference, done)


@pytest.mark.parametrize("jobs, sent", [(1, signal.SIGINT), (2, signal.SIGTERM)])
def test_interrupt_cleans_up_saves_the_manifest_and_a_rerun_goes_on(kill_setup, tmp_path, jobs,
                                                                    sent):
    root, recipe, reference = kill_setup
    out = tmp_path / "out"
    process = _start(root, recipe, out, jobs, tmp_path / "log")
    _wait_for_work(process, out)
    children = _descendants(process)
    process.send_signal(sent)
    assert process.wait(timeout=120) == 128 + sent, (tmp_path / "log").read_text()  # 130, 143
    _wait_for_descendants(children)
    assert "interrupted" in (tmp_path / "log").read_text()
    assert not hidden_temporaries(out)
    done = _check_outputs(out, reference)
    manifest = load_manifest(out / "manifest.json")
    assert manifest.last_run["interrupted"] is True
    recorded = {output.name for record in manifest for output in record.outputs}
    assert recorded <= done and len(manifest) < KILL_INPUTS
    _rerun_and_check(root, recipe, out, reference, done)


# --- Dask --------------------------------------------------------------------------------


def test_batch_on_a_dask_cluster_over_tcp(folder, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1", scheduler_port=0,
                                  dashboard_address=":0") as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        done = subprocess.run([*ENVMAP, "batch", str(folder), "-o", str(out), "--to", "vstrip",
                               "--size", "8", "--scheduler", address],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        assert "2 converted, 1 skipped" in done.stderr
    manifest = load_manifest(out / "manifest.json")
    assert manifest.last_run["scheduler"] == address
    # The cluster's worker (threads of this test process) did the work, not the client.
    assert {record.worker.rsplit(":", 1)[1] for record in manifest
            if record.status == "converted"} == {str(os.getpid())}
    assert envmap.read(out / "one_vstrip.exr").size == 8


def test_unreachable_scheduler_is_an_error(runner, folder, tmp_path):
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = runner.invoke(cli, ["batch", str(folder), "-o", str(tmp_path / "out"), "--to",
                                     "vstrip", "--scheduler", "tcp://127.0.0.1:9"])
    assert result.exit_code == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in result.stderr


def test_a_script_without_a_main_guard_fails_cleanly(folder, tmp_path):
    """Workers import the main script; run() refuses to start a batch there."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from envmap import pipeline\n"
        f"result = pipeline.run({{'outputs': [{{'layout': 'hcross', 'size': 8}}]}}, "
        f"[{str(folder / 'one.exr')!r}, {str(folder / 'two.exr')!r}], {str(tmp_path / 'out')!r}, "
        "jobs=2)\n"
        "print(result.summary())\n"
        "print(result.failed[0].reason)\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "0 converted, 0 skipped, 2 failed" in done.stdout
    assert 'if __name__ == "__main__"' in done.stdout

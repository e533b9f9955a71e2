"""SIGINT and SIGTERM end every command promptly, with 130 / 143, one line, and no file left.

Signals are sent at start-up (while the program imports its modules: the
moment is told by NumPy's extension appearing in the process's memory map)
and in the middle of a large write (the moment is told by the hidden
temporary file appearing).  After each, the output folder must be exactly
as before: no partial output, no ``.NAME.tmp-<hex>`` file.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ._run import ENV, ENVMAP, listing

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
SKY = SAMPLES / "sky_latlong.exr"

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc to time the signals")


def _commands(out: Path) -> dict[str, list[str]]:
    return {
        "convert": ["convert", str(SKY), str(out / "sky.exr"), "--to", "hcross", "--size", "64"],
        "info": ["info", str(SKY)],
        "render": ["render", str(SAMPLES / "torus_knot.ply"), str(SKY), "-o",
                   str(out / "knot.png"), "--resolution", "64x64"],
        "batch": ["batch", str(SKY), "-o", str(out / "batch"), "--to", "hcross", "--size", "8"],
    }


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([*ENVMAP, *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=ENV)


def _wait_for(condition, process: subprocess.Popen, timeout: float = 120.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if condition():
            return True
        time.sleep(0.0005)
    return False


def _importing_numpy(process: subprocess.Popen) -> bool:
    try:
        return "_multiarray_umath" in Path(f"/proc/{process.pid}/maps").read_text()
    except OSError:
        return False


def _finish(process: subprocess.Popen, sent: int) -> str:
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + sent, stderr  # 130 for SIGINT, 143 for SIGTERM
    lines = stderr.splitlines()
    assert "Traceback" not in stderr, stderr
    return "\n".join(lines)


@pytest.mark.parametrize("sent", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", ["convert", "info", "render", "batch"])
def test_a_signal_at_start_up(tmp_path, command, sent):
    out = tmp_path / "out"
    out.mkdir()
    process = _start(_commands(out)[command], tmp_path)
    assert _wait_for(lambda: _importing_numpy(process), process), "the program ended first"
    process.send_signal(sent)
    stderr = _finish(process, sent)
    assert stderr == f"envmap: interrupted ({signal.Signals(sent).name})"
    assert listing(out) == []


SCRIPT = Path(sys.executable).with_name("envmap")
"""The installed console script, which imports the command group as a module."""


@pytest.mark.skipif(not SCRIPT.exists(), reason="the envmap script is not installed here")
@pytest.mark.parametrize("sent", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_at_start_up_of_the_installed_script(tmp_path, sent):
    out = tmp_path / "out"
    out.mkdir()
    process = subprocess.Popen([str(SCRIPT), *_commands(out)["convert"]], cwd=tmp_path,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               env=ENV)
    assert _wait_for(lambda: _importing_numpy(process), process), "the program ended first"
    process.send_signal(sent)
    assert _finish(process, sent) == f"envmap: interrupted ({signal.Signals(sent).name})"
    assert listing(out) == []


def _temporaries(folder: Path) -> list[str]:
    return [name for name in listing(folder) if ".tmp-" in name]


def _signal_during_write(tmp_path: Path, args: list[str], sent: int, out: Path) -> str:
    process = _start(args, tmp_path)
    caught = _wait_for(lambda: bool(_temporaries(out)), process, timeout=300)
    if not caught:
        process.communicate(timeout=60)
        pytest.fail("the write was over before it could be interrupted")
    process.send_signal(sent)
    return _finish(process, sent)


@pytest.mark.parametrize("sent", [
    pytest.param(signal.SIGTERM, id="SIGTERM"),
    pytest.param(signal.SIGINT, id="SIGINT", marks=pytest.mark.slow),
])
def test_a_signal_during_a_large_convert_write_leaves_nothing(tmp_path, sent):
    out = tmp_path / "out"
    out.mkdir()
    args = ["convert", str(SKY), str(out / "big.exr"), "--to", "latlong", "--size", "4096",
            "--quality", "fast", "--dtype", "float"]
    stderr = _signal_during_write(tmp_path, args, sent, out)
    assert stderr.splitlines()[-1] == f"envmap: interrupted ({signal.Signals(sent).name})"
    assert listing(out) == []


@pytest.mark.slow
@pytest.mark.parametrize("sent", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_a_large_render_write_leaves_nothing(tmp_path, sent):
    out = tmp_path / "out"
    out.mkdir()
    args = ["render", str(SAMPLES / "torus_knot.ply"), str(SKY), "-o", str(out / "knot.exr"),
            "--resolution", "4096x4096"]
    _signal_during_write(tmp_path, args, sent, out)
    assert listing(out) == []


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.parametrize("sent", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_a_batch_and_its_workers_during_a_write(tmp_path, sent, jobs):
    """The whole process group gets the signal, as from a terminal or a service manager."""
    out = tmp_path / "out"
    inputs = tmp_path / "maps"
    inputs.mkdir()
    for number in range(3):
        (inputs / f"sky{number}.exr").write_bytes(SKY.read_bytes())
    args = ["-q", "batch", str(inputs), "-o", str(out), "--to", "latlong", "--size", "4096",
            "--quality", "fast", "--dtype", "float", "--jobs", str(jobs)]
    process = subprocess.Popen([*ENVMAP, *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, env=ENV,
                               start_new_session=True)
    caught = _wait_for(lambda: bool(_temporaries(out)), process, timeout=300)
    assert caught, "the batch finished before it could be interrupted"
    os.killpg(process.pid, sent)
    _finish(process, sent)
    time.sleep(0.5)  # workers leave after the batch process
    assert _temporaries(out) == []

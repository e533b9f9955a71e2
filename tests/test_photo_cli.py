"""``envmap ball``: the sample bracket end to end, views, and one-line errors."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli

import envmap
from envmap.io import read_image, write_image
from envmap.testing.photograph import Shot, backdrop, expose, sky, take_photograph, with_photographer

ROOT = Path(__file__).resolve().parent.parent
BRACKET = sorted((ROOT / "samples" / "bracket").glob("*.jpg"))
SAMPLE_CENTRE, SAMPLE_RADIUS = (350.0, 228.0), 200.0
"""The true ball of samples/bracket (samples/make_bracket.py's SHOT)."""


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def _circle(stderr: str) -> tuple[float, float, float]:
    found = re.search(r"ball at centre \(([\d.]+), ([\d.]+)\), radius ([\d.]+) px", stderr)
    assert found, stderr
    return tuple(float(v) for v in found.groups())  # type: ignore[return-value]


def assert_one_line_error(result, *words: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("envmap: error: "), result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in result.output


def test_the_sample_bracket_becomes_a_probe(runner, tmp_path):
    assert len(BRACKET) == 4
    out, preview = tmp_path / "probe.exr", tmp_path / "probe.png"
    result = runner.invoke(cli, ["ball", *map(str, BRACKET), "-o", str(out), "--fov", "40",
                                 "--size", "256", "--preview", str(preview)])
    assert result.exit_code == 0, result.output
    cx, cy, r = _circle(result.stderr)
    assert abs(cx - SAMPLE_CENTRE[0]) < 0.5 and abs(cy - SAMPLE_CENTRE[1]) < 0.5
    assert abs(r - SAMPLE_RADIUS) < 0.5
    assert "4 exposures over 9.0 stops" in result.stderr
    assert "distance 4.51 ball radii" in result.stderr
    assert "not seen: the" in result.stderr and "alpha 0 there" in result.stderr
    env = envmap.read(out)
    assert env.layout == "latlong" and env.pixels.shape == (128, 256, 4)
    dirs, _ = envmap.texel_directions("latlong", 256)
    behind = dirs[..., 2] < -0.99
    assert np.all(env.pixels[..., 3][behind] == 0.0)
    assert preview.exists()


def test_a_given_circle_and_another_layout(runner, tmp_path):
    out = tmp_path / "probe.exr"
    result = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(out), "--fov", "40",
                                 "--circle", "350,228,200", "--to", "angular", "--size", "128"])
    assert result.exit_code == 0, result.output
    assert "ball given at centre (350.00, 228.00), radius 200.00 px" in result.stderr
    assert envmap.read(out, layout="angular").pixels.shape == (128, 128, 4)


def test_a_given_circle_outside_the_frame_is_refused(runner, tmp_path):
    result = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(tmp_path / "o.exr"), "--fov", "40",
                                 "--circle", "100,228,200"])
    assert_one_line_error(result, BRACKET[0].name, "partly outside")


def test_formats_without_alpha_need_drop_alpha(runner, tmp_path):
    out = tmp_path / "probe.hdr"
    refused = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(out), "--fov", "40"])
    assert_one_line_error(refused, "probe.hdr", "--drop-alpha")
    result = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(out), "--fov", "40",
                                 "--size", "64", "--drop-alpha"])
    assert result.exit_code == 0, result.output
    assert envmap.read(out).pixels.shape == (32, 64, 3)


def test_two_views_merge_on_the_command_line(runner, tmp_path):
    files = []
    for yaw in (0.0, 90.0):
        shot = Shot(width=320, height=240, fov=40.0, centre=(160.0, 120.0), radius_px=100.0, yaw=yaw)
        photo = take_photograph(with_photographer(sky, yaw), shot, supersample=1)
        path = tmp_path / f"view{int(yaw)}.exr"
        write_image(path, expose(photo, 1.0 / 8.0))
        files.append(str(path))
    out = tmp_path / "merged.exr"
    result = runner.invoke(cli, ["ball", files[0], "--view", files[1], "--yaw", "90", "--no-align",
                                 "-o", str(out), "--fov", "40", "--size", "256"])
    assert result.exit_code == 0, result.output
    assert "views at yaws 0.00, 90.00 deg; 100.0% of the sphere covered" in result.stderr
    assert envmap.read(out).pixels[..., 3].min() == 1.0


def test_no_ball_is_one_line(runner, tmp_path):
    clutter = tmp_path / "clutter.exr"
    write_image(clutter, backdrop(240, 320, seed=4).astype(np.float32))
    result = runner.invoke(cli, ["ball", str(clutter), "-o", str(tmp_path / "o.exr"), "--fov", "40"])
    assert_one_line_error(result, "clutter.exr", "--circle")
    assert not (tmp_path / "o.exr").exists()


def test_a_camera_is_required(runner, tmp_path):
    result = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(tmp_path / "o.exr")])
    assert_one_line_error(result, BRACKET[0].name, "--fov")


def test_a_bracket_needs_times(runner, tmp_path):
    paths = []
    for k in range(2):
        path = tmp_path / f"e{k}.exr"
        write_image(path, np.full((32, 32, 3), 0.1 * (k + 1), dtype=np.float32))
        paths.append(str(path))
    result = runner.invoke(cli, ["ball", *paths, "-o", str(tmp_path / "o.exr"), "--fov", "40"])
    assert_one_line_error(result, "e0.exr", "--times")


@pytest.mark.parametrize("args, words", [
    (["--circle", "1,2"], ["CX,CY,R"]),
    (["--times", "1/0"], ["seconds"]),
    (["--focal-mm", "50"], ["--sensor-mm"]),
    (["--fov", "40", "--orthographic"], ["one camera"]),
    (["--fov", "-3"], ["> 0"]),
])
def test_bad_options_are_one_line(runner, tmp_path, args, words):
    result = runner.invoke(cli, ["ball", str(BRACKET[0]), "-o", str(tmp_path / "o.exr"), *args])
    assert_one_line_error(result, *words)


def test_exposure_times_come_from_exif():
    data = read_image(BRACKET[0])
    assert float(data.metadata["ExposureTime"]) in (1.0, 1 / 8, 1 / 64, 1 / 512)

"""The ``envmap`` command line: conversions, ``info``, and one-line errors (exit 2)."""

from __future__ import annotations

import inspect
import json
import math
import os
import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli.main import cli
from envmap_cli.options import parse_rotation

import envmap
import envmap.io

SIZE = 32
"""Lat-long width of the test inputs (face edge 8): small, so the suite stays fast."""


@pytest.fixture
def runner() -> CliRunner:
    # click < 8.2 mixes stderr into stdout unless told not to.
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def direction_map(layout: str = "latlong", size: int = SIZE, encode: bool = False):
    """A map whose texels hold their own direction (or (d + 1) / 2 with ``encode``)."""
    dirs, _ = envmap.texel_directions(layout, size)
    return envmap.EnvironmentMap.from_array((dirs + 1) / 2 if encode else dirs, layout)


def write_map(path: Path, env, **options) -> Path:
    env.write(path, **options)
    return path


def listing(directory: Path) -> list[str]:
    """Every entry of a directory, hidden temporary files included."""
    return sorted(os.listdir(directory))


def assert_decodes_to_directions(env, encoded: bool, tolerance: float) -> None:
    """Each valid texel's value is the direction it sees (resampling a smooth field)."""
    dirs, valid = env.directions()
    values = env.pixels[..., :3].astype(np.float64)
    if encoded:
        values = values * 2 - 1
    error = np.linalg.norm(values[valid] - dirs[valid], axis=-1)
    assert np.median(error) < tolerance / 4
    assert np.max(error) < tolerance


# --- conversions ----------------------------------------------------------------


CONVERSIONS = [
    # (input layout, input file, extra args, output layout, output file, bound on the
    # direction error: linear interpolation of directions at 8-32 texels, plus 8-bit
    # sRGB steps of up to ~0.01 in linear values near 1 for the PNG/TIFF cases)
    ("latlong", "sky.exr", [], "hcross", "cross.png", 0.1),
    ("latlong", "sky.exr", ["--size", "8"], "faces", "face_{face}.exr", 0.05),
    ("faces", "in_{face}.exr", [], "vcross", "cross.exr", 0.05),
    ("hcross", "cross.png", [], "latlong", "sky.exr", 0.15),
    ("latlong", "sky.exr", ["--preset", "gl"], "hstrip", "strip.png", 0.1),
    ("latlong", "sky.exr", [], "vstrip", "strip.tif", 0.1),
    ("vstrip", "strip.exr", ["--size", "32"], "mirrorball", "ball.exr", 0.3),
]


@pytest.mark.parametrize("src_layout, src_name, extra, dst_layout, dst_name, tolerance",
                         CONVERSIONS)
def test_convert_round_trip(runner, tmp_path, src_layout, src_name, extra, dst_layout,
                            dst_name, tolerance):
    src, dst = tmp_path / src_name, tmp_path / dst_name
    # Integer formats cannot hold negative values: store (d + 1) / 2 when one is involved.
    encoded = not {src.suffix, dst.suffix} <= {".exr"}
    write_map(src, direction_map(src_layout, 8 if src_layout != "latlong" else SIZE,
                                 encode=encoded))
    result = runner.invoke(cli, ["convert", str(src), str(dst), "--to", dst_layout, *extra])
    assert result.exit_code == 0, result.output
    out = envmap.read(dst, layout="mirrorball" if dst_layout == "mirrorball" else None)
    assert out.layout == dst_layout
    expected_size = envmap.natural_size(envmap.read(src), dst_layout)
    if "--size" in extra:
        expected_size = int(extra[extra.index("--size") + 1])
    assert out.size == expected_size
    height, width = envmap.get_projection(dst_layout).image_shape(expected_size)
    assert out.image.shape == (height, width, 3)
    if dst_layout == "faces":
        assert sorted(p.name for p in tmp_path.glob("face_*.exr")) == sorted(
            f"face_{name}.exr" for name in ("px", "nx", "py", "ny", "pz", "nz"))
    if "--preset" in extra:
        assert out.preset == extra[extra.index("--preset") + 1]
    assert_decodes_to_directions(out, encoded, tolerance)


def test_rotate_yaw_moves_front_toward_plus_x(runner, tmp_path):
    src = write_map(tmp_path / "sky.exr", direction_map(), dtype="float")
    plain, rotated = tmp_path / "plain.exr", tmp_path / "rotated.exr"
    args = ["--to", "latlong", "--filter", "nearest", "--dtype", "float"]
    assert runner.invoke(cli, ["convert", str(src), str(plain), *args]).exit_code == 0
    result = runner.invoke(cli, ["convert", str(src), str(rotated), *args, "--rotate", "90,0,0"])
    assert result.exit_code == 0, result.output
    # Texel looking at +X: column u = 0.25 on the equator (the two rows around it).
    column, rows = SIZE // 4, [SIZE // 4 - 1, SIZE // 4]
    seen_plain = envmap.read(plain).pixels[rows, column].mean(axis=0)
    seen_rotated = envmap.read(rotated).pixels[rows, column].mean(axis=0)
    assert np.argmax(seen_plain) == 0  # without --rotate, +X shows +X...
    assert seen_rotated[2] > 0.95 and abs(seen_rotated[0]) < 0.2  # ...with it, what was at +Z
    # Everywhere: out(d) = in(R^T d), so R @ out(d) = d.
    out = envmap.read(rotated)
    dirs, _ = out.directions()
    undone = out.pixels @ envmap.rotation_matrix(90, 0, 0).T
    assert np.max(np.linalg.norm(undone - dirs, axis=-1)) < 0.15


def test_rotate_option_parses_three_angles():
    assert parse_rotation(None, None, "90, 0,-12.5") == (90.0, 0.0, -12.5)
    assert parse_rotation(None, None, None) is None
    for bad in ("90,0", "a,b,c", "1,2,3,4", "nan,0,0", "inf,0,0", ""):
        with pytest.raises(click.BadParameter, match="YAW,PITCH,ROLL"):
            parse_rotation(None, None, bad)


# --- info -----------------------------------------------------------------------


def test_info_json_flux_of_a_constant_map_is_four_pi(runner, tmp_path):
    ones = envmap.EnvironmentMap.from_array(np.ones((SIZE // 2, SIZE, 3)), "latlong")
    sky = write_map(tmp_path / "ones.exr", ones)
    cross = tmp_path / "ones_cross.exr"
    assert runner.invoke(cli, ["convert", str(sky), str(cross), "--to", "hcross"]).exit_code == 0
    result = runner.invoke(cli, ["info", str(sky), str(cross), "--json"])
    assert result.exit_code == 0, result.output
    reports = json.loads(result.stdout)
    assert [r["file"] for r in reports] == [str(sky), str(cross)]
    latlong, hcross = reports
    assert latlong["layout"] == "latlong" and hcross["layout"] == "hcross"
    assert (latlong["size"], latlong["width"], latlong["height"]) == (SIZE, SIZE, SIZE // 2)
    assert (hcross["size"], hcross["width"], hcross["height"]) == (8, 32, 24)
    assert latlong["dtype"] == "half" and latlong["channels"] == ["R", "G", "B"]
    assert latlong["min"] == latlong["max"] == [1.0, 1.0, 1.0]
    assert latlong["nan"] == latlong["inf"] == 0
    # 1.0 is exact in half and both layouts' texel solid angles are closed forms
    # summing to 4 pi, so only float64 summation error (~1e-13) remains; the
    # cross's values went through bilinear weights summing to 1 in float32
    # (~1e-7 relative).
    for report, tolerance in ((latlong, 1e-9), (hcross, 1e-5)):
        assert report["flux"] == pytest.approx([4 * math.pi] * 3, rel=tolerance)
        assert report["mean"] == pytest.approx([1.0] * 3, rel=tolerance)


def test_info_counts_non_finite_values_and_ranges_the_rest(runner, tmp_path):
    pixels = np.full((SIZE // 2, SIZE, 3), 2.0, dtype=np.float32)
    pixels[3, 4, 0] = np.nan
    pixels[5, 6, 1] = np.inf
    pixels[7, 8, 2] = -0.5
    sky = write_map(tmp_path / "odd.exr", envmap.EnvironmentMap.from_array(pixels, "latlong"),
                    dtype="float")
    result = runner.invoke(cli, ["info", str(sky), "--json"])
    assert result.exit_code == 0, result.output
    (report,) = json.loads(result.stdout)
    assert report["dtype"] == "float"
    assert (report["nan"], report["inf"]) == (1, 1)
    assert report["min"] == [2.0, 2.0, -0.5]
    assert report["max"] == [2.0, 2.0, 2.0]
    assert all(math.isfinite(v) for v in report["flux"])


def test_info_text_is_aligned_and_names_everything(runner, tmp_path):
    sky = write_map(tmp_path / "sky.png", direction_map(encode=True))
    result = runner.invoke(cli, ["info", str(sky)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == str(sky)
    fields = dict(line.split(None, 1) for line in lines[1:6])
    assert fields["layout"] == "latlong"
    assert fields["size"] == f"{SIZE} ({SIZE}x{SIZE // 2})"
    assert fields["dtype"] == "uint8"
    assert fields["channels"] == "R, G, B"
    assert fields["non-finite"] == "0 NaN, 0 Inf"
    header, *rows = lines[6:]
    assert header.split() == ["R", "G", "B"]
    assert [row.split()[0] for row in rows] == ["min", "max", "flux", "mean"]
    assert len({len(line) for line in lines[6:]}) == 1  # the table's columns line up
    # (d + 1) / 2 averages to 1/2 over the sphere: mean radiance 0.5, flux 2 pi.
    flux = [float(v) for v in rows[2].split()[1:]]
    assert flux == pytest.approx([2 * math.pi] * 3, rel=0.02)


def test_info_reads_face_patterns(runner, tmp_path):
    write_map(tmp_path / "sky_{face}.exr", direction_map("faces", 8))
    result = runner.invoke(cli, ["info", str(tmp_path / "sky_{face}.exr"), "--json"])
    assert result.exit_code == 0, result.output
    (report,) = json.loads(result.stdout)
    assert (report["layout"], report["size"], report["files"]) == ("faces", 8, 6)
    assert (report["width"], report["height"]) == (8, 8)


# --- errors ---------------------------------------------------------------------


def _truncated_exr(directory: Path) -> Path:
    path = write_map(directory / "cut.exr", direction_map())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def _random_exr(directory: Path) -> Path:
    path = directory / "noise.exr"
    path.write_bytes(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    return path


def _square(directory: Path) -> Path:
    # Written without envmap's layout record, as a camera or another program would.
    path = directory / "square.exr"
    envmap.io.write_image(path, np.ones((16, 16, 3), dtype=np.float32))
    return path


def _latlong(directory: Path) -> Path:
    return write_map(directory / "sky.exr", direction_map())


# (name, make the input in `inputs`, args after IN with OUT as {out}, words the message must hold)
BAD_INPUTS = [
    ("missing input", lambda d: d / "absent.exr", ["{out}/o.exr", "--to", "hcross"],
     ["absent.exr", "no such file"]),
    ("random bytes", _random_exr, ["{out}/o.exr", "--to", "hcross"], ["noise.exr"]),
    ("truncated exr", _truncated_exr, ["{out}/o.exr", "--to", "hcross"], ["cut.exr"]),
    ("aspect vs --from", _latlong, ["{out}/o.exr", "--to", "latlong", "--from", "hcross"],
     ["sky.exr", "4:3", f"{SIZE}x{SIZE // 2}"]),
    ("square without --from", _square, ["{out}/o.exr", "--to", "latlong"],
     ["square.exr", "--from"]),
    ("unknown layout", _latlong, ["{out}/o.exr", "--to", "cubee"], ["cubee", "hcross"]),
    ("missing output directory", _latlong, ["{out}/nowhere/o.exr", "--to", "hcross"],
     ["nowhere", "does not exist"]),
    ("faces without {face}", _latlong, ["{out}/cube.exr", "--to", "faces"],
     ["cube.exr", "{face}"]),
    ("{face} for another layout", _latlong, ["{out}/c_{face}.exr", "--to", "hcross"],
     ["c_{face}.exr", "--to faces"]),
    ("odd lat-long width", _latlong, ["{out}/o.exr", "--to", "latlong", "--size", "33"],
     ["--size", "even"]),
    ("bad output extension", _latlong, ["{out}/o.bmp", "--to", "hcross"], ["o.bmp", ".exr"]),
    ("dtype the format lacks", _latlong, ["{out}/o.png", "--to", "hcross", "--dtype", "half"],
     ["o.png", "half"]),
    ("unknown compression", _latlong, ["{out}/o.exr", "--to", "hcross", "--compression", "zzz"],
     ["o.exr", "zzz"]),
    ("bad rotation", _latlong, ["{out}/o.exr", "--to", "hcross", "--rotate", "90,0"],
     ["--rotate", "YAW,PITCH,ROLL"]),
]


def assert_one_line_error(result, *words: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("envmap: error: ")
    for word in words:
        assert word in lines[0]
    assert "Traceback" not in result.output


@pytest.mark.parametrize("name, make_input, args, words", BAD_INPUTS,
                         ids=[case[0] for case in BAD_INPUTS])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(runner, tmp_path, name, make_input,
                                                         args, words):
    inputs, out = tmp_path / "inputs", tmp_path / "out"
    inputs.mkdir()
    out.mkdir()
    src = make_input(inputs)
    args = [arg.replace("{out}", str(out)) for arg in args]
    result = runner.invoke(cli, ["convert", str(src), *args])
    assert_one_line_error(result, *words)
    assert listing(out) == []


def test_existing_output_is_refused_and_untouched(runner, tmp_path):
    src = _latlong(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    target = out / "cross.exr"
    target.write_bytes(b"precious")
    before = target.stat()
    result = runner.invoke(cli, ["convert", str(src), str(target), "--to", "hcross"])
    assert_one_line_error(result, "cross.exr", "--overwrite")
    assert target.read_bytes() == b"precious"
    assert target.stat().st_mtime_ns == before.st_mtime_ns
    assert listing(out) == ["cross.exr"]
    result = runner.invoke(cli, ["convert", str(src), str(target), "--to", "hcross",
                                 "--overwrite"])
    assert result.exit_code == 0, result.output
    assert envmap.read(target).layout == "hcross"


@pytest.mark.parametrize("case", ["existing output", "missing directory"])
def test_output_is_checked_before_any_work(runner, tmp_path, monkeypatch, case):
    src = _latlong(tmp_path)
    target = tmp_path / "cross.exr"
    if case == "existing output":
        target.write_bytes(b"precious")
    else:
        target = tmp_path / "nowhere" / "cross.exr"
    calls = []
    monkeypatch.setattr(envmap, "read", lambda *args, **kwargs: calls.append(args))
    result = runner.invoke(cli, ["convert", str(src), str(target), "--to", "hcross"])
    assert_one_line_error(result, str(target))
    assert calls == []  # refused before reading (and so before converting)


def test_existing_face_file_is_refused(runner, tmp_path):
    src = _latlong(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "c_ny.exr").write_bytes(b"precious")
    result = runner.invoke(cli, ["convert", str(src), str(out / "c_{face}.exr"), "--to", "faces"])
    assert_one_line_error(result, "c_ny.exr", "--overwrite")
    assert listing(out) == ["c_ny.exr"]


def test_faces_pattern_contradicting_from(runner, tmp_path):
    result = runner.invoke(cli, ["convert", str(tmp_path / "in_{face}.exr"),
                                 str(tmp_path / "o.exr"), "--to", "latlong", "--from", "hcross"])
    assert_one_line_error(result, "in_{face}.exr", "--from")


def test_info_error_names_the_file(runner, tmp_path):
    good, bad = _latlong(tmp_path), _random_exr(tmp_path)
    result = runner.invoke(cli, ["info", str(good), str(bad), "--json"])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("envmap: error: ") and "noise.exr" in lines[0]
    assert "Traceback" not in result.output
    # the good file is still described, the bad one carries its error
    first, second = json.loads(result.stdout)
    assert first["layout"] == "latlong" and "noise.exr" in second["error"]


def test_usage_error_of_the_group_is_one_line(runner):
    result = runner.invoke(cli, ["--bogus"])
    assert_one_line_error(result, "--bogus")
    result = runner.invoke(cli, ["convrt"])
    assert_one_line_error(result, "convrt")


def test_warnings_are_reported_not_raised(runner, tmp_path):
    pixels = np.full((SIZE // 2, SIZE, 3), 1e5, dtype=np.float32)
    src = write_map(tmp_path / "bright.exr",
                    envmap.EnvironmentMap.from_array(pixels, "latlong"), dtype="float")
    dst = tmp_path / "cross.exr"
    result = runner.invoke(cli, ["convert", str(src), str(dst), "--to", "hcross"])
    assert result.exit_code == 0, result.output
    assert any(line.startswith("envmap: warning: ") and "cross.exr" in line
               for line in result.stderr.splitlines())
    result = runner.invoke(cli, ["-qq", "convert", str(src), str(dst), "--to", "hcross",
                                 "--overwrite"])
    assert result.exit_code == 0 and result.stderr == ""


# --- the group ------------------------------------------------------------------


def test_version(runner):
    result = runner.invoke(cli, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"envmap {version('envmap')}"


def test_success_line_and_quiet(runner, tmp_path):
    src = _latlong(tmp_path)
    # EXR: the direction map's negative values would be clipped (and said so) in a PNG
    result = runner.invoke(cli, ["convert", str(src), str(tmp_path / "c.exr"), "--to", "hcross"])
    assert result.exit_code == 0, result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"{src} (latlong {SIZE}x{SIZE // 2}) -> {tmp_path / 'c.exr'} "
                           f"(hcross, face {SIZE // 4}) in ")
    assert line.endswith(" s")
    result = runner.invoke(cli, ["-q", "convert", str(src), str(tmp_path / "d.exr"),
                                 "--to", "hcross"])
    assert result.exit_code == 0, result.output
    assert result.stderr == "" and result.stdout == ""
    assert (tmp_path / "d.exr").exists()


def test_verbose_shows_debug_lines(runner, tmp_path):
    src = _latlong(tmp_path)
    result = runner.invoke(cli, ["-v", "convert", str(src), str(tmp_path / "c.exr"),
                                 "--to", "hcross"])
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert any(line.startswith("envmap: debug: read ") for line in lines)
    assert " -> " in lines[-1]


def test_help_does_not_import_numba():
    code = (
        "import sys\n"
        "from click.testing import CliRunner\n"
        "from envmap_cli.main import cli\n"
        "for args in (['--help'], ['convert', '--help'], ['info', '--help'], ['--version']):\n"
        "    result = CliRunner().invoke(cli, args)\n"
        "    assert result.exit_code == 0, result.output\n"
        # envmap.kernels.codes (plain ints, re-exported by envmap.conventions) is no kernel
        "print('numba' in sys.modules, any(m.startswith('envmap.kernels.')\n"
        "      and m != 'envmap.kernels.codes' for m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["False", "False"]


def test_help_texts_show_examples(runner):
    for args, example in ((["--help"], "envmap convert sky.exr cross.png --to hcross"),
                          (["convert", "--help"], "envmap convert sky.exr cross.png --to hcross"),
                          (["info", "--help"], "envmap info sky.exr")):
        result = runner.invoke(cli, args)
        assert result.exit_code == 0 and example in result.stdout


def test_installed_executable_converts(tmp_path):
    executable = shutil.which("envmap") or str(Path(sys.executable).with_name("envmap"))
    assert Path(executable).exists(), "the envmap console script is not installed"
    src = _latlong(tmp_path)
    dst = tmp_path / "sky_{face}.exr"
    done = subprocess.run([executable, "convert", str(src), str(dst), "--to", "faces"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "-> " in done.stderr
    out = envmap.read(dst)
    assert out.layout == "faces" and out.pixels.shape == (6, SIZE // 4, SIZE // 4, 3)


def test_convert_only_some_faces(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    dirs, _ = envmap.texel_directions("latlong", 64)
    src = tmp_path / "in.exr"
    envmap.EnvironmentMap.from_array((dirs + 1) / 2, "latlong").write(src)
    out = tmp_path / "out"
    out.mkdir()
    result = CliRunner().invoke(cli, ["convert", str(src), str(out / "c_{face}.exr"),
                                      "--to", "faces", "--faces", "px,nz", "--size", "8"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["c_nz.exr", "c_px.exr"]
    bad = CliRunner().invoke(cli, ["convert", str(src), str(out / "c_{face}.exr"), "--to",
                                   "faces", "--faces", "front", "--overwrite"])
    assert bad.exit_code == 2 and "unknown face" in bad.output


def test_convert_writes_a_tone_mapped_preview_and_warns_about_clipping(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    image = np.full((32, 64, 3), 0.2, np.float32)
    image[12:20] = 1.5  # a band around the horizon, above the 8-bit range
    src = tmp_path / "hdr.exr"
    envmap.EnvironmentMap.from_array(image, "latlong").write(src)
    result = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / "c.exr"), "--to",
                                      "hcross", "--size", "16", "--preview",
                                      str(tmp_path / "c.png")])
    assert result.exit_code == 0, result.output
    preview = envmap.io.read_image(tmp_path / "c.png").pixels
    # 1.5 rolls off to 1 - 0.2 exp(-3.5) = 0.994, not clipped; 0.2 stays 0.2
    assert 0.98 < preview.max() < 1.0
    assert np.any(np.abs(preview - 0.2) < 0.01)
    clipped = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / "c8.png"), "--to",
                                       "hcross", "--size", "16"])
    assert clipped.exit_code == 0 and "clipped" in clipped.output


def test_info_on_a_folder_reports_every_file_and_flags_the_bad_ones(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    dirs, _ = envmap.texel_directions("latlong", 32)
    envmap.EnvironmentMap.from_array((dirs + 1) / 2, "latlong").write(tmp_path / "a.exr")
    envmap.EnvironmentMap.from_array(np.ones((16, 16, 3)), "mirrorball").write(
        tmp_path / "ball.exr")
    envmap.io.write_image(tmp_path / "square.png", np.ones((8, 8, 3), np.float32))
    (tmp_path / "notes.txt").write_text("not an image")
    result = CliRunner(mix_stderr=False).invoke(cli, ["info", str(tmp_path), "--json"]) \
        if "mix_stderr" in inspect.signature(CliRunner).parameters \
        else CliRunner().invoke(cli, ["info", str(tmp_path), "--json"])
    assert result.exit_code == 2
    reports = {os.path.basename(r["file"]): r for r in json.loads(result.stdout)}
    assert reports["a.exr"]["layout"] == "latlong"
    assert reports["ball.exr"]["layout"] == "mirrorball"
    assert "--from" in reports["square.png"]["error"]
    assert "notes.txt" not in reports

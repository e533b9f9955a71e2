"""Checks before the work, and the vocabulary the CLI reads from the registries.

Each case here was a crash, a hang or a misleading result: it must now be
refused in one line with exit status 2 before anything is allocated or
written, or work as a user expects.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli import options
from envmap_cli.main import cli

import envmap
from envmap.errors import ArgumentError, ImageIOError, ResourceError
from envmap.limits import MAX_SUPERSAMPLE, check_memory, format_bytes

ROOT = Path(__file__).resolve().parent.parent
LATLONG = str(ROOT / "samples" / "sky_latlong.exr")
MIRRORBALL = str(ROOT / "samples" / "sky_mirrorball.exr")


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """The installed command in a fresh process, as a user runs it."""
    code = "import sys; from envmap_cli.main import cli; sys.exit(cli(prog_name='envmap'))"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def assert_refused(done: subprocess.CompletedProcess[str], *fragments: str) -> None:
    """Exit status 2, one line on stderr naming the problem, no traceback."""
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    for fragment in fragments:
        assert fragment in lines[0]


# --- limits before work -------------------------------------------------------------


@pytest.mark.parametrize("layout, size", [("latlong", "100000"), ("hcross", "100000")])
def test_a_size_beyond_memory_is_refused_before_anything_is_allocated(tmp_path, layout, size):
    done = run_cli("convert", LATLONG, "out.exr", "--to", layout, "--size", size, cwd=tmp_path)
    assert_refused(done, "needs", "of memory", "is available", "100000")
    assert "converting" not in done.stderr            # refused before the progress bar
    assert list(tmp_path.iterdir()) == []


def test_the_memory_check_compares_with_what_is_available(monkeypatch):
    monkeypatch.setattr("envmap.limits.available_memory", lambda: 1000)
    check_memory(700, "a small thing")
    with pytest.raises(ResourceError, match=r"a big thing needs 1000 B of memory; 1000 B"):
        check_memory(1000, "a big thing")
    assert issubclass(ResourceError, MemoryError)
    assert format_bytes(3 * 1024**3) == "3.0 GiB"


def test_supersample_is_bounded_at_parse_time_and_in_the_library(tmp_path):
    done = run_cli("convert", LATLONG, "out.exr", "--to", "hcross", "--supersample", "100000",
                   cwd=tmp_path)
    assert_refused(done, "--supersample", str(MAX_SUPERSAMPLE))
    env = envmap.read(LATLONG)
    with pytest.raises(ArgumentError, match="at most"):
        envmap.convert(env, "hcross", size=8, supersample=MAX_SUPERSAMPLE + 1)
    with pytest.raises(ArgumentError, match="samples"):   # total work, not only K
        envmap.check_convert(env, "latlong", size=8192, supersample=MAX_SUPERSAMPLE)


# --- outputs checked before the work -----------------------------------------------------


@pytest.mark.parametrize("extension", [".hdr", ".jpg"])
def test_rgba_to_a_format_without_alpha_is_refused_before_converting(tmp_path, extension):
    done = run_cli("convert", MIRRORBALL, f"out{extension}", "--from", "mirrorball", "--to",
                   "latlong", "--size", "64", cwd=tmp_path)
    assert_refused(done, "4 channels including alpha", "--drop-alpha")
    assert list(tmp_path.iterdir()) == []


def test_drop_alpha_writes_rgb(tmp_path):
    done = run_cli("convert", MIRRORBALL, "out.hdr", "--from", "mirrorball", "--to", "latlong",
                   "--size", "64", "--drop-alpha", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = envmap.read(tmp_path / "out.hdr")
    assert out.channel_names == ("R", "G", "B")
    ball = envmap.read(MIRRORBALL, layout="mirrorball")
    expected = envmap.convert(ball, "latlong", size=64).pixels[..., :3]
    # Radiance HDR shares one exponent among a texel's channels and keeps 8 bits of
    # mantissa: each channel is within 2^-7 of the texel's largest one
    bound = expected.max(axis=-1, keepdims=True) / 128
    assert np.all(np.abs(out.pixels - expected) <= bound + 1e-12)


def test_a_preview_named_like_the_output_is_refused_before_writing(tmp_path):
    done = run_cli("convert", LATLONG, "out.png", "--to", "hcross", "--size", "8", "--preview",
                   "out.png", cwd=tmp_path)
    assert_refused(done, "out.png", "the same file is given twice")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_non_finite_exposure_is_refused(tmp_path, value):
    done = run_cli("convert", LATLONG, "out.exr", "--to", "hcross", "--size", "8", "--preview",
                   "p.png", f"--exposure={value}", cwd=tmp_path)
    assert_refused(done, "--exposure", "finite")
    assert list(tmp_path.iterdir()) == []


def test_directories_as_input_or_output_are_named_as_directories(tmp_path):
    (tmp_path / "folder.exr").mkdir()
    done = run_cli("convert", "folder.exr", "out.exr", "--to", "hcross", cwd=tmp_path)
    assert_refused(done, "folder.exr", "found a directory")
    done = run_cli("convert", LATLONG, "folder.exr", "--to", "hcross", cwd=tmp_path)
    assert_refused(done, "folder.exr", "found a directory")
    done = run_cli("convert", LATLONG, str(tmp_path), "--to", "hcross", cwd=tmp_path)
    assert_refused(done, "found a directory")
    assert "extension" not in done.stderr


def test_check_output_refuses_what_a_write_would_refuse(tmp_path):
    from envmap.io.write_map import check_output

    with pytest.raises(ImageIOError, match="sample type float; expected one of uint8"):
        check_output(tmp_path / "a.jpg", "latlong", "openexr", 3, dtype="float")
    with pytest.raises(ImageIOError, match=r"compression zip; .*no choice"):
        check_output(tmp_path / "a.hdr", "latlong", "openexr", 3, compression="zip")
    with pytest.raises(ImageIOError, match=r"\{face\}"):
        check_output(tmp_path / "a.exr", "faces", "openexr", 3)
    assert check_output(tmp_path / "s_{face}.exr", "faces", "gl", 3, faces=["px", "nz"]) == [
        tmp_path / "s_px.exr", tmp_path / "s_nz.exr"]
    assert list(tmp_path.iterdir()) == []


# --- results that misled -------------------------------------------------------------


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
@pytest.mark.parametrize("layout, size", [("latlong", 64), ("mirrorball", 32), ("angular", 32)])
def test_the_same_geometry_at_the_same_size_copies_texels(quality, layout, size):
    rng = np.random.default_rng(7)
    source = envmap.convert(envmap.read(LATLONG), layout, size=size)
    noisy = envmap.EnvironmentMap.from_array(
        source.pixels * rng.uniform(0.5, 1.5, source.pixels.shape).astype(np.float32), layout)
    out = envmap.convert(noisy, layout, quality=quality)
    np.testing.assert_array_equal(out.pixels, noisy.pixels)
    assert out.pixels is not noisy.pixels


def test_a_same_size_latlong_conversion_from_the_cli_changes_no_code(tmp_path):
    source = envmap.convert(envmap.read(LATLONG), "latlong", size=128)
    source = source.with_pixels(source.pixels / source.pixels.max(), "latlong", "openexr")
    source.write(tmp_path / "in.png")
    done = run_cli("convert", "in.png", "out.png", "--to", "latlong", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    first = envmap.io.read_image(tmp_path / "in.png", linear=True).pixels
    second = envmap.io.read_image(tmp_path / "out.png", linear=True).pixels
    np.testing.assert_array_equal(first, second)


def test_an_in_place_resize_keeps_the_faces_preset(tmp_path):
    gl = envmap.convert(envmap.read(LATLONG), "faces", size=16, preset="gl")
    assert envmap.convert(gl, "faces", size=8).preset == "gl"
    assert envmap.convert(gl, "faces", size=8, preset="openexr").preset == "openexr"
    assert envmap.convert(envmap.read(LATLONG), "vstrip", size=8).preset == "openexr"
    gl.write(tmp_path / "sky_{face}.exr")
    done = run_cli("convert", "sky_{face}.exr", "small_{face}.exr", "--to", "faces", "--size",
                   "8", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert envmap.read(tmp_path / "small_{face}.exr").preset == "gl"


def test_rotation_matrix_takes_the_tuple_convert_takes():
    expected = envmap.rotation_matrix(90, 10, -5)
    np.testing.assert_array_equal(envmap.rotation_matrix((90, 10, -5)), expected)
    # positive yaw moves +Z towards +X (docs/conventions.md §8), written out by hand
    np.testing.assert_allclose(envmap.rotation_matrix((90, 0, 0)) @ [0, 0, 1], [1, 0, 0],
                               atol=1e-15)
    with pytest.raises(ArgumentError):
        envmap.rotation_matrix((90, 0))
    with pytest.raises(ArgumentError):
        envmap.rotation_matrix(float("nan"))


def test_options_after_the_target_are_keywords_and_old_positions_warn():
    env = envmap.read(LATLONG)
    with pytest.warns(DeprecationWarning, match="by keyword"):
        old = envmap.convert(env, "hcross", 8)
    np.testing.assert_array_equal(old.pixels, envmap.convert(env, "hcross", size=8).pixels)
    with pytest.raises(ArgumentError, match="twice"), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        envmap.convert(env, "hcross", 8, size=8)


# --- one vocabulary, from the registries ---------------------------------------------


def _choices(command: click.Command, name: str) -> tuple[str, ...]:
    option = next(p for p in command.params if p.name == name)
    assert isinstance(option.type, click.Choice)
    return tuple(option.type.choices)


def test_every_choice_on_the_command_line_comes_from_a_registry():
    convert = cli.commands["convert"]
    assert _choices(convert, "to_layout") == envmap.LAYOUT_NAMES == tuple(envmap.LAYOUTS)
    assert _choices(convert, "from_layout") == envmap.LAYOUT_NAMES
    assert _choices(convert, "quality") == tuple(envmap.QUALITY_LEVELS)
    assert _choices(convert, "filter_name") == tuple(envmap.FILTERS)
    assert _choices(convert, "nan_policy") == tuple(envmap.NAN_POLICIES)
    assert _choices(convert, "preset") == tuple(envmap.PRESETS)
    dtypes = {d for f in envmap.io.FILE_FORMATS.values() for d in f.dtypes}
    assert set(_choices(convert, "dtype")) == dtypes


def test_the_quality_help_says_what_the_registry_says():
    result = CliRunner().invoke(cli, ["convert", "--help"], terminal_width=10_000)
    text = " ".join(result.output.split())
    for level in envmap.QUALITY_LEVELS.values():
        assert " ".join(level.description.split()) in text
    for policy in envmap.NAN_POLICIES.values():
        assert policy.description in text


def test_quality_levels_are_frozen_records_and_the_old_spelling_warns():
    level = envmap.QUALITY_LEVELS["best"]
    assert level.filter == "bilinear" and level.solid_angle_weights
    with pytest.raises(AttributeError):
        level.filter = "nearest"  # type: ignore[misc]
    with pytest.warns(DeprecationWarning):
        assert level["filter"] == "bilinear"


def test_the_layout_registry_drives_detection_and_default_sizes():
    from envmap.io.read_map import detect_layout

    for name, layout in envmap.LAYOUTS.items():
        if layout.aspect is not None:
            width, height = (8 * a for a in layout.aspect)
            assert detect_layout((height, width)) == name
    env = envmap.read(LATLONG)                     # 1024 wide
    assert envmap.natural_size(env, "hcross") == 256
    assert envmap.natural_size(env, "mirrorball") == 512


def test_every_error_lives_in_envmap_errors_and_argument_errors_are_value_errors():
    import inspect

    import envmap.errors as errors

    for name in errors.__all__:
        cls = getattr(errors, name)
        assert cls.__module__ == "envmap.errors"
    for cls in (errors.LayoutError, errors.RotationError, errors.CameraError, errors.MeshError,
                errors.RenderError, errors.PipelineError, errors.RecipeError,
                errors.TemplateError, errors.ManifestError):
        assert issubclass(cls, errors.ArgumentError) and issubclass(cls, ValueError)
    defined = []
    for folder in (ROOT / "envmap", ROOT / "cli"):
        for path in folder.rglob("*.py"):
            for line in path.read_text().splitlines():
                if line.startswith("class ") and ("Error(" in line or "Warning(" in line
                                                  or "Interrupted(" in line):
                    defined.append(f"{path.relative_to(ROOT)}: {line}")
    # the command line's own exceptions (click's, signals) stay in cli/
    allowed = [d for d in defined if d.startswith(os.path.join("envmap", "errors.py"))
               or d.startswith("cli" + os.sep)]
    assert defined == allowed
    assert inspect.isclass(options.CliError)


def test_quiet_and_verbose_work_after_the_command_too(tmp_path):
    after = run_cli("convert", LATLONG, "a.exr", "--to", "hcross", "--size", "8", "-q",
                    cwd=tmp_path)
    before = run_cli("-q", "convert", LATLONG, "b.exr", "--to", "hcross", "--size", "8",
                     cwd=tmp_path)
    assert after.returncode == before.returncode == 0
    assert after.stderr == before.stderr == ""
    loud = run_cli("convert", LATLONG, "c.exr", "--to", "hcross", "--size", "8", "-v",
                   cwd=tmp_path)
    assert "debug:" in loud.stderr


def test_a_render_into_a_cube_container_is_refused_before_the_work(tmp_path):
    done = run_cli("render", str(ROOT / "samples" / "torus_knot.ply"), LATLONG, "-o",
                   "knot.ktx2", "--resolution", "32x32", cwd=tmp_path)
    assert_refused(done, "knot.ktx2", "cube maps")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_command_shows_its_error_alone(tmp_path):
    """Warnings raised before a failure are not shown: the error is the one line."""
    (tmp_path / "taken.png").write_bytes(b"")
    done = run_cli("convert", LATLONG, "taken.png", "--to", "hcross", "--size", "8",
                   cwd=tmp_path)
    assert_refused(done, "taken.png", "use --overwrite")
    assert "overwrite=True" not in done.stderr

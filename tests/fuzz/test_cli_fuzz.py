"""The command line on damaged files and hostile names: one line and status 2, or a clean success.

The short lane (``pytest tests/fuzz -m "not slow"``) runs ``batch`` and
``info`` over the whole corpus in one process each, ``convert`` on a sample
of it, and a few seeded random truncations and flips; the long lane
(``-m slow``) runs ``convert`` on every file to several layouts and formats,
``info`` on each file alone, ``batch`` with workers, and many more random
cases.  See README.md.
"""

from __future__ import annotations

import json
import random
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envmap.pipeline import load_manifest

from ._run import FAILED, OK, USAGE, check, listing, run
from .make_corpus import CONTAINER_EXTENSIONS, EXTENSIONS, Case, flip_bytes, make_corpus, truncate

RECIPE = """\
[[outputs]]
layout = "hcross"
size = 4
format = "png"
name = "{stem}_cross.{ext}"

[[outputs]]
layout = "latlong"
size = 8
format = "exr"
name = "{stem}_latlong.{ext}"

[[outputs]]
layout = "faces"
size = 2
format = "tif"
name = "faces/{stem}_{face}.{ext}"
"""
"""Three outputs per input: an 8-bit cross, a float lat-long, six TIFF faces."""

CONVERSIONS = [
    ("hcross", ".png"),
    ("latlong", ".exr"),
    ("mirrorball", ".jpg"),
    ("faces", "_{face}.tif"),
    ("vstrip", ".hdr"),
]
"""Layouts and output formats of the long lane's conversions."""


SHORT_SAMPLE = [(kind, extension, note) for extension in EXTENSIONS + CONTAINER_EXTENSIONS
                for kind, note in (("truncated", "at16"), ("flipped", "data0"), ("forged", "big"))]
"""The cases the short lane converts one by one: a truncation, flips, a forged size per format."""


def _convert_checked(case_path: Path, tmp_path: Path, layout: str, suffix: str,
                     extra: tuple[str, ...] = ()) -> None:
    out = tmp_path / "out"
    out.mkdir(parents=True, exist_ok=True)
    before = listing(out)
    target = out / f"result{suffix}"
    outcome = run(["convert", "--to", layout, "--size", "4", *extra, "--", str(case_path),
                   str(target)], cwd=tmp_path)
    check(outcome, out, before)


# --- batch and info over the whole corpus ---------------------------------------------


def _check_batch(corpus: list[Case], tmp_path: Path, jobs: int) -> None:
    recipe = tmp_path / "recipe.toml"
    recipe.write_text(RECIPE)
    out = tmp_path / "out"
    folder = corpus[0].path.parent
    outcome = run(["-qq", "batch", str(folder), "-o", str(out), "--recipe", str(recipe),
                   "--jobs", str(jobs)], cwd=tmp_path, timeout=600)
    text = outcome.describe()
    assert outcome.status in (OK, FAILED), text
    assert "Traceback" not in outcome.stderr, text
    manifest = load_manifest(out / "manifest.json")
    records = {Path(record.path).name: record for record in manifest}
    assert set(records) == {case.path.name for case in corpus}, text
    failed = [record for record in manifest if record.status == "failed"]
    lines = outcome.stderr.splitlines()
    # -qq: one line per failed input, naming it; nothing else.
    assert len(lines) == len(failed), text
    for line, record in zip(sorted(lines), sorted(f"envmap: error: {r.path}: " for r in failed)):
        assert line.startswith(record), text
    written = {name for record in manifest for output in record.outputs
               if output.status == "written" for name in output.files}
    on_disk = {name for name in listing(out) if not (out / name).is_dir()} - {"manifest.json"}
    assert on_disk == written, text  # no partial file of a failed output, no temporary file
    for record in manifest:
        assert "\n" not in (record.reason or "")
        if record.path.endswith(("valid_half_c3_16x8_exr.exr", "valid_float_c3_16x8_hdr.hdr")):
            assert record.status == "converted", record.reason


def test_batch_over_the_corpus(corpus, tmp_path):
    _check_batch(corpus, tmp_path, jobs=1)


@pytest.mark.slow
def test_batch_over_the_long_corpus_with_workers(long_corpus, tmp_path):
    _check_batch(long_corpus, tmp_path, jobs=2)


def test_info_over_the_corpus(corpus, tmp_path):
    # A {face} pattern whose faces are missing stops info before it starts (one
    # line, status 2); it is run alone in test_hostile_names_given_as_they_are.
    paths = [str(case.path) for case in corpus if "{face}" not in case.path.name]
    outcome = run(["info", "--json", *paths], cwd=tmp_path)
    text = outcome.describe()
    assert outcome.status == USAGE, text  # some files cannot be described
    assert "Traceback" not in outcome.stderr, text
    reports = json.loads(outcome.stdout)
    assert [report["file"] for report in reports] == paths
    errors = [report for report in reports if "error" in report]
    lines = outcome.stderr.splitlines()
    assert len(lines) == len(errors), text
    for line, report in zip(lines, errors):
        assert line == f"envmap: error: {report['error']}", text
        assert report["error"].startswith(report["file"] + ": ") or "{face}" in report["file"]


@pytest.mark.slow
def test_info_on_each_file_of_the_long_corpus(long_corpus, tmp_path):
    for case in long_corpus:
        outcome = run(["info", "--", str(case.path)], cwd=tmp_path)
        check(outcome, tmp_path / "none", [], allowed=(OK, USAGE))


# --- convert -------------------------------------------------------------------------------


@pytest.mark.parametrize(("kind", "extension", "note"), SHORT_SAMPLE,
                         ids=[f"{kind}-{extension[1:]}-{note}" for kind, extension, note
                              in SHORT_SAMPLE])
def test_convert_a_sample_of_the_corpus(corpus, tmp_path, kind, extension, note):
    (case,) = [case for case in corpus
               if (case.kind, case.extension, case.note) == (kind, extension, note)]
    _convert_checked(case.path, tmp_path, "hcross", ".png")


@pytest.mark.slow
@pytest.mark.parametrize(("layout", "suffix"), CONVERSIONS)
def test_convert_every_file_of_the_long_corpus(long_corpus, tmp_path, layout, suffix):
    """Each file once, to one of the five targets in turn (every target sees every kind)."""
    turn = [conversion[0] for conversion in CONVERSIONS].index(layout)
    for number, case in enumerate(long_corpus):
        if number % len(CONVERSIONS) != turn:
            continue
        _convert_checked(case.path, tmp_path / str(number), layout, suffix,
                         ("--from", "mirrorball") if case.note.endswith("1x1") else ())


def _names(corpus: list[Case]) -> list[Case]:
    return [case for case in corpus if case.kind == "name"]


@pytest.mark.parametrize("stem", ["-leading-dash", "braces_{face}"])
def test_hostile_names_given_as_they_are(corpus, tmp_path, stem):
    """Relative names from their folder: a leading dash reads as an option, braces as faces."""
    (case,) = [case for case in _names(corpus) if case.path.stem == stem]
    out = tmp_path / "out"
    out.mkdir()
    outcome = run(["convert", case.path.name, str(out / "x.png"), "--to", "hcross", "--size",
                   "4"], cwd=case.path.parent)
    check(outcome, out, [])
    assert outcome.status == USAGE


def test_hostile_names_described_by_info(corpus, tmp_path):
    cases = _names(corpus)
    names = [case.path.name for case in cases if "{face}" not in case.path.name]
    outcome = run(["info", "--json", "--", *names], cwd=cases[0].path.parent)
    assert outcome.status == OK, outcome.describe()
    assert [report["file"] for report in json.loads(outcome.stdout)] == names


@pytest.mark.slow
def test_hostile_names_converted_one_by_one(corpus, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for case in _names(corpus):
        before = listing(out)
        outcome = run(["convert", "--to", "hcross", "--size", "4", "--", case.path.name,
                       str(out / f"{case.path.stem[:200]}.png")], cwd=case.path.parent)
        check(outcome, out, before)


@pytest.mark.parametrize("name", ["out", "x" * 250 + ".png", "ciel étoilé.png", "-dash.png",
                                  "o_{face}.png", "out.bmp"])
def test_hostile_output_names(corpus, tmp_path, name):
    source = next(case.path for case in corpus if case.note == "half_c3_16x8")
    out = tmp_path / "out"
    out.mkdir()
    (out / "out").mkdir()  # OUT is a directory
    before = listing(out)
    outcome = run(["convert", "--to", "hcross", "--size", "4", "--", str(source),
                   str(out / name)], cwd=tmp_path)
    check(outcome, out, before)


# --- random damage (hypothesis, seeded) -----------------------------------------------------


@pytest.fixture(scope="module")
def originals(tmp_path_factory) -> dict[str, bytes]:
    """One valid 64x32 RGB file per format, as bytes."""
    cases = make_corpus(tmp_path_factory.mktemp("originals"))
    return {case.extension: case.path.read_bytes() for case in cases
            if case.kind == "valid" and case.note.endswith("_c3_16x8")}


def _damage(data: bytes, seed: int, mode: str, amount: float) -> bytes:
    if mode == "truncate":
        return truncate(data, int(amount * len(data)))
    return flip_bytes(data, random.Random(seed), 1 + int(amount * 16))


_damages = st.tuples(st.sampled_from(EXTENSIONS), st.integers(0, 2**32 - 1),
                     st.sampled_from(["truncate", "flip"]), st.floats(0.0, 1.0))


def _random_damage_case(originals, tmp_path, damage, commands) -> None:
    extension, seed, mode, amount = damage
    folder = Path(tempfile.mkdtemp(prefix=f"case{seed}_{mode}_", dir=tmp_path))
    source = folder / f"damaged{extension}"
    source.write_bytes(_damage(originals[extension], seed, mode, amount))
    if "convert" in commands:
        _convert_checked(source, folder, "hcross", ".png")
    if "info" in commands:
        check(run(["info", "--", str(source)], cwd=folder), folder / "none", [])
    if "batch" in commands:
        out = folder / "batch"
        outcome = run(["-qq", "batch", str(source), "-o", str(out), "--to", "vstrip",
                       "--size", "2"], cwd=folder)
        assert outcome.status in (OK, FAILED), outcome.describe()
        assert "Traceback" not in outcome.stderr, outcome.describe()
        assert len(outcome.stderr.splitlines()) == (outcome.status == FAILED), outcome.describe()
        assert not [name for name in listing(out) if ".tmp-" in name]


_SHORT_SETTINGS = settings(max_examples=4, deadline=None, derandomize=True, database=None,
                           suppress_health_check=[HealthCheck.function_scoped_fixture])
_LONG_SETTINGS = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])


@_SHORT_SETTINGS
@given(damage=_damages)
def test_random_damage_short(originals, tmp_path, damage):
    _random_damage_case(originals, tmp_path, damage, ("convert",))


@pytest.mark.slow
@_LONG_SETTINGS
@given(damage=_damages)
def test_random_damage_long(originals, tmp_path, damage):
    _random_damage_case(originals, tmp_path, damage, ("convert", "info", "batch"))

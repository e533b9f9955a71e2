"""The first run and the warm start: the kernel cache, ``envmap warm-up``, what commands import.

Timing-free: a cache is shown to be filled by its files and by numba's own
count of cache hits and misses in a second process; what a command imports
is read from ``sys.modules``; the PLY reader is checked against the arrays
a file was written from and against trimesh reading the same file.
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from envmap_cli import warmup
from envmap_cli.main import cli

from envmap.kernels import jit
from envmap.render import mesh as mesh_module
from envmap.render._ply import read_triangle_ply

REPO = Path(__file__).resolve().parent.parent
KNOT = REPO / "samples" / "torus_knot.ply"
SKY = REPO / "samples" / "sky_latlong.exr"


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def run_python(code: str, env: dict[str, str] | None = None, timeout: float = 600) -> str:
    """Run ``code`` in a fresh interpreter; its last stdout line."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=REPO)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.strip().splitlines()[-1]


# --- the cache directory ---------------------------------------------------------------


def read_only_package(tmp_path: Path) -> Path:
    """A package directory where no ``__pycache__`` can be made (its subpackages are files)."""
    package = tmp_path / "package"
    package.mkdir()
    (package / "kernels").write_text("a file, not a directory")
    (package / "render").write_text("a file, not a directory")
    return package


def test_read_only_package_caches_in_the_user_cache_dir(tmp_path):
    environ = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    chosen = jit.choose_cache_dir(environ, read_only_package(tmp_path), numba_imported=False)
    assert chosen == tmp_path / "xdg" / "envmap" / "numba"
    assert environ[jit.CACHE_DIR_VARIABLE] == str(chosen)


def test_user_cache_dir_without_xdg_is_under_home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    assert jit.user_cache_dir({}) == tmp_path / ".cache" / "envmap" / "numba"
    assert jit.user_cache_dir({"XDG_CACHE_HOME": ""}) == tmp_path / ".cache" / "envmap" / "numba"


def test_writable_package_keeps_the_cache_beside_the_sources(tmp_path):
    package = tmp_path / "package"
    (package / "kernels").mkdir(parents=True)
    (package / "render").mkdir()
    environ: dict[str, str] = {}
    assert jit.choose_cache_dir(environ, package, numba_imported=False) is None
    assert environ == {}


@pytest.mark.parametrize("environ, imported", [({"NUMBA_CACHE_DIR": "/somewhere"}, False),
                                               ({}, True)])
def test_a_chosen_cache_dir_or_an_imported_numba_is_left_alone(tmp_path, environ, imported):
    before = dict(environ)
    assert jit.choose_cache_dir(environ, read_only_package(tmp_path),
                                numba_imported=imported) is None
    assert environ == before


def test_cache_path_is_numbas_own_answer(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    code = ("from envmap.kernels.jit import cache_path, cache_is_warm\n"
            "from envmap.kernels.resample import resample\n"
            "print(cache_path(resample), cache_is_warm(resample))")
    place, warm = run_python(code, env).rsplit(" ", 1)
    assert Path(place).parent == tmp_path
    assert warm == "False"


# --- envmap warm-up ----------------------------------------------------------------------

STEP = "convert latlong -> hcross 4 (fast)"
"""One warm-up step, small enough to compile in a test."""

RUN_STEP = f"""
import json, sys, tempfile
from pathlib import Path
from numba.core.registry import CPUDispatcher
from envmap_cli.warmup import warm_up_steps
[step] = [s for s in warm_up_steps(("convert",), Path(tempfile.mkdtemp())) if s.name == {STEP!r}]
step.run()
hits = misses = 0
for name, module in list(sys.modules.items()):
    if name.startswith("envmap."):
        for value in vars(module).values():
            if isinstance(value, CPUDispatcher) and value.__module__ == name:
                hits += sum(value.stats.cache_hits.values())
                misses += sum(value.stats.cache_misses.values())
print(json.dumps({{"hits": hits, "misses": misses}}))
"""


def cache_files(cache: Path) -> set[str]:
    return {p.name for p in cache.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_warm_up_fills_a_fresh_cache_so_the_next_process_only_loads(tmp_path):
    cache = tmp_path / "cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    first = json.loads(run_python(RUN_STEP, env))
    files = cache_files(cache)
    assert first["misses"] > 0 and first["hits"] == 0          # compiled: the cache was empty
    assert any(name.endswith(".nbc") for name in files)
    second = json.loads(run_python(RUN_STEP, env))
    assert second == {"hits": second["hits"], "misses": 0}      # loaded, nothing compiled
    assert second["hits"] > 0
    assert cache_files(cache) == files                          # and nothing new written


def test_warm_up_steps_cover_every_layout_quality_and_render_mode(tmp_path):
    steps = warmup.warm_up_steps(warmup.PARTS, tmp_path)
    names = [step.name for step in steps]
    assert len(set(names)) == len(names)
    for source in warmup.SOURCE_LAYOUTS:
        for target in warmup.TARGET_LAYOUTS:
            for quality in warmup.QUALITIES:
                assert sum(n.startswith(f"convert {source} -> {target} ") and
                           n.endswith(f"({quality})") for n in names) == 2
    for mode in ("reflect", "spheremap"):
        assert any(f"({mode}, supersample 2)" in n for n in names)
    only = warmup.warm_up_steps(("render",), tmp_path)
    assert {step.part for step in only} == {"render"}
    # image-based lighting, and the 16x minifications that split source texels
    ibl = [step.name for step in warmup.warm_up_steps(("ibl",), tmp_path)]
    assert {"ibl specular (balanced)", "ibl irradiance (best)", "ibl DFG table"} <= set(ibl)
    assert sum("16x smaller" in n for n in names) == 4


def test_warm_up_command_runs_every_step_with_progress(runner, monkeypatch):
    ran: list[str] = []
    fake = [warmup.Step(f"step {n}", "convert", lambda n=n: ran.append(f"step {n}"))
            for n in range(3)]
    monkeypatch.setattr(warmup, "warm_up_steps", lambda parts, scratch: fake)
    result = runner.invoke(cli, ["warm-up", "--only", "convert"], prog_name="envmap")
    assert result.exit_code == 0, result.output
    assert ran == ["step 0", "step 1", "step 2"]
    assert "3 calls compiled or loaded their kernels" in result.stderr
    assert result.stdout == ""


def test_warm_up_print_cache_dir_prints_numbas_directories(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    code = ("import sys\nfrom envmap_cli.main import cli\n"
            "cli(['warm-up', '--print-cache-dir'], prog_name='envmap')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    places = [Path(line) for line in done.stdout.splitlines()]
    assert len(places) == 2                                      # envmap/kernels and envmap/render
    assert all(place.parent == tmp_path for place in places)
    assert cache_files(tmp_path) == set()                        # nothing compiled to print them


def test_warm_up_rejects_an_unknown_part(runner):
    result = runner.invoke(cli, ["warm-up", "--only", "info"], prog_name="envmap")
    assert result.exit_code == 2
    assert "'info' is not one of 'convert', 'render'" in result.stderr


# --- what the commands import ----------------------------------------------------------


def test_convert_and_reading_a_ply_do_not_import_trimesh(tmp_path):
    code = ("import sys\nfrom envmap_cli.main import cli\n"
            f"args = ['convert', {str(SKY)!r}, {str(tmp_path / 'out.exr')!r}, '--to', 'hcross',"
            " '--size', '8', '--quality', 'fast']\n"
            "try:\n    cli(args, prog_name='envmap')\nexcept SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "from envmap.render import load_mesh\n"
            f"mesh = load_mesh({str(KNOT)!r})\n"
            "print(sorted(m for m in ('trimesh', 'scipy.spatial', 'networkx') "
            "if m in sys.modules))")
    assert run_python(code) == "[]"



def test_a_convert_imports_no_scipy_and_numbas_blas_functions_still_work(tmp_path):
    # numba's BLAS probe imports SciPy's linear algebra at start-up; envmap hides SciPy
    # from that probe. A conversion must then run without SciPy, and afterwards SciPy must
    # import and numba's np.dot (which needs it) and np.convolve (which took its loop
    # version) must still give the right numbers.
    code = ("import sys\nfrom envmap_cli.main import cli\n"
            f"args = ['convert', {str(SKY)!r}, {str(tmp_path / 'out.exr')!r}, '--to', 'hcross',"
            " '--size', '8', '--quality', 'fast']\n"
            "try:\n    cli(args, prog_name='envmap')\nexcept SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "loaded = 'scipy' in sys.modules\n"
            "import numba, numpy as np\n"
            "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
            "conv = numba.njit(lambda a, b: np.convolve(a, b))\n"
            "a, b = np.arange(1.0, 4.0), np.array([2.0, -1.0, 0.5])\n"
            "print(loaded, dot(a, b), conv(a, b).tolist())")
    assert run_python(code) == "False 1.5 [2.0, 3.0, 4.5, -2.0, 1.5]"

# --- the PLY reader ---------------------------------------------------------------------


def write_ply(path: Path, vertices, faces, *, normals=None, order: str = "<",
              vertex_type: str = "float", count_type: str = "uchar", index_type: str = "int",
              extra_vertex: bool = False, extra_element: bool = False,
              extra_face: bool = False, counts=None) -> Path:
    """A binary PLY of these arrays, written field by field (independently of the reader)."""
    codes = {"float": "f4", "double": "f8", "uchar": "u1", "ushort": "u2", "int": "i4",
             "uint": "u4", "uint8": "u1", "int32": "i4"}
    lines = ["ply", f"format binary_{'little' if order == '<' else 'big'}_endian 1.0",
             "comment written by the tests", f"element vertex {len(vertices)}"]
    vertex_fields = [(axis, order + codes[vertex_type]) for axis in "xyz"]
    lines += [f"property {vertex_type} {axis}" for axis in "xyz"]
    if normals is not None:
        vertex_fields += [(axis, order + codes[vertex_type]) for axis in ("nx", "ny", "nz")]
        lines += [f"property {vertex_type} {axis}" for axis in ("nx", "ny", "nz")]
    if extra_vertex:
        vertex_fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        lines += ["property uchar red", "property uchar green", "property uchar blue"]
    body = []
    record = np.zeros(len(vertices), vertex_fields)
    for k, axis in enumerate("xyz"):
        record[axis] = vertices[:, k]
    if normals is not None:
        for k, axis in enumerate(("nx", "ny", "nz")):
            record[axis] = normals[:, k]
    body.append(record.tobytes())
    if extra_element:
        lines += ["element material 2", "property float shine"]
        body.append(np.array([0.5, 0.25], order + "f4").tobytes())
    lines += [f"element face {len(faces)}",
              f"property list {count_type} {index_type} vertex_indices"]
    face_fields = [("n", order + codes[count_type]), ("i", order + codes[index_type], (3,))]
    if extra_face:
        lines.append("property int flags")
        face_fields.append(("flags", order + "i4"))
    record = np.zeros(len(faces), face_fields)
    record["n"] = 3 if counts is None else counts
    record["i"] = faces
    body.append(record.tobytes())
    path.write_bytes(("\n".join(lines + ["end_header"]) + "\n").encode("ascii") + b"".join(body))
    return path


def random_mesh(seed: int, count: int = 6):
    """A bumpy grid of count x count vertices, consistently wound, and random normals."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(count), np.arange(count))
    heights = rng.normal(size=(count, count))
    vertices = np.stack([u, heights, v], axis=-1).reshape(-1, 3)
    vertices = vertices.astype(np.float32).astype(np.float64)
    corner = (v[:-1, :-1] * count + u[:-1, :-1]).reshape(-1)
    faces = np.concatenate([np.stack([corner, corner + count, corner + 1], axis=1),
                            np.stack([corner + 1, corner + count, corner + count + 1], axis=1)])
    normals = rng.normal(size=vertices.shape).astype(np.float32).astype(np.float64)
    return vertices, faces.astype(np.int64), normals


def through_trimesh(path: Path) -> mesh_module.Mesh:
    """The mesh as trimesh reads it (the loader's path for every other file)."""
    import trimesh

    parts = mesh_module._mesh_parts(mesh_module._load_file(trimesh, path), trimesh)
    [(vertices, faces, normals)] = parts
    return mesh_module.Mesh.from_arrays(vertices, faces, normals, source=str(path))


def assert_same_mesh(a: mesh_module.Mesh, b: mesh_module.Mesh) -> None:
    for field in ("vertices", "faces", "normals", "unit_vertices", "centre"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert (a.magnitude, a.radius, a.normals_from_file) == (b.magnitude, b.radius,
                                                             b.normals_from_file)


CASES = {
    "little endian, normals": {},
    "big endian, doubles": {"order": ">", "vertex_type": "double"},
    "no normals": {"normals": False},
    "uint indices, ushort counts": {"count_type": "ushort", "index_type": "uint"},
    "colours, another element, a face property": {"extra_vertex": True, "extra_element": True,
                                                  "extra_face": True},
    "numpy type names": {"count_type": "uint8", "index_type": "int32"},
}


@pytest.mark.parametrize("case", CASES)
def test_binary_ply_gives_back_the_arrays_written_and_what_trimesh_reads(tmp_path, case):
    vertices, faces, normals = random_mesh(len(case))
    options = dict(CASES[case])
    with_normals = options.pop("normals", True)
    path = write_ply(tmp_path / "mesh.ply", vertices, faces,
                     normals=normals if with_normals else None, **options)
    read = read_triangle_ply(path.read_bytes())
    assert read is not None
    np.testing.assert_array_equal(read[0], vertices)
    np.testing.assert_array_equal(read[1], faces)
    if with_normals:
        np.testing.assert_array_equal(read[2], normals)
    else:
        assert read[2] is None
    assert read[0].dtype == np.float64 and read[1].dtype == np.int64
    assert_same_mesh(mesh_module.load_mesh(path), through_trimesh(path))


def test_the_sample_knot_reads_as_trimesh_reads_it():
    assert_same_mesh(mesh_module.load_mesh(KNOT), through_trimesh(KNOT))


def test_other_plys_are_left_to_trimesh_with_the_same_result(tmp_path):
    vertices, faces, normals = random_mesh(7)
    text = tmp_path / "ascii.ply"
    header = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}",
              "property float x", "property float y", "property float z",
              f"element face {len(faces)}", "property list uchar int vertex_indices",
              "end_header"]
    text.write_text("\n".join(header + [" ".join(repr(float(c)) for c in v) for v in vertices]
                              + [f"3 {a} {b} {c}" for a, b, c in faces]) + "\n")
    assert read_triangle_ply(text.read_bytes()) is None
    assert_same_mesh(mesh_module.load_mesh(text), through_trimesh(text))
    good = write_ply(tmp_path / "good.ply", vertices, faces, normals=normals).read_bytes()
    for name, data in (("short", good[:-5]), ("trailing", good + b"\0\0"),
                       ("no header", good[good.find(b"end_header") + 11:])):
        assert read_triangle_ply(data) is None, name


def test_a_polygon_that_is_not_a_triangle_is_left_to_trimesh(tmp_path):
    path = tmp_path / "quad.ply"
    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
              b"property float y\nproperty float z\nelement face 1\n"
              b"property list uchar int vertex_indices\nend_header\n")
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4").tobytes()
    path.write_bytes(header + square + bytes([4]) + np.array([0, 1, 2, 3], "<i4").tobytes())
    assert read_triangle_ply(path.read_bytes()) is None
    loaded = mesh_module.load_mesh(path)
    assert len(loaded.faces) == 2                                 # trimesh split the square

"""The repository's promises: the README's commands and examples work as written."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = 'pip install -e ".[test]" && pytest'
    assert command in readme
    assert command in ci.splitlines()


def test_readme_python_example_runs(tmp_path, monkeypatch):
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## Python\n\n```python\n(.*?)```", readme, re.S).group(1)
    monkeypatch.chdir(ROOT)
    block = block.replace('"sky_cross.exr"', repr(str(tmp_path / "sky_cross.exr")))
    block = block.replace('"out_{face}.exr"', repr(str(tmp_path / "out_{face}.exr")))
    exec(compile(block, "README.md", "exec"), {})
    assert (tmp_path / "sky_cross.exr").exists()
    assert (tmp_path / "out_px.exr").exists()


def test_the_library_entry_points_are_reachable_from_the_package():
    import subprocess
    import sys

    code = ("import sys, envmap; assert 'numba' not in sys.modules; "
            "r = envmap.render_mesh('samples/torus_knot.ply', 'samples/sky_latlong.exr', "
            "resolution=(32, 32), supersample=1); assert r.image.shape == (32, 32, 3); "
            "assert callable(envmap.render.render); "
            "assert callable(envmap.pipeline.run)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr

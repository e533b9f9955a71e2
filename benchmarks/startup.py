"""Wall time of a first run and of a warm run, broken down: imports, compiles, cache loads.

    python benchmarks/startup.py [--quick] [--before DIR]

Every figure is a whole process.  A *cold* run has ``NUMBA_CACHE_DIR``
pointing at a new empty directory (as after installing, or in a fresh
container); a *warm* run uses a cache directory filled by an earlier run of
the same command.  The real cache is never touched.

* imports, each its own process: ``python -c pass``, ``import envmap``,
  ``import envmap_cli.main``, ``import numba``, ``import trimesh``,
  ``import OpenImageIO``, ``envmap --help``;
* ``envmap convert samples/sky_latlong.exr OUT.exr --to hcross`` (default
  size and quality) and ``envmap render samples/torus_knot.ply
  samples/sky_latlong.exr -o OUT.png --resolution 512 --supersample 2``
  (spp 4): warm medians, and cold runs each followed at once by a warm run
  (back to back), with the ratio cold / warm of each pair;
* a breakdown of one cold and one warm run of each command inside an
  instrumented process: the imports, numba's one-time set-up, each kernel's
  compile time (cold; numba's ``numba:compile`` events, outermost only, so a
  kernel's figure includes the helpers it compiles) and cache load time
  (warm), the rest of the command, the third-party modules it imported, and
  for the render the frame alone (the same render again in that process);
* ``envmap warm-up`` into a fresh cache, then the breakdown of each command's
  first run from that cache (for trees that have the command).

``--before DIR`` measures a second source tree (a ``git worktree`` of an
earlier commit) the same way, interleaved with this one, and prints the two
side by side.  Writes ``benchmarks/results/startup.json``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import _common as common

SKY = common.REPO / "samples" / "sky_latlong.exr"
KNOT = common.REPO / "samples" / "torus_knot.ply"
RESOLUTION = 512
SUPERSAMPLE = 2
"""The render: 512x512, 2x2 = 4 samples per pixel."""

LAUNCH = "import sys; from envmap_cli.main import cli; sys.exit(cli(prog_name='envmap'))"
"""How each tree's command line is started (the console script's entry point)."""

HEAVY_MODULES = ("numba", "llvmlite", "trimesh", "scipy", "networkx", "skimage", "dask", "OpenImageIO",
                 "PIL")
"""Third-party modules whose presence after a command the breakdown reports."""


def convert_args(out_dir: Path) -> list[str]:
    """``envmap convert`` of the sample to a cube layout at the default quality."""
    return ["convert", str(SKY), str(out_dir / "sky_hcross.exr"), "--to", "hcross",
            "--overwrite"]


def render_args(out_dir: Path) -> list[str]:
    """``envmap render`` of the knot at 512^2, spp 4."""
    return ["render", str(KNOT), str(SKY), "-o", str(out_dir / "knot.png"), "--resolution",
            str(RESOLUTION), "--supersample", str(SUPERSAMPLE), "--overwrite"]


# --- the instrumented worker (runs inside a child process) ---------------------------


def worker(command: str, out_dir: str) -> None:
    """Run one command inside this process, timing its phases; print JSON."""
    from time import perf_counter

    marks: dict[str, float] = {}
    start = perf_counter()
    import envmap_cli.main as cli_main

    marks["import_cli_s"] = perf_counter() - start
    t0 = perf_counter()
    import numba  # noqa: F401 - timed: the import the kernels need
    from numba.core import caching, event
    from numba.core.registry import cpu_target

    marks["import_numba_s"] = perf_counter() - t0
    t0 = perf_counter()
    cpu_target.target_context.refresh()       # numba's one-time set-up of its CPU target
    marks["numba_setup_s"] = perf_counter() - t0

    compiles: list[dict[str, Any]] = []
    loads: list[dict[str, Any]] = []

    def name_of(function: Any) -> str:
        module = getattr(function, "__module__", "?").replace("envmap.", "")
        return f"{module}.{getattr(function, '__qualname__', function)}"

    class Compiles(event.Listener):
        def __init__(self) -> None:
            self.stack: list[float] = []

        def on_start(self, ev: Any) -> None:
            self.stack.append(perf_counter())

        def on_end(self, ev: Any) -> None:
            began = self.stack.pop()
            if not self.stack:
                dispatcher = ev.data.get("dispatcher")
                compiles.append({"kernel": name_of(dispatcher.py_func),
                                 "seconds": perf_counter() - began})

    event.register("numba:compile", Compiles())
    original = caching.Cache.load_overload

    def timed_load(self: Any, sig: Any, target_context: Any) -> Any:
        began = perf_counter()
        result = original(self, sig, target_context)
        if result is not None:
            loads.append({"kernel": name_of(self._py_func), "seconds": perf_counter() - began})
        return result

    caching.Cache.load_overload = timed_load
    args = convert_args(Path(out_dir)) if command == "convert" else render_args(Path(out_dir))
    t0 = perf_counter()
    try:
        cli_main.cli.main(args=args, prog_name="envmap", standalone_mode=False)
    except SystemExit as error:
        if error.code:
            raise
    marks["command_s"] = perf_counter() - t0
    imported = [name for name in HEAVY_MODULES if name in sys.modules]
    if command == "render":
        import envmap
        from envmap.render import load_mesh, render

        mesh, env = load_mesh(KNOT), envmap.read(SKY)
        t0 = perf_counter()
        render(mesh, env, resolution=(RESOLUTION, RESOLUTION), supersample=SUPERSAMPLE)
        marks["frame_s"] = perf_counter() - t0
    compiled = sum(c["seconds"] for c in compiles)
    loaded = sum(c["seconds"] for c in loads)
    marks["compile_s"] = compiled
    marks["cache_load_s"] = loaded
    marks["rest_of_command_s"] = marks["command_s"] - compiled - loaded
    common.worker_reply({**marks, "compiles": compiles, "loads": loads,
                         "modules": imported, "process_s": perf_counter() - start})


# --- whole-process timings -------------------------------------------------------------


class Tree:
    """A source tree to measure: its import path and its own cache directories.

    Every process runs in a directory of its own (``-c`` puts the working
    directory first on ``sys.path``, where a source tree would shadow the
    tree measured) and imports ``envmap`` and ``envmap_cli`` through links
    to the tree, so its kernels are cached under one path.
    """

    def __init__(self, label: str, source: Path, work: Path) -> None:
        self.label = label
        self.source = source
        self.root = work / label
        path = self.root / "path"
        path.mkdir(parents=True)
        (path / "envmap").symlink_to(source / "envmap")
        (path / "envmap_cli").symlink_to(source / "cli")
        self.out = self.root / "out"
        self.out.mkdir()
        self.warm_cache = self.root / "warm-cache"
        self.warm_cache.mkdir()
        self.env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        self.env["PYTHONPATH"] = os.pathsep.join(
            [str(path), str(common.HERE)] + ([os.environ["PYTHONPATH"]]
                                             if os.environ.get("PYTHONPATH") else []))
        self._colds = 0

    def cold_cache(self) -> Path:
        """A new empty cache directory."""
        self._colds += 1
        cache = self.root / f"cold-cache-{self._colds}"
        cache.mkdir()
        return cache

    def environ(self, cache: Path | None = None) -> dict[str, str]:
        return dict(self.env, NUMBA_CACHE_DIR=str(cache or self.warm_cache))

    def check_imports(self) -> None:
        """Make sure a process started as the measured ones are imports this tree's code."""
        code = "import envmap, envmap_cli; print(envmap.__file__); print(envmap_cli.__file__)"
        found = subprocess.run([sys.executable, "-c", code], env=self.environ(), cwd=self.root,
                               capture_output=True, text=True, check=True).stdout.split()
        expected = [self.source / "envmap" / "__init__.py", self.source / "cli" / "__init__.py"]
        if [Path(f).resolve() for f in found] != expected:
            raise SystemExit(f"{self.label}: imports {found}, not {self.source}'s modules")

    def cli(self, args: list[str]) -> list[str]:
        return [sys.executable, "-c", LAUNCH, *args]


def wall(command: list[str], env: dict[str, str], cwd: Path) -> float:
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({proc.returncode}):\n{proc.stderr}")
    return seconds


def summary(times: list[float]) -> dict[str, Any]:
    return {"median_s": statistics.median(times), "min_s": min(times), "runs_s": times}


def interleaved(trees: list[Tree], command: Any, runs: int) -> dict[str, dict[str, Any]]:
    """``command(tree)`` (an argv and an environment) timed ``runs`` times per tree, in turn."""
    times: dict[str, list[float]] = {tree.label: [] for tree in trees}
    for tree in trees:                       # one run each not counted (file caches, pyc)
        wall(*command(tree), cwd=tree.root)
    for _ in range(runs):
        for tree in trees:
            times[tree.label].append(wall(*command(tree), cwd=tree.root))
    return {label: summary(values) for label, values in times.items()}


IMPORTS = {
    "python -c pass": "pass",
    "import envmap": "import envmap",
    "import envmap_cli.main": "import envmap_cli.main",
    "import numba": "import numba",
    "import trimesh": "import trimesh",
    "import OpenImageIO": "import OpenImageIO",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 warm runs, 1 cold pair")
    parser.add_argument("--before", type=Path, default=None, metavar="DIR",
                        help="also measure the source tree DIR (e.g. a git worktree of an "
                             "earlier commit), side by side")
    parser.add_argument("--cold-runs", type=int, default=None, metavar="N",
                        help="cold/warm pairs per command (default 2, --quick 1)")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    parser.add_argument("--worker", nargs=2, metavar=("COMMAND", "OUT_DIR"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(*args.worker)
        return 0
    runs = 3 if args.quick else 5
    cold_runs = args.cold_runs or (1 if args.quick else 2)
    for sample in (SKY, KNOT):
        if not sample.exists():
            raise SystemExit(f"missing {sample}")

    quiet = common.wait_for_quiet(args.wait_quiet)
    work = Path(tempfile.mkdtemp(prefix="envmap-startup-"))
    trees = [Tree("after", common.REPO, work)]
    if args.before is not None:
        trees.insert(0, Tree("before", args.before.resolve(), work))
    results: dict[str, Any] = {"imports": {}, "warm": {}, "cold_pairs": {}, "breakdown": {}}
    try:
        for tree in trees:
            tree.check_imports()
        print("imports ...", flush=True)
        for name, code in IMPORTS.items():
            results["imports"][name] = interleaved(
                trees, lambda t, code=code: ([sys.executable, "-c", code], t.environ()), runs)
        results["imports"]["envmap --help"] = interleaved(
            trees, lambda t: (t.cli(["--help"]), t.environ()), runs)

        commands = {"convert": convert_args, "render": render_args}
        for name, make in commands.items():
            print(f"envmap {name}, warm ...", flush=True)
            results["warm"][name] = interleaved(
                trees, lambda t, make=make: (t.cli(make(t.out)), t.environ()), runs)

        for name, make in commands.items():
            pairs: dict[str, list[dict[str, float]]] = {t.label: [] for t in trees}
            for _ in range(cold_runs):
                for tree in trees:
                    cache = tree.cold_cache()
                    cold = wall(tree.cli(make(tree.out)), tree.environ(cache), tree.root)
                    warm = wall(tree.cli(make(tree.out)), tree.environ(cache), tree.root)
                    pairs[tree.label].append({"cold_s": cold, "warm_s": warm,
                                              "ratio": cold / warm})
                    print(f"  {tree.label}: envmap {name} cold {cold:.2f} s, then warm "
                          f"{warm:.2f} s ({cold / warm:.1f}x)", flush=True)
            results["cold_pairs"][name] = {
                label: {"pairs": values,
                        "cold_median_s": statistics.median(p["cold_s"] for p in values),
                        "warm_median_s": statistics.median(p["warm_s"] for p in values),
                        "ratio_median": statistics.median(p["ratio"] for p in values)}
                for label, values in pairs.items()}

        for name in commands:
            print(f"breakdown of envmap {name} ...", flush=True)
            for tree in trees:
                worker_args = [str(Path(__file__).resolve()), "--worker", name, str(tree.out)]
                cold = common.run_worker(worker_args, env=tree.environ(tree.cold_cache()))
                warm = common.run_worker(worker_args, env=tree.environ())
                results["breakdown"].setdefault(name, {})[tree.label] = {"cold": cold,
                                                                         "warm": warm}

        for tree in trees:
            if not (tree.source / "cli" / "warmup.py").exists():
                continue
            print(f"envmap warm-up into a fresh cache, then each command ({tree.label}) ...",
                  flush=True)
            cache = tree.cold_cache()
            seconds = wall(tree.cli(["warm-up"]), tree.environ(cache), tree.root)
            after = {"warm_up_s": seconds}
            for name in commands:
                worker_args = [str(Path(__file__).resolve()), "--worker", name, str(tree.out)]
                after[name] = common.run_worker(worker_args, env=tree.environ(cache))
            results.setdefault("after_warm_up", {})[tree.label] = after
    finally:
        shutil.rmtree(work, ignore_errors=True)

    labels = [t.label for t in trees]
    data = {"commands": {"convert": "envmap " + " ".join(convert_args(Path("."))),
                         "render": "envmap " + " ".join(render_args(Path(".")))},
            "trees": {t.label: str(t.source) for t in trees}, "runs": runs,
            "cold_runs": cold_runs, "quiet": quiet, "loadavg": os.getloadavg(),
            "results": results}
    path = common.write_json("startup-quick" if args.quick else "startup", data)
    print()
    print(report(results, labels))
    print(f"wrote {path}")
    return 0


def report(results: dict[str, Any], labels: list[str]) -> str:
    """The tables: whole-process figures, then the breakdowns."""
    ms = common.ms
    rows = [[name] + [ms(figures[label]["median_s"]) for label in labels]
            for name, figures in results["imports"].items()]
    for name, figures in results["warm"].items():
        rows.append([f"envmap {name}, warm"] + [ms(figures[label]["median_s"])
                                                 for label in labels])
    for name, figures in results["cold_pairs"].items():
        rows.append([f"envmap {name}, cold"] + [ms(figures[label]["cold_median_s"])
                                                 for label in labels])
        rows.append([f"envmap {name}, cold / warm (back to back)"]
                    + [f"{figures[label]['ratio_median']:.1f}x" for label in labels])
    lines = [common.format_table(["whole process (median)"] + [f"{label} ms" for label in labels],
                                 rows), ""]
    for name, trees in results["breakdown"].items():
        for label in labels:
            cold, warm = trees[label]["cold"], trees[label]["warm"]
            phase_rows = [[phase, ms(cold.get(key)), ms(warm.get(key))] for phase, key in (
                ("import envmap_cli.main", "import_cli_s"), ("import numba", "import_numba_s"),
                ("numba set-up", "numba_setup_s"), ("compile", "compile_s"),
                ("cache load", "cache_load_s"), ("rest of the command", "rest_of_command_s"),
                ("the frame alone", "frame_s"), ("whole process", "child_wall_s"))]
            lines.append(f"envmap {name} ({label}); modules imported, warm: "
                         + ", ".join(warm["modules"]))
            lines.append(common.format_table(["phase", "cold ms", "warm ms"], phase_rows))
            kernels: dict[str, list[Any]] = {}
            for entry in cold["compiles"]:
                kernels.setdefault(entry["kernel"], [0.0, 0.0])[0] += entry["seconds"]
            for entry in warm["loads"]:
                kernels.setdefault(entry["kernel"], [0.0, 0.0])[1] += entry["seconds"]
            lines.append(common.format_table(
                ["kernel", "compile ms", "cache load ms"],
                [[k, ms(v[0]), ms(v[1])] for k, v in sorted(kernels.items(),
                                                             key=lambda kv: -kv[1][0])]))
            lines.append("")
    for label, after in results.get("after_warm_up", {}).items():
        lines.append(f"after `envmap warm-up` into a fresh cache ({label}, "
                     f"{after['warm_up_s']:.1f} s):")
        lines.append(common.format_table(
            ["first run", "whole process ms", "compile ms", "cache load ms"],
            [[f"envmap {name}", ms(after[name]["child_wall_s"]), ms(after[name]["compile_s"]),
              ms(after[name]["cache_load_s"])] for name in ("convert", "render")]))
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

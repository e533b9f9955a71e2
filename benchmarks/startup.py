"""Wall time of the command line: start-up, a small conversion, a cold JIT cache.

    python benchmarks/startup.py [--quick]

Each figure is a fresh process (median of 5; cold runs median of 3):

* ``envmap --help``;
* ``python -c "import envmap"`` and the import of the CLI module;
* ``envmap convert samples/sky_latlong.exr OUT.png --to hcross --size 128
  --overwrite`` with a warm numba cache;
* the same with a cold cache: ``NUMBA_CACHE_DIR`` points at a new empty
  directory for each run, so the real cache is left alone;
* the first ``envmap.convert`` call in a fresh process (warm cache), from
  Python.

Also records the slowest imports (``python -X importtime``).  Writes
``benchmarks/results/startup.json``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common as common

SAMPLE = common.REPO / "samples" / "sky_latlong.exr"
_SCRIPT = shutil.which("envmap", path=str(Path(sys.executable).parent))
CLI = [_SCRIPT] if _SCRIPT else [sys.executable, "-c",
                                 "import sys; from envmap_cli.main import cli; sys.exit(cli())"]
"""The ``envmap`` console script beside this interpreter, else its entry point."""

FIRST_CONVERT = """
import time
t0 = time.perf_counter()
import numpy as np
import envmap
t1 = time.perf_counter()
env = envmap.EnvironmentMap.from_array(np.ones((64, 128, 3), np.float32), "latlong")
envmap.convert(env, "hcross", size=32)
t2 = time.perf_counter()
envmap.convert(env, "hcross", size=32)
t3 = time.perf_counter()
print('{"import_s": %f, "first_convert_s": %f, "second_convert_s": %f}' % (t1 - t0, t2 - t1, t3 - t2))
"""


def wall(command: list[str], env: dict[str, str] | None = None) -> float:
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({proc.returncode}):\n{proc.stderr}")
    return seconds


def median_wall(command: list[str], runs: int, env: dict[str, str] | None = None,
                warmup: int = 1) -> dict:
    for _ in range(warmup):
        wall(command, env)
    times = [wall(command, env) for _ in range(runs)]
    return {"median_s": statistics.median(times), "min_s": min(times), "runs_s": times}


def slowest_imports(module: str, count: int = 12) -> list[dict]:
    """The imports with the largest cumulative times (ms), any depth."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"],
                          capture_output=True, text=True, check=True)
    rows = []
    for line in proc.stderr.splitlines():
        match = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
        if match:
            rows.append({"module": match.group(4), "cumulative_ms": int(match.group(2)) / 1e3,
                         "depth": (len(match.group(3)) - 1) // 2})
    rows.sort(key=lambda r: -r["cumulative_ms"])
    return rows[:count]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 runs, 1 cold run")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    args = parser.parse_args(argv)
    runs = 3 if args.quick else 5
    cold_runs = 1 if args.quick else 3
    if not SAMPLE.exists():
        raise SystemExit(f"missing {SAMPLE}")

    quiet = common.wait_for_quiet(args.wait_quiet)
    work = Path(tempfile.mkdtemp(prefix="envmap-startup-"))
    out_png = work / "x.png"
    convert = CLI[:] + ["convert", str(SAMPLE), str(out_png), "--to", "hcross", "--size", "128",
                        "--overwrite"]
    base_env = dict(os.environ)
    base_env.pop("NUMBA_CACHE_DIR", None)
    results: dict = {}
    try:
        print("envmap --help ...", flush=True)
        results["help"] = median_wall(CLI + ["--help"], runs, base_env)
        print("imports ...", flush=True)
        results["python_bare"] = median_wall([sys.executable, "-c", "pass"], runs, base_env)
        results["import_envmap"] = median_wall([sys.executable, "-c", "import envmap"], runs,
                                               base_env)
        results["import_cli"] = median_wall([sys.executable, "-c", "import envmap_cli.main"],
                                            runs, base_env)
        results["import_numba"] = median_wall([sys.executable, "-c", "import numba"], runs,
                                              base_env)
        print("envmap convert, warm cache ...", flush=True)
        results["convert_warm"] = median_wall(convert, runs, base_env, warmup=1)
        print("first envmap.convert in a fresh process ...", flush=True)
        api = [common.run_worker(["-c", FIRST_CONVERT], env=base_env) for _ in range(runs)]
        results["api_first_convert"] = {
            key: statistics.median(a[key] for a in api)
            for key in ("import_s", "first_convert_s", "second_convert_s")}
        print("envmap convert, cold cache ...", flush=True)
        cold = []
        for n in range(cold_runs):
            cache = work / f"numba-cache-{n}"
            cache.mkdir()
            env = dict(base_env, NUMBA_CACHE_DIR=str(cache))
            cold.append(wall(convert, env))
            print(f"  cold run {n + 1}: {cold[-1]:.2f} s", flush=True)
        results["convert_cold"] = {"median_s": statistics.median(cold), "min_s": min(cold),
                                   "runs_s": cold}
        results["slowest_imports_cli"] = slowest_imports("envmap_cli.main")
    finally:
        shutil.rmtree(work, ignore_errors=True)

    data = {"command": " ".join(["envmap"] + convert[len(CLI):]).replace(str(out_png), "OUT.png")
            .replace(str(common.REPO) + "/", ""), "runs": runs, "cold_runs": cold_runs,
            "quiet": quiet, "loadavg": os.getloadavg(), "results": results}
    path = common.write_json("startup-quick" if args.quick else "startup", data)
    rows = [["envmap --help", common.ms(results["help"]["median_s"])],
            ["python -c pass", common.ms(results["python_bare"]["median_s"])],
            ["import numba", common.ms(results["import_numba"]["median_s"])],
            ["import envmap", common.ms(results["import_envmap"]["median_s"])],
            ["import envmap_cli.main", common.ms(results["import_cli"]["median_s"])],
            ["envmap convert ... --to hcross --size 128 (warm cache)",
             common.ms(results["convert_warm"]["median_s"])],
            ["envmap convert ... (cold cache: first run ever)",
             common.ms(results["convert_cold"]["median_s"])],
            ["envmap.convert first call in a process (warm cache)",
             common.ms(results["api_first_convert"]["first_convert_s"])],
            ["envmap.convert second call", common.ms(results["api_first_convert"]["second_convert_s"])]]
    print()
    print(common.format_table(["wall time", "ms"], rows))
    print("slowest imports of the CLI (cumulative ms): " + ", ".join(
        f"{r['module']} {r['cumulative_ms']:.0f}" for r in results["slowest_imports_cli"][:10]))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Throughput of ``envmap batch`` (maps per minute) against the number of workers.

    python benchmarks/batch.py [--quick] [--maps N] [--width W] [--workers 1,2] [--no-dask]

A batch of N lat-long maps (W x W/2, half-float EXR, all different) is run
through a four-output recipe like the one in ``samples/recipe.toml``: a float
vstrip for an engine, a PNG hcross preview, a PNG mirror-ball thumbnail and a
small lat-long.  Each configuration writes into a fresh OUTDIR, so every map is
really converted:

* ``local``: ``envmap.pipeline.run(jobs=n, threads=1)`` -- n local worker
  processes, each converting with one thread, so the speed-up measures the
  process pool alone;
* ``dask``: a ``distributed.LocalCluster`` of n single-threaded worker
  processes (``processes=True``), started (and warmed up) before timing, as a
  long-lived cluster would be, each conversion with one thread (``threads=1``);
* ``this process``: ``jobs=1`` with numba's default threads (all CPUs inside
  each conversion), for reference.

Two rates are reported: over the whole wall-clock time (including starting
local workers), and the steady rate after the first wave of maps (what a long
batch approaches).  The settings are run in ``--repeats`` rounds and the best
run of each is kept: on a shared machine the best run is the least disturbed.
"busy CPUs" is the whole machine's CPU use during that run (``/proc/stat``):
about the worker count when nothing else ran.  Prints a table and writes
``benchmarks/results/batch.json`` (``batch-quick.json`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import _common as common
import numpy as np

RECIPE = """\
[defaults]
quality = "balanced"

[[outputs]]
layout = "vstrip"
size = 256
format = "exr"
dtype = "float"
name = "engine/{stem}_cube.{ext}"

[[outputs]]
layout = "hcross"
size = 128
format = "png"
name = "preview/{stem}_cross.{ext}"

[[outputs]]
layout = "mirrorball"
size = 256
format = "png"
name = "thumbs/{stem}_ball.{ext}"

[[outputs]]
layout = "latlong"
size = 128
format = "exr"
name = "tool/{stem}_latlong.{ext}"
"""


def make_inputs(folder: Path, count: int, width: int) -> list[Path]:
    """``count`` different lat-longs of the shared test scene, as half-float EXR."""
    import envmap

    folder.mkdir(parents=True, exist_ok=True)
    base = common.latlong_scene(width)
    paths = []
    for number in range(count):
        # Roll each map by a different longitude so no two inputs are alike.
        pixels = np.roll(base, shift=(number * width) // max(1, count), axis=1)
        path = folder / f"map{number:03d}.exr"
        envmap.EnvironmentMap.from_array(pixels, "latlong").write(path, overwrite=True)
        paths.append(path)
    return paths


def machine_busy() -> tuple[int, int]:
    """(busy, total) CPU jiffies of the whole machine so far (``/proc/stat``)."""
    try:
        with open("/proc/stat", encoding="ascii") as stream:
            fields = [int(v) for v in stream.readline().split()[1:]]
    except OSError:
        return 0, 0
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return sum(fields) - idle, sum(fields)


def timed_batch(recipe: Path, inputs: list[Path], outdir: Path, **options: Any) -> dict[str, Any]:
    """Run one batch into a fresh OUTDIR: wall time, when each map came back, machine use."""
    from envmap import pipeline

    shutil.rmtree(outdir, ignore_errors=True)
    finished: list[float] = []

    def progress(event) -> None:
        if event.event == "done":
            finished.append(time.perf_counter())

    busy_before, total_before = machine_busy()
    start = time.perf_counter()
    result = pipeline.run(recipe, inputs, outdir, progress=progress, **options)
    wall = time.perf_counter() - start
    busy_after, total_after = machine_busy()
    if not result.ok or len(result.converted) != len(inputs):
        raise RuntimeError(f"benchmark batch failed: {result.summary()}")
    cpus = os.cpu_count() or 1
    machine = (busy_after - busy_before) / max(1, total_after - total_before)
    return {"wall_s": wall, "finished_s": [t - start for t in finished],
            "outputs": result.outputs_written, "machine_busy": machine * cpus}


def rates(run: dict[str, Any], maps: int, workers: int) -> dict[str, float]:
    """Maps per minute over the wall time, and after the first wave of ``workers`` maps."""
    finished = sorted(run["finished_s"])
    wall_rate = 60.0 * maps / run["wall_s"]
    steady = None
    if len(finished) > workers:
        span = finished[-1] - finished[workers - 1]
        if span > 0:
            steady = 60.0 * (len(finished) - workers) / span
    return {"maps_per_min": wall_rate, "steady_maps_per_min": steady}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="8 maps of 512, one round")
    parser.add_argument("--maps", type=int, default=None, help="number of input maps (24)")
    parser.add_argument("--width", type=int, default=None, help="lat-long width (1024)")
    parser.add_argument("--workers", default="1,2", help="worker counts, e.g. 1,2,4")
    parser.add_argument("--repeats", type=int, default=None,
                        help="rounds over every setting; the best run of each is kept (3)")
    parser.add_argument("--no-dask", action="store_true", help="local processes only")
    args = parser.parse_args()
    maps = args.maps or (8 if args.quick else 24)
    width = args.width or (512 if args.quick else 1024)
    repeats = args.repeats or (1 if args.quick else 3)
    worker_counts = [int(n) for n in args.workers.split(",")]
    try:
        import distributed
    except ImportError:
        distributed = None
    if args.no_dask:
        distributed = None
    elif distributed is None:
        print("dask.distributed is not installed: no Dask rows", file=sys.stderr)

    settings = [("this process", 1, os.cpu_count() or 1)]
    settings += [("local", count, 1) for count in worker_counts]
    settings += [("dask", count, 1) for count in worker_counts] if distributed else []
    runs: dict[tuple, list[dict[str, Any]]] = {setting: [] for setting in settings}
    with tempfile.TemporaryDirectory(prefix="envmap-batch-bench-") as scratch:
        root = Path(scratch)
        recipe = root / "recipe.toml"
        recipe.write_text(RECIPE)
        inputs = make_inputs(root / "maps", maps, width)
        timed_batch(recipe, inputs[:1], root / "warm")  # compile/load the kernels once
        # Rounds over all settings, so that a burst of other work on a shared
        # machine spoils one run of a setting rather than all of them.
        for round_number in range(repeats):
            for setting in settings:
                mode, count, _ = setting
                if mode == "this process":
                    run = timed_batch(recipe, inputs, root / "out")
                elif mode == "local":
                    run = timed_batch(recipe, inputs, root / "out", jobs=count, threads=1)
                else:
                    with distributed.LocalCluster(n_workers=count, threads_per_worker=1,
                                                  processes=True,
                                                  dashboard_address=":0") as cluster, \
                            distributed.Client(cluster) as client:
                        timed_batch(recipe, inputs[:count], root / "warm", scheduler=client,
                                    threads=1)
                        run = timed_batch(recipe, inputs, root / "out", scheduler=client,
                                          threads=1)
                runs[setting].append(run)
                print(f"round {round_number + 1}: {mode} x{count}: "
                      f"{60.0 * maps / run['wall_s']:.1f} maps/min, machine busy "
                      f"{run['machine_busy']:.2f} CPUs", file=sys.stderr)

    rows: list[dict[str, Any]] = []
    for setting in settings:
        mode, count, threads = setting
        best = min(runs[setting], key=lambda run: run["wall_s"])
        rows.append({"mode": mode, "workers": count, "threads": threads, **best,
                     **rates(best, maps, count),
                     "all_wall_s": [run["wall_s"] for run in runs[setting]]})
    for row in rows:
        first = next(r for r in rows if r["mode"] == row["mode"])
        row["speedup"] = row["maps_per_min"] / first["maps_per_min"]
        steady_first = first.get("steady_maps_per_min")
        row["steady_speedup"] = (row["steady_maps_per_min"] / steady_first
                                 if row.get("steady_maps_per_min") and steady_first else None)

    def fmt(value, digits=1):
        return "-" if value is None else f"{value:.{digits}f}"

    table = common.format_table(
        ["mode", "workers", "threads", "wall s", "maps/min", "x", "steady maps/min", "x",
         "busy CPUs"],
        [[r["mode"], r["workers"], r["threads"], fmt(r["wall_s"], 2), fmt(r["maps_per_min"]),
          fmt(r["speedup"], 2), fmt(r["steady_maps_per_min"]), fmt(r["steady_speedup"], 2),
          fmt(r["machine_busy"], 2)]
         for r in rows])
    print(f"{maps} maps of {width}x{width // 2}, 4 outputs each, best of {repeats} rounds; "
          f"busy CPUs: the whole machine's CPU use during the best run "
          f"(of {os.cpu_count()}), others' work included")
    print(table)
    path = common.write_json("batch-quick" if args.quick else "batch", {
        "maps": maps, "width": width, "repeats": repeats, "recipe": RECIPE, "rows": rows})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""Speed of the preview renderer (``envmap.render``).

    python benchmarks/render.py [--quick] [--warm-only] [--wait-quiet S]

The scene of the issue's targets: a (2, 3) torus knot of 100 000 triangles
(:func:`envmap.data.shapes.torus_knot`, 1000 rings of 50 vertices, file-style
normals), the sample sky ``samples/sky_latlong.exr`` (1024 x 512 lat-long),
the automatic camera (the mesh framed from azimuth 30, elevation 20, fov 40),
``reflect`` mode, the environment as background.

Rows:

* ``512x512 supersample 2`` (target <= 0.07 s warm) and ``1024x1024 supersample 4``
  (target <= 2 s): warm median and minimum of several renders
  (``envmap.render.render`` on a loaded mesh and map), and the process CPU
  time of the median run (all threads). The targets are judged on the
  minimum: on a shared machine the others' work only ever adds time. Each
  case first waits for idle CPUs again; when CPU time is close to wall time
  with two threads, a core was taken by other work during the runs;
* the same 512 scene with a transparent background (only covered samples
  are shaded), in ``spheremap`` mode, and with one thread;
* the first call in a fresh process, with numba's cache cold (an empty
  ``NUMBA_CACHE_DIR``: every kernel compiles) and warm (the same directory
  after a first run), for ``import envmap.render`` plus one 512 supersample 2 render;
* a 36-frame turntable of the 512 supersample 2 scene written as PNG frames plus the
  animated GIF (``render_turntable``): seconds per frame;
* where the time of a 512 supersample 2 frame goes, with two threads and with one
  (:func:`stage_breakdown`): each stage timed on its own or as the difference
  of two renders that differ by it (minima over repeats).

Writes ``benchmarks/results/render.json`` (``render-quick.json`` with
``--quick``: fewer repeats, no 1024 supersample 4 row). ``--warm-only``
times only the warm rows (no fresh processes, turntable or stages) and
writes nothing: the quick check for comparing two versions side by side
(``PYTHONPATH=TREE python benchmarks/render.py --quick --warm-only``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import _common as common

TARGETS = {"512x512 supersample 2": 0.07, "1024x1024 supersample 4": 2.0}
"""The issue's warm-time targets, in seconds."""

SKY = common.REPO / "samples" / "sky_latlong.exr"

WORKER = r"""
import json, sys, time
start = time.perf_counter()
import envmap
import envmap.render as R
from envmap.data.shapes import torus_knot
imported = time.perf_counter() - start
mesh = R.Mesh.from_arrays(*torus_knot(segments=1000, sides=50))
env = envmap.read(sys.argv[1])
tick = time.perf_counter()
R.render(mesh, env, resolution=(512, 512), supersample=2)
first = time.perf_counter() - tick
tick = time.perf_counter()
R.render(mesh, env, resolution=(512, 512), supersample=2)
second = time.perf_counter() - tick
print(json.dumps({"import_s": imported, "first_render_s": first, "second_render_s": second}))
"""


def knot_mesh():
    import envmap.render as R
    from envmap.data.shapes import torus_knot

    return R.Mesh.from_arrays(*torus_knot(segments=1000, sides=50))


def stage_breakdown(mesh, env, repeats: int) -> dict:
    """Seconds of each stage of the 512 x 512 supersample 2 frame (minima over ``repeats``).

    * ``front``: option checks, mesh and map checks, the camera;
    * ``raster setup``: projection, triangle setup, clipping, binning
      (:func:`envmap.render.raster.prepare`);
    * ``rasterization``: drawing every band's triangles into full-size
      buffers, without shading (``rasterize_bands``, as the visibility query
      does; the renderer draws each band into a small scratch buffer
      instead, so this is an upper bound);
    * ``mirror shading``: a render with a transparent background (only the
      mirror's samples are shaded) less the two stages above;
    * ``background lookups``: a render with the environment as background
      less the transparent one;
    * ``python and results``: ``render`` less ``draw`` and ``front``;
    * ``display and PNG``: the tone-mapped PNG of the frame (a turntable's
      per-frame output, without the GIF).
    """
    import numpy as np

    import envmap.render as R
    from envmap.render import raster, renderer
    from envmap.render._raster_kernels import rasterize_bands
    from envmap.render.output import write_result

    def best(function) -> float:
        return common.timed(function, repeats=repeats)["min_s"]

    resolution, k = (512, 512), 2
    options = renderer.check_options(supersample=k)
    transparent = renderer.check_options(supersample=k, background="transparent")
    unit, world, _ = renderer.resolve_camera(mesh, resolution=resolution)
    front = best(lambda: (renderer.check_options(supersample=k), renderer.as_mesh(mesh),
                          renderer.checked_environment(renderer.as_environment(env)),
                          renderer.resolve_camera(mesh, resolution=resolution)))
    scratch = raster.Scratch()
    setup_s = best(lambda: raster.prepare(mesh, unit, 2, scratch=scratch))
    setup = raster.prepare(mesh, unit, 2)
    depth = np.full((setup.height, setup.width), -np.inf)
    ids = np.full((setup.height, setup.width), -1, np.int32)

    def rasterize():
        depth.fill(-np.inf)
        ids.fill(-1)
        rasterize_bands(setup.bins, setup.offsets, setup.band_rows, setup.tri_fixed, setup.tri_q,
                        setup.tri_src, setup.tri_box, depth, ids, False)

    raster_s = best(rasterize)
    clear_s = best(lambda: (depth.fill(-np.inf), ids.fill(-1)))
    draw_transparent = best(lambda: renderer.draw(mesh, env, unit, world, transparent))
    draw_env = best(lambda: renderer.draw(mesh, env, unit, world, options))
    full = best(lambda: R.render(mesh, env, resolution=resolution, supersample=k))
    result = R.render(mesh, env, resolution=resolution, supersample=k)
    with tempfile.TemporaryDirectory(prefix="envmap-stages-") as folder:
        png = Path(folder) / "frame.png"
        png_s = best(lambda: write_result(result, png, overwrite=True))
    raster_only = max(raster_s - clear_s, 0.0)
    return {
        "front": front,
        "raster setup": setup_s,
        "rasterization": raster_only,
        "mirror shading": draw_transparent - setup_s - raster_only,
        "background lookups": draw_env - draw_transparent,
        "python and results": full - draw_env - front,
        "render total": full,
        "display and PNG": png_s,
    }


def first_call(cache_dir: str) -> dict:
    """A fresh process: import, then two renders; numba caching to ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    return common.run_worker(["-c", WORKER, str(SKY)], env=env)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no 1024 row")
    parser.add_argument("--warm-only", action="store_true",
                        help="only the warm rows; write no results file")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 15

    quiet = common.wait_for_quiet(args.wait_quiet)
    load_before = os.getloadavg()

    # first calls in fresh processes, before this process compiles anything
    if not args.warm_only:
        with tempfile.TemporaryDirectory(prefix="envmap-numba-") as cache_dir:
            cold = first_call(cache_dir)
            warm_cache = first_call(cache_dir)

    import numba

    import envmap
    import envmap.render as R
    from envmap.render.output import render_turntable

    mesh = knot_mesh()
    env = envmap.read(SKY)
    threads = numba.get_num_threads()
    cases = [("512x512 supersample 2", dict(resolution=(512, 512), supersample=2))]
    if not args.quick:
        cases.append(("1024x1024 supersample 4", dict(resolution=(1024, 1024), supersample=4)))
    cases += [
        ("512x512 supersample 2, transparent",
         dict(resolution=(512, 512), supersample=2, background="transparent")),
        ("512x512 supersample 2, spheremap",
         dict(resolution=(512, 512), supersample=2, mode="spheremap")),
        ("512x512 supersample 1", dict(resolution=(512, 512), supersample=1)),
    ]
    rows = {}
    for name, options in cases:
        big = options["resolution"][0] > 512
        # other people's work starting mid-run takes a core: wait again before each case
        case_quiet = common.wait_for_quiet(min(args.wait_quiet, 120.0))
        timing = common.timed(lambda options=options: R.render(mesh, env, **options),
                              repeats=3 if big else repeats)
        timing["busy_before"] = case_quiet["busy_before"]
        result = R.render(mesh, env, **options)
        timing["coverage"] = float(result.coverage.mean())
        timing["stages_s"] = result.timings
        rows[name] = timing
        print(f"{name}: {timing['median_s']:.4f} s", flush=True)
    numba.set_num_threads(1)
    rows["512x512 supersample 2, 1 thread"] = common.timed(
        lambda: R.render(mesh, env, resolution=(512, 512), supersample=2), repeats=max(3, repeats // 3))
    numba.set_num_threads(threads)
    if args.warm_only:
        print()
        print(f"{envmap.__file__}; {threads} threads")
        print(common.format_table(
            ["case", "median s", "min s", "cpu s"],
            [[name, f"{t['median_s']:.4f}", f"{t['min_s']:.4f}", f"{t['cpu_median_s']:.4f}"]
             for name, t in rows.items()]))
        return {"warm": rows}

    with tempfile.TemporaryDirectory(prefix="envmap-turntable-") as folder:
        start = time.perf_counter()
        report = render_turntable(mesh, env, Path(folder) / "knot_{frame}.png", 36,
                                  resolution=(512, 512), supersample=2)
        turntable_s = time.perf_counter() - start
    turntable = {"frames": 36, "total_s": turntable_s, "per_frame_s": turntable_s / 36,
                 "render_and_write_per_frame_s": report["seconds_per_frame"]}

    stages = {}
    for count in sorted({threads, 1}, reverse=True):
        numba.set_num_threads(count)
        common.wait_for_quiet(min(args.wait_quiet, 120.0))
        stages[f"{count} threads"] = stage_breakdown(mesh, env, repeats)
    numba.set_num_threads(threads)

    table = []
    for name, timing in rows.items():
        target = TARGETS.get(name)
        table.append([name, f"{timing['median_s']:.4f}", f"{timing['min_s']:.4f}",
                      f"{timing['cpu_median_s']:.4f}",
                      "" if target is None else f"{target:g}",
                      "" if target is None else ("yes" if timing["min_s"] <= target else "no")])
    print()
    print(f"torus knot, {len(mesh.faces)} triangles; {SKY.name}; reflect; {threads} threads; "
          f"CPUs busy before: {quiet['busy_before']:.0%}")
    print(common.format_table(["case", "median s", "min s", "cpu s", "target s", "met"], table))
    print()
    print(common.format_table(
        ["first call in a fresh process", "import s", "first render s", "second render s"],
        [["numba cache cold", f"{cold['import_s']:.2f}", f"{cold['first_render_s']:.2f}",
          f"{cold['second_render_s']:.3f}"],
         ["numba cache warm", f"{warm_cache['import_s']:.2f}",
          f"{warm_cache['first_render_s']:.2f}", f"{warm_cache['second_render_s']:.3f}"]]))
    print()
    print(f"turntable, 36 frames of 512x512 supersample 2 with PNG frames and a GIF: "
          f"{turntable['per_frame_s']:.3f} s per frame ({turntable_s:.1f} s in all)")
    print()
    names = list(next(iter(stages.values())))
    print(common.format_table(
        ["512x512 supersample 2 stage, ms (min)"] + list(stages),
        [[name] + [f"{stages[key][name] * 1e3:.1f}" for key in stages] for name in names]))

    payload = {"quiet": quiet, "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
               "threads": threads, "triangles": int(len(mesh.faces)), "environment": SKY.name,
               "targets_s": TARGETS, "warm": rows, "first_call": {"cold": cold,
                                                                 "warm_cache": warm_cache},
               "turntable": turntable, "stages_s": stages}
    path = common.write_json("render-quick" if args.quick else "render", payload)
    print(f"\nwrote {path.relative_to(common.REPO)}")
    return payload


if __name__ == "__main__":
    sys.exit(main() and 0)

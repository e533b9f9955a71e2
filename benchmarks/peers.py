"""envmap against other Python cube-map converters, on the same inputs.

    python benchmarks/peers.py [--quick] [--big] [--repeats N]

Measures, in one process (one child process for py360convert without OpenCV),
float32 RGB, bilinear everywhere:

* lat-long 4096x2048 -> six 1024^2 faces, and six 1024^2 faces -> lat-long
  4096x2048 (``--quick``: 2048x1024 and 512^2);
* warm times (median of several runs after the library has seen that geometry)
  and the first call on a geometry never seen before in the process (lat-long
  4000x2000 / faces 1000^2, after a warm-up on other sizes);
* that every library computes the same thing: mean absolute difference of its
  output from envmap's and from the analytic scene the inputs are made of;
* envmap and py360convert called in turn, round after round (with OpenCV in
  this process, with scipy in the child process): the ratio of each round's
  pair, steadier on a shared machine than a ratio of two medians taken
  minutes apart;
* peak RSS of one conversion (each in its own child process) against the
  size of its input and output; ``--big`` adds a 16384x8192 -> 4096^2 envmap
  conversion.

Writes ``benchmarks/results/peers.json`` (``peers-quick.json`` with --quick).
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import _common as common
import numpy as np

# py360convert's face keys and the GL faces they hold (FEATURES §2.8, docs/conventions.md §4:
# GL faces match py360convert's e2c).  envmap's faces are stored +X -X +Y -Y +Z -Z.
PY360_FACES = {"F": 4, "R": 0, "B": 5, "L": 1, "U": 2, "D": 3}
ROTS = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0}


# --- inputs -----------------------------------------------------------------


class Inputs:
    """The same float32 inputs, in each library's own container."""

    def __init__(self, width: int, face: int):
        import envmap

        self.width = width
        self.face = face
        self.latlong = common.latlong_scene(width)
        dirs, _ = envmap.texel_directions("faces", face, preset="gl")
        self.faces_gl = common.scene(dirs)  # (6, N, N, 3), exact values at GL texel centres
        del dirs

    # envmap
    def env_latlong(self):
        import envmap

        return envmap.EnvironmentMap.from_array(self.latlong, "latlong")

    def env_faces(self):
        import envmap

        return envmap.EnvironmentMap.from_array(self.faces_gl, "faces", preset="gl")

    # py360convert: (H, W, C) arrays, faces as a dict F R B L U D
    def py360_faces(self) -> dict[str, np.ndarray]:
        return {key: self.faces_gl[index] for key, index in PY360_FACES.items()}

    # pyequilib: channels first
    def equilib_latlong(self) -> np.ndarray:
        return np.ascontiguousarray(self.latlong.transpose(2, 0, 1))

    def equilib_faces(self) -> dict[str, np.ndarray]:
        return {key: np.ascontiguousarray(self.faces_gl[index].transpose(2, 0, 1))
                for key, index in PY360_FACES.items()}


def faces_from_py360(cube: dict[str, np.ndarray]) -> np.ndarray:
    """(6, N, N, C) in envmap's GL order from a py360convert/pyequilib F R B L U D dict."""
    first = next(iter(cube.values()))
    out = np.empty((6,) + first.shape, dtype=first.dtype)
    for key, index in PY360_FACES.items():
        out[index] = cube[key]
    return out


# --- the libraries ----------------------------------------------------------


def envmap_runner(inputs: Inputs, defaults: bool = False):
    import envmap

    latlong = inputs.env_latlong()
    faces = inputs.env_faces()
    kwargs = {} if defaults else common.plain_bilinear()

    def e2c():
        return envmap.convert(latlong, "faces", size=inputs.face, preset="gl", **kwargs).pixels

    def c2e():
        return envmap.convert(faces, "latlong", size=inputs.width, **kwargs).pixels

    return e2c, c2e


def envmap_default_runner(inputs: Inputs):
    """envmap.convert with its default quality (mip pyramid where the output minifies)."""
    return envmap_runner(inputs, defaults=True)


def py360_runner(inputs: Inputs):
    import py360convert

    latlong = inputs.latlong
    faces = inputs.py360_faces()

    def e2c():
        return faces_from_py360(py360convert.e2c(latlong, face_w=inputs.face, mode="bilinear",
                                                 cube_format="dict"))

    def c2e():
        return py360convert.c2e(faces, h=inputs.width // 2, w=inputs.width, mode="bilinear",
                                cube_format="dict")

    return e2c, c2e


def equilib_runner(inputs: Inputs):
    from equilib import Cube2Equi, Equi2Cube

    latlong = inputs.equilib_latlong()
    faces = inputs.equilib_faces()
    # the class API: Equi2Cube keeps its direction grid between calls
    to_cube = Equi2Cube(w_face=inputs.face, cube_format="dict", mode="bilinear")
    to_equi = Cube2Equi(height=inputs.width // 2, width=inputs.width, cube_format="dict",
                        mode="bilinear")

    def e2c():
        cube = to_cube(latlong, rots=ROTS)
        return faces_from_py360({k: v.transpose(1, 2, 0) for k, v in cube.items()})

    def c2e():
        return to_equi(faces).transpose(1, 2, 0)

    return e2c, c2e


RUNNERS: dict[str, Callable[[Inputs], tuple[Callable, Callable]]] = {
    "envmap": envmap_runner,
    "envmap-default": envmap_default_runner,
    "py360convert": py360_runner,
    "equilib": equilib_runner,
}


def hide_opencv() -> None:
    """Make ``import cv2`` fail, so py360convert takes its scipy path."""
    sys.modules["cv2"] = None  # type: ignore[assignment]


def check_py360_backend(expect_cv2: bool) -> str:
    import py360convert.utils as utils

    has = utils.cv2 is not None
    if has != expect_cv2:
        raise RuntimeError(f"py360convert uses cv2={has}, expected {expect_cv2}")
    return f"cv2 {utils.cv2.__version__}" if has else "scipy.ndimage.map_coordinates"


# --- measuring one library ----------------------------------------------------


def measure(lib: str, sizes: dict[str, Any], repeats: int, threads: int | None = None,
            keep_outputs: bool = False) -> dict[str, Any]:
    """Warm-up, warm median at the main geometry, first call at a new one."""
    if threads is not None:
        import numba

        numba.set_num_threads(threads)
    runner = RUNNERS[lib]
    result: dict[str, Any] = {}

    # warm-up on another geometry: JIT compilation, imports, lazy initialisation
    small_e2c, small_c2e = runner(Inputs(sizes["warm_width"], sizes["warm_face"]))
    small_e2c()
    small_c2e()

    main = Inputs(sizes["width"], sizes["face"])
    e2c, c2e = runner(main)
    for name, function in (("e2c", e2c), ("c2e", c2e)):
        first, output = common.once(function)
        reps = repeats if first < 3.0 else max(2, min(repeats, 3))
        stats = common.timed(function, repeats=reps, warmup=0)
        result[name] = {"first_s": first, **stats}
        if keep_outputs:
            result[name]["output"] = output
        del output
        gc.collect()

    # a geometry this process has never seen: the cost of one-off conversions
    fresh = Inputs(sizes["new_width"], sizes["new_face"])
    e2c, c2e = runner(fresh)
    for name, function in (("e2c", e2c), ("c2e", c2e)):
        first, _ = common.once(function)
        again = common.timed(function, repeats=2, warmup=0)
        result[name]["new_geometry_first_s"] = first
        result[name]["new_geometry_warm_s"] = again["median_s"]
    del fresh, e2c, c2e
    gc.collect()
    return result


def head_to_head(sizes: dict[str, Any], rounds: int, peer: str) -> dict[str, Any]:
    """envmap and py360convert called in turn, round after round.

    On a shared machine the load changes from second to second; calls made
    side by side see the same load, so the ratio of each round's pair is a
    steadier figure than the ratio of two medians taken minutes apart.
    ``peer`` names py360convert's set-up in this process (with OpenCV, or
    scipy in the child process that hides OpenCV).  Returns, per direction,
    each library's median time and the median and range of the per-round
    ratios (py360convert's time / envmap's).
    """
    inputs = Inputs(sizes["width"], sizes["face"])
    ours = dict(zip(("e2c", "c2e"), envmap_runner(inputs)))
    default = dict(zip(("e2c", "c2e"), envmap_default_runner(inputs)))
    theirs = dict(zip(("e2c", "c2e"), py360_runner(inputs)))
    result: dict[str, Any] = {"rounds": rounds, "peer": peer}
    for name in ("e2c", "c2e"):
        ours[name]()
        default[name]()
        theirs[name]()
        triples = []
        for _ in range(rounds):
            mine, _ = common.once(ours[name])
            balanced, _ = common.once(default[name])
            other, _ = common.once(theirs[name])
            triples.append((mine, other, balanced))
            gc.collect()
        mine, other, balanced = (np.array(column) for column in zip(*triples))
        ratios = other / mine
        default_ratios = other / balanced
        own_ratios = balanced / mine
        result[name] = {"envmap_median_s": float(np.median(mine)),
                        "peer_median_s": float(np.median(other)),
                        "ratio_median": float(np.median(ratios)),
                        "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max()),
                        "default_median_s": float(np.median(balanced)),
                        "default_ratio_median": float(np.median(default_ratios)),
                        "default_ratio_min": float(default_ratios.min()),
                        "default_ratio_max": float(default_ratios.max()),
                        "default_over_fast_median": float(np.median(own_ratios)),
                        "default_over_fast_max": float(own_ratios.max())}
        gc.collect()
    return result


def head_to_head_table(data: dict[str, Any]) -> str:
    peer = data["peer"]
    rows = []
    for name, d in data.items():
        if name not in ("e2c", "c2e"):
            continue
        rows.append([f"{name} fast", common.ms(d["envmap_median_s"]),
                     common.ms(d["peer_median_s"]), f"{d['ratio_median']:.2f}",
                     f"{d['ratio_min']:.2f}-{d['ratio_max']:.2f}", "1"])
        if "default_median_s" in d:
            rows.append([f"{name} default (balanced)", common.ms(d["default_median_s"]),
                         common.ms(d["peer_median_s"]), f"{d['default_ratio_median']:.2f}",
                         f"{d['default_ratio_min']:.2f}-{d['default_ratio_max']:.2f}",
                         f"{d['default_over_fast_median']:.2f}"])
    return (f"side by side with {peer}, {data['rounds']} rounds of alternating calls (ms; "
            f"x = {peer} / envmap, per round; / fast = envmap's default over its fast, per "
            "round)\n"
            + common.format_table(["direction", "envmap", peer, "x median", "x range",
                                   "/ fast"], rows))


def accuracy(inputs: Inputs, e2c_out: np.ndarray, c2e_out: np.ndarray,
             reference: dict[str, np.ndarray] | None) -> dict[str, float]:
    """Mean |difference| from envmap's outputs and from the analytic scene."""
    acc = {
        "e2c_mad_vs_truth": float(np.abs(e2c_out - inputs.faces_gl).mean()),
        "c2e_mad_vs_truth": float(np.abs(c2e_out - inputs.latlong).mean()),
    }
    if reference is not None:
        acc["e2c_mad_vs_envmap"] = float(np.abs(e2c_out - reference["e2c"]).mean())
        acc["e2c_maxad_vs_envmap"] = float(np.abs(e2c_out - reference["e2c"]).max())
        acc["c2e_mad_vs_envmap"] = float(np.abs(c2e_out - reference["c2e"]).mean())
        acc["c2e_maxad_vs_envmap"] = float(np.abs(c2e_out - reference["c2e"]).max())
    return acc


def envmap_reference(inputs: Inputs) -> dict[str, np.ndarray]:
    e2c, c2e = envmap_runner(inputs)
    return {"e2c": e2c(), "c2e": c2e()}


# --- workers (child processes) ----------------------------------------------


def worker_py360_scipy(sizes: dict[str, Any], repeats: int, rounds: int) -> None:
    hide_opencv()
    backend = check_py360_backend(expect_cv2=False)
    result = measure("py360convert", sizes, repeats, keep_outputs=True)
    main = Inputs(sizes["width"], sizes["face"])
    acc = accuracy(main, result["e2c"].pop("output"), result["c2e"].pop("output"),
                   envmap_reference(main))
    del main
    gc.collect()
    side_by_side = head_to_head(sizes, rounds, "py360convert, scipy")
    common.worker_reply({"backend": backend, "timing": result, "accuracy": acc,
                         "head_to_head": side_by_side})


def worker_rss(lib: str, direction: str, width: int, face: int, no_cv2: bool) -> None:
    """Peak RSS of one conversion, over what the process held before it."""
    if no_cv2:
        hide_opencv()
    runner = RUNNERS[lib]
    warm_e2c, warm_c2e = runner(Inputs(256, 64))
    (warm_e2c if direction == "e2c" else warm_c2e)()
    del warm_e2c, warm_c2e
    if direction == "e2c":
        inputs_mb = width * (width // 2) * 3 * 4 / 1e6
    else:
        inputs_mb = 6 * face * face * 3 * 4 / 1e6
    inputs = Inputs.__new__(Inputs)
    inputs.width, inputs.face = width, face
    if direction == "e2c":
        inputs.latlong = common.latlong_scene(width)
        inputs.faces_gl = np.zeros((6, 1, 1, 3), np.float32)  # unused
    else:
        import envmap

        dirs, _ = envmap.texel_directions("faces", face, preset="gl")
        inputs.faces_gl = common.scene(dirs)
        del dirs
        inputs.latlong = np.zeros((1, 2, 3), np.float32)  # unused
    e2c, c2e = runner(inputs)
    function = e2c if direction == "e2c" else c2e
    gc.collect()
    reset = common.reset_peak_rss()
    before = common.rss_mb()
    start = time.perf_counter()
    out = function()
    seconds = time.perf_counter() - start
    peak = common.peak_rss_mb()
    output_mb = out.nbytes / 1e6
    common.worker_reply({
        "lib": lib + (" (no OpenCV)" if no_cv2 else ""), "direction": direction,
        "width": width, "face": face, "seconds": seconds,
        "input_mb": inputs_mb, "output_mb": output_mb, "rss_before_mb": before,
        "peak_rss_mb": peak, "peak_reset": reset,
        "extra_mb": peak - before - output_mb,
    })


# --- main -------------------------------------------------------------------


def memory_cases(script: str, sizes: dict[str, Any], big: bool) -> list[dict[str, Any]]:
    """Peak RSS of single conversions, one child process each."""
    print("peak memory (one child process per conversion) ...", flush=True)
    memory = []
    w, f = sizes["width"], sizes["face"]
    cases = [("envmap", "e2c", w, f, False), ("envmap", "c2e", w, f, False),
             ("py360convert", "e2c", w, f, False), ("py360convert", "c2e", w, f, False),
             ("py360convert", "e2c", w, f, True), ("py360convert", "c2e", w, f, True)]
    if importlib.util.find_spec("equilib") is not None:
        cases += [("equilib", "e2c", w, f, False), ("equilib", "c2e", w, f, False)]
    if big:
        cases.append(("envmap", "e2c", 16384, 4096, False))
    for lib, direction, width, face, no_cv2 in cases:
        print(f"  {lib} {direction} {width}/{face}{' no cv2' if no_cv2 else ''}", flush=True)
        memory.append(common.run_worker(
            [script, "--worker", "rss", "--lib", lib, "--direction", direction,
             "--width", str(width), "--face", str(face)] + (["--no-cv2"] if no_cv2 else [])))
    return memory


def memory_table(memory: list[dict[str, Any]]) -> str:
    rows = [[m["lib"], m["direction"], f"{m['width']}/{m['face']}", f"{m['input_mb']:.0f}",
             f"{m['output_mb']:.0f}", f"{m['rss_before_mb']:.0f}", f"{m['peak_rss_mb']:.0f}",
             f"{m['extra_mb']:.0f}", f"{m['seconds']:.2f}"] for m in memory]
    return ("peak RSS of one conversion (MB; extra = peak - RSS before - output)\n"
            + common.format_table(["library", "dir", "size", "input", "output", "before",
                                   "peak", "extra", "s"], rows))


def scipy_rounds(quick: bool) -> int:
    """Side-by-side rounds with py360convert's scipy path (about 3 s a round at full size)."""
    return 3 if quick else 7


def sizes_for(quick: bool) -> dict[str, Any]:
    if quick:
        return {"width": 2048, "face": 512, "new_width": 2000, "new_face": 500,
                "warm_width": 512, "warm_face": 128}
    return {"width": 4096, "face": 1024, "new_width": 4000, "new_face": 1000,
            "warm_width": 1024, "warm_face": 256}


def versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("envmap", "numba", "py360convert", "pyequilib", "opencv-python-headless",
                 "scipy", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="half the sizes, fewer runs")
    parser.add_argument("--big", action="store_true",
                        help="also the 16384x8192 -> 4096^2 peak-memory test (~3 GB)")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per case")
    parser.add_argument("--memory-only", action="store_true",
                        help="only the peak-memory cases (writes peers-memory.json)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    parser.add_argument("--lib", help=argparse.SUPPRESS)
    parser.add_argument("--direction", help=argparse.SUPPRESS)
    parser.add_argument("--width", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--face", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--no-cv2", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    sizes = sizes_for(args.quick)
    repeats = args.repeats or (3 if args.quick else 7)

    if args.worker == "py360-scipy":
        worker_py360_scipy(sizes, repeats, scipy_rounds(args.quick))
        return 0
    if args.worker == "rss":
        worker_rss(args.lib, args.direction, args.width, args.face, args.no_cv2)
        return 0

    quiet = common.wait_for_quiet(args.wait_quiet)
    script = __file__
    if args.memory_only:
        memory = memory_cases(script, sizes, args.big)
        data = {"quiet": quiet, "sizes": sizes, "versions": versions(), "memory": memory}
        path = common.write_json("peers-memory", data)
        print(memory_table(memory))
        print(f"wrote {path}")
        return 0
    print(f"sizes: lat-long {sizes['width']}x{sizes['width'] // 2} <-> faces "
          f"6x{sizes['face']}^2; new geometry {sizes['new_width']} / {sizes['new_face']}; "
          f"{repeats} warm runs", flush=True)
    timing: dict[str, Any] = {}
    acc: dict[str, Any] = {}
    backends: dict[str, str] = {}

    print("envmap ...", flush=True)
    timing["envmap"] = measure("envmap", sizes, repeats, keep_outputs=True)
    reference = {k: timing["envmap"][k].pop("output") for k in ("e2c", "c2e")}
    main_inputs = Inputs(sizes["width"], sizes["face"])
    acc["envmap"] = accuracy(main_inputs, reference["e2c"], reference["c2e"], None)
    backends["envmap"] = "numba, parallel"

    print("envmap, 1 thread ...", flush=True)
    import numba

    threads = numba.get_num_threads()
    timing["envmap (1 thread)"] = measure("envmap", sizes, repeats, threads=1)
    numba.set_num_threads(threads)
    backends["envmap (1 thread)"] = "numba, 1 thread"

    print("envmap, default quality ...", flush=True)
    timing["envmap, default quality"] = measure("envmap-default", sizes, repeats,
                                                keep_outputs=True)
    acc["envmap, default quality"] = accuracy(
        main_inputs, timing["envmap, default quality"]["e2c"].pop("output"),
        timing["envmap, default quality"]["c2e"].pop("output"), reference)
    backends["envmap, default quality"] = "numba, parallel, convert() defaults"

    print("py360convert + OpenCV ...", flush=True)
    backends["py360convert + OpenCV"] = check_py360_backend(expect_cv2=True)
    timing["py360convert + OpenCV"] = measure("py360convert", sizes, repeats, keep_outputs=True)
    acc["py360convert + OpenCV"] = accuracy(main_inputs,
                                            timing["py360convert + OpenCV"]["e2c"].pop("output"),
                                            timing["py360convert + OpenCV"]["c2e"].pop("output"),
                                            reference)

    print("py360convert without OpenCV (child process) ...", flush=True)
    answer = common.run_worker([script, "--worker", "py360-scipy"]
                               + (["--quick"] if args.quick else [])
                               + ["--repeats", str(repeats)])
    timing["py360convert, scipy"] = answer["timing"]
    scipy_side_by_side = answer["head_to_head"]
    acc["py360convert, scipy"] = answer["accuracy"]
    backends["py360convert, scipy"] = answer["backend"]

    if importlib.util.find_spec("equilib") is not None:
        print("pyequilib (numpy) ...", flush=True)
        timing["pyequilib numpy"] = measure("equilib", sizes, repeats, keep_outputs=True)
        acc["pyequilib numpy"] = accuracy(main_inputs,
                                          timing["pyequilib numpy"]["e2c"].pop("output"),
                                          timing["pyequilib numpy"]["c2e"].pop("output"),
                                          reference)
        backends["pyequilib numpy"] = "numpy fancy indexing, class API"
    else:
        print("pyequilib: not installed, skipped", flush=True)
    del reference, main_inputs
    gc.collect()

    print("envmap and py360convert + OpenCV side by side ...", flush=True)
    side_by_side = head_to_head(sizes, 5 if args.quick else 15, "py360convert + OpenCV")

    memory = memory_cases(script, sizes, args.big)

    data = {"quiet": quiet, "loadavg_after": os.getloadavg(), "sizes": sizes,
            "repeats": repeats, "versions": versions(), "backends": backends,
            "timing": timing, "head_to_head": side_by_side,
            "head_to_head_scipy": scipy_side_by_side, "accuracy": acc,
            "memory": memory}
    path = common.write_json("peers-quick" if args.quick else "peers", data)
    print()
    print(report(data))
    print(f"\nwrote {path}")
    return 0


def report(data: dict[str, Any]) -> str:
    timing = data["timing"]
    base = timing["envmap"]
    rows = []
    for lib, t in timing.items():
        row = [lib]
        for d in ("e2c", "c2e"):
            row += [common.ms(t[d]["median_s"]), f"{t[d]['median_s'] / base[d]['median_s']:.2f}",
                    common.ms(t[d]["cpu_median_s"]),
                    common.ms(t[d]["new_geometry_first_s"]),
                    f"{t[d]['new_geometry_first_s'] / base[d]['new_geometry_first_s']:.2f}"]
        rows.append(row)
    s = data["sizes"]
    lines = [f"lat-long {s['width']}x{s['width'] // 2} -> faces 6x{s['face']}^2 (e2c) and back "
             f"(c2e); float32 RGB, bilinear; ms; ratio = time / envmap's time",
             common.format_table(["library", "e2c warm", "x", "CPU", "e2c new geom", "x",
                                  "c2e warm", "x", "CPU", "c2e new geom", "x"], rows), "",
             "same work? mean |difference| (max) from envmap's output, and from the analytic scene"]
    rows = []
    for lib, a in data["accuracy"].items():
        rows.append([lib,
                     "-" if "e2c_mad_vs_envmap" not in a else
                     f"{a['e2c_mad_vs_envmap']:.2e} ({a['e2c_maxad_vs_envmap']:.1e})",
                     f"{a['e2c_mad_vs_truth']:.2e}",
                     "-" if "c2e_mad_vs_envmap" not in a else
                     f"{a['c2e_mad_vs_envmap']:.2e} ({a['c2e_maxad_vs_envmap']:.1e})",
                     f"{a['c2e_mad_vs_truth']:.2e}"])
    lines.append(common.format_table(["library", "e2c vs envmap", "e2c vs truth",
                                      "c2e vs envmap", "c2e vs truth"], rows))
    for key in ("head_to_head", "head_to_head_scipy"):
        if key in data:
            lines += ["", head_to_head_table(data[key])]
    lines += ["", memory_table(data["memory"])]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

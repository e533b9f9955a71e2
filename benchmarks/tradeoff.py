"""Speed against accuracy of every filter and quality level, on the analytic ground truth.

    python benchmarks/tradeoff.py [--quick] [--repeats N]

For each conversion (lat-long -> faces, faces -> lat-long, mirror ball ->
lat-long, lat-long -> mirror ball, lat-long -> angular) at three scale ratios
(the output has 4x the source's linear resolution, about the same, or 1/8 of
it), every filter of ``envmap.conventions.FILTER_CODES`` (one sample per
texel, no mip pyramid) and every quality level of
``envmap.convert.QUALITY_LEVELS`` is timed (median of several warm runs) and
scored against the ground truth of :mod:`envmap.testing.groundtruth`:

* the source is ``exact_texels`` of the source layout at the source size;
* the reference is ``exact_texels`` of the target layout at the target size;
* scores: relative L1 and PSNR (linear and tone-mapped), weighted by solid
  angle over the valid texels, and the flux error against the source map's
  flux (what the conversion should keep) and against the analytic flux.

Sizes are matched through the equivalent lat-long width W (a cube face of
W/4, a mirror ball of W/2, an angular map of W).  The target has W = 256
(``--quick``: 128).

Writes ``benchmarks/results/tradeoff.json`` (``tradeoff-quick.json``),
``benchmarks/results/tradeoff.md`` and ``docs/images/tradeoff.png`` (not in
``--quick`` mode).  Ground-truth arrays are cached in
``benchmarks/results/cache/`` (delete it to recompute; the key includes the
scene's definition and the quadrature's settings).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib
import inspect
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import _common as common
import numpy as np

CACHE = common.RESULTS / "cache"
IMAGE = common.REPO / "docs" / "images" / "tradeoff.png"

CONVERSIONS: tuple[tuple[str, str], ...] = (
    ("latlong", "faces"),
    ("faces", "latlong"),
    ("mirrorball", "latlong"),
    ("latlong", "mirrorball"),
    ("latlong", "angular"),
)
"""(source, target) layouts of the conversions measured."""

SCALES: tuple[tuple[str, float], ...] = (
    ("4x magnification", 0.25),
    ("1:1", 1.0),
    ("8x minification", 8.0),
)
"""(name, source W / target W) of the three scale ratios."""

WIDTH_PER_SIZE = {"latlong": 1, "faces": 4, "hcross": 4, "mirrorball": 2, "angular": 1}
"""Equivalent lat-long width of one unit of each layout's ``size``."""


def size_for(layout: str, width: int) -> int:
    """The layout's ``size`` at an equivalent lat-long width."""
    return max(1, int(round(width / WIDTH_PER_SIZE[layout])))


# --- what to measure ------------------------------------------------------------------


def methods() -> list[dict[str, Any]]:
    """Every filter (plain, one sample per texel) and every quality level envmap offers.

    Discovered from ``envmap.conventions.FILTER_CODES``,
    ``envmap.convert.QUALITY_LEVELS`` and the signature of
    :func:`envmap.convert`, so new filters and levels are picked up.
    """
    import envmap
    from envmap.conventions import FILTER_CODES

    module = importlib.import_module("envmap.convert")
    parameters = inspect.signature(envmap.convert).parameters
    levels = getattr(module, "QUALITY_LEVELS", None) or {}
    found = []
    for name in FILTER_CODES:
        options: dict[str, Any] = {"filter": name}
        if "supersample" in parameters:
            options["supersample"] = 1
        if "prefilter" in parameters:
            options["prefilter"] = False
        if "quality" in parameters and "fast" in levels:
            options["quality"] = "fast"  # the other options override its choices
        found.append({"name": name, "kind": "filter", "options": options})
    if "quality" in parameters:
        for name, level in levels.items():
            found.append({"name": name, "kind": "quality", "options": {"quality": name},
                          "level": dataclasses.asdict(level)})
    return found


# --- ground truth, cached -------------------------------------------------------------


def _scene_key(spacing: float, min_samples: int) -> str:
    from envmap.testing import groundtruth

    settings = (spacing, min_samples, groundtruth.SMOOTH_SPACING_FACTOR, groundtruth.MAX_SAMPLES)
    text = repr(groundtruth.SCENE) + repr(settings)
    text += inspect.getsource(groundtruth)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def ground_truth(layout: str, size: int, spacing: float, min_samples: int) -> np.ndarray:
    """``exact_texels(layout, size)`` as float64, from the cache when it is there."""
    from envmap.testing import groundtruth

    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"{layout}-{size}-{_scene_key(spacing, min_samples)}.npy"
    if path.exists():
        return np.load(path)
    start = time.perf_counter()
    texels = groundtruth.exact_texels(layout, size, spacing_deg=spacing,
                                      min_samples=min_samples)
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, texels)
    tmp.replace(path)
    print(f"  ground truth {layout} {size}: {time.perf_counter() - start:.1f} s", flush=True)
    return texels


# --- one measurement ---------------------------------------------------------------


def timed(function, repeats: int, warmup: int = 1) -> dict[str, Any]:
    """Wall and CPU times (all threads of this process) of warm runs of `function`.

    The CPU time is steadier than the wall time when other work shares the machine.
    """
    for _ in range(warmup):
        function()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return {"median_s": float(np.median(wall)), "min_s": min(wall),
            "cpu_median_s": float(np.median(cpu)), "runs_s": wall}


def score(out, reference: np.ndarray, source_flux: np.ndarray) -> dict[str, float]:
    """Errors of a converted map against the reference texels."""
    from envmap.testing import groundtruth as gt

    weights = out.solid_angles() * out.valid_mask()
    pixels = out.pixels[..., :3].astype(np.float64)
    flux = out.flux()[:3]
    truth = gt.analytic_flux()
    return {
        "relative_l1": gt.relative_l1(pixels, reference, weights),
        "psnr_linear_db": gt.psnr_linear(pixels, reference, weights),
        "psnr_tonemapped_db": gt.psnr_tonemapped(pixels, reference, weights),
        "flux_error_vs_source": float(np.max(np.abs(gt.flux_error(flux, source_flux)))),
        "flux_error_vs_truth": float(np.max(np.abs(gt.flux_error(flux, truth)))),
    }


def measure(source_layout: str, target_layout: str, scale_name: str, ratio: float,
            target_width: int, spacing: float, min_samples: int, repeats: int,
            found: list[dict]) -> list[dict]:
    import envmap

    source_size = size_for(source_layout, target_width * ratio)
    target_size = size_for(target_layout, target_width)
    source = envmap.EnvironmentMap.from_array(
        ground_truth(source_layout, source_size, spacing, min_samples).astype(np.float32),
        source_layout)
    reference = ground_truth(target_layout, target_size, spacing, min_samples)
    source_flux = source.flux()
    rows = []
    for method in found:
        def run():
            return envmap.convert(source, target_layout, size=target_size, **method["options"])

        timing = timed(run, repeats=repeats, warmup=1)
        row = {
            "conversion": f"{source_layout}->{target_layout}",
            "scale": scale_name,
            "source_size": source_size,
            "target_size": target_size,
            "method": method["name"],
            "kind": method["kind"],
            "options": method["options"],
            "time_s": timing["median_s"],
            "min_time_s": timing["min_s"],
            "cpu_time_s": timing["cpu_median_s"],
            "runs": len(timing["runs_s"]),
            **score(run(), reference, source_flux),
        }
        rows.append(row)
        print(f"  {row['conversion']:22s} {scale_name:17s} {method['name']:9s} "
              f"{1e3 * row['time_s']:8.2f} ms  L1 {row['relative_l1']:.4f}  "
              f"tm {row['psnr_tonemapped_db']:5.1f} dB  flux {row['flux_error_vs_source']:.2e}",
              flush=True)
    return rows


# --- reports -----------------------------------------------------------------------


def markdown(rows: list[dict], settings: dict[str, Any], machine: dict[str, Any]) -> str:
    busy = settings.get("cpu", {}).get("busy_before")
    load = ("" if busy is None else
            f"  Other work kept the CPUs {busy:.0%} busy just before the run, so the times "
            "are slower and noisier than on an idle machine (the minimum of the runs is "
            "the steadier figure).")
    lines = [
        "# Speed against accuracy",
        "",
        "Generated by `python benchmarks/tradeoff.py`; `docs/accuracy.md` explains what is "
        "measured.",
        f"Time: median (and minimum) wall time of {settings['repeats']} warm runs after "
        f"{settings['warmup_runs']} untimed one, on {machine.get('cpus', '?')} CPUs "
        f"({machine.get('cpu', 'unknown CPU')}); CPU: median CPU time of the process over "
        f"all threads.{load}",
        "Errors are against `envmap.testing.groundtruth.exact_texels` of the target: relative L1 and "
        "PSNR weighted by solid angle over the valid texels, tone-mapped PSNR after "
        "`x / (1 + x)` and gamma 2.2; the flux error is against the source map's flux.",
        f"The target has an equivalent lat-long width of {settings['target_width']}; sizes "
        "are the layouts' `size` (lat-long width, face edge, disk image edge).",
        "",
    ]
    for conversion in dict.fromkeys(row["conversion"] for row in rows):
        lines += [f"## {conversion}", "",
                  "| scale | sizes | method | time (ms) | min (ms) | CPU (ms) | rel. L1 "
                  "| PSNR lin (dB) | PSNR tm (dB) | flux err |",
                  "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for row in rows:
            if row["conversion"] != conversion:
                continue
            lines.append(
                f"| {row['scale']} | {row['source_size']} -> {row['target_size']} "
                f"| {row['method']} | {1e3 * row['time_s']:.2f} "
                f"| {1e3 * row.get('min_time_s', row['time_s']):.2f} "
                f"| {1e3 * row.get('cpu_time_s', math.nan):.2f} | {row['relative_l1']:.4f} "
                f"| {row['psnr_linear_db']:.1f} | {row['psnr_tonemapped_db']:.1f} "
                f"| {100 * row['flux_error_vs_source']:.3f} % |")
        lines.append("")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conversions = list(dict.fromkeys(row["conversion"] for row in rows))
    scales = list(dict.fromkeys(row["scale"] for row in rows))
    names = list(dict.fromkeys(row["method"] for row in rows))
    markers = dict(zip(names, "o^sDvP*X"))
    colours = dict(zip(scales, ("tab:blue", "tab:orange", "tab:green", "tab:red")))
    columns = 3
    rows_of_panels = math.ceil(len(conversions) / columns)
    figure, axes = plt.subplots(rows_of_panels, columns, figsize=(4.2 * columns,
                                                                   3.6 * rows_of_panels))
    axes = np.atleast_1d(axes).ravel()
    for axis, conversion in zip(axes, conversions):
        for scale in scales:
            points = sorted((row["time_s"] * 1e3, row["relative_l1"], row["method"])
                            for row in rows
                            if row["conversion"] == conversion and row["scale"] == scale)
            axis.plot([p[0] for p in points], [p[1] for p in points], "-",
                      color=colours[scale], alpha=0.5, linewidth=1)
            for t, error, name in points:
                axis.plot(t, error, markers[name], color=colours[scale], markersize=6,
                          markeredgecolor="black", markeredgewidth=0.4)
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_title(conversion)
        axis.set_xlabel("time (ms)")
        axis.set_ylabel("relative L1 error")
        axis.grid(True, which="both", alpha=0.3)
    for axis in axes[len(conversions):]:
        axis.axis("off")
    legend_axis = axes[-1] if len(conversions) < len(axes) else axes[0]
    handles = [plt.Line2D([], [], color=colours[s], label=s) for s in scales]
    handles += [plt.Line2D([], [], linestyle="none", marker=markers[n], color="grey",
                           markeredgecolor="black", label=n) for n in names]
    legend_axis.legend(handles=handles, loc="center", frameon=False)
    figure.suptitle("envmap: error against time (lines join one scale ratio)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def write_reports(rows: list[dict], settings: dict[str, Any], machine: dict[str, Any]) -> None:
    """Write benchmarks/results/tradeoff.md and docs/images/tradeoff.png."""
    md = common.RESULTS / "tradeoff.md"
    md.write_text(markdown(rows, settings, machine) + "\n", encoding="utf-8")
    plot(rows, IMAGE)
    print(f"wrote {md} and {IMAGE}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="smaller sizes, coarser ground truth, fewer runs (about a minute)")
    parser.add_argument("--repeats", type=int, default=None, help="timed warm runs per method")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite tradeoff.md and tradeoff.png from tradeoff.json")
    args = parser.parse_args(argv)
    if args.report_only:
        data = json.loads((common.RESULTS / "tradeoff.json").read_text(encoding="utf-8"))
        write_reports(data["rows"], data["settings"], data["machine"])
        return 0
    target_width = 128 if args.quick else 256
    spacing = 0.2 if args.quick else 0.1
    min_samples = 2 if args.quick else 4
    repeats = args.repeats or (3 if args.quick else 7)
    settings = {"target_width": target_width, "ground_truth_spacing_deg": spacing,
                "ground_truth_min_samples": min_samples,
                "repeats": repeats, "warmup_runs": 1, "quick": args.quick}
    wait = getattr(common, "wait_for_quiet", None)
    if wait is not None:
        settings["cpu"] = wait(5.0 if args.quick else 30.0)
    found = methods()
    print("methods:", ", ".join(m["name"] for m in found), flush=True)
    start = time.perf_counter()
    rows = []
    for source_layout, target_layout in CONVERSIONS:
        for scale_name, ratio in SCALES:
            rows += measure(source_layout, target_layout, scale_name, ratio, target_width,
                            spacing, min_samples, repeats, found)
    settings["wall_s"] = time.perf_counter() - start
    name = "tradeoff-quick" if args.quick else "tradeoff"
    path = common.write_json(name, {"settings": settings, "methods": found, "rows": rows})
    print(f"wrote {path}")
    if not args.quick:
        write_reports(rows, settings, common.machine_info())
    print(f"total {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

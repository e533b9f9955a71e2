"""Time of a lat-long -> faces conversion against its number of output texels.

    python benchmarks/scaling.py [--quick] [--max-face N] [--threads T]

Two series, bilinear, float32 RGB, warm (median of several runs):

* ``natural``: source lat-long 4N x 2N for faces N^2 (envmap's natural size:
  the source has 4/3 texels per output texel at every size, so the access
  pattern is the same and only the working-set size grows);
* ``fixed``: a fixed 8192 x 4096 source (small faces then sample it sparsely:
  each output texel's taps land on their own cache lines).

Face sizes 64^2 ... 4096^2 (``--quick``: up to 1024^2).  Reports ns per output
texel, writes ``benchmarks/results/scaling.json`` and
``docs/images/scaling.png``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time

import _common as common
import numpy as np

FIXED_WIDTH = 8192
IMAGE = common.REPO / "docs" / "images" / "scaling.png"


def adaptive(function, budget_s: float = 3.0, min_runs: int = 3, max_runs: int = 15):
    """Median of at least ``min_runs`` runs, more while within ``budget_s``."""
    function()  # warm: this geometry, page faults of the allocator
    runs = []
    cpu = []
    start = time.perf_counter()
    while len(runs) < max_runs and (len(runs) < min_runs
                                    or time.perf_counter() - start < budget_s):
        t0 = time.perf_counter()
        c0 = time.process_time()
        function()
        cpu.append(time.process_time() - c0)
        runs.append(time.perf_counter() - t0)
    runs.sort()
    return float(np.median(runs)), runs, float(np.median(cpu))


def series(kind: str, faces: list[int]) -> list[dict]:
    import envmap

    out = []
    kwargs = common.plain_bilinear()
    fixed = None
    if kind == "fixed":
        fixed = envmap.EnvironmentMap.from_array(common.latlong_scene(FIXED_WIDTH), "latlong")
    for face in faces:
        if fixed is None:
            source = envmap.EnvironmentMap.from_array(common.latlong_scene(4 * face), "latlong")
        else:
            source = fixed
        load = os.getloadavg()[0]
        median, runs, cpu = adaptive(lambda: envmap.convert(source, "faces", size=face,
                                                            **kwargs))
        texels = 6 * face * face
        row = {"face": face, "source_width": source.pixels.shape[1], "output_texels": texels,
               "median_s": median, "min_s": runs[0], "runs": len(runs),
               "ns_per_texel": median / texels * 1e9, "min_ns_per_texel": runs[0] / texels * 1e9,
               "cpu_ns_per_texel": cpu / texels * 1e9, "loadavg": load}
        out.append(row)
        print(f"  {kind:7s} face {face:5d}  source {row['source_width']:5d}  "
              f"{median * 1e3:9.2f} ms  {row['ns_per_texel']:7.1f} ns/texel "
              f"(best {row['min_ns_per_texel']:.1f}; CPU {row['cpu_ns_per_texel']:.1f}; "
              f"load {load:.1f})", flush=True)
        if fixed is None:
            del source
        gc.collect()
    return out


def knee(rows: list[dict]) -> dict | None:
    """The first size past which ns/texel rises by more than 25% over its minimum so far."""
    low = rows[0]["ns_per_texel"]
    for prev, row in zip(rows, rows[1:]):
        low = min(low, prev["ns_per_texel"])
        if row["ns_per_texel"] > 1.25 * low:
            return {"face": row["face"], "ns_per_texel": row["ns_per_texel"],
                    "lowest_before_ns": low}
    return None


def plot(data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=120)
    threads = data["threads"]
    for name, rows, style in (("source 4N x 2N (natural size), wall", data["natural"], "o-"),
                              (f"source fixed {FIXED_WIDTH} x {FIXED_WIDTH // 2}, wall",
                               data["fixed"], "s--")):
        x = [r["output_texels"] for r in rows]
        y = [r["ns_per_texel"] for r in rows]
        ax.plot(x, y, style, label=name)
        for r in rows:
            if name.startswith("source 4N"):
                ax.annotate(f"{r['face']}²", (r["output_texels"], r["ns_per_texel"]),
                            textcoords="offset points", xytext=(0, 7), ha="center", fontsize=7)
    rows = data["natural"]
    if all("cpu_ns_per_texel" in r for r in rows):
        ax.plot([r["output_texels"] for r in rows],
                [r["cpu_ns_per_texel"] / threads for r in rows], "o:", color="C0", alpha=0.6,
                label=f"natural size, CPU time / {threads} threads")
    bound = common.RESULTS / "bound.json"
    if bound.exists():
        b = json.loads(bound.read_text())
        key = str(b["threads"])
        if key in b["per_texel"]:
            ax.axhline(b["per_texel"][key]["fused_ns"], color="grey", lw=0.8, ls=":")
            ax.text(rows[0]["output_texels"], b["per_texel"][key]["fused_ns"],
                    f" minimal fused kernel, 1024² ({b.get('metric', 'wall')} time)",
                    va="bottom", fontsize=7, color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("output texels (6 N², log scale)")
    ax.set_ylabel("ns per output texel (log scale)")
    ax.set_title(f"envmap.convert lat-long -> faces, bilinear, float32 RGB, {threads} threads",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    IMAGE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMAGE)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="faces up to 1024^2")
    parser.add_argument("--max-face", type=int, default=None)
    parser.add_argument("--threads", type=int, default=None, help="numba threads")
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--plot-only", action="store_true",
                        help="redraw docs/images/scaling.png from results/scaling.json")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    args = parser.parse_args(argv)
    if args.plot_only:
        plot(json.loads((common.RESULTS / "scaling.json").read_text()))
        print(f"wrote {IMAGE}")
        return 0
    max_face = args.max_face or (1024 if args.quick else 4096)
    faces = [f for f in (64, 128, 256, 512, 1024, 2048, 4096) if f <= max_face]

    quiet = common.wait_for_quiet(args.wait_quiet)
    import numba

    import envmap

    if args.threads:
        numba.set_num_threads(args.threads)
    # JIT warm-up on a size the series does not use
    warm = envmap.EnvironmentMap.from_array(common.latlong_scene(200), "latlong")
    envmap.convert(warm, "faces", size=50, **common.plain_bilinear())

    data = {"quiet": quiet, "convert_kwargs": common.plain_bilinear(), "threads": numba.get_num_threads(), "faces": faces}
    print("natural-size source:", flush=True)
    data["natural"] = series("natural", faces)
    print(f"fixed {FIXED_WIDTH}-wide source:", flush=True)
    data["fixed"] = series("fixed", faces)
    data["knee"] = {"natural": knee(data["natural"]), "fixed": knee(data["fixed"])}
    name = "scaling" if not args.quick else "scaling-quick"
    if args.threads:
        name += f"-{args.threads}thread"
    path = common.write_json(name, data)
    if not args.no_plot and not args.quick and not args.threads:
        plot(data)
        print(f"wrote {IMAGE}")
    print(f"knee: {data['knee']}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

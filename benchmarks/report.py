"""Markdown tables of the latest results, for benchmarks/README.md.

    python benchmarks/report.py

Reads ``benchmarks/results/{peers,peers-memory,scaling,startup,bound}.json``
(whichever exist) and prints their tables.
"""

from __future__ import annotations

import json
import sys

import _common as common


def load(name: str):
    path = common.RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def md(headers, rows) -> str:
    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join("---" if i == 0 else "---:" for i in range(len(headers))) + "|"]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def peers(data) -> str:
    t = data["timing"]
    base = t["envmap"]
    rows = []
    for lib, r in t.items():
        row = [lib]
        for d in ("e2c", "c2e"):
            row.append(f"{r[d]['median_s'] * 1e3:.0f} ({r[d]['min_s'] * 1e3:.0f})")
            row.append(f"{r[d]['median_s'] / base[d]['median_s']:.2f}")
            row.append(f"{r[d].get('cpu_median_s', float('nan')) * 1e3:.0f}")
            row.append(f"{r[d]['new_geometry_first_s'] * 1e3:.0f}")
        rows.append(row)
    s = data["sizes"]
    out = [f"Lat-long {s['width']}x{s['width'] // 2} <-> six {s['face']}² faces; new geometry "
           f"{s['new_width']}x{s['new_width'] // 2} / {s['new_face']}²; ms, median (best) of "
           f"{data['repeats']}; x = time / envmap's.", "",
           md(["library", "e2c warm", "x", "e2c CPU", "e2c first, new geometry", "c2e warm",
               "x", "c2e CPU", "c2e first, new geometry"], rows), ""]
    rows = []
    for lib, a in data["accuracy"].items():
        rows.append([lib, f"{a['e2c_mad_vs_envmap']:.1e}" if "e2c_mad_vs_envmap" in a else "-",
                     f"{a['e2c_mad_vs_truth']:.1e}",
                     f"{a['c2e_mad_vs_envmap']:.1e}" if "c2e_mad_vs_envmap" in a else "-",
                     f"{a['c2e_mad_vs_truth']:.1e}"])
    out += ["Mean |difference| of the outputs (values ~0.2-0.8):", "",
            md(["library", "e2c vs envmap", "e2c vs analytic", "c2e vs envmap",
                "c2e vs analytic"], rows)]
    return "\n".join(out)


def memory(items) -> str:
    rows = [[m["lib"], m["direction"], f"{m['width']}x{m['width'] // 2} / {m['face']}²",
             f"{m['input_mb']:.0f}", f"{m['output_mb']:.0f}", f"{m['peak_rss_mb'] - m['rss_before_mb']:.0f}",
             f"{m['extra_mb']:.0f}"] for m in items]
    return md(["library", "dir", "size", "input MB", "output MB", "peak - before MB",
               "extra over output MB"], rows)


def scaling(data) -> str:
    rows = []
    for a, b in zip(data["natural"], data["fixed"]):
        rows.append([f"{a['face']}²", f"{a['output_texels'] / 1e6:.3g}", f"{a['source_width']}",
                     f"{a['median_s'] * 1e3:.1f}", f"{a['ns_per_texel']:.0f}",
                     f"{a['min_ns_per_texel']:.0f}", f"{a.get('cpu_ns_per_texel', float('nan')):.0f}",
                     f"{b['median_s'] * 1e3:.1f}", f"{b['ns_per_texel']:.0f}",
                     f"{b['min_ns_per_texel']:.0f}", f"{b.get('cpu_ns_per_texel', float('nan')):.0f}"])
    return md(["faces", "Mtexels", "natural source width", "ms", "ns/texel", "best", "CPU ns/texel",
               "fixed 8192 source ms", "ns/texel", "best", "CPU ns/texel"], rows)


def startup(data) -> str:
    r = data["results"]
    rows = [["`envmap --help`", f"{r['help']['median_s'] * 1e3:.0f}"],
            ["`python -c pass`", f"{r['python_bare']['median_s'] * 1e3:.0f}"],
            ["`import numba`", f"{r['import_numba']['median_s'] * 1e3:.0f}"],
            ["`import envmap`", f"{r['import_envmap']['median_s'] * 1e3:.0f}"],
            ["`import envmap_cli.main`", f"{r['import_cli']['median_s'] * 1e3:.0f}"],
            ["`envmap convert ... --to hcross --size 128`, warm cache",
             f"{r['convert_warm']['median_s'] * 1e3:.0f}"],
            ["same, cold cache (first run ever)", f"{r['convert_cold']['median_s'] * 1e3:.0f}"],
            ["first `envmap.convert` in a process, warm cache",
             f"{r['api_first_convert']['first_convert_s'] * 1e3:.0f}"],
            ["second `envmap.convert` (64x128 -> 32² hcross)",
             f"{r['api_first_convert']['second_convert_s'] * 1e3:.1f}"]]
    return md(["wall time (median)", "ms"], rows)


def bound(data) -> str:
    threads = [k for k in data["per_texel"]]
    keys = list(data["per_texel"][threads[0]])
    rows = [[k[:-3].replace("_", " ")] + [f"{data['per_texel'][t][k]:.1f}" for t in threads]
            for k in keys]
    stages = data.get("envmap_stages") or {}
    if all(stages.get(t) for t in threads):
        keys = ("directions_ns", "plus_coordinates_ns", "coordinates_resolve_tap_ns",
                "coordinates_resolve_tap_add_tap_ns", "plus_sampling_ns")
        for key in (k for k in keys if k in stages[threads[0]]):
            rows.append([f"envmap stages: {key[:-3].replace('_', ' ')}"]
                        + [f"{stages[t][key]:.1f}" for t in threads])
    rows.append(["envmap.convert"] + [f"{data['envmap_ns'][t]:.1f}" for t in threads])
    bw = data["bandwidth"]
    ops = data["ops_serial"]
    head = (f"Copy bandwidth (read + write): numpy {bw['numpy_copy_GBps']:.1f} GB/s, numba "
            f"{bw['numba_copy_1thread_GBps']:.1f} GB/s (1 thread), {bw['numba_copy_GBps']:.1f} "
            f"GB/s ({data['threads']} threads).  Serial cost per call: atan2 "
            f"{ops['atan2_ns']:.1f} ns, hypot {ops['hypot_ns']:.1f} ns, sqrt {ops['sqrt_ns']:.1f} "
            f"ns.  Faces {data['face']}² from a {4 * data['face']}-wide lat-long.")
    return head + "\n\n" + md(["ns per output texel"] + [f"{t} thread(s)" for t in threads], rows)


def main() -> int:
    for name, fmt in (("peers", peers), ("scaling", scaling), ("startup", startup),
                      ("bound", bound)):
        data = load(name)
        if data is not None:
            print(f"### {name}\n")
            print(fmt(data))
            if name == "peers":
                print()
                print(memory(data["memory"]))
            print()
    extra = load("peers-memory")
    if extra is not None:
        print("### peers-memory\n")
        print(memory(extra["memory"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

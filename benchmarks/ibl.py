"""Image-based lighting: every output and level against the exact mode, with times, and cmft.

    python benchmarks/ibl.py [--quick] [--texels N] [--no-cmft]

For each scene (the sample sky, and the analytic scene of
``envmap.testing.groundtruth`` with its three suns up to 1e4), as a
2048x1024 lat-long (``--quick``: 1024x512):

* the specular chain, 256^2 faces (``--quick``: 128^2), 6 levels, mapping
  ``filament``, at ``fast``, ``balanced`` and ``best``: wall time of the whole
  chain (median of warm runs, each on a new map object, so that making the
  source cube and its pyramid is in the time), the time of each level (level
  0 holds making the source), and per level the relative error in linear
  radiance, RMS and max over every channel of N random texels (default 256 a
  level, the same texels for every quality), against the exact mode's sums
  over all 2 M source texels in float64 at those texels.  Level 0
  (roughness 0, the map itself) is scored against ``convert(quality="best")``
  of the same faces;
* per level, the flux of the level (sum of LD x texel solid angle) against
  the source's flux;
* the irradiance cube (32^2) at each quality and SH-9 irradiance: error
  against the exact E/pi; for SH, the order-2 truncation error (vs the exact
  irradiance) apart from the projection error (a map that is an order-2 SH
  function, its coefficients against the function's);
* the DFG table (128^2): time;
* cmft (``../shared/tools/cmft/cmft``, if it runs), same input, 256^2 faces,
  6 levels, Blinn-BRDF lobes, two worker threads: wall time in the same run,
  and its error against the exact sums of its own lobe (max(0, r.l)^p, p its
  cosine power) at the same kind of random texels.

Writes ``benchmarks/results/ibl.json`` (``ibl-quick.json``) and
``benchmarks/results/ibl.md`` (``ibl-quick.md``), and ``docs/images/ibl_error_time.png``
(error against time per quality level) unless --quick.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import _common as common
import numpy as np

CMFT = common.REPO.parent / "shared" / "tools" / "cmft" / "cmft"
QUALITIES = ("fast", "balanced", "best")
LEVELS = 6
GLOSS_SCALE = 10
GLOSS_BIAS = 1


def _scenes(width: int) -> dict[str, Any]:
    import envmap
    from envmap.testing import groundtruth

    sky = envmap.read(common.REPO / "samples" / "sky_latlong.exr")
    sky = sky.convert("latlong", size=width, quality="best")
    dirs, _ = envmap.texel_directions("latlong", width)
    analytic = groundtruth.environment(dirs.reshape(-1, 3)).reshape(dirs.shape[:2] + (-1,))
    truth = envmap.EnvironmentMap.from_array(analytic.astype(np.float32), "latlong")
    return {"sky": sky, "groundtruth": truth}


def _errors(values: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    rel = np.abs(values.astype(np.float64) - reference) / np.maximum(np.abs(reference), 1e-12)
    return {"rms": float(np.sqrt(np.mean(rel ** 2))), "max": float(np.max(rel))}


def _specular(env, size: int, texels: int, rng, repeats: int) -> dict[str, Any]:
    import envmap.ibl as ibl
    from envmap.ibl._source import cube_directions
    from envmap.ibl.exact import exact_sums

    rows: dict[str, Any] = {}
    source_flux = env.flux()
    chains = {}
    for quality in QUALITIES:
        marks: list[float] = []

        def chain(q: str = quality, marks: list[float] = marks) -> None:
            # a new map object each run: the source cube and its pyramid are made in the
            # time, as cmft's time includes reading and converting its input
            fresh = env.with_pixels(env.pixels, env.layout, env.preset)
            marks[:] = [time.perf_counter()]
            chains[q] = ibl.specular(fresh, size, levels=LEVELS, quality=q,
                                     progress=lambda done, total: marks.append(
                                         time.perf_counter()))

        run = common.timed(chain, repeats=repeats, warmup=1)
        rows[quality] = {"time_s": run["median_s"], "cpu_s": run["cpu_median_s"],
                         "runs_s": run["runs_s"],
                         "level_times_s": [b - a for a, b in zip(marks, marks[1:])],
                         "levels": []}
    first = chains[QUALITIES[0]]
    reference_zero = env.convert("faces", size=size, quality="best").pixels
    for k, level in enumerate(first):
        rho = level.metadata["envmap:roughness"]
        face = level.pixels.shape[1]
        dirs = cube_directions(face, level.preset)
        pick = np.sort(rng.choice(dirs.shape[0], min(texels, dirs.shape[0]), replace=False))
        if rho == 0.0:
            exact = reference_zero.reshape(-1, env.channels)[pick].astype(np.float64)
            against = "convert best"
        else:
            start = time.perf_counter()
            exact = exact_sums(dirs[pick], env, "ggx", rho)
            against = f"exact ({time.perf_counter() - start:.1f} s for {pick.size} texels)"
        for quality in QUALITIES:
            chain_level = chains[quality][k]
            got = chain_level.pixels.reshape(-1, env.channels)[pick]
            flux = chain_level.flux()
            rows[quality]["levels"].append({
                "level": k, "size": face, "roughness": rho,
                "samples": chain_level.metadata["envmap:ibl_samples"],
                "method": chain_level.metadata["envmap:ibl_method"],
                "time_s": rows[quality]["level_times_s"][k],
                "against": against, **_errors(got, exact),
                "flux_error": float(np.max(np.abs(flux / source_flux - 1.0))),
            })
    return rows


def _irradiance(env, texels: int, rng, repeats: int) -> dict[str, Any]:
    import envmap.ibl as ibl
    from envmap.ibl._source import cube_directions
    from envmap.ibl.exact import exact_sums

    size = 32
    dirs = cube_directions(size, "openexr")
    pick = np.sort(rng.choice(dirs.shape[0], min(texels, dirs.shape[0]), replace=False))
    exact = exact_sums(dirs[pick], env, "cosine")
    out: dict[str, Any] = {}
    holder: dict[str, Any] = {}
    for quality in QUALITIES:
        ibl.irradiance(env, 8, quality=quality)
        run = common.timed(lambda q=quality: holder.__setitem__(
            "cube", ibl.irradiance(env, size, quality=q)), repeats=repeats, warmup=0)
        got = holder["cube"].pixels.reshape(-1, env.channels)[pick]
        out[quality] = {"time_s": run["median_s"], **_errors(got, exact)}
    run = common.timed(lambda: holder.__setitem__("sh", ibl.sh_coefficients(env, 2)),
                       repeats=repeats, warmup=1)
    sh = ibl.sh_irradiance(holder["sh"], dirs[pick])
    out["sh9"] = {"time_s": run["median_s"], "truncation": _errors(sh, exact)}
    return out


def _sh_projection(width: int) -> dict[str, float]:
    """Coefficients of a map that is an order-2 SH function, against the function's."""
    import envmap
    import envmap.ibl as ibl

    dirs, _ = envmap.texel_directions("latlong", width)
    truth = np.array([1.0, 0.3, -0.2, 0.5, 0.1, -0.25, 0.4, 0.15, -0.3])
    values = ibl.sh_basis(2, dirs) @ truth
    env = envmap.EnvironmentMap.from_array(values[..., None].astype(np.float32), "latlong")
    got = ibl.sh_coefficients(env, 2)[:, 0]
    return {"max_abs_error_over_c0": float(np.max(np.abs(got - truth)) / truth[0])}


def _cmft(env, size: int, texels: int, rng) -> dict[str, Any]:
    """cmft on the same input: time, and error against the exact sums of its own lobe."""
    import envmap
    from envmap.ibl.exact import exact_sums
    from envmap.io.dds import read_dds

    if not CMFT.exists():
        return {"ran": False, "why": f"{CMFT} not found"}
    work = Path(tempfile.mkdtemp(prefix="ibl-cmft-"))
    try:
        source = work / "in.hdr"
        env.write(source)
        command = [str(CMFT), "--input", str(source), "--filter", "radiance",
                   "--srcFaceSize", str(size), "--dstFaceSize", str(size),
                   "--excludeBase", "false", "--mipCount", str(LEVELS),
                   "--glossScale", str(GLOSS_SCALE), "--glossBias", str(GLOSS_BIAS),
                   "--lightingModel", "blinnbrdf", "--edgeFixup", "none",
                   "--numCpuProcessingThreads", "3", "--useOpenCL", "false",
                   "--outputNum", "1", "--output0", str(work / "out"),
                   "--output0params", "dds,rgba32f,cubemap"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        if done.returncode != 0:
            return {"ran": False, "why": done.stderr[-400:] or done.stdout[-400:]}
        cube = read_dds(work / "out.dds")
        levels = []
        for k, faces in enumerate(cube.levels[:LEVELS]):
            face = faces.shape[1]
            gloss = max(0.0, 1.0 - k / (LEVELS - 1))
            power = 2.0 ** (GLOSS_SCALE * gloss + GLOSS_BIAS) / 4.0 + 1.0     # blinnbrdf
            projection = envmap.get_projection("faces", "cmft")
            dirs, _ = projection.texel_directions(projection.image_shape(face))
            dirs = dirs.reshape(-1, 3).astype(np.float64)
            pick = np.sort(rng.choice(dirs.shape[0], min(texels, dirs.shape[0]), replace=False))
            exact = exact_sums(dirs[pick], env, "power", power)
            got = faces.reshape(-1, 4)[pick, :env.channels]
            levels.append({"level": k, "size": face, "power": power, **_errors(got, exact)})
        return {"ran": True, "time_s": elapsed, "cpu_s": cpu, "command": " ".join(command[1:]),
                "lobe": "blinnbrdf (max(0, r.l)^(2^(10 g + 1)/4 + 1))", "levels": levels}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _markdown(results: dict[str, Any]) -> str:
    lines = ["# IBL benchmark", "",
             f"Input lat-long {results['width']}x{results['width'] // 2}, specular "
             f"{results['size']}^2 faces, {LEVELS} levels (filament mapping); relative error "
             f"in linear radiance over {results['texels']} random texels a level against the "
             "exact mode (level 0: against convert best). Machine load shown below.", ""]
    for name, scene in results["scenes"].items():
        lines += [f"## {name}", "", "| quality | chain wall time (s) | " + " | ".join(
            f"L{k} rms / max" for k in range(LEVELS)) + " | worst flux error |",
                  "|---|---|" + "---|" * LEVELS + "---|"]
        for quality in QUALITIES:
            row = scene["specular"][quality]
            cells = [f"{lv['rms'] * 100:.2f} % / {lv['max'] * 100:.1f} %" for lv in row["levels"]]
            flux = max(lv["flux_error"] for lv in row["levels"][1:])
            lines.append(f"| {quality} | {row['time_s']:.2f} | " + " | ".join(cells)
                         + f" | {flux * 100:.3f} % |")
        lines += ["", "| quality | " + " | ".join(f"L{k} time (s), method" for k in range(LEVELS))
                  + " |", "|---|" + "---|" * LEVELS]
        for quality in QUALITIES:
            row = scene["specular"][quality]
            cells = [f"{lv['time_s']:.2f}, {lv['method']}"
                     + (f" {lv['samples']}" if lv["samples"] else "") for lv in row["levels"]]
            lines.append(f"| {quality} | " + " | ".join(cells) + " |")
        lines.append("\nLevel 0's time holds making the source cube, its pyramid and the "
                     "bright-texel split (shared by the levels).\n")
        cmft = scene.get("cmft", {})
        if cmft.get("ran"):
            lines += ["| quality | chain wall time (s) | " + " | ".join(
                f"L{k} rms / max" for k in range(LEVELS)) + " | |", "|---|---|" + "---|" * LEVELS
                + "---|"]
            cells = [f"{lv['rms'] * 100:.2f} % / {lv['max'] * 100:.1f} %" for lv in cmft["levels"]]
            lines.append(f"| cmft (own lobe) | {cmft['time_s']:.2f} | " + " | ".join(cells)
                         + " | |")
            for quality in QUALITIES:
                ratio = cmft["time_s"] / scene["specular"][quality]["time_s"]
                cpu = cmft["cpu_s"] / scene["specular"][quality]["cpu_s"]
                lines.append(f"\n{quality}: {ratio:.1f}x faster than cmft in this run "
                             f"(wall time); {cpu:.1f}x less CPU time ({cmft['cpu_s']:.1f} s "
                             f"against {scene['specular'][quality]['cpu_s']:.1f} s).")
        elif cmft:
            lines.append(f"\ncmft did not run: {cmft.get('why')}")
        irr = scene["irradiance"]
        lines += ["", "| irradiance 32^2 | time (s) | rms | max |", "|---|---|---|---|"]
        for quality in QUALITIES:
            lines.append(f"| {quality} | {irr[quality]['time_s']:.3f} | "
                         f"{irr[quality]['rms'] * 100:.3f} % | {irr[quality]['max'] * 100:.3f} % |")
        trunc = irr["sh9"]["truncation"]
        lines.append(f"| SH-9 (order-2 truncation) | {irr['sh9']['time_s']:.3f} | "
                     f"{trunc['rms'] * 100:.2f} % | {trunc['max'] * 100:.1f} % |")
        lines.append("")
    lines.append(f"SH projection error (order-2 map): "
                 f"{results['sh_projection']['max_abs_error_over_c0']:.2e} of c00.")
    lines.append(f"DFG table 128^2: {results['dfg_time_s']:.2f} s.")
    lines.append(f"Load average at start / end: {results['load_start']} / {results['load_end']}.")
    return "\n".join(lines) + "\n"


def _plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, scene in results["scenes"].items():
        times = [scene["specular"][q]["time_s"] for q in QUALITIES]
        errors = [max(lv["rms"] for lv in scene["specular"][q]["levels"][1:]) * 100
                  for q in QUALITIES]
        ax.plot(times, errors, "o-", label=f"envmap, {name}")
        for q, t, e in zip(QUALITIES, times, errors):
            ax.annotate(q, (t, e), textcoords="offset points", xytext=(4, 4), fontsize=8)
        cmft = scene.get("cmft", {})
        if cmft.get("ran"):
            worst = max(lv["rms"] for lv in cmft["levels"][1:]) * 100
            ax.plot([cmft["time_s"]], [worst], "s", label=f"cmft (own lobe), {name}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("specular chain time (s)")
    ax.set_ylabel("worst level's RMS relative error (%)")
    ax.set_title("GGX specular chain vs the exact mode")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--texels", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-cmft", action="store_true")
    args = parser.parse_args()
    import os

    width, size = (1024, 128) if args.quick else (2048, 256)
    rng = np.random.default_rng(20261221)
    results: dict[str, Any] = {"width": width, "size": size, "texels": args.texels,
                               "load_start": os.getloadavg()[0], "scenes": {}}
    for name, env in _scenes(width).items():
        print(f"{name}: specular...", file=sys.stderr)
        scene: dict[str, Any] = {"specular": _specular(env, size, args.texels, rng,
                                                       args.repeats)}
        print(f"{name}: irradiance...", file=sys.stderr)
        scene["irradiance"] = _irradiance(env, args.texels, rng, args.repeats)
        if not args.no_cmft:
            print(f"{name}: cmft...", file=sys.stderr)
            scene["cmft"] = _cmft(env, size, args.texels, rng)
        results["scenes"][name] = scene
    results["sh_projection"] = _sh_projection(width)
    import envmap.ibl as ibl

    ibl.dfg_table(8)
    results["dfg_time_s"] = common.timed(lambda: ibl.dfg_table(128), repeats=1)["median_s"]
    results["load_end"] = os.getloadavg()[0]
    suffix = "-quick" if args.quick else ""
    path = common.write_json(f"ibl{suffix}", results)
    markdown = _markdown(results)
    (common.RESULTS / f"ibl{suffix}.md").write_text(markdown, encoding="utf-8")
    if not args.quick:
        _plot(results, common.REPO / "docs" / "images" / "ibl_error_time.png")
    print(markdown)
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()

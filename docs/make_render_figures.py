"""Regenerate the figures and measurements of ``docs/render.md``.

Run ``python docs/make_render_figures.py`` from anywhere. The PNGs go to
``docs/images/render_*.png`` (or ``--output-dir``); the measured figures are
printed as Markdown tables and written to
``benchmarks/results/render-accuracy.json``.

Figures
-------
``render_previews_torus_knot.png``, ``render_previews_sphere_detail.png``
    Each sample mesh under every sample environment (``sky_latlong.exr``,
    ``sky_mirrorball.exr`` read as a mirror ball, ``sky_hcross.png``,
    ``orientation_latlong.png``), in ``reflect`` and ``spheremap`` modes:
    the automatic camera, 240 x 240, supersample 2.
``render_spheremap_error.png``
    ``spheremap`` against ``reflect`` as the field of view grows: median and
    95th-percentile direction error, and PSNR.
``render_self_reflection.png``
    Where each sample mesh would reflect itself (environment mapping's
    blind spot), marked in red.

Measurements
------------
* a unit icosphere (20 480 triangles), orthographic, 256 x 256: the
  direction each pixel shows against a ray-traced mirror sphere, and the
  image against ``envmap.convert(env, "mirrorball")``;
* a square mirror against the planar-mirror construction;
* ``spheremap`` against ``reflect`` for fields of view from orthographic to
  90 degrees, on the sphere and the torus knot: direction error (degrees,
  decoded from a map of directions) and PSNR (tone-mapped sky);
* the share of covered pixels whose reflection would hit the mesh again.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

import envmap
import envmap.render as R
from envmap.data.shapes import grid_patch, icosphere
from envmap.io import linear_to_srgb

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
IMAGES = Path(__file__).resolve().parent / "images"
RESULTS = ROOT / "benchmarks" / "results" / "render-accuracy.json"

ENVIRONMENTS = (("sky_latlong.exr", None), ("sky_mirrorball.exr", "mirrorball"),
                ("sky_hcross.png", None), ("orientation_latlong.png", None))
"""The sample maps and the layout each is read with (None: from the file)."""
MESHES = ("torus_knot.ply", "sphere_detail.obj")
"""The sample meshes."""
FIELDS_OF_VIEW = (None, 5, 10, 20, 30, 40, 60, 90)
"""Views compared in the spheremap measurement (None: orthographic)."""
TILE = 240
"""Edge of each preview tile, in pixels."""
DPI = 100
MAX_FIGURE_BYTES = 1_500_000
"""Upper limit on each PNG written."""


# --- helpers ----------------------------------------------------------------------------


def shown(image: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """sRGB-encoded display values of a linear render (what a .png preview holds)."""
    return np.clip(linear_to_srgb(R.display(image[..., :3], exposure)), 0.0, 1.0)


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.sum(a * b, axis=-1)))


def decode(image: np.ndarray) -> np.ndarray:
    d = image[..., :3].astype(np.float64) * 2 - 1
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """PSNR in dB of two renders' tone-mapped sRGB values over ``mask``."""
    error = np.mean((shown(a)[mask] - shown(b)[mask]) ** 2)
    return float("inf") if error == 0 else float(10 * np.log10(1.0 / error))


def direction_map(width: int = 1024) -> envmap.EnvironmentMap:
    dirs, _ = envmap.texel_directions("latlong", width)
    return envmap.EnvironmentMap.from_array((dirs + 1) / 2, "latlong")


def save(fig, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, facecolor="white")
    plt.close(fig)
    buffer.seek(0)
    Image.open(buffer).convert("RGB").save(path, optimize=True)
    size = path.stat().st_size
    if size > MAX_FIGURE_BYTES:
        raise SystemExit(f"{path.name} is {size / 1e6:.2f} MB; the limit is "
                         f"{MAX_FIGURE_BYTES / 1e6:.1f} MB")
    return path


# --- previews ---------------------------------------------------------------------------


def figure_previews(mesh_name: str, environments: list, out: Path) -> Path:
    mesh = R.load_mesh(SAMPLES / mesh_name)
    columns = len(environments)
    fig, axes = plt.subplots(2, columns, figsize=(columns * 2.5, 2 * 2.9), dpi=DPI)
    for col, (name, env) in enumerate(environments):
        for row, mode in enumerate(R.MODES):
            result = R.render(mesh, env, resolution=(TILE, TILE), supersample=2, mode=mode)
            ax = axes[row, col]
            ax.imshow(shown(result.image), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{name}\n{mode}", fontsize=7.5)
    fig.suptitle(f"{mesh_name}: automatic camera, {TILE}x{TILE}, supersample 2", fontsize=9)
    fig.tight_layout()
    return save(fig, out)


# --- accuracy ---------------------------------------------------------------------------


def traced_sphere(n: int):
    """Reflected directions of an orthographic unit mirror sphere (ray/sphere hits)."""
    x = 2 * (np.arange(n) + 0.5) / n - 1
    px, py = np.meshgrid(x, -x)
    rho2 = px * px + py * py
    nz = np.sqrt(np.clip(1 - rho2, 0, None))
    normal = np.stack([px, py, nz], -1)
    view = np.array([0.0, 0.0, -1.0])
    reflected = view - 2 * (normal @ view)[..., None] * normal
    return reflected, np.sqrt(rho2)


def measure_sphere(sphere, directions, sky, n: int = 256) -> dict:
    camera = dict(resolution=(n, n), eye=(0, 0, 5), target=(0, 0, 0), ortho=1.0)
    traced, radius = traced_sphere(n)
    interior = radius < 1 - 2.5 / n
    rendered = R.render(sphere, directions, **camera)
    error = angle_deg(decode(rendered.image), traced)[interior]
    ball = envmap.convert(directions, "mirrorball", size=n, quality="fast")
    error_ball = angle_deg(decode(rendered.image), decode(ball.pixels))[interior]
    shaded = R.render(sphere, sky, **camera)
    sky_ball = envmap.convert(sky, "mirrorball", size=n, quality="fast").pixels[..., :3]
    return {
        "size": n, "triangles": int(len(sphere.faces)),
        "vs_trace_deg": {"max": float(error.max()), "mean": float(error.mean()),
                         "p99": float(np.percentile(error, 99))},
        "vs_convert_deg": {"max": float(error_ball.max()), "mean": float(error_ball.mean())},
        "sky_psnr_vs_convert_db": psnr(shaded.image, sky_ball, interior),
        "silhouette_pixels": int(((radius >= 1 - 2.5 / n) & (radius < 1 + 1.5 / n)).sum()),
    }


def measure_planar(sky) -> dict:
    mirror = R.Mesh.from_arrays(*grid_patch(4, 4, size=3.0))
    eye, target, up = np.array([0.4, 0.7, 2.2]), np.array([-0.1, 0.2, 0.0]), np.array([0, 1, 0.3])
    flip = np.array([1.0, 1.0, -1.0])
    seen = R.render(mirror, sky, resolution=(256, 192), eye=eye, target=target, up=up, fov=55)
    mirrored = R.render(mirror, sky, resolution=(256, 192), eye=eye * flip, target=target * flip,
                        up=up * flip, fov=55, backfaces="cull")
    on = seen.coverage == 1
    construction = mirrored.image[:, ::-1]
    relative = np.abs(seen.image[on] - construction[on]) / (construction[on] + 1e-3)
    return {"pixels": int(on.sum()), "max_relative": float(relative.max())}


def measure_spheremap(meshes: dict, directions, sky, n: int = 256) -> list[dict]:
    rows = []
    for mesh_name, mesh in meshes.items():
        for fov in FIELDS_OF_VIEW:
            view = dict(ortho=1.25) if fov is None else dict(fov=fov)
            camera = dict(resolution=(n, n), orbit=(0, 0), supersample=2, **view)
            reflect = R.render(mesh, directions, **camera)
            spheremap = R.render(mesh, directions, mode="spheremap", **camera)
            big = R.render(mesh, directions, mode="spheremap", ball_size=1024, **camera)
            covered = reflect.coverage == 1
            error = angle_deg(decode(reflect.image), decode(spheremap.image))[covered]
            error_big = angle_deg(decode(reflect.image), decode(big.image))[covered]
            sky_reflect = R.render(mesh, sky, **camera)
            sky_spheremap = R.render(mesh, sky, mode="spheremap", **camera)
            sky_big = R.render(mesh, sky, mode="spheremap", ball_size=1024, **camera)
            rows.append({
                "mesh": mesh_name, "fov": "ortho" if fov is None else fov,
                "ball": spheremap.ball_size,
                "median_deg": float(np.median(error)), "p95_deg": float(np.percentile(error, 95)),
                "median_deg_ball1024": float(np.median(error_big)),
                "p95_deg_ball1024": float(np.percentile(error_big, 95)),
                "psnr_db": psnr(sky_reflect.image, sky_spheremap.image, covered),
                "psnr_db_ball1024": psnr(sky_reflect.image, sky_big.image, covered),
            })
            print(f"  {mesh_name} fov {rows[-1]['fov']}: median {rows[-1]['median_deg']:.2f} deg, "
                  f"PSNR {rows[-1]['psnr_db']:.1f} dB", flush=True)
    return rows


def figure_spheremap(rows: list[dict], out: Path) -> Path:
    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.2), dpi=DPI)
    for mesh_name, style in (("sphere", "o-"), ("torus_knot.ply", "s--")):
        picked = [r for r in rows if r["mesh"] == mesh_name and r["fov"] != "ortho"]
        fov = [r["fov"] for r in picked]
        left.plot(fov, [r["median_deg"] for r in picked], style, label=f"{mesh_name} median")
        left.plot(fov, [r["p95_deg"] for r in picked], style, alpha=0.5,
                  label=f"{mesh_name} 95th percentile")
        right.plot(fov, [r["psnr_db"] for r in picked], style, label=mesh_name)
    left.set_xlabel("vertical field of view (degrees)")
    left.set_ylabel("direction error (degrees)")
    left.set_title("spheremap vs reflect: direction", fontsize=9)
    left.legend(fontsize=6.5)
    left.grid(alpha=0.3)
    right.set_xlabel("vertical field of view (degrees)")
    right.set_ylabel("PSNR (dB, tone-mapped sky)")
    right.set_title("spheremap vs reflect: image", fontsize=9)
    right.legend(fontsize=6.5)
    right.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out)


def measure_self_reflection(meshes: dict, sky, out: Path) -> tuple[list[dict], Path]:
    rows = []
    fig, axes = plt.subplots(1, len(meshes), figsize=(3.2 * len(meshes), 3.4), dpi=DPI)
    for ax, (name, mesh) in zip(axes, meshes.items()):
        found = R.self_reflection_mask(mesh, resolution=(512, 512))
        rows.append({"mesh": name, "covered_pixels": int(found.covered.sum()),
                     "self_reflecting_pixels": int(found.mask.sum()),
                     "fraction": found.fraction})
        image = shown(R.render(mesh, sky, resolution=(512, 512)).image)
        image[found.mask] = 0.35 * image[found.mask] + 0.65 * np.array([1.0, 0.0, 0.0])
        ax.imshow(image)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{name}: {found.fraction:.1%} of the mesh's pixels", fontsize=8)
    fig.suptitle("red: the reflected ray would hit the mesh (the map is shown instead)",
                 fontsize=8.5)
    fig.tight_layout()
    return rows, save(fig, out)


# --- main -------------------------------------------------------------------------------


def markdown(headers, rows) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=IMAGES)
    args = parser.parse_args(argv)
    out = args.output_dir
    out.mkdir(parents=True, exist_ok=True)

    environments = [(name, envmap.read(SAMPLES / name, layout=layout))
                    for name, layout in ENVIRONMENTS]
    written = [figure_previews(mesh, environments, out / f"render_previews_{Path(mesh).stem}.png")
               for mesh in MESHES]

    sky = environments[0][1]
    directions = direction_map()
    sphere = R.Mesh.from_arrays(*icosphere(5))
    knot = R.load_mesh(SAMPLES / "torus_knot.ply")
    print("sphere and planar mirror", flush=True)
    sphere_figures = measure_sphere(sphere, directions, sky)
    planar = measure_planar(sky)
    print("spheremap against reflect", flush=True)
    spheremap_rows = measure_spheremap({"sphere": sphere, "torus_knot.ply": knot}, directions, sky)
    written.append(figure_spheremap(spheremap_rows, out / "render_spheremap_error.png"))
    meshes = {name: R.load_mesh(SAMPLES / name) for name in MESHES}
    self_rows, path = measure_self_reflection(meshes, sky, out / "render_self_reflection.png")
    written.append(path)

    figures = {"sphere": sphere_figures, "planar_mirror": planar, "spheremap": spheremap_rows,
               "self_reflection": self_rows}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")

    print()
    s = sphere_figures
    print(f"sphere ({s['triangles']} triangles, {s['size']}^2, orthographic): direction error "
          f"against the ray trace max {s['vs_trace_deg']['max']:.3f} deg, mean "
          f"{s['vs_trace_deg']['mean']:.4f} deg; against convert max "
          f"{s['vs_convert_deg']['max']:.3f} deg; sky PSNR against convert "
          f"{s['sky_psnr_vs_convert_db']:.1f} dB")
    print(f"planar mirror: {planar['pixels']} pixels, max relative difference "
          f"{planar['max_relative']:.2e}")
    print()
    print(markdown(["mesh", "view", "ball", "median error", "95th pct", "PSNR",
                    "median (ball 1024)", "PSNR (ball 1024)"],
                   [[r["mesh"], "ortho" if r["fov"] == "ortho" else f"fov {r['fov']}",
                     r["ball"], f"{r['median_deg']:.2f}°", f"{r['p95_deg']:.2f}°",
                     f"{r['psnr_db']:.1f} dB", f"{r['median_deg_ball1024']:.2f}°",
                     f"{r['psnr_db_ball1024']:.1f} dB"] for r in spheremap_rows]))
    print()
    print(markdown(["mesh", "covered pixels", "self-reflecting", "share"],
                   [[r["mesh"], r["covered_pixels"], r["self_reflecting_pixels"],
                     f"{r['fraction']:.1%}"] for r in self_rows]))
    print()
    for path in written:
        print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return figures


if __name__ == "__main__":
    main()

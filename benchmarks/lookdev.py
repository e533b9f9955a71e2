"""Speed and accuracy of look-development previews (``envmap.lookdev``).

    python benchmarks/lookdev.py [--quick] [--wait-quiet S]

Rows (the targets of the look-development issue, this machine):

* the sample torus knot (100 000 triangles) as ``metal`` roughness 0.3 on a
  ``shadow+mirror`` ground under ``samples/sky_latlong.exr``, 512 x 512 at
  supersample 2 (4 samples per pixel): warm median and minimum per frame
  (target < 0.15 s), with each stage's time;
* a 36-frame turntable of it written as PNG frames and a GIF,
  ``render_scene_turntable`` on a fresh scene (preparation included; warm
  kernel cache): total seconds (target < 8 s);
* accuracy: a diffuse white sphere, orthographic, 128 x 128 (one sample a pixel),
  against the exact irradiance shading E(n)/pi summed over every texel of
  the sky (target >= 40 dB); a metal sphere at roughness 0.3 (F0 0.9)
  against the exact split sum (the GGX lobe summed over every texel, times a
  dense DFG integral) (target >= 35 dB). PSNR over the pixels wholly inside
  the silhouette, after ``x / (1 + x)`` of the values divided by the
  reference's mean (references in :mod:`envmap.testing.shading`).

Writes ``benchmarks/results/lookdev.json`` (``lookdev-quick.json`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import _common as common
import numpy as np

SKY = common.REPO / "samples" / "sky_latlong.exr"
KNOT = common.REPO / "samples" / "torus_knot.ply"

TARGETS = {"frame_s": 0.15, "turntable_s": 8.0, "diffuse_db": 40.0, "metal_db": 35.0}
"""The issue's targets."""


def knot_scene():
    from envmap.lookdev import Ground, Material, Scene, SceneObject

    return Scene(str(SKY), (SceneObject(str(KNOT), Material.parse("metal", roughness=0.3)),),
                 ground=Ground("shadow+mirror"))


def sphere_mesh(rings: int = 200, segments: int = 400):
    """A unit UV sphere with exact normals, (vertices, faces, normals)."""
    theta = np.linspace(0.0, math.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], -1).reshape(-1, 3)
    index = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b = index[:-1, :-1].ravel(), index[1:, :-1].ravel()
    c, d = index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return vertices, faces, vertices.copy()


def sphere_score(material, reference) -> dict:
    """PSNR of an orthographic sphere render against ``reference(normals, view)``."""
    import envmap
    from envmap.lookdev import Scene, SceneObject, render_scene
    from envmap.render.camera import Camera
    from envmap.testing.shading import psnr, tone

    env = envmap.read(SKY)
    scene = Scene(env, (SceneObject(sphere_mesh(), material),))
    size, k = 128, 1
    camera = Camera.look_at((0.0, 0.3, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                            resolution=(size, size), ortho=1.1)
    start = time.perf_counter()
    result = render_scene(scene, camera=camera, supersample=k, background=(0.0, 0.0, 0.0))
    seconds = time.perf_counter() - start
    # every sample of the pixel on the sphere: pixel centres within radius - 1 pixel
    x = (np.arange(size) + 0.5 - size / 2) * (2 * 1.1 / size)
    xx, yy = np.meshgrid(x, -x)
    inside = np.hypot(xx, yy) < 1.0 - 2 * (2 * 1.1 / size)
    # the exact shading at each sample of those pixels, averaged like the render's box filter
    sub = (np.arange(size * k) + 0.5 - size * k / 2) * (2 * 1.1 / (size * k))
    sx, sy = np.meshgrid(sub, -sub)
    right, up, forward = camera.right, camera.up, camera.forward
    origin_plane = sx[..., None] * right + sy[..., None] * up               # (Hk, Wk, 3)
    pixel_inside = np.repeat(np.repeat(inside, k, 0), k, 1)
    points = origin_plane[pixel_inside]
    # ray o + t f from the plane through the centre: the sphere point is p + sqrt(1 - |p|^2) (-f)
    along = np.sqrt(np.maximum(0.0, 1.0 - np.einsum("ij,ij->i", points, points)))
    normals = points - along[:, None] * forward
    expected_samples = reference(normals, np.broadcast_to(-forward, normals.shape))
    expected = np.zeros((size * k, size * k, 3))
    expected[pixel_inside] = expected_samples[:, :3]
    expected = expected.reshape(size, k, size, k, 3).mean(axis=(1, 3))[inside]
    got = result.image[inside][:, :3].astype(np.float64)
    scale = 1.0 / float(expected.mean())
    return {"psnr_db": psnr(tone(got, scale), tone(expected, scale)), "render_s": seconds,
            "pixels": int(inside.sum()),
            "max_relative": float(np.max(np.abs(got - expected) / np.maximum(expected, 1e-6)))}


def accuracy() -> dict:
    import envmap
    from envmap.lookdev import Material
    from envmap.testing.shading import exact_dfg, exact_irradiance, exact_prefiltered

    image = envmap.read(SKY).image
    diffuse = sphere_score(Material.parse("diffuse", base_colour=(1.0, 1.0, 1.0)),
                           lambda n, v: exact_irradiance(image, n))
    f0, rho = 0.9, 0.3

    def metal(n, v):
        cos_v = np.clip(np.einsum("ij,ij->i", n, v), 1e-4, 1.0)
        r = 2.0 * cos_v[:, None] * n - v
        table_v = np.linspace(0.0, 1.0, 65)
        dfg = exact_dfg(np.maximum(table_v, 1e-4), np.full(65, rho))
        scale = np.interp(cos_v, table_v, dfg[:, 0])
        bias = np.interp(cos_v, table_v, dfg[:, 1])
        return exact_prefiltered(image, r, rho) * (f0 * scale + bias)[:, None]

    metal_score = sphere_score(Material.parse("metal", roughness=rho, base_colour=(f0, f0, f0)),
                               metal)
    return {"diffuse": diffuse, "metal": metal_score}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no turntable")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 15
    quiet = common.wait_for_quiet(args.wait_quiet)
    load_before = os.getloadavg()

    from envmap.lookdev import render_scene_turntable
    from envmap.lookdev.frame import draw, prepared_scene, scene_camera

    scene = knot_scene()
    start = time.perf_counter()
    prepared = prepared_scene(scene)
    camera, _ = scene_camera(prepared, resolution=(512, 512))
    first = draw(prepared, camera, 2)
    first_s = time.perf_counter() - start
    timing = common.timed(lambda: draw(prepared, camera, 2), repeats=repeats)
    stages = draw(prepared, camera, 2).timings
    frame = {**timing, "first_call_s": first_s, "stages_s": stages,
             "prepare_s": dict(prepared.timings), "coverage": float(first.coverage.mean())}
    print(f"frame: median {timing['median_s']:.3f} s, min {timing['min_s']:.3f} s", flush=True)

    turntable = None
    if not args.quick:
        common.wait_for_quiet(min(args.wait_quiet, 120.0))
        with tempfile.TemporaryDirectory(prefix="envmap-lookdev-") as folder:
            start = time.perf_counter()
            report = render_scene_turntable(knot_scene(), Path(folder) / "knot_{frame}.png", 36,
                                            resolution=(512, 512), supersample=2)
            total = time.perf_counter() - start
        turntable = {"frames": 36, "total_s": total,
                     "draw_and_write_per_frame_s": report["seconds_per_frame"]}
        print(f"turntable: {total:.1f} s", flush=True)

    scores = accuracy()
    rows = [
        ["knot, metal 0.3, shadow+mirror, 512x512 supersample 2 (min s per frame)",
         f"{timing['min_s']:.3f}", f"< {TARGETS['frame_s']}",
         "yes" if timing["min_s"] < TARGETS["frame_s"] else "no"],
    ]
    if turntable is not None:
        rows.append(["36-frame turntable with PNG frames and GIF (s)", f"{turntable['total_s']:.1f}",
                     f"< {TARGETS['turntable_s']:g}",
                     "yes" if turntable["total_s"] < TARGETS["turntable_s"] else "no"])
    rows += [
        ["diffuse sphere vs exact irradiance (dB)", f"{scores['diffuse']['psnr_db']:.1f}",
         f">= {TARGETS['diffuse_db']:g}",
         "yes" if scores["diffuse"]["psnr_db"] >= TARGETS["diffuse_db"] else "no"],
        ["metal sphere 0.3 vs exact split sum (dB)", f"{scores['metal']['psnr_db']:.1f}",
         f">= {TARGETS['metal_db']:g}",
         "yes" if scores["metal"]["psnr_db"] >= TARGETS["metal_db"] else "no"],
    ]
    print()
    print(f"CPUs busy before: {quiet['busy_before']:.0%}; load {load_before[0]:.1f}")
    print(common.format_table(["case", "measured", "target", "met"], rows))
    print()
    print(common.format_table(["frame stage", "ms"],
                              [[name, f"{value * 1e3:.1f}"] for name, value in stages.items()]))
    data = {"machine": common.machine_info(), "load_before": load_before, "frame": frame,
            "turntable": turntable, "accuracy": scores, "targets": TARGETS}
    path = common.write_json("lookdev-quick" if args.quick else "lookdev", data)
    print(f"\nwrote {path}")
    return data


if __name__ == "__main__":
    main()

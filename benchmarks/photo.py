"""Accuracy and time of each step from photographs of a mirror ball to a map.

    python benchmarks/photo.py [--quick]

Scored against ``envmap.testing.photograph`` (an independent ray tracer: a pinhole
camera, a mirror ball, a cluttered backdrop, a known environment with a sun):

* ``find_ball``: error of the centre and the radius (pixels) at five positions of a
  205 px ball in an 800x600 photograph at ``--fov 40``, with noise; and its time;
* ``unwrap``: PSNR (tone-mapped, x / (1 + x) then sRGB) over the directions more than 20
  degrees from the camera's own direction behind the ball, through the pinhole model
  and through the orthographic one, at ``--fov 40`` and ``--fov 60``; and its time;
* ``merge_exposures``: largest and mean relative error where some exposure is well
  exposed, and the sun's flux, for linear and 8-bit brackets (sRGB curve and recovered
  response), noiseless and noisy; and its time;
* ``merge_views``: PSNR over the whole sphere of two views 90 degrees apart with a
  photographer in each, against the single view over its good region; the refined yaw
  from a given 85 degrees; and its time.

Prints a table and writes ``benchmarks/results/photo.json``.
"""

from __future__ import annotations

import argparse
import math
import time

import _common as common
import numpy as np

import envmap
from envmap.photo import Circle, camera_from_fov, find_ball, merge_exposures, merge_views, unwrap
from envmap.testing.photograph import (
    SUN_RADIANCE,
    Shot,
    expose,
    sky,
    srgb_encode,
    take_photograph,
    with_photographer,
)

GOOD_REGION_DEG = 20.0
"""The well-seen region: more than this from the camera's direction behind the ball."""


def tone(x):
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return srgb_encode(x / (1.0 + x))


def psnr(a, b) -> float:
    return float(10.0 * np.log10(1.0 / np.mean((a - b) ** 2)))


def true_latlong(size: int, k: int = 3) -> np.ndarray:
    dirs, _ = envmap.texel_directions("latlong", size * k)
    h, w = dirs.shape[:2]
    values = sky(dirs.reshape(-1, 3).astype(np.float64)).reshape(h, w, 3)
    return values.reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def timed_once(function, *args, **kwargs):
    """Wall time of one call, and its result."""
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return time.perf_counter() - start, result


def bench_find(quick: bool) -> list[dict]:
    positions = [(400.0, 300.0), (240.0, 230.0), (555.0, 368.0), (560.0, 235.0), (245.0, 370.0)]
    rows = []
    for centre in positions[:2] if quick else positions:
        shot = Shot(width=800, height=600, fov=40.0, centre=centre, radius_px=205.0)
        image = expose(take_photograph(sky, shot, supersample=2, seed=3), 1.0, noise=0.01, seed=5)
        camera = camera_from_fov(40.0, image.shape)
        seconds, circle = timed_once(find_ball, image, camera=camera)
        rows.append({"centre": centre, "radius": shot.radius_px, "found": list(circle[:3]),
                     "centre_error_px": math.hypot(circle.cx - centre[0], circle.cy - centre[1]),
                     "radius_error_px": abs(circle.r - shot.radius_px), "score": circle.score,
                     "seconds": seconds})
    return rows


def bench_unwrap(quick: bool) -> list[dict]:
    size = 512
    truth = tone(true_latlong(size))
    dirs, _ = envmap.texel_directions("latlong", size)
    away = dirs[..., 2] > -math.cos(math.radians(GOOD_REGION_DEG))
    rows = []
    for fov in (40.0,) if quick else (40.0, 60.0):
        shot = Shot(width=640, height=480, fov=fov, centre=(262.0, 262.0), radius_px=200.0)
        photo = take_photograph(sky, shot, supersample=3).radiance.astype(np.float32)
        camera = camera_from_fov(fov, photo.shape)
        circle = find_ball(np.clip(photo, 0.0, 1.0), camera=camera)
        seconds, result = timed_once(unwrap, photo, circle, camera, size=size,
                                     reflectance=shot.reflectance)
        flat = unwrap(photo, circle, None, size=size, reflectance=shot.reflectance)
        good = away & (result.env.pixels[..., 3] > 0.999)
        both = good & (flat.env.pixels[..., 3] > 0.999)
        rows.append({
            "fov": fov, "distance_radii": result.distance, "unseen_deg": result.unseen_angle,
            "seen": result.seen, "good_share": float(good.mean()),
            "psnr_pinhole_db": psnr(tone(result.env.pixels[..., :3])[good], truth[good]),
            "psnr_orthographic_db": psnr(tone(flat.env.pixels[..., :3])[both], truth[both]),
            "seconds": seconds, "size": size})
    return rows


def bench_exposures(quick: bool) -> list[dict]:
    shot = Shot(width=640, height=480, fov=40.0, centre=(320.0, 240.0), radius_px=200.0)
    scene = take_photograph(sky, shot, supersample=2)
    truth = scene.radiance
    times = tuple(4.0 ** -k for k in range(6))
    well = np.zeros(truth.shape, dtype=bool)
    for t in times:
        well |= (truth * t >= 0.05) & (truth.max(axis=-1, keepdims=True) * t <= 0.9)
    sun = truth.max(axis=-1) > SUN_RADIANCE / 10.0
    cases = [("linear", None, 0.0, "recover"), ("linear", None, 0.002, "recover"),
             ("8-bit", 8, 0.0, "srgb"), ("8-bit", 8, 0.0, "recover"),
             ("8-bit", 8, 0.002, "srgb"), ("8-bit", 8, 0.002, "recover")]
    rows = []
    for kind, bits, noise, response in cases[:3] if quick else cases:
        images = [expose(scene, t, noise=noise, bits=bits, seed=k) for k, t in enumerate(times)]
        seconds, merged = timed_once(merge_exposures, images, times, response=response)
        relative = (np.abs(merged.radiance - truth) / truth)[well]
        rows.append({"input": kind, "noise": noise, "response": response if bits else "-",
                     "max_error": float(relative.max()), "mean_error": float(relative.mean()),
                     "sun_flux_ratio": float(merged.radiance[sun].sum() / truth[sun].sum()),
                     "saturated": merged.saturated, "seconds": seconds})
    return rows


def bench_views(quick: bool) -> dict:
    size = 384
    maps = []
    for yaw, centre in ((0.0, (330.0, 236.0)), (90.0, (302.0, 250.0))):
        shot = Shot(width=640, height=480, fov=40.0, centre=centre, radius_px=200.0, yaw=yaw)
        photo = take_photograph(with_photographer(sky, yaw), shot, supersample=2, seed=int(yaw) + 1)
        camera = camera_from_fov(40.0, photo.radiance.shape)
        maps.append(unwrap(photo.radiance, Circle(*centre, 200.0), camera, size=size,
                           reflectance=shot.reflectance).env)
    truth = tone(true_latlong(size))
    dirs, _ = envmap.texel_directions("latlong", size)
    seconds, merged = timed_once(merge_views, maps, (0.0, 85.0))
    single = maps[0].pixels
    good = (dirs[..., 2] > -math.cos(math.radians(GOOD_REGION_DEG))) & (single[..., 3] > 0.999) \
        & (dirs[..., 2] < math.cos(math.radians(14.0)))
    return {"psnr_whole_sphere_db": psnr(tone(merged.env.pixels[..., :3]), truth),
            "psnr_single_good_db": psnr(tone(single[..., :3])[good], truth[good]),
            "refined_yaw_deg": merged.yaws[1], "given_yaw_deg": 85.0, "true_yaw_deg": 90.0,
            "covered": merged.covered, "seconds": seconds, "size": size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases")
    args = parser.parse_args()
    find = bench_find(args.quick)
    print(common.format_table(
        ["find_ball: centre", "centre err px", "radius err px", "score", "s"],
        [[f"({r['centre'][0]:.0f}, {r['centre'][1]:.0f})", f"{r['centre_error_px']:.3f}",
          f"{r['radius_error_px']:.3f}", f"{r['score']:.2f}", f"{r['seconds']:.2f}"] for r in find]))
    print()
    unwrapped = bench_unwrap(args.quick)
    print(common.format_table(
        ["unwrap: fov", "distance", "pinhole dB", "orthographic dB", "unseen deg", "s"],
        [[f"{r['fov']:.0f}", f"{r['distance_radii']:.2f}", f"{r['psnr_pinhole_db']:.1f}",
          f"{r['psnr_orthographic_db']:.1f}", f"{r['unseen_deg']:.1f}", f"{r['seconds']:.2f}"]
         for r in unwrapped]))
    print()
    exposures = bench_exposures(args.quick)
    print(common.format_table(
        ["merge_exposures: input", "noise", "response", "max err", "mean err", "sun flux", "s"],
        [[r["input"], f"{r['noise']:g}", r["response"], f"{r['max_error']:.2%}",
          f"{r['mean_error']:.2%}", f"{r['sun_flux_ratio']:.4f}", f"{r['seconds']:.2f}"]
         for r in exposures]))
    print()
    views = bench_views(args.quick)
    print(common.format_table(
        ["merge_views", "whole sphere dB", "single good dB", "yaw from 85", "s"],
        [["2 views, 90 deg", f"{views['psnr_whole_sphere_db']:.1f}",
          f"{views['psnr_single_good_db']:.1f}", f"{views['refined_yaw_deg']:.2f}",
          f"{views['seconds']:.2f}"]]))
    path = common.write_json("photo", {"quick": args.quick, "find_ball": find, "unwrap": unwrapped,
                                       "merge_exposures": exposures, "merge_views": views})
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()

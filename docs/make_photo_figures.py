"""Draw docs/images/photo_*.png: one capture from photographs to a lat-long, step by step.

    python docs/make_photo_figures.py

Reads samples/bracket/ (made by samples/make_bracket.py) and runs envmap.photo's steps
on it; the truth and the two-view example come from envmap.testing.photograph.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import envmap
from envmap.io import read_image
from envmap.photo import (
    camera_from_fov,
    find_ball,
    merge_exposures,
    merge_views,
    srgb_response,
    unwrap,
)
from envmap.testing.photograph import Shot, sky, srgb_encode, take_photograph, with_photographer

ROOT = Path(__file__).resolve().parent.parent
IMAGES = ROOT / "docs" / "images"
BRACKET = ROOT / "samples" / "bracket"
FOV = 40.0
REFLECTANCE = 0.8
SIZE = 512


def tone(x: np.ndarray) -> np.ndarray:
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return np.clip(srgb_encode(x / (1.0 + x)), 0.0, 1.0)


def shown(env_pixels: np.ndarray) -> np.ndarray:
    """Tone-mapped colour, with what was not seen drawn as a grey checkerboard."""
    if env_pixels.shape[-1] < 4:
        return tone(env_pixels[..., :3])
    alpha = np.clip(env_pixels[..., 3:4], 0.0, 1.0)
    h, w = alpha.shape[:2]
    checker = ((np.arange(h)[:, None] // 8 + np.arange(w)[None, :] // 8) % 2)[..., None]
    back = 0.55 + 0.15 * checker
    with np.errstate(divide="ignore", invalid="ignore"):
        straight = np.where(alpha > 0, tone(env_pixels[..., :3] / np.maximum(alpha, 1e-6)), 0.0)
    return straight * alpha + back * (1.0 - alpha)


def read_bracket():
    files = sorted(BRACKET.glob("*.jpg"), key=lambda p: -float(read_image(p).metadata["ExposureTime"]))
    images, times = [], []
    for path in files:
        data = read_image(path, linear=True)
        images.append(np.round(data.pixels[..., :3] * 255.0).astype(np.uint8))
        times.append(float(data.metadata["ExposureTime"]))
    return files, images, times


def figure_bracket(files, images, times) -> None:
    fig, axes = plt.subplots(1, len(images), figsize=(3.2 * len(images), 3.1))
    for ax, path, image, t in zip(axes, files, images, times):
        ax.imshow(image)
        ax.set_title(f"{path.name}\n{'1' if t >= 1 else f'1/{round(1 / t)}'} s", fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(IMAGES / "photo_bracket.png", dpi=80)
    plt.close(fig)


def figure_ball(merged, circle, flat_circle) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    picture = tone(merged.radiance * 0.5)
    for ax, zoom in zip(axes, (False, True)):
        ax.imshow(picture)
        for c, colour, label in ((flat_circle, "tab:orange", "circle in the image"),
                                 (circle, "tab:cyan", "cone through the camera (reported)")):
            ax.add_patch(plt.Circle((c.cx - 0.5, c.cy - 0.5), c.r, fill=False, color=colour, lw=1.2,
                                    label=label))
            ax.plot(c.cx - 0.5, c.cy - 0.5, "+", color=colour)
        if zoom:
            ax.set_xlim(circle.cx - circle.r - 20, circle.cx - circle.r + 40)
            ax.set_ylim(circle.cy + 30, circle.cy - 30)
            ax.set_title("the left rim, magnified", fontsize=9)
        else:
            ax.set_title(f"merged bracket, ball at ({circle.cx:.2f}, {circle.cy:.2f}), r {circle.r:.2f}",
                         fontsize=9)
            ax.legend(loc="lower left", fontsize=7)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(IMAGES / "photo_ball.png", dpi=80)
    plt.close(fig)


def figure_unwrap(pinhole, flat, truth) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(7, 10.5))
    for ax, image, title in ((axes[0], shown(pinhole.env.pixels), "pinhole camera, --fov 40"),
                             (axes[1], shown(flat.env.pixels),
                              "orthographic model (the mirrorball layout's)"),
                             (axes[2], tone(truth), "the environment the bracket was traced from")):
        ax.imshow(image)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(IMAGES / "photo_unwrap.png", dpi=70)
    plt.close(fig)


def figure_response(merged) -> None:
    codes = np.arange(256)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    if merged.response is not None:
        for channel, colour in enumerate(("tab:red", "tab:green", "tab:blue")):
            ax.semilogy(codes[1:], merged.response[1:, channel], color=colour, lw=1,
                        label=f"recovered, {'RGB'[channel]}")
    ax.semilogy(codes[1:], srgb_response()[1:], "k--", lw=1, label="sRGB curve")
    ax.set_xlabel("8-bit code")
    ax.set_ylabel("linear value")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(IMAGES / "photo_response.png", dpi=80)
    plt.close(fig)


def figure_views() -> None:
    size = 384
    maps = []
    for yaw, centre in ((0.0, (330.0, 236.0)), (90.0, (302.0, 250.0))):
        shot = Shot(width=640, height=480, fov=FOV, centre=centre, radius_px=200.0, yaw=yaw)
        photo = take_photograph(with_photographer(sky, yaw), shot, supersample=2, seed=int(yaw) + 1)
        camera = camera_from_fov(FOV, photo.radiance.shape)
        circle = find_ball(np.clip(photo.radiance, 0.0, 1.0), camera=camera)
        maps.append(unwrap(photo.radiance, circle, camera, size=size, reflectance=REFLECTANCE).env)
    merged = merge_views(maps, (0.0, 90.0))
    turned = envmap.convert(maps[1], "latlong", rotate=(90.0, 0.0, 0.0), quality="fast")
    fig, axes = plt.subplots(3, 1, figsize=(6, 9))
    for ax, pixels, title in ((axes[0], maps[0].pixels, "view 1 (its photographer at +Z, the centre)"),
                              (axes[1], turned.pixels,
                               "view 2, shot from 90 deg, turned into view 1's frame"),
                              (axes[2], merged.env.pixels,
                               f"merged (yaw refined to {merged.yaws[1]:.2f} deg)")):
        ax.imshow(shown(pixels))
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(IMAGES / "photo_views.png", dpi=70)
    plt.close(fig)


def main() -> int:
    files, images, times = read_bracket()
    figure_bracket(files, images, times)
    merged = merge_exposures(images, times)
    camera = camera_from_fov(FOV, merged.radiance.shape)
    circle = find_ball(merged.radiance, camera=camera)
    flat_circle = find_ball(merged.radiance)
    figure_ball(merged, circle, flat_circle)
    pinhole = unwrap(merged.radiance, circle, camera, size=SIZE, reflectance=REFLECTANCE)
    flat = unwrap(merged.radiance, flat_circle, None, size=SIZE, reflectance=REFLECTANCE)
    dirs, _ = envmap.texel_directions("latlong", SIZE)
    truth = with_photographer(sky, 0.0)(dirs.reshape(-1, 3).astype(np.float64)).reshape(dirs.shape)
    figure_unwrap(pinhole, flat, truth)
    figure_response(merged)
    figure_views()
    print(f"ball {circle}; distance {pinhole.distance:.2f} radii; {merged.summary()}")
    print(f"wrote {', '.join(sorted(p.name for p in IMAGES.glob('photo_*.png')))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Draw docs/images/presets_hstrips.png (the orientation pattern in every preset's faces)
and docs/images/godot_grid2x3.png (the pattern as Godot's 2x3 cube import takes it).

Each row is the shipped orientation pattern (``samples/orientation_latlong.png``)
converted to an ``hstrip`` with one preset: the six faces in the order an
engine stores them (px nx py ny pz nz), each labelled by the envmap axis at its
centre, as that engine's files hold them. Made by envmap's own API from the
sample. Run: ``python docs/make_engine_figures.py`` (needs Pillow).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import envmap
from envmap.io import linear_to_srgb

DOCS = Path(__file__).resolve().parent
OUT = DOCS / "images" / "presets_hstrips.png"
GRID_OUT = DOCS / "images" / "godot_grid2x3.png"
FACE = 64
LABEL_WIDTH = 150


def main() -> None:
    pattern = envmap.read(DOCS.parent / "samples" / "orientation_latlong.png")
    rows = []
    for name in envmap.PRESETS:
        strip = envmap.convert(pattern, "hstrip", size=FACE, preset=name, quality="best")
        pixels = (np.clip(linear_to_srgb(np.clip(strip.pixels[..., :3], 0, 1)), 0, 1) * 255)
        row = Image.new("RGB", (LABEL_WIDTH + 6 * FACE, FACE), "white")
        row.paste(Image.fromarray(pixels.round().astype(np.uint8)), (LABEL_WIDTH, 0))
        ImageDraw.Draw(row).text((6, FACE // 2 - 6), name, fill="black")
        rows.append(row)
    header = Image.new("RGB", (LABEL_WIDTH + 6 * FACE, 16), "white")
    draw = ImageDraw.Draw(header)
    for k, token in enumerate(envmap.PRESETS["openexr"].face_names):
        draw.text((LABEL_WIDTH + k * FACE + FACE // 2 - 6, 2), token, fill="black")
    sheet = Image.new("RGB", (LABEL_WIDTH + 6 * FACE, 16 + FACE * len(rows)), "white")
    sheet.paste(header, (0, 0))
    for k, row in enumerate(rows):
        sheet.paste(row, (0, 16 + k * FACE))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    sheet.quantize(128).save(OUT, optimize=True)
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")
    godot_grid(pattern)


def godot_grid(pattern: envmap.EnvironmentMap) -> None:
    """The pattern as a grid2x3 with the godot preset, each slice labelled by Godot's layer."""
    grid = envmap.convert(pattern, "grid2x3", size=FACE, preset="godot", quality="best")
    pixels = (np.clip(linear_to_srgb(np.clip(grid.pixels[..., :3], 0, 1)), 0, 1) * 255)
    image = Image.fromarray(pixels.round().astype(np.uint8))
    draw = ImageDraw.Draw(image)
    for k, layer in enumerate(("X+", "X-", "Y+", "Y-", "Z+", "Z-")):
        row, col = divmod(k, 2)
        draw.text((col * FACE + 3, row * FACE + 2), layer, fill="white")
    image.quantize(128).save(GRID_OUT, optimize=True)
    print(f"wrote {GRID_OUT} ({GRID_OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()

"""Regenerate the preview sheet and the figures of ``docs/lookdev.md``.

Run ``python docs/make_lookdev_figures.py`` from anywhere. The PNGs go to
``docs/images/lookdev_*.png`` (or ``--output-dir``). Everything is drawn from
the samples (``samples/make_lookdev_samples.py``, ``samples/scene.toml``)
under ``samples/sky_latlong.exr`` by :func:`envmap.lookdev.render_scene`,
tone-mapped as ``envmap render`` writes a PNG (exposure 0).

Figures
-------
``lookdev_sheet.png``
    The preview sheet, 256 x 256 tiles at supersample 2. First row: the
    torus knot as each material (``mirror``, ``metal`` at roughness 0.3,
    ``plastic``, ``diffuse``) and the textured sphere (checker base colour,
    stud normal map). Second row: the metal knot on each ground mode
    (``none``, ``shadow``, ``mirror``, ``shadow+mirror``) and on a
    ``shadow+mirror`` ground with the checker as its texture. Third row: the
    sample scene (``samples/scene.toml``) from its own camera, from high
    above (the billboards stay upright) and turned half round, then the
    knot's shadow caught on a transparent background, composited over a
    checkerboard, and that render's alpha.
``lookdev_scene.png``
    ``samples/scene.toml`` as ``envmap render --scene samples/scene.toml``
    draws it (512 x 512, supersample 2).
``lookdev_shadow_catcher.png``
    The shadow catcher: the knot over a transparent background with
    ``--ground shadow``, composited over a checkerboard and over a flat
    colour, and its alpha.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import envmap
from envmap.io import linear_to_srgb
from envmap.lookdev import Ground, Material, Scene, SceneObject, load_scene, render_scene
from envmap.render import display

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
IMAGES = Path(__file__).resolve().parent / "images"

TILE = 256
"""Edge of each tile of the sheet, in pixels."""
SUPERSAMPLE = 2
"""k x k samples per pixel of every render."""
LABEL_HEIGHT = 18
"""Height of the label strip under each tile."""
MAX_FIGURE_BYTES = 1_200_000
"""Upper limit on each PNG written."""
MAX_TOTAL_BYTES = 2_000_000
"""Upper limit on all the PNGs together."""

KNOT_TURN = -25.0
"""Degrees the knot turns about +Y to face the sheet's camera."""
KNOT_CAMERA = dict(orbit=(KNOT_TURN, 15.0))
"""The knot tiles' view: azimuth, elevation (degrees), framed automatically."""
SPHERE_ORBIT = (0.0, 12.0, 4.5)
"""The textured sphere's view: azimuth, elevation (degrees) and distance from its centre."""
CHECKER = (np.array([0.8, 0.8, 0.8]), np.array([0.55, 0.55, 0.55]))
"""Linear greys of the checkerboard a transparent render is composited over."""
CHECKER_CELL = 16
"""Pixels per checkerboard square."""
FLAT_BACKDROP = np.array([0.25, 0.45, 0.30])
"""Linear colour of the flat backdrop of the shadow catcher figure."""


# --- scenes -----------------------------------------------------------------------------


def knot(material: Material) -> SceneObject:
    """The sample torus knot stood upright on y = 0 (as in samples/scene.toml)."""
    from envmap.lookdev import transform_matrix

    return SceneObject(str(SAMPLES / "torus_knot.ply"), material,
                       transform_matrix((0.0, 1.3, 0.0), (90.0, KNOT_TURN, 0.0), 0.8))


def textured_sphere() -> SceneObject:
    """The sample UV sphere on y = 0 in checkered plastic with the stud normal map."""
    from envmap.lookdev import parse_texture_matrix, transform_matrix

    material = Material.parse("plastic", roughness=0.35,
                              textures={"base": str(SAMPLES / "textures" / "checker.png"),
                                        "normal": str(SAMPLES / "textures" / "bumps_normal.png")},
                              texture_matrix=parse_texture_matrix("scale=2,1"))
    return SceneObject(str(SAMPLES / "textured_sphere.obj"), material,
                       transform_matrix((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), 1.0))


METAL = Material.parse("metal", roughness=0.3, base_colour=(0.92, 0.66, 0.3))
"""The knot's metal (as in samples/scene.toml)."""

MATERIAL_TILES = (
    ("mirror", Material.parse("mirror")),
    ("metal, roughness 0.3", METAL),
    ("plastic, roughness 0.4", Material.parse("plastic", roughness=0.4,
                                              base_colour=(0.32, 0.05, 0.03))),
    ("diffuse", Material.parse("diffuse", base_colour=(0.3, 0.3, 0.3))),
)
"""(label, material) of the first row's knot tiles. The albedos are low because the sample
sky's sun is strong: a surface facing up receives E / pi = 2.9 (linear), so an albedo of
0.3 already shows at about 0.85."""

GROUND_COLOUR = (0.16, 0.16, 0.15)
"""Linear albedo of the grounds (as in samples/scene.toml)."""


def ground(mode: str, **options) -> Ground:
    """A ground at y = 0 with the sample scene's colour and reflectance, unless ``options``
    say otherwise (keys of :class:`envmap.lookdev.Ground`)."""
    settings = dict(height=0.0, colour=GROUND_COLOUR, reflectance=0.2)
    settings.update(options)
    return Ground(mode=mode, **settings)


# --- images -----------------------------------------------------------------------------


def shown(image: np.ndarray) -> np.ndarray:
    """8-bit sRGB of an opaque linear render, as a .png preview holds it."""
    values = linear_to_srgb(display(image[..., :3], 0.0))
    return np.round(np.clip(values, 0.0, 1.0) * 255.0).astype(np.uint8)


def checkerboard(height: int, width: int, cell: int = CHECKER_CELL) -> np.ndarray:
    """(H, W, 3) linear greys in squares of ``cell`` pixels."""
    rows, cols = np.indices((height, width)) // cell
    return np.where(((rows + cols) % 2 == 0)[..., None], CHECKER[0], CHECKER[1])


def over(image: np.ndarray, backdrop: np.ndarray) -> np.ndarray:
    """8-bit sRGB of a premultiplied RGBA render composited over a linear backdrop.

    The render is tone-mapped first (as a .png preview of it would be), then
    laid over the backdrop: ``colour + (1 - alpha) x backdrop``.
    """
    values = display(image, 0.0, alpha=True)
    colour, alpha = values[..., :3], values[..., 3:]
    mixed = colour + (1.0 - alpha) * backdrop
    return np.round(np.clip(linear_to_srgb(mixed), 0.0, 1.0) * 255.0).astype(np.uint8)


def alpha_image(image: np.ndarray) -> np.ndarray:
    """The alpha channel as 8-bit grey (white: opaque)."""
    grey = np.round(np.clip(image[..., 3], 0.0, 1.0) * 255.0).astype(np.uint8)
    return np.repeat(grey[..., None], 3, axis=2)


def labelled(tiles: list[list[tuple[str, np.ndarray]]], tile: int) -> Image.Image:
    """A contact sheet: rows of (label, (tile, tile, 3) uint8) with a label under each."""
    columns = max(len(row) for row in tiles)
    sheet = Image.new("RGB", (columns * tile, len(tiles) * (tile + LABEL_HEIGHT)), "white")
    draw = ImageDraw.Draw(sheet)
    for r, row in enumerate(tiles):
        for c, (label, pixels) in enumerate(row):
            x, y = c * tile, r * (tile + LABEL_HEIGHT)
            sheet.paste(Image.fromarray(pixels), (x, y))
            width = draw.textlength(label)
            draw.text((x + (tile - width) / 2, y + tile + 4), label, fill=(20, 20, 20))
    return sheet


def save(image: Image.Image, path: Path) -> Path:
    image.save(path, optimize=True)
    size = path.stat().st_size
    if size > MAX_FIGURE_BYTES:
        raise SystemExit(f"{path.name} is {size / 1e6:.2f} MB; the limit is "
                         f"{MAX_FIGURE_BYTES / 1e6:.1f} MB")
    return path


# --- figures ----------------------------------------------------------------------------


def render(scene: Scene, size: int = TILE, **view) -> np.ndarray:
    return render_scene(scene, resolution=(size, size), supersample=SUPERSAMPLE, **view).image


def sheet(env: envmap.EnvironmentMap, sample_scene: Scene, out: Path) -> Path:
    rows: list[list[tuple[str, np.ndarray]]] = [[], [], []]
    for label, material in MATERIAL_TILES:
        scene = Scene(env, (knot(material),))
        rows[0].append((label, shown(render(scene, **KNOT_CAMERA))))
        print(f"  {label}", flush=True)
    scene = Scene(env, (textured_sphere(),))
    rows[0].append(("textured: checker + normal map", shown(render(scene, orbit=SPHERE_ORBIT))))
    print("  textured", flush=True)

    for mode in ("none", "shadow", "mirror", "shadow+mirror"):
        scene = Scene(env, (knot(METAL),), ground=ground(mode))
        rows[1].append((f"ground {mode}", shown(render(scene, **KNOT_CAMERA))))
        print(f"  ground {mode}", flush=True)
    scene = Scene(env, (knot(METAL),),
                  ground=ground("shadow+mirror", colour=(0.35, 0.35, 0.35),
                                texture=str(SAMPLES / "textures" / "checker.png"), texture_matrix=_quarter()))
    rows[1].append(("shadow+mirror, checker ground", shown(render(scene, **KNOT_CAMERA))))
    print("  textured ground", flush=True)

    camera = dict(sample_scene.camera)
    rows[2].append(("scene.toml: billboards", shown(render(sample_scene))))
    high = (camera["orbit"][0], 62.0, camera["orbit"][2])
    rows[2].append(("from above: trees stay upright", shown(render(sample_scene, orbit=high))))
    behind = (camera["orbit"][0] + 150.0, camera["orbit"][1], camera["orbit"][2])
    rows[2].append(("turned 150 degrees", shown(render(sample_scene, orbit=behind))))
    print("  scene", flush=True)
    catcher = shadow_catcher_render(env, TILE)
    rows[2].append(("shadow catcher over a checkerboard",
                    over(catcher, checkerboard(TILE, TILE))))
    rows[2].append(("its alpha", alpha_image(catcher)))
    print("  shadow catcher", flush=True)
    return save(labelled(rows, TILE), out)


def _quarter() -> np.ndarray:
    """Texture matrix of a quarter repeat per world unit (a 4-unit checker tile)."""
    from envmap.lookdev import parse_texture_matrix

    return parse_texture_matrix("scale=0.25,0.25")


def shadow_catcher_render(env: envmap.EnvironmentMap, size: int) -> np.ndarray:
    """The metal knot on a ``shadow`` ground over a transparent background: (H, W, 4)."""
    scene = Scene(env, (knot(METAL),), ground=ground("shadow"))
    return render(scene, size, background="transparent", **KNOT_CAMERA)


def shadow_catcher_figure(env: envmap.EnvironmentMap, out: Path, size: int = 320) -> Path:
    image = shadow_catcher_render(env, size)
    flat = np.broadcast_to(FLAT_BACKDROP, (size, size, 3))
    tiles = [[("over a checkerboard", over(image, checkerboard(size, size))),
              ("over a flat colour", over(image, flat)),
              ("alpha: the knot and its shadow", alpha_image(image))]]
    return save(labelled(tiles, size), out)


def scene_figure(sample_scene: Scene, out: Path) -> Path:
    resolution = sample_scene.camera.get("resolution", (512, 512))
    result = render_scene(sample_scene)
    assert result.image.shape[:2] == (resolution[1], resolution[0])
    return save(Image.fromarray(shown(result.image)), out)


# --- main -------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> list[Path]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=IMAGES)
    args = parser.parse_args(argv)
    out = args.output_dir
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    env = envmap.read(SAMPLES / "sky_latlong.exr")
    sample_scene = dataclasses.replace(load_scene(SAMPLES / "scene.toml"), environment=env)
    print("the sample scene", flush=True)
    written = [scene_figure(sample_scene, out / "lookdev_scene.png")]
    print("the preview sheet", flush=True)
    written.append(sheet(env, sample_scene, out / "lookdev_sheet.png"))
    print("the shadow catcher", flush=True)
    written.append(shadow_catcher_figure(env, out / "lookdev_shadow_catcher.png"))

    total = sum(path.stat().st_size for path in written)
    for path in written:
        shown_path = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        print(f"wrote {shown_path} ({path.stat().st_size / 1e3:.0f} kB)")
    print(f"{total / 1e6:.2f} MB in {time.perf_counter() - start:.0f} s")
    if total > MAX_TOTAL_BYTES:
        raise SystemExit(f"the figures take {total / 1e6:.2f} MB; the limit is "
                         f"{MAX_TOTAL_BYTES / 1e6:.1f} MB")
    return written


if __name__ == "__main__":
    main()

"""Regenerate the look-development samples in ``samples/``.

Run ``python samples/make_lookdev_samples.py`` from anywhere; the files are
written next to this script (or to ``--output-dir``), the images in ``textures/``
(so that ``envmap batch samples/`` finds only environment maps). Everything is drawn
procedurally with NumPy (fixed random seeds, so the files are reproducible);
``samples/scene.toml`` puts them together (docs/lookdev.md).

Samples
-------
``textures/tree.png``
    A stylised tree for a billboard: a tapering trunk with bark stripes and a
    crown of overlapping round clusters of leaves, lit from the upper left.
    256 x 384 RGBA, 8-bit sRGB; alpha 0 around the tree (straight alpha,
    edges antialiased from 4 x 4 samples per pixel).
``textures/checker.png``
    A colour texture for the ground and meshes: an 8 x 8 checker of cream and
    terracotta tiles with grout lines, and a one-pixel line every 8 pixels
    inside each tile. The fine lines are what mip-mapping is for: sampled
    without a pyramid, a distant ground shows them as moire. 512 x 512 RGB,
    8-bit sRGB.
``textures/bumps_normal.png``
    A tangent-space normal map of round studs, 32 x 16 of them (square on
    ``textured_sphere.obj``, whose u runs around the sphere and v from pole
    to pole): x along +u, y along +v (the OpenGL convention), z out of the
    surface, stored as (n + 1) / 2. 512 x 256 RGB, 8-bit *linear* (a normal
    map is data, not colour).
``textured_sphere.obj``
    A unit UV sphere (48 segments, 24 rings) with texture coordinates and
    normals: u = 0..1 once around +Y, starting at +Z and turning towards +X
    (so a texture reads unmirrored from outside), v = 0 at the south pole, 1
    at the north pole; the seam's vertices are doubled, the poles have one
    vertex per segment.

Every file must stay under :data:`MAX_SAMPLE_BYTES`; the script checks it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from envmap.io import linear_to_srgb

SAMPLES_DIR = Path(__file__).resolve().parent
"""Default output folder: the folder holding this script."""

TEXTURES = "textures"
"""Subfolder of the images: ``envmap batch samples/`` reads the maps beside them, not these."""

MAX_SAMPLE_BYTES = 300 * 1000
"""Upper limit on each file written (samples live in git)."""

TREE_SIZE = (256, 384)
"""Width and height of ``tree.png``."""
TREE_SUPERSAMPLE = 4
"""Samples per pixel along each axis for the tree's coverage and colour."""
TREE_SEED = 17
"""Seed of the leaf clusters' placement and shades."""

CHECKER_SIZE = 512
"""Edge of ``checker.png``."""
CHECKER_TILES = 8
"""Tiles along each edge of ``checker.png``."""
CHECKER_LINE_SPACING = 8
"""Pixels between the fine lines inside a tile."""

NORMAL_SIZE = (512, 256)
"""Width and height of ``bumps_normal.png``."""
NORMAL_STUDS = (32, 16)
"""Studs along u and v."""
STUD_RADIUS = 0.38
"""A stud's radius as a fraction of its cell."""
STUD_SLOPE = 1.2
"""Steepest slope of a stud's rim (height per unit of cell width at the rim)."""

SPHERE_SEGMENTS = 48
"""Vertices around the UV sphere (plus the doubled seam)."""
SPHERE_RINGS = 24
"""Bands of the UV sphere from pole to pole."""

F64 = NDArray[np.float64]


# --- helpers ---------------------------------------------------------------------------


def _srgb8(linear: F64) -> NDArray[np.uint8]:
    """Linear [0, 1] values to 8-bit sRGB codes."""
    encoded = linear_to_srgb(np.clip(linear, 0.0, 1.0))
    return np.round(np.asarray(encoded, np.float64) * 255.0).astype(np.uint8)


def _box_down(image: F64, k: int) -> F64:
    """Mean of each k x k block of an (H k, W k, C) image."""
    h, w = image.shape[0] // k, image.shape[1] // k
    return image.reshape(h, k, w, k, -1).mean(axis=(1, 3))


def _smoothstep(edge0: float, edge1: float, x: F64) -> F64:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


# --- tree.png ---------------------------------------------------------------------------


CROWN_BLOBS = ((0.50, 0.98, 0.30), (0.27, 0.86, 0.19), (0.73, 0.86, 0.19),
               (0.33, 1.13, 0.21), (0.67, 1.13, 0.21), (0.50, 1.27, 0.19),
               (0.18, 1.00, 0.13), (0.82, 1.00, 0.13))
"""The crown's round clusters: centre x, centre y, radius, in units of the image width
(y up from the bottom edge; the image is 1.5 units tall)."""

TRUNK_TOP = 0.80
"""Height of the trunk's top (hidden in the crown), in image widths."""

LIGHT = np.array([-0.55, 0.65, 0.52]) / np.linalg.norm([-0.55, 0.65, 0.52])
"""Direction towards the light the tree is painted under (x right, y up, z out)."""


def tree_image(width: int = TREE_SIZE[0], height: int = TREE_SIZE[1],
               supersample: int = TREE_SUPERSAMPLE, seed: int = TREE_SEED) -> NDArray[np.uint8]:
    """The tree billboard as (height, width, 4) uint8 sRGB with straight alpha."""
    k = supersample
    cols, rows = width * k, height * k
    x = (np.arange(cols) + 0.5) / cols                                   # 0..1 across
    y = (rows - np.arange(rows) - 0.5) / cols                            # up, in widths
    xx, yy = np.meshgrid(x, y)
    colour = np.zeros((rows, cols, 3))
    cover = np.zeros((rows, cols))

    # trunk: a tapering column with a flared foot, shaded as a cylinder
    half = 0.034 + 0.022 * (1.0 - np.clip(yy / TRUNK_TOP, 0.0, 1.0)) \
        + 0.05 * np.exp(-yy / 0.035)
    across = (xx - 0.5 - 0.012 * np.sin(yy * 9.0)) / half
    trunk = (np.abs(across) < 1.0) & (yy < TRUNK_TOP) & (yy >= 0.0)
    shade = 0.55 + 0.45 * np.sqrt(np.clip(1.0 - across ** 2, 0.0, 1.0)) * (0.7 - 0.3 * across)
    bark = 0.85 + 0.15 * np.sin(across * 7.0 + 40.0 * yy + 3.0 * np.sin(yy * 23.0))
    trunk_rgb = np.array([0.16, 0.085, 0.04])
    colour[trunk] = (trunk_rgb * (shade * bark)[..., None])[trunk]
    cover[trunk] = 1.0

    # crown: the union of the clusters, each shaded as a sphere
    crown = np.zeros((rows, cols), bool)
    normal = np.zeros((rows, cols, 3))
    depth = np.full((rows, cols), -np.inf)
    for cx, cy, radius in CROWN_BLOBS:
        dx, dy = (xx - cx) / radius, (yy - cy) / radius
        inside = dx * dx + dy * dy < 1.0
        dz = np.sqrt(np.clip(1.0 - dx * dx - dy * dy, 0.0, 1.0))
        front = inside & (dz * radius + 0.3 * cy > depth)   # higher, nearer clusters on top
        normal[front] = np.stack([dx, dy, dz], axis=-1)[front]
        depth[front] = (dz * radius + 0.3 * cy)[front]
        crown |= inside
    lambert = np.clip(normal @ LIGHT, 0.0, 1.0)
    leaf = np.array([0.05, 0.22, 0.04])
    crown_rgb = leaf * (0.35 + 0.9 * lambert)[..., None]

    # leaf clusters: small discs of lighter and darker greens over the crown
    rng = np.random.default_rng(seed)
    count = 900
    centres = np.stack([rng.uniform(0.0, 1.0, count), rng.uniform(0.5, 1.5, count)], axis=1)
    radii = rng.uniform(0.012, 0.03, count)
    tints = rng.uniform(0.7, 1.35, count)
    hue = rng.uniform(-0.2, 0.2, count)
    for (cx, cy), radius, tint, shift in zip(centres, radii, tints, hue):
        c0, c1 = int((cx - radius) * cols), int(math.ceil((cx + radius) * cols))
        r0, r1 = int((1.5 - cy - radius) * cols), int(math.ceil((1.5 - cy + radius) * cols))
        c0, r0 = max(c0, 0), max(r0, 0)
        patch = (slice(r0, r1), slice(c0, c1))
        disc = (xx[patch] - cx) ** 2 + (yy[patch] - cy) ** 2 < radius ** 2
        disc &= crown[patch]
        if not disc.any():
            continue
        rgb = crown_rgb[patch]
        rgb[disc] *= tint * np.array([1.0 + shift, 1.0, 1.0 - shift])
        crown_rgb[patch] = rgb

    # the crown's lower part lies in its own shadow
    crown_rgb *= (0.6 + 0.4 * _smoothstep(0.65, 1.05, yy))[..., None]
    colour[crown] = crown_rgb[crown]
    cover[crown] = 1.0

    premultiplied = _box_down(colour * cover[..., None], k)
    alpha = _box_down(cover[..., None], k)[..., 0]
    straight = premultiplied / np.maximum(alpha, 1e-6)[..., None]
    out = np.zeros((height, width, 4), np.uint8)
    out[..., :3] = _srgb8(straight)
    out[..., 3] = np.round(alpha * 255.0).astype(np.uint8)
    out[out[..., 3] == 0, :3] = 0
    return out


# --- checker.png -------------------------------------------------------------------------


CHECKER_COLOURS = (np.array([0.72, 0.64, 0.50]), np.array([0.42, 0.16, 0.09]))
"""Linear colours of the two kinds of tile (cream, terracotta)."""
GROUT = np.array([0.10, 0.09, 0.08])
"""Linear colour of the grout between tiles."""


def checker_image(size: int = CHECKER_SIZE, tiles: int = CHECKER_TILES,
                  spacing: int = CHECKER_LINE_SPACING) -> NDArray[np.uint8]:
    """The checker texture as (size, size, 3) uint8 sRGB."""
    cell = size // tiles
    index = np.arange(size)
    tile = index // cell
    inner = index % cell
    parity = (tile[:, None] + tile[None, :]) % 2
    colour = np.where(parity[..., None] == 0, CHECKER_COLOURS[0], CHECKER_COLOURS[1])
    fine = ((inner % spacing) == spacing // 2)
    lines = fine[:, None] | fine[None, :]
    colour = np.where(lines[..., None], colour * 0.62, colour)
    grout = (inner < 2) | (inner >= cell - 2)
    colour = np.where((grout[:, None] | grout[None, :])[..., None], GROUT, colour)
    return _srgb8(colour)


# --- bumps_normal.png ---------------------------------------------------------------------


def bumps_normal_image(width: int = NORMAL_SIZE[0], height: int = NORMAL_SIZE[1],
                       studs: tuple[int, int] = NORMAL_STUDS) -> NDArray[np.uint8]:
    """The studs' tangent-space normal map as (height, width, 3) uint8, linear.

    Each stud is a smooth bump ``h = a (1 - (d / R)^2)^2`` of radius R (in
    cells); the normal is ``normalize(-dh/du, -dh/dv, 1)`` with u, v in cell
    units, so a stud looks the same on any cell size.
    """
    cell_u = width / studs[0]
    cell_v = height / studs[1]
    x = (np.arange(width) + 0.5) / cell_u                 # cells along +u
    v = (height - np.arange(height) - 0.5) / cell_v       # cells along +v (row 0 is v = 1)
    uu, vv = np.meshgrid(x, v)
    du = uu - np.floor(uu) - 0.5
    dv = vv - np.floor(vv) - 0.5
    radius = STUD_RADIUS
    s = 1.0 - (du * du + dv * dv) / (radius * radius)
    inside = s > 0
    # a chosen so that the steepest slope, at d = R / sqrt(3), is STUD_SLOPE
    amplitude = STUD_SLOPE * radius / (4.0 * (1.0 / math.sqrt(3.0)) * (2.0 / 3.0))
    # dh/du = a * 2 s * (-2 du / R^2)
    dh_du = np.where(inside, amplitude * 2.0 * s * (-2.0 * du / radius ** 2), 0.0)
    dh_dv = np.where(inside, amplitude * 2.0 * s * (-2.0 * dv / radius ** 2), 0.0)
    n = np.stack([-dh_du, -dh_dv, np.ones_like(du)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.round((n + 1.0) * 0.5 * 255.0).astype(np.uint8)


# --- textured_sphere.obj -------------------------------------------------------------------


def uv_sphere(segments: int = SPHERE_SEGMENTS, rings: int = SPHERE_RINGS
              ) -> tuple[F64, F64, NDArray[np.int64]]:
    """A unit UV sphere: vertices (V, 3), texture coordinates (V, 2), triangles (F, 3).

    Normals equal the positions. Triangles wind counter-clockwise seen from
    outside.
    """
    vertices, texcoords = [], []
    index = {}
    for i in range(rings + 1):
        theta = math.pi * i / rings                        # from the north pole
        pole = i in (0, rings)
        for j in range(segments + 1):
            u = (j + 0.5) / segments if pole else j / segments
            if pole and j == segments:
                continue
            phi = 2.0 * math.pi * u
            index[i, j] = len(vertices)
            vertices.append((math.sin(theta) * math.sin(phi), math.cos(theta),
                             math.sin(theta) * math.cos(phi)))
            texcoords.append((u, 1.0 - i / rings))
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = index.get((i, j)), index.get((i, j + 1))
            c, d = index.get((i + 1, j)), index.get((i + 1, j + 1))
            if i == 0:
                faces.append((a, c, d))
            elif i == rings - 1:
                faces.append((a, c, b))
            else:
                faces.append((a, c, d))
                faces.append((a, d, b))
    vertices_a = np.asarray(vertices, np.float64)
    faces_a = np.asarray(faces, np.int64)
    # counter-clockwise from outside: the face normal points away from the centre
    p0, p1, p2 = (vertices_a[faces_a[:, k]] for k in range(3))
    outward = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), p0 + p1 + p2)
    assert np.all(outward > 0), "uv_sphere: a triangle winds inwards"
    return vertices_a, np.asarray(texcoords, np.float64), faces_a


def write_textured_obj(path: Path, vertices: F64, texcoords: F64, faces: NDArray[np.int64]) -> None:
    """Text OBJ with positions, texture coordinates, normals (= positions) and triangles."""
    lines = ["# envmap sample mesh: unit UV sphere with texture coordinates, "
             "see samples/make_lookdev_samples.py", "o textured_sphere"]
    lines += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in vertices]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in texcoords]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in vertices]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in face) for face in faces]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


# --- main --------------------------------------------------------------------------------


def make_lookdev_samples(folder: Path) -> list[Path]:
    """Write every look-development sample into `folder`, check sizes, return the paths."""
    (folder / TEXTURES).mkdir(parents=True, exist_ok=True)
    paths = []
    for name, image in (("tree.png", tree_image()), ("checker.png", checker_image()),
                        ("bumps_normal.png", bumps_normal_image())):
        path = folder / TEXTURES / name
        Image.fromarray(image).save(path, optimize=True)
        paths.append(path)
    sphere = folder / "textured_sphere.obj"
    write_textured_obj(sphere, *uv_sphere())
    paths.append(sphere)
    for path in paths:
        size = path.stat().st_size
        if size > MAX_SAMPLE_BYTES:
            raise SystemExit(f"{path}: {size} bytes is over the {MAX_SAMPLE_BYTES}-byte limit "
                             f"for samples")
    return paths


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: regenerate the samples and list them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=SAMPLES_DIR,
                        help=f"folder to write the samples to (default: {SAMPLES_DIR})")
    arguments = parser.parse_args(argv)
    for path in make_lookdev_samples(arguments.output_dir):
        print(f"{path.relative_to(arguments.output_dir).as_posix():28s} {path.stat().st_size / 1000:8.1f} kB")


if __name__ == "__main__":
    main()

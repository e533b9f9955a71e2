"""Regenerate every figure of ``docs/conventions.md``.

Run ``python docs/make_figures.py`` from anywhere; the PNGs are written to
``docs/images/`` (or to ``--output-dir``). Every picture is made by envmap's
own API (:func:`envmap.read`, :func:`envmap.convert`,
:func:`envmap.texel_directions`, :func:`envmap.io.write_image`) from the
files in ``samples/``, so the figures show what the library does, not what
the documentation says it does. Before drawing anything the script checks
the facts the captions state (where +X sits in a lat-long, which direction
each cell of each layout holds, what a 90-degree yaw does) and stops if one
of them does not hold.

Figures
-------
``orientation_latlong_axes.png``
    The orientation pattern lat-long with u, v, longitude and latitude axes
    and the six axis directions marked.
``layout_mirrorball_angular.png``, ``layout_crosses.png``
    The pattern as a mirror ball, an angular map, a horizontal and a vertical
    cross (the same for every preset).
``layout_faces.png``, ``layout_hstrip.png``, ``layout_vstrip.png``
    The pattern as six faces and as strips, for the ``openexr`` and ``gl``
    presets.
``sky_latlong.png``, ``sky_conversions.png``, ``sky_mirrorball_check.png``
    The HDR sky, tone-mapped; its conversions to a cross, a mirror ball and
    an angular map; the ray-traced mirror ball against the converted one.
``rotation_yaw90.png``
    The pattern before and after ``rotate=(90, 0, 0)`` (``--rotate 90,0,0``).

Every file must stay under :data:`MAX_FIGURE_BYTES` and the whole set under
:data:`MAX_TOTAL_BYTES`; the script checks both.
"""

from __future__ import annotations

import argparse
import io
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray
from PIL import Image

import envmap
from envmap.io import linear_to_srgb, write_image

DOCS_DIR = Path(__file__).resolve().parent
"""The folder holding this script (``docs/``)."""

SAMPLES_DIR = DOCS_DIR.parent / "samples"
"""Where the sample environment maps are read from."""

IMAGES_DIR = DOCS_DIR / "images"
"""Default output folder of the figures."""

MAX_FIGURE_BYTES = 300 * 1024
"""Upper limit on the size of each figure file."""

MAX_TOTAL_BYTES = 3 * 1024 * 1024
"""Upper limit on the size of all figures together."""

DPI = 100
"""Resolution of the matplotlib figures (inches are chosen so images show near 1:1)."""

FACE_SIZE = 128
"""Face edge of the cube layouts drawn from the orientation pattern."""

DISK_SIZE = 384
"""Image edge of the mirror balls and angular maps drawn from the orientation pattern."""

SKY_EXPOSURE = 1.5
"""Factor applied to the sky's linear radiance before the tone curve."""

SKY_WHITE = 4.0
"""Exposed radiance that the tone curve maps to display white."""

DIFFERENCE_GAIN = 10
"""Factor applied to display-value differences in the mirror-ball comparison."""

EMPTY = np.array([0.93, 0.93, 0.93], dtype=np.float32)
"""Display colour (sRGB-encoded) of texels that see no direction."""

AXIS_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
AXIS_VECTORS = np.array(
    [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], dtype=np.float64
)

CROSS_ROLES = {"+Z": "front", "+X": "left", "-X": "right", "-Z": "back", "+Y": "up", "-Y": "down"}
"""Role of each axis in the crosses (the front shows the lat-long centre, +Z)."""

FONT = {"family": "DejaVu Sans", "size": 9}


# --------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------


def axis_name(direction: NDArray[np.floating]) -> str:
    """Name of the axis (+X ... -Z) nearest to a direction."""
    return AXIS_NAMES[int(np.argmax(AXIS_VECTORS @ np.asarray(direction, dtype=np.float64)))]


def reinhard_extended(radiance: NDArray[np.floating], exposure: float,
                      white: float) -> NDArray[np.float32]:
    """Display-linear values: Reinhard's curve with a white point, per channel.

    ``x = exposure * radiance``, then ``x (1 + x / white^2) / (1 + x)``,
    clipped to [0, 1]; values at or above ``white`` become 1.
    """
    x = np.maximum(np.asarray(radiance, dtype=np.float32), 0.0) * np.float32(exposure)
    mapped = x * (1.0 + x / np.float32(white * white)) / (1.0 + x)
    return np.clip(mapped, 0.0, 1.0).astype(np.float32)


def to_display(env: envmap.EnvironmentMap, hdr: bool) -> NDArray[np.float32]:
    """(H, W, 3) sRGB-encoded values in [0, 1] of a map, for matplotlib.

    Colour is un-premultiplied where there is an alpha channel, tone-mapped
    when ``hdr``, sRGB-encoded, and composited over :data:`EMPTY` using the
    alpha (or, without alpha, the map's valid texels).
    """
    pixels = env.image
    colour = pixels[..., :3]
    if env.alpha_channel is not None:
        alpha = np.clip(pixels[..., env.alpha_channel], 0.0, 1.0)
        colour = np.divide(colour, alpha[..., None], out=np.zeros_like(colour),
                           where=alpha[..., None] > 0)
    else:
        alpha = env.valid_mask().reshape(pixels.shape[:2]).astype(np.float32)
    linear = reinhard_extended(colour, SKY_EXPOSURE, SKY_WHITE) if hdr else np.clip(colour, 0, 1)
    encoded = linear_to_srgb(linear)
    return encoded * alpha[..., None] + EMPTY * (1.0 - alpha[..., None])


def new_figure(width_px: float, height_px: float):
    """A blank matplotlib figure of the given size in pixels."""
    return plt.figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)


def show(ax, image: NDArray[np.floating], title: str | None = None) -> None:
    """Draw an image in an axes with no frame or ticks."""
    ax.imshow(image, interpolation="antialiased")
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)
    if title:
        ax.set_title(title, fontdict=FONT, pad=4)


def tag(ax, x: float, y: float, text: str, *, size: float = 7.5, ha: str = "left",
        va: str = "top") -> None:
    """A small text label on a light box, at data coordinates (pixels)."""
    ax.text(x, y, text, fontsize=size, family="DejaVu Sans", ha=ha, va=va,
            bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "0.4",
                  "linewidth": 0.5, "alpha": 0.85})


def save(fig, path: Path) -> Path:
    """Save a matplotlib figure as an RGB PNG (no alpha, maximum compression) and close it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, facecolor="white")
    plt.close(fig)
    buffer.seek(0)
    with Image.open(buffer) as rendered:
        rendered.convert("RGB").save(path, format="PNG", optimize=True)
    return path


def cell_axes(layout: str, preset: str) -> list[tuple[int, int, str]]:
    """(row, column, axis name) of the cells of a cube layout, from its texel directions.

    Cells are in storage order for strips (row-major grid order for crosses);
    empty cells of a cross are left out.
    """
    dirs, valid = envmap.texel_directions(layout, FACE_SIZE, preset)
    if layout == "faces":
        return [(k, 0, axis_name(dirs[k, FACE_SIZE // 2, FACE_SIZE // 2])) for k in range(6)]
    rows, cols = dirs.shape[0] // FACE_SIZE, dirs.shape[1] // FACE_SIZE
    cells = []
    for row in range(rows):
        for col in range(cols):
            i, j = row * FACE_SIZE + FACE_SIZE // 2, col * FACE_SIZE + FACE_SIZE // 2
            if valid[i, j]:
                cells.append((row, col, axis_name(dirs[i, j])))
    return cells


# --------------------------------------------------------------------------
# The facts the captions state, checked against the library
# --------------------------------------------------------------------------


def check_claims(pattern: envmap.EnvironmentMap) -> None:
    """Raise AssertionError if the library disagrees with a statement of the docs."""
    latlong = envmap.get_projection("latlong")
    shape = (512, 1024)
    expected = {(0.25, 0.5): "+X", (0.5, 0.5): "+Z", (0.75, 0.5): "-X", (0.0, 0.5): "-Z",
                (1.0, 0.5): "-Z", (0.5, 0.0): "+Y", (0.5, 1.0): "-Y"}
    for uv, name in expected.items():
        d, _ = latlong.to_direction(np.array(uv), shape)
        assert axis_name(d) == name and abs(np.max(np.abs(d)) - 1) < 1e-9, (uv, d)

    for name in ("mirrorball", "angular"):
        disk = envmap.get_projection(name)
        centre, _ = disk.to_direction(np.array([0.5, 0.5]), (512, 512))
        assert axis_name(centre) == "+Z", (name, centre)
        right, _ = disk.to_uv(np.array([1.0, 0.0, 0.0]), (512, 512))
        up, _ = disk.to_uv(np.array([0.0, 1.0, 0.0]), (512, 512))
        back, _ = disk.to_uv(np.array([0.0, 0.0, -1.0]), (512, 512))
        assert right[0] > 0.5 and abs(right[1] - 0.5) < 1e-9, (name, right)   # +X on the right
        assert up[1] < 0.5 and abs(up[0] - 0.5) < 1e-9, (name, up)            # +Y at the top
        assert np.allclose(back, (0.5, 0.0)), (name, back)                     # -Z: top of rim

    # Face tables written out independently: openexr as (F, R, U) with
    # d = F + a R - b U; gl as the GL (major axis, sc, tc) table with
    # d = M (ma + a sc + b tc), M = diag(-1, 1, 1).
    x, y, z = np.eye(3)
    openexr = ((x, z, y), (-x, -z, y), (y, x, z), (-y, x, -z), (z, -x, y), (-z, x, y))
    gl = ((x, -z, -y), (-x, z, -y), (y, x, z), (-y, x, -z), (z, x, -y), (-z, -x, -y))
    mirror = np.diag([-1.0, 1.0, 1.0])
    n = 8
    a = (np.arange(n) + 0.5) / n * 2 - 1
    across, down = np.meshgrid(a, a)
    across, down = across[..., None], down[..., None]
    for preset, table in (("openexr", openexr), ("gl", gl)):
        dirs, _ = envmap.texel_directions("faces", n, preset)
        for k, (first, second, third) in enumerate(table):
            if preset == "openexr":
                d = first + across * second - down * third
            else:
                d = (first + across * second + down * third) @ mirror.T
            d /= np.linalg.norm(d, axis=-1, keepdims=True)
            assert np.abs(d - dirs[k]).max() < 1e-6, (preset, k)

    storage = {
        "openexr": ["+X", "-X", "+Y", "-Y", "+Z", "-Z"],
        "gl": ["-X", "+X", "+Y", "-Y", "+Z", "-Z"],  # a GL face labelled L holds M L
    }
    for preset, axes in storage.items():
        for layout in ("faces", "hstrip", "vstrip"):
            assert [c[2] for c in cell_axes(layout, preset)] == axes, (layout, preset)
    for preset in ("openexr", "gl"):
        assert cell_axes("hcross", preset) == [
            (0, 1, "+Y"), (1, 0, "+X"), (1, 1, "+Z"), (1, 2, "-X"), (1, 3, "-Z"), (2, 1, "-Y")]
        assert cell_axes("vcross", preset) == [
            (0, 1, "+Y"), (1, 0, "+X"), (1, 1, "+Z"), (1, 2, "-X"), (2, 1, "-Y"), (3, 1, "-Z")]

    # Pixel relations between layouts and presets, on the pattern itself.
    m = 32
    exr = envmap.convert(pattern, "faces", size=m, filter="nearest").pixels
    glf = envmap.convert(pattern, "faces", size=m, filter="nearest", preset="gl").pixels
    turned = lambda face: face[::-1, ::-1]
    assert np.array_equal(glf[0], exr[1]) and np.array_equal(glf[1], exr[0])
    assert np.array_equal(glf[2], turned(exr[2])) and np.array_equal(glf[3], turned(exr[3]))
    assert np.array_equal(glf[4], exr[4]) and np.array_equal(glf[5], exr[5])
    hcross = envmap.convert(pattern, "hcross", size=m, filter="nearest").pixels
    vcross = envmap.convert(pattern, "vcross", size=m, filter="nearest").pixels
    cell = lambda image, row, col: image[row * m:(row + 1) * m, col * m:(col + 1) * m]
    hcross_cells = {(0, 1): turned(exr[2]), (1, 0): exr[0], (1, 1): exr[4], (1, 2): exr[1],
                    (1, 3): exr[5], (2, 1): turned(exr[3])}
    for (row, col), face in hcross_cells.items():
        assert np.array_equal(cell(hcross, row, col), face), ("hcross", row, col)
    assert np.array_equal(cell(vcross, 3, 1), turned(exr[5]))
    for layout in ("latlong", "mirrorball", "angular", "hcross", "vcross"):
        size = 64
        assert np.array_equal(envmap.convert(pattern, layout, size=size).pixels,
                              envmap.convert(pattern, layout, size=size, preset="gl").pixels)

    rotation = envmap.rotation_matrix(90, 0, 0)
    assert np.allclose(rotation @ (0, 0, 1), (1, 0, 0))   # what was at +Z moves to +X
    assert np.allclose(envmap.rotation_matrix(0, 90, 0) @ (0, 1, 0), (0, 0, 1))
    assert np.allclose(envmap.rotation_matrix(0, 0, 90) @ (1, 0, 0), (0, 1, 0))
    assert np.allclose(envmap.rotation_matrix(30, 20, 10), envmap.rotation_matrix(30, 0, 0)
                       @ envmap.rotation_matrix(0, 20, 0) @ envmap.rotation_matrix(0, 0, 10))
    rotated = envmap.convert(pattern, "latlong", size=256, filter="nearest", rotate=(90, 0, 0))
    lon, lat = np.radians(37.5), np.radians(22.5)  # inside a graticule cell, off every line
    probe = np.array([[0.0, 0.0, 1.0],
                      [np.sin(lon) * np.cos(lat), np.sin(lat), np.cos(lon) * np.cos(lat)]])
    assert np.allclose(envmap.sample(rotated, probe @ rotation.T, filter="nearest"),
                       envmap.sample(pattern, probe, filter="nearest"), atol=0.05)

    sizes = {"latlong": (512, 1024), "mirrorball": (512, 512), "angular": (512, 512),
             "hcross": (384, 512), "vcross": (512, 384), "hstrip": (128, 768),
             "vstrip": (768, 128)}
    for layout, size in sizes.items():
        n = 1024 if layout == "latlong" else 512 if size[0] == size[1] else 128
        assert envmap.get_projection(layout).image_shape(n) == size, layout


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------


def latlong_axes(ax, width: int, height: int, *, top: bool = True, left: bool = True) -> None:
    """u / longitude ticks (with the axis at each) and v / latitude ticks on a lat-long."""
    us = [0.0, 0.25, 0.5, 0.75, 1.0]
    names = ["-Z", "+X", "+Z", "-X", "-Z"]
    ax.set_xticks([u * width - 0.5 for u in us])
    ax.set_xticklabels([f"{n}\nu = {u:g}" for n, u in zip(names, us)], fontsize=8)
    if top:
        top_axis = ax.secondary_xaxis("top")
        top_axis.set_xticks([u * width - 0.5 for u in us])
        top_axis.set_xticklabels([f"lon {180 * (1 - 2 * u):+.0f}°" for u in us], fontsize=8)
    vs = [0.0, 0.25, 0.5, 0.75, 1.0]
    ax.set_yticks([v * height - 0.5 for v in vs])
    if left:
        ax.set_yticklabels([f"v = {v:g}" + {0.0: "  +Y", 1.0: "  -Y"}.get(v, "") for v in vs],
                           fontsize=8)
        right_axis = ax.secondary_yaxis("right")
        right_axis.set_yticks([v * height - 0.5 for v in vs])
        right_axis.set_yticklabels([f"lat {180 * (0.5 - v):+.0f}°" for v in vs], fontsize=8)
    else:
        ax.set_yticklabels([])


def figure_orientation_axes(pattern: envmap.EnvironmentMap, out: Path) -> Path:
    """The orientation lat-long with its axes marked."""
    image = to_display(pattern, hdr=False)
    height, width = image.shape[:2]
    fig = new_figure(width + 190, height + 130)
    ax = fig.add_axes([95 / (width + 190), 60 / (height + 130),
                       width / (width + 190), height / (height + 130)])
    ax.imshow(image, interpolation="antialiased")
    latlong_axes(ax, width, height)
    spots = [(0.25, 0.5, "+X (1, 0, 0)"), (0.5, 0.5, "+Z (0, 0, 1)"),
             (0.75, 0.5, "-X (-1, 0, 0)"), (0.0, 0.5, "-Z"), (1.0, 0.5, "-Z")]
    for u, v, text in spots:
        x, y = u * width - 0.5, v * height - 0.5
        ax.plot([x], [y], marker="o", markersize=5, markerfacecolor="none",
                markeredgecolor="red", markeredgewidth=1.2)
        if "(" in text:
            tag(ax, x, y + 0.085 * height, text, size=8, ha="center")
    tag(ax, 0.5 * width, 0.035 * height, "+Y (0, 1, 0): the whole top row", size=8, ha="center")
    tag(ax, 0.5 * width, 0.965 * height, "-Y (0, -1, 0): the whole bottom row", size=8,
        ha="center", va="bottom")
    tag(ax, 0.125 * width, 0.30 * height, "d = (sin lon cos lat,\n       sin lat,\n"
        "       cos lon cos lat)", size=7.5, ha="center")
    return save(fig, out)


def figure_disks(pattern: envmap.EnvironmentMap, out: Path) -> Path:
    """Mirror ball and angular map of the pattern, side by side."""
    ball = envmap.convert(pattern, "mirrorball", size=DISK_SIZE, supersample=2)
    angular = envmap.convert(pattern, "angular", size=DISK_SIZE, supersample=2)
    n = DISK_SIZE
    width, height = 2 * n + 60, n + 60
    fig = new_figure(width, height)
    for k, (env, title) in enumerate(((ball, "mirrorball"), (angular, "angular"))):
        ax = fig.add_axes([(20 + k * (n + 20)) / width, 10 / height, n / width, n / height])
        show(ax, to_display(env, hdr=False), f"{title} (size {n}; any preset)")
        tag(ax, 4, n - 4, "centre: +Z\nright: +X   up: +Y\nrim: -Z", size=7, va="bottom")
    return save(fig, out)


def figure_crosses(pattern: envmap.EnvironmentMap, out: Path) -> Path:
    """Horizontal and vertical crosses of the pattern, cells labelled."""
    n = FACE_SIZE
    hcross = envmap.convert(pattern, "hcross", size=n, supersample=2)
    vcross = envmap.convert(pattern, "vcross", size=n, supersample=2)
    width, height = 4 * n + 3 * n + 60, 4 * n + 40
    fig = new_figure(width, height)
    placements = ((hcross, "hcross", 4, 3, 20, (height - 3 * n - 30) / 2),
                  (vcross, "vcross", 3, 4, 4 * n + 40, 10))
    for env, name, cols, rows, left, bottom in placements:
        ax = fig.add_axes([left / width, bottom / height, cols * n / width, rows * n / height])
        show(ax, to_display(env, hdr=False), f"{name} (face {n}; any preset)")
        for row, col, axis in cell_axes(name, "openexr"):
            role = CROSS_ROLES[axis]
            if name == "vcross" and axis == "-Z":
                role += ", turned 180°"
            tag(ax, col * n + 3, row * n + 3, f"{axis} {role}", size=7)
    return save(fig, out)


def figure_faces(pattern: envmap.EnvironmentMap, out: Path) -> Path:
    """The six faces for the openexr and gl presets, one labelled row each."""
    n = FACE_SIZE
    gap, label_w = 10, 70
    width, height = label_w + 6 * n + 5 * gap + 10, 2 * (n + 40) + 20
    fig = new_figure(width, height)
    for r, preset in enumerate(("openexr", "gl")):
        faces = envmap.convert(pattern, "faces", size=n, preset=preset, supersample=2)
        names = envmap.PRESETS[preset].face_names
        axes = [c[2] for c in cell_axes("faces", preset)]
        bottom = height - (r + 1) * (n + 40) + 5
        fig.text(8 / width, (bottom + n / 2) / height, f"preset\n{preset}", fontsize=9,
                 family="DejaVu Sans", va="center")
        for k in range(6):
            ax = fig.add_axes([(label_w + k * (n + gap)) / width, bottom / height,
                               n / width, n / height])
            show(ax, linear_to_srgb(np.clip(faces.pixels[k, ..., :3], 0, 1)),
                 f"{names[k]}  (holds {axes[k]})")
    return save(fig, out)


def figure_strips(pattern: envmap.EnvironmentMap, layout: str, out: Path) -> Path:
    """A strip layout for the openexr and gl presets, cells labelled "token: axis"."""
    n = FACE_SIZE
    horizontal = layout == "hstrip"
    if horizontal:
        width, height = 6 * n + 70, 2 * (n + 14) + 16
    else:
        width, height = 2 * n + 100, 6 * n + 36
    fig = new_figure(width, height)
    for k, preset in enumerate(("openexr", "gl")):
        strip = envmap.convert(pattern, layout, size=n, preset=preset, supersample=2)
        names = envmap.PRESETS[preset].face_names
        if horizontal:
            rect = [50 / width, (height - (k + 1) * (n + 14) - 4) / height,
                    6 * n / width, n / height]
        else:
            rect = [(30 + k * (n + 40)) / width, 8 / height, n / width, 6 * n / height]
        ax = fig.add_axes(rect)
        show(ax, to_display(strip, hdr=False), None if horizontal else f"preset {preset}")
        if horizontal:
            ax.set_ylabel(preset, fontdict=FONT)
        for index, (row, col, axis) in enumerate(cell_axes(layout, preset)):
            tag(ax, col * n + 2, row * n + 2, f"{names[index]}: {axis}", size=7)
    return save(fig, out)


def figure_rotation(pattern: envmap.EnvironmentMap, out: Path) -> Path:
    """The pattern lat-long before and after a 90-degree yaw."""
    width = 768
    before = envmap.convert(pattern, "latlong", size=width, supersample=2)
    after = envmap.convert(pattern, "latlong", size=width, supersample=2, rotate=(90, 0, 0))
    height = width // 2
    fig_w, fig_h = width + 110, 2 * height + 150
    fig = new_figure(fig_w, fig_h)
    titles = ("before", "after  rotate=(90, 0, 0)   (envmap convert ... --rotate 90,0,0)")
    for k, (env, title) in enumerate(((before, titles[0]), (after, titles[1]))):
        bottom = fig_h - (k + 1) * (height + 70) + 35
        ax = fig.add_axes([80 / fig_w, bottom / fig_h, width / fig_w, height / fig_h])
        ax.imshow(to_display(env, hdr=False), interpolation="antialiased")
        latlong_axes(ax, width, height, top=False, left=False)
        ax.set_yticks([])
        ax.set_title(title, fontdict=FONT, pad=4)
        if k == 0:
            ax.annotate("", xy=(0.25 * width, 0.62 * height), xytext=(0.5 * width, 0.62 * height),
                        arrowprops={"arrowstyle": "->", "color": "red", "linewidth": 1.5})
            tag(ax, 0.375 * width, 0.66 * height, "yaw +90°: what was at +Z moves to +X",
                size=8, ha="center")
    return save(fig, out)


def figure_sky_latlong(sky: envmap.EnvironmentMap, out: Path) -> Path:
    """The HDR sky lat-long, tone-mapped, written through envmap.io.write_image."""
    display = reinhard_extended(sky.pixels[..., :3], SKY_EXPOSURE, SKY_WHITE)
    write_image(out, display, dtype="uint8", overwrite=True,
                metadata={"ImageDescription": "samples/sky_latlong.exr, exposure "
                          f"{SKY_EXPOSURE:g}, Reinhard with white {SKY_WHITE:g}, sRGB"})
    return out


def figure_sky_conversions(sky: envmap.EnvironmentMap, out: Path) -> Path:
    """The sky as a horizontal cross, a mirror ball and an angular map."""
    n, disk = 112, 336
    cross = envmap.convert(sky, "hcross", size=n, supersample=4)
    ball = envmap.convert(sky, "mirrorball", size=disk, supersample=4)
    angular = envmap.convert(sky, "angular", size=disk, supersample=4)
    width, height = 4 * n + 2 * disk + 80, disk + 50
    fig = new_figure(width, height)
    panels = ((cross, "hcross", 4 * n, 3 * n, 20), (ball, "mirrorball", disk, disk, 4 * n + 40),
              (angular, "angular", disk, disk, 4 * n + disk + 60))
    for env, title, w, h, left in panels:
        ax = fig.add_axes([left / width, (10 + (disk - h) / 2) / height, w / width, h / height])
        show(ax, to_display(env, hdr=True), title)
        if title == "hcross":
            for row, col, axis in cell_axes("hcross", "openexr"):
                tag(ax, col * n + 2, row * n + 2, f"{axis} {CROSS_ROLES[axis]}", size=6.5)
    return save(fig, out)


def figure_sky_mirrorball_check(sky: envmap.EnvironmentMap, traced: envmap.EnvironmentMap,
                                out: Path) -> Path:
    """Ray-traced mirror ball, converted mirror ball and their difference."""
    size = traced.size
    converted = envmap.convert(sky, "mirrorball", size=size, supersample=4)
    traced_display = to_display(traced, hdr=True)
    converted_display = to_display(converted, hdr=True)
    alpha = traced.pixels[..., traced.alpha_channel]
    compared = (alpha >= 1.0) & converted.valid_mask()
    difference = np.abs(traced_display - converted_display).max(axis=-1) * compared
    codes = difference * 255.0
    inside = codes[compared]
    flux_traced, flux_converted = traced.flux()[:3], converted.flux()[:3]
    flux_error = np.max(np.abs(flux_converted / flux_traced - 1.0))
    stats = (f"display difference over the {inside.size} texels fully on the disk: mean "
             f"{inside.mean():.2f}, 99th percentile {np.percentile(inside, 99):.1f}, max "
             f"{inside.max():.0f} (8-bit codes);  total flux differs by {flux_error:.1e}")
    shown = 384
    width, height = 3 * shown + 80, shown + 80
    fig = new_figure(width, height)
    panels = ((traced_display, "ray-traced: samples/sky_mirrorball.exr"),
              (converted_display, 'convert(sky_latlong, "mirrorball")'),
              (1.0 - np.clip(difference * DIFFERENCE_GAIN, 0, 1)[..., None] * np.ones(3),
               f"|difference| x {DIFFERENCE_GAIN} (dark = differs)"))
    for k, (image, title) in enumerate(panels):
        ax = fig.add_axes([(20 + k * (shown + 20)) / width, 40 / height,
                           shown / width, shown / height])
        show(ax, image, title)
    fig.text(0.5, 12 / height, stats, ha="center", fontsize=8, family="DejaVu Sans")
    print(f"  mirror-ball check: {stats}")
    return save(fig, out)


# --------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------


def make_figures(folder: Path) -> list[Path]:
    """Check the documented conventions, then write every figure into `folder`."""
    pattern = envmap.read(SAMPLES_DIR / "orientation_latlong.png")
    check_claims(pattern)
    folder.mkdir(parents=True, exist_ok=True)
    sky = envmap.read(SAMPLES_DIR / "sky_latlong.exr")
    traced = envmap.read(SAMPLES_DIR / "sky_mirrorball.exr", layout="mirrorball")
    jobs: list[tuple[str, Callable[[Path], Path]]] = [
        ("orientation_latlong_axes.png", lambda p: figure_orientation_axes(pattern, p)),
        ("layout_mirrorball_angular.png", lambda p: figure_disks(pattern, p)),
        ("layout_crosses.png", lambda p: figure_crosses(pattern, p)),
        ("layout_faces.png", lambda p: figure_faces(pattern, p)),
        ("layout_hstrip.png", lambda p: figure_strips(pattern, "hstrip", p)),
        ("layout_vstrip.png", lambda p: figure_strips(pattern, "vstrip", p)),
        ("rotation_yaw90.png", lambda p: figure_rotation(pattern, p)),
        ("sky_latlong.png", lambda p: figure_sky_latlong(sky, p)),
        ("sky_conversions.png", lambda p: figure_sky_conversions(sky, p)),
        ("sky_mirrorball_check.png", lambda p: figure_sky_mirrorball_check(sky, traced, p)),
    ]
    written = []
    for name, job in jobs:
        path = job(folder / name)
        size = path.stat().st_size
        print(f"{name:32s} {size / 1024:7.1f} KiB")
        if size > MAX_FIGURE_BYTES:
            raise RuntimeError(f"{path}: {size} bytes is over the {MAX_FIGURE_BYTES}-byte limit")
        written.append(path)
    total = sum(p.stat().st_size for p in written)
    if total > MAX_TOTAL_BYTES:
        raise RuntimeError(f"the figures take {total} bytes, over {MAX_TOTAL_BYTES}")
    print(f"{'total':32s} {total / 1024:7.1f} KiB")
    return written


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=IMAGES_DIR,
                        help=f"folder to write the figures to (default: {IMAGES_DIR})")
    make_figures(parser.parse_args(argv).output_dir)


if __name__ == "__main__":
    main()

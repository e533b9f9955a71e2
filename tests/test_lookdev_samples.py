"""The shipped look-development samples: samples/scene.toml loads, names files that exist,
and ``envmap render --scene`` draws its objects.

The objects are found in the image where an independent pinhole camera, built here
from the scene's ``[camera]`` table, projects them, and told apart from the sky and the
ground by their colours: the gold knot and the checkered sphere are red over blue, the
trees' crowns green over red and blue, which the sample sky and grey ground never are.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from envmap.lookdev import load_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
SCENE = SAMPLES / "scene.toml"

SMALL = 64
"""Edge of the test render, in pixels."""

FOV = 40.0
"""The renderer's default vertical field of view, in degrees (the scene gives none)."""

WARM = 0.08
"""A knot or sphere pixel's red exceeds its blue by more than this (display values 0..1)."""

KNOT_WARM_SHARE = 0.35
"""Warm pixels in the knot's bounding box: about 0.5 with the gold knot, 0.19 with a grey one."""

LEAFY = 0.05
"""A crown pixel's green exceeds its red and blue by more than this."""


def _envmap_command() -> list[str]:
    """The installed ``envmap`` command (beside this interpreter), else ``python -m``."""
    found = Path(sys.executable).with_name("envmap")
    if found.exists():
        return [str(found)]
    which = shutil.which("envmap")
    if which:
        return [which]
    return [sys.executable, "-m", "envmap_cli.main"]


def _project(points: np.ndarray, camera: dict, width: int, height: int) -> np.ndarray:
    """Pixel (x, y) positions of world points for an orbit camera (az, el, distance)
    about ``target``: azimuth from +Z towards +X, +Y up, vertical field of view FOV."""
    azimuth, elevation, distance = (math.radians(camera["orbit"][0]),
                                    math.radians(camera["orbit"][1]), camera["orbit"][2])
    target = np.asarray(camera["target"], np.float64)
    back = np.array([math.cos(elevation) * math.sin(azimuth), math.sin(elevation),
                     math.cos(elevation) * math.cos(azimuth)])
    eye = target + distance * back
    forward = -back
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    relative = np.atleast_2d(points) - eye
    depth = relative @ forward
    focal = 0.5 * height / math.tan(math.radians(FOV) / 2)
    x = 0.5 * width + focal * (relative @ right) / depth
    y = 0.5 * height - focal * (relative @ up) / depth
    return np.stack([x, y], axis=1)


def test_the_sample_scene_loads_and_names_files_that_exist():
    scene = load_scene(SCENE)
    assert Path(scene.environment).is_file()
    assert len(scene.objects) == 2 and len(scene.billboards) >= 2
    for item in scene.objects:
        assert Path(item.mesh).is_file(), item.mesh
        for path in item.material.textures.values():
            assert Path(path).is_file(), path
    for board in scene.billboards:
        assert Path(board.image).is_file(), board.image
    assert scene.ground.mode == "shadow+mirror"
    assert scene.camera["resolution"] == (512, 512) and scene.camera["supersample"] == 2
    kinds = sorted(item.material.kind for item in scene.objects)
    assert kinds == ["metal", "plastic"]
    # the file's own paths, read as plain TOML, are relative to it
    data = tomllib.loads(SCENE.read_text(encoding="utf-8"))
    named = [data["environment"]] + [m["path"] for m in data["mesh"]] \
        + [b["image"] for b in data["billboard"]] \
        + [p for m in data["mesh"] for p in m.get("texture", {}).values()]
    for name in named:
        assert not Path(name).is_absolute() and (SAMPLES / name).is_file(), name


def test_objects_stand_on_the_ground_without_sinking():
    """Every mesh's lowest point is on the ground (within 1 % of its size), none below."""
    from envmap.lookdev.assets import load_asset

    scene = load_scene(SCENE)
    ground = scene.ground.height
    for item in scene.objects:
        vertices = load_asset(item.mesh).vertices
        world = vertices @ item.transform[:3, :3].T + item.transform[:3, 3]
        size = float(np.ptp(world[:, 1]))
        assert ground <= world[:, 1].min() <= ground + 0.01 * size, item.mesh
    for board in scene.billboards:
        assert board.position[1] == pytest.approx(ground)


def test_envmap_render_scene_draws_the_objects(tmp_path):
    out = tmp_path / "preview.png"
    done = subprocess.run(_envmap_command() + ["render", "--scene", "samples/scene.toml", "-o",
                                               str(out), "--resolution", f"{SMALL}x{SMALL}",
                                               "--supersample", "1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    image = np.asarray(Image.open(out).convert("RGB"), np.float64) / 255.0
    assert image.shape == (SMALL, SMALL, 3)
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    warm = red - blue > WARM
    leafy = (green - red > LEAFY) & (green - blue > LEAFY)
    # the sky (top rows) is neither: the colour tests below can only pass on objects
    assert not warm[:3].any() and not leafy[:3].any()

    data = tomllib.loads(SCENE.read_text(encoding="utf-8"))
    camera = data["camera"]
    knot, sphere = data["mesh"]
    # the sphere: a unit sphere scaled and moved; its middle third is checker, warm
    centre = np.asarray(sphere["translate"], np.float64)
    (cx, cy), = _project(centre, camera, SMALL, SMALL)
    edge, = _project(centre + [0.0, sphere["scale"], 0.0], camera, SMALL, SMALL)
    radius = abs(cy - edge[1])
    yy, xx = np.mgrid[0:SMALL, 0:SMALL] + 0.5
    disk = (xx - cx) ** 2 + (yy - cy) ** 2 < (radius / 2) ** 2
    assert disk.sum() >= 4 and warm[disk].mean() > 0.5
    # the knot: its bounding box is half gold (its centre is a hole); a grey knot there
    # leaves about a fifth of the box warm (the trunks, the sphere, warm reflections)
    middle = np.asarray(knot["translate"], np.float64)
    half = 1.7 * knot["scale"]
    corners = _project(np.array([middle + [sx * half, sy * half, 0.0]
                                 for sx in (-1, 1) for sy in (-1, 1)]), camera, SMALL, SMALL)
    (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
    box = (xx > x0) & (xx < x1) & (yy > y0) & (yy < y1)
    assert warm[box].mean() > KNOT_WARM_SHARE
    # each tree: the crown's middle (two thirds of the way up the picture) is green
    for board in data["billboard"]:
        crown = np.asarray(board["position"], np.float64) + [0.0, 0.65 * board["height"], 0.0]
        (bx, by), = _project(crown, camera, SMALL, SMALL)
        window = leafy[int(by) - 1:int(by) + 2, int(bx) - 1:int(bx) + 2]
        assert window.mean() > 0.5, board

"""Pixel-centre rules applied in conversions: texel i of N at (i + o) / (N - s).

The programs' own formulas are transcribed here with their citations (through
../shared/research/ENGINES.md, which quotes them), apart from envmap's kernels:

- OpenEXR, ``src/lib/OpenEXR/ImfEnvmap.cpp`` ``LatLongMap::direction``:
  ``latitude = -pi ((y - min.y) / (max.y - min.y) - 0.5)``,
  ``longitude = -2 pi ((x - min.x) / (max.x - min.x) - 0.5)``,
  ``direction = (sin(lon) cos(lat), sin(lat), cos(lon) cos(lat))``: edge-inclusive,
  texel (x, y) of a W x H data window at x / (W - 1), y / (H - 1);
- Unreal, ``TextureCompressorModule.cpp`` ``LookupLongLat``: ``X = (1 + atan2(D.X, -D.Z)
  / pi) / 2 SizeX``, ``Y = acos(D.Y) / pi SizeY``, read by ``LookupFiltered`` between
  texels floor(X) and floor(X) + 1, so texel i sits at X = i (u = i / W); D is the
  Unreal world vector (X, Y, Z) with Y and Z swapped (``FVector(Ret.X, Ret.Z, Ret.Y)``).

A lat-long whose texels hold the direction the program's formula gives them is
converted with the rule; the result must hold, at every texel, its own direction
(within a tenth of a texel), and the same conversion with texel centres must not.
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap
from envmap.errors import ArgumentError
from envmap.projections.presets import PRESETS
from envmap.testing import reference


def openexr_latlong(width: int, height: int) -> np.ndarray:
    """(H, W, 3) ImfEnvmap LatLongMap::direction of every texel (data window 0..W-1, 0..H-1)."""
    x, y = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    latitude = -np.pi * (y / (height - 1) - 0.5)
    longitude = -2 * np.pi * (x / (width - 1) - 0.5)
    return np.stack([np.sin(longitude) * np.cos(latitude), np.sin(latitude),
                     np.cos(longitude) * np.cos(latitude)], -1)


def unreal_latlong(width: int, height: int) -> np.ndarray:
    """(H, W, 3) envmap directions (M_unreal d_ue) of texels at X = i, Y = j of LookupLongLat."""
    i, j = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    phi = np.pi * (2 * i / width - 1)                 # atan2(D.X, -D.Z)
    theta = np.pi * j / height                        # acos(D.Y)
    d = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta), -np.cos(phi) * np.sin(theta)], -1)
    ue = d[..., [0, 2, 1]]                            # (D.X, D.Z, D.Y) = (X, Y, Z) of the world
    return ue @ PRESETS["unreal"].matrix.T


def face_texel_directions(size: int, rule: str = "centre") -> np.ndarray:
    """(6, N, N, 3) directions of the openexr faces' texels (the reference's face table)."""
    steps = np.arange(size, dtype=float)
    points = (steps + 0.5) / size if rule == "centre" else steps / (size - 1)
    u, v = np.meshgrid(points, points)
    return np.stack([reference.strip_direction(reference.CANONICAL_FACES, k, u, v)
                     for k in range(6)])


def angle(found: np.ndarray, expected: np.ndarray) -> np.ndarray:
    found = found[..., :3].astype(np.float64)
    found = found / np.linalg.norm(found, axis=-1, keepdims=True)
    return np.arccos(np.clip(np.sum(found * expected, -1), -1.0, 1.0))


def as_map(directions: np.ndarray, layout: str, preset: str = "openexr"):
    return envmap.EnvironmentMap.from_array(directions.astype(np.float32), layout, preset=preset)


FACE = 64
FACE_TEXEL = 2.0 / FACE                    # radians a face texel spans at a face's centre


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
def test_an_openexr_latlong_read_edge_inclusive_lands_on_its_own_directions(quality):
    source = as_map(openexr_latlong(256, 128), "latlong")
    expected = face_texel_directions(FACE)
    ruled = envmap.convert(source, "faces", size=FACE, quality=quality,
                           source_pixel_centres="edge")
    assert angle(ruled.pixels, expected).max() < 0.1 * FACE_TEXEL
    # read as texel centres, it is half a source texel (half a face texel) off
    plain = envmap.convert(source, "faces", size=FACE, quality=quality)
    assert angle(plain.pixels, expected).max() > 0.3 * FACE_TEXEL


@pytest.mark.parametrize("quality", ["fast", "balanced"])
def test_an_unreal_latlong_read_with_its_corner_rule_lands_on_its_own_directions(quality):
    source = as_map(unreal_latlong(256, 128), "latlong", preset="unreal")
    expected = face_texel_directions(FACE)
    ruled = envmap.convert(source, "faces", size=FACE, quality=quality, preset="openexr",
                           source_pixel_centres="preset")        # unreal's: corner
    assert angle(ruled.pixels, expected).max() < 0.1 * FACE_TEXEL
    plain = envmap.convert(source, "faces", size=FACE, quality=quality, preset="openexr")
    assert angle(plain.pixels, expected).max() > 0.3 * FACE_TEXEL


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
@pytest.mark.parametrize("rule, formula", [("edge", openexr_latlong), ("corner", unreal_latlong)])
def test_a_latlong_written_with_a_rule_holds_the_programs_directions(quality, rule, formula):
    """Fine faces (256) to a 128-wide lat-long: each texel holds what the program's formula
    puts there, within a tenth of a lat-long texel."""
    faces = as_map(face_texel_directions(256), "faces")
    out = envmap.convert(faces, "latlong", size=128, quality=quality, pixel_centres=rule)
    texel = np.pi / 64
    assert angle(out.pixels, formula(128, 64)).max() < 0.1 * texel
    plain = envmap.convert(faces, "latlong", size=128, quality=quality)
    assert angle(plain.pixels, formula(128, 64)).max() > 0.3 * texel
    if rule == "edge" and quality == "fast":
        # one sample a texel: the first and last columns see one meridian, the first row
        # the pole
        np.testing.assert_allclose(out.pixels[:, 0], out.pixels[:, -1], atol=1e-6)
        np.testing.assert_allclose(out.pixels[0], out.pixels[0, :1].repeat(128, 0), atol=1e-6)


def test_the_unreal_preset_writes_its_latlong_with_the_corner_rule():
    faces = as_map(face_texel_directions(256), "faces")
    out = envmap.convert(faces, "latlong", size=128, quality="fast", preset="unreal",
                         pixel_centres="preset")
    assert angle(out.pixels, unreal_latlong(128, 64)).max() < 0.1 * np.pi / 64


@pytest.mark.parametrize("quality", ["fast", "balanced"])
def test_edge_inclusive_faces_both_ways(quality):
    """OpenEXR's and cmft's faces: texel i of N at i / (N - 1) (ImfEnvmap CubeMap::direction)."""
    source = as_map(openexr_latlong(128, 64), "latlong")
    faces = envmap.convert(source, "vstrip", size=32, quality=quality, pixel_centres="preset",
                           source_pixel_centres="edge")           # openexr faces: edge
    expected = face_texel_directions(32, "edge").reshape(6 * 32, 32, 3)
    assert angle(faces.pixels, expected).max() < 0.1 * (2.0 / 32)
    back = envmap.convert(as_map(face_texel_directions(64, "edge"), "faces"), "latlong",
                          size=128, quality=quality, prefilter=False,
                          source_pixel_centres="edge", pixel_centres="edge")
    assert angle(back.pixels, openexr_latlong(128, 64)).max() < 0.1 * np.pi / 64


def test_same_rule_same_geometry_copies_and_a_round_trip_comes_back():
    source = as_map(openexr_latlong(128, 64), "latlong")
    same = envmap.convert(source, "latlong", pixel_centres="edge", source_pixel_centres="edge")
    np.testing.assert_array_equal(same.pixels, source.pixels)
    faces = envmap.convert(source, "faces", size=64, source_pixel_centres="edge")
    back = envmap.convert(faces, "latlong", size=128, pixel_centres="edge")
    assert angle(back.pixels, openexr_latlong(128, 64)).max() < 0.1 * np.pi / 64
    cube = envmap.convert(faces, "hcross", pixel_centres="edge")       # edge faces
    again = envmap.convert(cube, "faces", source_pixel_centres="edge", pixel_centres="edge")
    np.testing.assert_array_equal(again.pixels, envmap.convert(cube, "faces").pixels)


def test_the_command_line_round_trip(tmp_path):
    from click.testing import CliRunner
    from envmap_cli.main import cli

    faces = as_map(face_texel_directions(256), "faces")
    envmap.convert(faces, "vstrip").write(tmp_path / "cube.exr", dtype="float")
    runner = CliRunner()
    done = runner.invoke(cli, ["convert", str(tmp_path / "cube.exr"), str(tmp_path / "ue.exr"),
                               "--to", "latlong", "--size", "256", "--preset", "unreal",
                               "--pixel-centres", "preset", "--quality", "fast",
                               "--dtype", "float"])
    assert done.exit_code == 0, done.output
    written = envmap.read(tmp_path / "ue.exr")
    assert angle(written.pixels, unreal_latlong(256, 128)).max() < 0.1 * np.pi / 128
    done = runner.invoke(cli, ["convert", str(tmp_path / "ue.exr"), str(tmp_path / "back.exr"),
                               "--to", "vstrip", "--size", "64", "--preset", "openexr",
                               "--from-preset", "unreal", "--from-pixel-centres", "preset",
                               "--quality", "fast", "--dtype", "float"])
    assert done.exit_code == 0, done.output
    back = envmap.read(tmp_path / "back.exr")
    expected = face_texel_directions(64).reshape(6 * 64, 64, 3)
    assert angle(back.pixels, expected).max() < 0.1 * FACE_TEXEL


def test_a_strong_minification_honours_the_output_rule():
    """16x: the flux path keeps texel centres, so an edge-inclusive output takes mip levels."""
    source = as_map(envmap.texel_directions("latlong", 2048)[0], "latlong")
    out = envmap.convert(source, "latlong", size=128, quality="balanced", pixel_centres="edge")
    assert angle(out.pixels, openexr_latlong(128, 64)).max() < 0.1 * np.pi / 64


@pytest.mark.parametrize("options, words", [
    (dict(to="mirrorball", pixel_centres="edge"), "lat-longs and cube layouts"),
    (dict(to="faces", size=32, source_pixel_centres="edge", filter="bicubic"), "bicubic"),
    (dict(to="faces", size=16, source_pixel_centres="edge", quality="balanced"),
     "without mip levels"),
    (dict(to="faces", size=32, pixel_centres="middle"), "unknown pixel_centres"),
])
def test_what_a_rule_cannot_do_is_refused_before_the_work(options, words):
    source = as_map(openexr_latlong(256, 128), "latlong")
    to = options.pop("to")
    with pytest.raises(ArgumentError, match=words):
        envmap.check_convert(source, to, **options)
    with pytest.raises(ArgumentError, match=words):
        envmap.convert(source, to, **options)


def test_a_cube_source_is_read_with_centres_or_edges_only():
    cube = as_map(face_texel_directions(8), "faces")
    with pytest.raises(ArgumentError, match="centre or edge"):
        envmap.convert(cube, "latlong", size=32, source_pixel_centres="corner")

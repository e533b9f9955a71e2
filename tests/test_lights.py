"""The lights of a map (``envmap.ibl.lights``) against suns drawn analytically.

Every map here is drawn in this file with NumPy in float64, from the lat-long
and cube formulas of docs/conventions.md written out again: a constant sky
plus disks ("suns") of known direction, angular radius and radiance, each
texel holding the area-weighted fraction of it the disk covers (supersampled
where the rim crosses the texel).  The expected values are the analytic
ones: the sun's direction, the cap's solid angle 2 pi (1 - cos r) and
irradiance radiance x that solid angle.
"""

from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

import envmap
from envmap.errors import ArgumentError
from envmap.ibl import Light, dominant_light, find_lights
from envmap.ibl.lights import DOMINANT_MAX_EXTENT, is_dominant

WIDTH = 512
"""Lat-long width of the drawn maps (0.70 degrees a texel)."""

SKY = np.array([0.5, 0.6, 0.8])
"""Linear RGB radiance of the constant sky behind the suns."""

SUN = np.array([5000.0, 4000.0, 3000.0])
"""Linear RGB radiance of a sun disk."""

RADIUS = math.radians(3.0)
"""Angular radius of the suns (4.3 texels of a 512 lat-long)."""

SUPERSAMPLE = 16
"""Sub-samples per axis of a texel crossed by a disk's rim."""

SUPERSAMPLE_ROWS = 64
"""Sub-samples along v of a lat-long texel crossed by a rim: a cap around a pole crosses
every texel of a row at the same latitude, so their errors add up instead of averaging."""

# Tolerances of the issue: the direction within a fraction of the sun's
# radius, the solid angle within 10 %, the irradiance within 5 %.
DIRECTION_TOLERANCE = 0.1
SOLID_ANGLE_TOLERANCE = 0.10
IRRADIANCE_TOLERANCE = 0.05

FACES_OPENEXR = (  # (F, R, U) per face, px nx py ny pz nz (docs/conventions.md §4)
    ((1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((-1, 0, 0), (0, 0, -1), (0, 1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, -1)),
    ((0, 0, 1), (-1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (1, 0, 0), (0, 1, 0)),
)


def direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector at an azimuth (from +Z towards +X) and elevation, degrees."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit vectors, stable for small angles: 2 asin(|a - b| / 2)."""
    return 2.0 * np.arcsin(np.minimum(np.linalg.norm(a - b, axis=-1) / 2.0, 1.0))


def cap_solid_angle(radius: float) -> float:
    return 2.0 * math.pi * (1.0 - math.cos(radius))


def latlong_points(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) directions of lat-long image points; lon = pi (1 - 2u), lat = pi (1/2 - v)."""
    lon, lat = np.pi * (1.0 - 2.0 * u), np.pi * (0.5 - v)
    return np.stack([np.sin(lon) * np.cos(lat), np.sin(lat), np.cos(lon) * np.cos(lat)], -1)


def latlong_coverage(width: int, axis: np.ndarray, radius: float) -> np.ndarray:
    """(H, W) fraction of each texel's solid angle inside the cap (axis, radius)."""
    height = width // 2
    j, i = np.mgrid[0:height, 0:width].astype(np.float64)
    centre = angle_between(latlong_points((i + 0.5) / width, (j + 0.5) / height), axis)
    coverage = (centre < radius).astype(np.float64)
    # a texel spans pi/H of latitude and at most 2 pi/W of arc along its parallel
    margin = 0.5 * np.pi / height + np.pi / width
    rim = np.abs(centre - radius) < margin
    across = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE
    down = (np.arange(SUPERSAMPLE_ROWS) + 0.5) / SUPERSAMPLE_ROWS
    su, sv = np.broadcast_arrays((i[rim][:, None, None] + across[None, None, :]) / width,
                                 (j[rim][:, None, None] + down[None, :, None]) / height)
    inside = angle_between(latlong_points(su, sv), axis) < radius
    area = np.cos(np.pi * (0.5 - sv))  # the lat-long's solid angle per unit (u, v)
    coverage[rim] = (inside * area).sum(axis=(1, 2)) / area.sum(axis=(1, 2))
    return coverage


def cube_points(face: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) directions of face points, a = 2u - 1 right, b = 2v - 1 down (openexr)."""
    f, r, up = (np.array(x, dtype=np.float64) for x in FACES_OPENEXR[face])
    d = f + a[..., None] * r - b[..., None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def cube_coverage(edge: int, axis: np.ndarray, radius: float) -> np.ndarray:
    """(6, N, N) fraction of each face texel's solid angle inside the cap."""
    out = np.zeros((6, edge, edge))
    j, i = np.mgrid[0:edge, 0:edge].astype(np.float64)
    margin = 1.5 * 2.0 / edge  # a texel spans at most 2/N radians
    offsets = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE
    for face in range(6):
        centre = angle_between(cube_points(face, 2 * (i + 0.5) / edge - 1,
                                           2 * (j + 0.5) / edge - 1), axis)
        coverage = (centre < radius).astype(np.float64)
        rim = np.abs(centre - radius) < margin
        sa = 2 * (i[rim][:, None, None] + offsets[None, None, :]) / edge - 1
        sb = 2 * (j[rim][:, None, None] + offsets[None, :, None]) / edge - 1
        sa, sb = np.broadcast_arrays(sa, sb)
        inside = angle_between(cube_points(face, sa, sb), axis) < radius
        area = (1.0 + sa**2 + sb**2) ** -1.5  # the cube's solid angle per unit (a, b)
        coverage[rim] = (inside * area).sum(axis=(1, 2)) / area.sum(axis=(1, 2))
        out[face] = coverage
    return out


def sky_with_suns(suns, width: int = WIDTH, layout: str = "latlong") -> envmap.EnvironmentMap:
    """A constant sky with disks drawn over it; suns = [(axis, radius, radiance)]."""
    shape = (6, width // 4, width // 4) if layout == "faces" else (width // 2, width)
    pixels = np.broadcast_to(SKY, shape + (3,)).copy()
    for axis, radius, radiance in suns:
        if layout == "faces":
            coverage = cube_coverage(width // 4, axis, radius)
        else:
            coverage = latlong_coverage(width, axis, radius)
        pixels += coverage[..., None] * (np.asarray(radiance) - SKY)
    return envmap.EnvironmentMap.from_array(pixels, layout)


def assert_recovers(light: Light, axis: np.ndarray, radius: float, radiance: np.ndarray,
                    drawn: bool = True) -> None:
    """The light is the sun: direction, solid angle, irradiance, radiance and radius.

    ``drawn``: the map was drawn here in float64 (no sample above the sun's radiance).
    """
    expected_omega = cap_solid_angle(radius)
    error = float(angle_between(light.direction, axis))
    assert error < DIRECTION_TOLERANCE * radius, (math.degrees(error), light)
    assert abs(np.linalg.norm(light.direction) - 1.0) < 1e-12
    assert light.solid_angle == pytest.approx(expected_omega, rel=SOLID_ANGLE_TOLERANCE)
    np.testing.assert_allclose(light.irradiance, radiance * expected_omega,
                               rtol=IRRADIANCE_TOLERANCE)
    np.testing.assert_allclose(light.radiance, radiance, rtol=SOLID_ANGLE_TOLERANCE)
    assert light.angular_radius == pytest.approx(radius, rel=SOLID_ANGLE_TOLERANCE / 2)
    if drawn:
        assert light.peak <= float(np.dot(radiance, [0.2126, 0.7152, 0.0722])) * (1 + 1e-6)


def same_light(a: Light | None, b: Light) -> bool:
    return a is not None and a.to_dict() == b.to_dict()


# --- one sun --------------------------------------------------------------------


@pytest.mark.parametrize("azimuth, elevation", [
    (30.0, 20.0),
    (180.0, 0.0),      # on the seam: split between u = 0 and u = 1
    (-178.0, 40.0),    # overlapping the seam
    (0.0, 85.0),       # near the north pole: stretched over many columns
    (-120.0, -85.0),   # near the south pole
    (60.0, 88.5),      # touching the top row
    (0.0, 90.0),       # on the pole: the top rows, every column
])
def test_one_sun_in_a_latlong(azimuth, elevation):
    axis = direction(azimuth, elevation)
    env = sky_with_suns([(axis, RADIUS, SUN)])
    lights = find_lights(env)
    assert len(lights) == 1, lights  # one region, joined across the seam and the pole
    assert_recovers(lights[0], axis, RADIUS, SUN)
    assert same_light(dominant_light(env), lights[0])


@pytest.mark.parametrize("azimuth, elevation", [
    (45.0, math.degrees(math.atan(1 / math.sqrt(2)))),  # a cube corner (+X +Y +Z)
    (-45.0, 0.0),                                       # on the edge of -X and +Z
    (170.0, -30.0),
])
def test_one_sun_in_a_cube(azimuth, elevation):
    axis = direction(azimuth, elevation)
    env = sky_with_suns([(axis, RADIUS, SUN)], layout="faces")
    lights = find_lights(env)
    assert len(lights) == 1, lights
    assert_recovers(lights[0], axis, RADIUS, SUN)


def test_a_larger_map_is_read_at_the_size_asked_and_keeps_the_flux():
    axis = direction(-100.0, 35.0)
    env = sky_with_suns([(axis, RADIUS, SUN)], width=1024)
    light = find_lights(env, size=512)[0]
    assert_recovers(light, axis, RADIUS, SUN)


def test_a_sun_smaller_than_a_texel_keeps_its_flux():
    """Prefiltering spreads a small sun over a texel or two, but keeps its light."""
    radius = math.radians(0.3)  # a twentieth of a texel of the 256 working map in area
    axis = direction(75.0, 25.0)
    env = sky_with_suns([(axis, radius, SUN * 20)], width=1024)
    light = find_lights(env, size=256)[0]
    texel = 2 * math.pi / 256
    assert float(angle_between(light.direction, axis)) < 0.5 * texel
    np.testing.assert_allclose(light.irradiance, SUN * 20 * cap_solid_angle(radius),
                               rtol=IRRADIANCE_TOLERANCE)
    # the disk is not resolved: its solid angle is at most a few working texels
    assert cap_solid_angle(radius) < light.solid_angle < 4 * texel**2


@settings(max_examples=6, deadline=None)
@given(st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(
    lambda v: 0.1 < math.sqrt(sum(c * c for c in v)) <= 1))
def test_suns_anywhere_are_recovered(vector):
    axis = np.array(vector) / np.linalg.norm(vector)
    env = sky_with_suns([(axis, RADIUS, SUN)])
    light = dominant_light(env)
    assert light is not None
    assert_recovers(light, axis, RADIUS, SUN)


def test_spots_touching_a_pole_row_are_one_light():
    """Two spots reaching the top row from opposite meridians: a pole row is one ring."""
    radius = math.radians(0.5)
    spots = [(direction(azimuth, 89.2), radius, SUN) for azimuth in (0.0, 180.0)]
    env = sky_with_suns(spots)
    lights = find_lights(env)
    assert len(lights) == 1, lights
    (light,) = lights
    assert float(angle_between(light.direction, np.array([0.0, 1.0, 0.0]))) < 0.1 * radius
    np.testing.assert_allclose(light.irradiance, 2 * SUN * cap_solid_angle(radius),
                               rtol=IRRADIANCE_TOLERANCE)


# --- several suns, none ------------------------------------------------------------


def test_two_suns_come_brightest_first():
    """Brightest means most light: the wide dimmer sun before the small brighter one."""
    wide = (direction(-60.0, 30.0), math.radians(4.0), np.array([2000.0, 1800.0, 1500.0]))
    small = (direction(150.0, 10.0), math.radians(2.0), np.array([6000.0, 6000.0, 6000.0]))
    env = sky_with_suns([small, wide])
    lights = find_lights(env)
    assert len(lights) == 2
    first, second = lights
    assert_recovers(first, *wide)
    assert_recovers(second, *small)
    assert second.peak > first.peak and second.share < first.share
    flux = [float(np.dot(radiance, [0.2126, 0.7152, 0.0722])) * cap_solid_angle(radius)
            for _, radius, radiance in (wide, small)]
    total = flux[0] + flux[1] + float(np.dot(SKY, [0.2126, 0.7152, 0.0722])) * 4 * math.pi
    for light, part in zip(lights, flux):
        assert light.share == pytest.approx(part / total, rel=IRRADIANCE_TOLERANCE)
    assert [same_light(light, first) for light in find_lights(env, count=1)] == [True]
    assert same_light(dominant_light(env), first)


def test_a_dim_sun_beside_a_bright_one_keeps_its_rim():
    """At a fifteenth of the peak, only texels the dim sun covers by more than 75 % pass the
    threshold (0.05 of the peak); growing the region counts the rest of its rim."""
    dim = (direction(150.0, 10.0), RADIUS, SUN / 15)
    env = sky_with_suns([dim, (direction(-60.0, 30.0), RADIUS, SUN)])
    lights = find_lights(env)
    assert len(lights) == 2
    assert_recovers(lights[1], *dim)


def test_a_constant_map_has_no_light():
    env = envmap.EnvironmentMap.from_array(np.full((128, 256, 3), 2.5), "latlong")
    assert find_lights(env) == []
    assert dominant_light(env) is None


def test_a_smooth_map_has_no_light():
    """A sky brightening fivefold towards the zenith: no texel is ten times the median."""
    dirs, _ = envmap.texel_directions("latlong", 256)
    sky = 1.0 + 2.0 * (1.0 + dirs[..., 1:2].astype(np.float64))
    env = envmap.EnvironmentMap.from_array(np.repeat(sky, 3, axis=-1), "latlong")
    assert dominant_light(env) is None


def test_a_wide_glow_is_a_light_but_not_a_dominant_one():
    radius = math.radians(25.0)
    axis = direction(10.0, 40.0)
    env = sky_with_suns([(axis, radius, SKY * 100)], width=256)
    lights = find_lights(env)
    assert len(lights) == 1 and lights[0].extent > DOMINANT_MAX_EXTENT
    assert not is_dominant(lights[0])
    assert dominant_light(env) is None


def test_a_black_map_and_bad_arguments():
    black = envmap.EnvironmentMap.from_array(np.zeros((64, 128, 3)), "latlong")
    assert find_lights(black) == [] and dominant_light(black) is None
    for bad in ({"count": 0}, {"count": 1.5}, {"threshold": 0.0}, {"threshold": 1.0},
                {"size": 3}, {"size": 257}):
        with pytest.raises(ArgumentError):
            find_lights(black, **bad)


def test_one_channel_maps_are_luminance():
    axis = direction(20.0, 10.0)
    rgb = sky_with_suns([(axis, RADIUS, SUN)])
    grey = envmap.EnvironmentMap.from_array(rgb.pixels[..., :1], "latlong")
    light = find_lights(grey)[0]
    assert float(angle_between(light.direction, axis)) < DIRECTION_TOLERANCE * RADIUS
    np.testing.assert_allclose(light.irradiance, SUN[0] * cap_solid_angle(RADIUS),
                               rtol=IRRADIANCE_TOLERANCE)


# --- the sample sky -------------------------------------------------------------------


def test_the_sample_sky_has_a_dominant_sun_above_the_horizon():
    from pathlib import Path

    from envmap.data.scenes import SUNS

    env = envmap.read(Path(__file__).parent.parent / "samples" / "sky_latlong.exr")
    light = dominant_light(env)
    assert light is not None
    print(f"sample sky: direction {np.round(light.direction, 4)}, azimuth "
          f"{light.azimuth_deg:.2f}, elevation {light.elevation_deg:.2f} deg, diameter "
          f"{light.angular_diameter_deg:.3f} deg, share {100 * light.share:.1f} %")
    assert light.direction[1] > 0 and light.elevation_deg > 0
    # the scene's brightest sun (envmap.data.scenes.SUNS, written apart from this code); the
    # file is half floats (6000 is stored as 6004) and the sun sits on a glow, so its peak
    # may exceed the nominal radiance
    sun = SUNS[0]
    assert_recovers(light, np.array(sun.direction), sun.angular_radius, np.array(sun.radiance),
                    drawn=False)


# --- the command line ----------------------------------------------------------------


@pytest.fixture
def runner() -> CliRunner:
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)
    return CliRunner()


def test_info_lists_the_lights(runner, tmp_path):
    from envmap_cli.main import cli

    axis = direction(-30.0, 45.0)
    path = tmp_path / "sun.exr"
    sky_with_suns([(axis, RADIUS, SUN)]).write(path, dtype="float")
    result = runner.invoke(cli, ["info", str(path), "--lights"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert "lights" in text and "dominant" in text
    assert "-0.3536, +0.7071, +0.6124" in text            # (X, Y, Z) of (-30, 45)
    assert "azimuth -30.0" in text and "elevation +45.0" in text
    assert "diameter 6.0" in text                          # 2 x 3 degrees
    result = runner.invoke(cli, ["info", str(path), "--lights", "--json"])
    assert result.exit_code == 0, result.output
    (report,) = json.loads(result.stdout)
    (light,) = report["lights"]
    assert light["dominant"] is True
    assert angle_between(np.array(light["direction"]), axis) < DIRECTION_TOLERANCE * RADIUS
    assert light["azimuth_deg"] == pytest.approx(-30.0, abs=0.1)
    assert light["elevation_deg"] == pytest.approx(45.0, abs=0.1)
    assert light["solid_angle"] == pytest.approx(cap_solid_angle(RADIUS),
                                                 rel=SOLID_ANGLE_TOLERANCE)
    # without --lights, no lights in the report
    result = runner.invoke(cli, ["info", str(path), "--json"])
    assert "lights" not in json.loads(result.stdout)[0]


def test_info_lights_of_a_constant_map_say_none(runner, tmp_path):
    from envmap_cli.main import cli

    path = tmp_path / "grey.exr"
    envmap.EnvironmentMap.from_array(np.ones((32, 64, 3)), "latlong").write(path)
    result = runner.invoke(cli, ["info", str(path), "--lights"])
    assert result.exit_code == 0, result.output
    assert "none" in result.stdout
    result = runner.invoke(cli, ["info", str(path), "--lights", "--json"])
    assert json.loads(result.stdout)[0]["lights"] == []


def test_info_lights_of_a_missing_file_is_one_line(runner, tmp_path):
    from envmap_cli.main import cli

    result = runner.invoke(cli, ["info", str(tmp_path / "missing.exr"), "--lights"])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("envmap: error: ")
    assert "missing.exr" in lines[0] and "Traceback" not in result.output

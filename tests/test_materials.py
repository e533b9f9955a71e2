"""Materials and image-based lighting of surfaces (envmap.lookdev.materials, .lighting).

The references are written here, apart from the code under test, in float64:
the irradiance and the GGX-prefiltered radiance by sums over every texel of a
small lat-long map (texel centres from ``envmap.texel_directions``, solid
angles from the latitude bands), the scale and bias of F0 by a midpoint rule
over the GGX distribution of half vectors (not the VNDF samples
``envmap.ibl.dfg_table`` uses), and a linear map's irradiance in closed form.

Images are compared by PSNR after the tone map ``(x / (1 + x))^(1/2.2)`` on
every channel of every sample: ``10 log10(1 / mean squared difference)``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import envmap
import envmap.ibl
from envmap.errors import RenderError
from envmap.lookdev.lighting import Lighting
from envmap.lookdev.materials import MATERIALS, Material, prepare_lighting, shade
from tests.strategies import unit_directions, unit_interval

SKY = Path(__file__).resolve().parent.parent / "samples" / "sky_latlong.exr"

DIFFUSE_DB = 40.0
"""The issue's target for the diffuse sphere against the exact irradiance (tone-mapped)."""

METAL_DB = 35.0
"""The issue's target for the metal sphere against the exact split sum (tone-mapped)."""

LINEAR_A = np.array([1.0, 0.8, 0.6])
LINEAR_B = np.array([[0.5, 0.3, -0.2], [-0.3, 0.5, 0.1], [0.2, -0.1, 0.4]])
"""The analytic map: channel c is L_c(d) = A_c + B_c . d, whose E/pi is A_c + (2/3) B_c . n."""


# -- references ---------------------------------------------------------------------------

def tone(x: np.ndarray) -> np.ndarray:
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    return (x / (1.0 + x)) ** (1.0 / 2.2)


def psnr(test: np.ndarray, reference: np.ndarray) -> float:
    mse = float(np.mean((tone(test) - tone(reference)) ** 2))
    return math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)


def latlong_texels(width: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre directions (M, 3) and exact solid angles (M,) of a width x width/2 lat-long."""
    height = width // 2
    dirs, _ = envmap.texel_directions("latlong", width)
    polar = np.pi * np.arange(height + 1) / height
    band = (2.0 * np.pi / width) * (np.cos(polar[:-1]) - np.cos(polar[1:]))
    omega = np.repeat(band, width)
    return dirs.reshape(-1, 3).astype(np.float64), omega


def brute_irradiance(env: envmap.EnvironmentMap, normals: np.ndarray) -> np.ndarray:
    """E(n)/pi = (1/pi) sum_t L_t max(0, n.l_t) omega_t over every texel."""
    dirs, omega = latlong_texels(env.image.shape[1])
    radiance = env.pixels.reshape(-1, env.channels)[:, :3].astype(np.float64)
    cosine = np.maximum(normals @ dirs.T, 0.0) * omega
    return cosine @ radiance / np.pi


def brute_prefiltered(env: envmap.EnvironmentMap, r: np.ndarray, roughness: float
                      ) -> np.ndarray:
    """LD(r) = sum L D(h) max(0, r.l) omega / sum D(h) max(0, r.l) omega, n = v = r."""
    dirs, omega = latlong_texels(env.image.shape[1])
    radiance = env.pixels.reshape(-1, env.channels)[:, :3].astype(np.float64)
    a2 = roughness ** 4
    out = np.zeros((r.shape[0], 3))
    for start in range(0, r.shape[0], 64):
        rr = r[start:start + 64]
        cos_l = rr @ dirs.T                                   # r.l
        cos_h2 = np.clip(0.5 * (1.0 + cos_l), 0.0, 1.0)       # (r.h)^2, h = normalize(r + l)
        d = a2 / (np.pi * ((a2 - 1.0) * cos_h2 + 1.0) ** 2)
        weight = d * np.maximum(cos_l, 0.0) * omega
        out[start:start + 64] = (weight @ radiance) / weight.sum(axis=1, keepdims=True)
    return out


def brute_dfg(n_dot_v: float, roughness: float, steps: int = 1024, turns: int = 256
              ) -> tuple[float, float]:
    """(A, B) = int D V (1 - Fc) n.l dl, int D V Fc n.l dl (Smith height-correlated V,
    Fc = (1 - v.h)^5), by a midpoint rule in the GGX distribution of half vectors:
    pdf(h) = D(h) n.h, dl = 4 v.h dh."""
    alpha = roughness ** 2
    a2 = alpha ** 2
    xi = (np.arange(steps) + 0.5) / steps
    phi = 2.0 * np.pi * (np.arange(turns) + 0.5) / turns
    cos_h = np.sqrt((1.0 - xi) / (1.0 + (a2 - 1.0) * xi))[:, None]
    sin_h = np.sqrt(1.0 - cos_h ** 2)
    hx, hy, hz = sin_h * np.cos(phi), sin_h * np.sin(phi), np.broadcast_to(cos_h, (steps, turns))
    v = np.array([math.sqrt(1.0 - n_dot_v ** 2), 0.0, n_dot_v])
    v_h = v[0] * hx + v[1] * hy + v[2] * hz
    n_l = 2.0 * v_h * hz - v[2]
    ok = (n_l > 0.0) & (v_h > 0.0)
    n_l = np.where(ok, n_l, 0.0)
    vis = 0.5 / (n_l * math.sqrt(n_dot_v ** 2 * (1.0 - a2) + a2)
                 + n_dot_v * np.sqrt(n_l ** 2 * (1.0 - a2) + a2))
    common = np.where(ok, vis * n_l * 4.0 * v_h / hz, 0.0)
    fc = (1.0 - np.clip(v_h, 0.0, 1.0)) ** 5
    return float(np.mean(common * (1.0 - fc))), float(np.mean(common * fc))


def sphere_normals(rings: int = 24, turns: int = 24, max_polar: float = 80.0) -> np.ndarray:
    """A grid of a sphere's normals seen from +z: polar angle about +z, azimuth."""
    polar = np.radians(np.linspace(2.0, max_polar, rings))
    azimuth = np.linspace(0.0, 2.0 * np.pi, turns, endpoint=False)
    p, a = np.meshgrid(polar, azimuth, indexing="ij")
    return np.stack([np.sin(p) * np.cos(a), np.sin(p) * np.sin(a), np.cos(p)], -1).reshape(-1, 3)


def all_normals(count: int = 1500) -> np.ndarray:
    """Near-uniform unit vectors over the whole sphere (a Fibonacci spiral)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = np.pi * (1.0 + 5 ** 0.5) * k
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], -1)


# -- maps and lightings, shared ----------------------------------------------------------

@pytest.fixture(scope="module")
def sky() -> envmap.EnvironmentMap:
    return envmap.read(SKY)


@pytest.fixture(scope="module")
def small_sky(sky) -> envmap.EnvironmentMap:
    return envmap.convert(sky, "latlong", size=64)


@pytest.fixture(scope="module")
def linear_map() -> envmap.EnvironmentMap:
    dirs, _ = envmap.texel_directions("latlong", 64)
    pixels = LINEAR_A + dirs.astype(np.float64) @ LINEAR_B.T
    return envmap.EnvironmentMap(pixels.astype(np.float32), "latlong")


@pytest.fixture(scope="module")
def furnace() -> Lighting:
    """A map of radiance 1 everywhere, with a whole chain and the irradiance."""
    env = envmap.EnvironmentMap(np.ones((32, 64, 3), np.float32), "latlong")
    return Lighting.prepare(env, [0.3], textured_roughness=True, needs_irradiance=True)


# -- 1. the diffuse sphere ----------------------------------------------------------------

def test_linear_reference_is_exact(linear_map):
    """The brute-force sum reproduces the closed form on the linear map (checks the reference)."""
    normals = all_normals(200)
    exact = LINEAR_A + (2.0 / 3.0) * normals @ LINEAR_B.T
    assert np.max(np.abs(brute_irradiance(linear_map, normals) - exact)) < 2e-3


@pytest.mark.parametrize("scene", ["sky", "linear"])
def test_diffuse_sphere_against_exact_irradiance(scene, small_sky, linear_map):
    env = small_sky if scene == "sky" else linear_map
    normals = all_normals()
    if scene == "sky":
        exact = brute_irradiance(env, normals)
    else:
        exact = LINEAR_A + (2.0 / 3.0) * normals @ LINEAR_B.T
    white = Material("diffuse", base_colour=1.0)
    lighting = prepare_lighting(env, [white])
    assert lighting.irradiance_cube is not None and lighting.cube_count == 1
    count = normals.shape[0]
    out = shade(white, lighting, normals, normals, np.ones((count, 3)), np.ones(count),
                np.zeros(count))
    assert out.dtype == np.float32 and out.shape == (count, 3)
    score = psnr(out, exact)
    print(f"diffuse sphere, {scene}: {score:.1f} dB")
    assert score >= DIFFUSE_DB


def test_diffuse_takes_base_colour(small_sky):
    colour = np.array([0.2, 0.5, 0.9])
    material = Material("diffuse", base_colour=colour)
    lighting = prepare_lighting(small_sky, [material])
    normals = all_normals(300)
    count = normals.shape[0]
    out = shade(material, lighting, normals, normals, np.tile(colour, (count, 1)),
                np.ones(count), np.zeros(count))
    assert np.allclose(out, lighting.irradiance(normals) * colour.astype(np.float32), rtol=1e-6)


# -- 2. the metal sphere -------------------------------------------------------------------

@pytest.fixture(scope="module")
def metal_scene(sky):
    env = envmap.convert(sky, "latlong", size=256)
    material = Material("metal", base_colour=(0.95, 0.64, 0.54), roughness=0.3)
    return env, material, prepare_lighting(env, [material])


def test_metal_sphere_against_exact_split_sum(metal_scene):
    env, material, lighting = metal_scene
    assert lighting.roughness_levels == (0.0, 0.3) and lighting.irradiance_cube is None
    normals = sphere_normals()
    view = np.array([0.0, 0.0, 1.0])
    n_dot_v = normals[:, 2]
    reflected = 2.0 * n_dot_v[:, None] * normals - view
    prefiltered = brute_prefiltered(env, reflected, 0.3)
    terms = {value: brute_dfg(value, 0.3) for value in np.unique(n_dot_v)}
    scale = np.array([terms[value][0] for value in n_dot_v])[:, None]
    bias = np.array([terms[value][1] for value in n_dot_v])[:, None]
    f0 = np.array(material.base_colour)
    exact = prefiltered * (f0 * scale + bias)
    count = normals.shape[0]
    out = shade(material, lighting, normals, np.tile(view, (count, 1)),
                np.tile(f0, (count, 1)), np.full(count, 0.3), np.ones(count))
    score = psnr(out, exact)
    relative = np.sqrt(np.mean(((out - exact) / exact) ** 2))
    print(f"metal sphere, roughness 0.3: {score:.1f} dB, {100 * relative:.2f} % relative RMS")
    assert score >= METAL_DB


def test_dfg_lookup_against_brute_force(metal_scene):
    """The bilinear DFG lookup at a few points off the table's grid, against the midpoint rule."""
    _, _, lighting = metal_scene
    points = [(0.9, 0.3), (0.5, 0.3), (0.23, 0.61), (0.97, 0.05)]
    got = lighting.dfg(np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    want = np.array([brute_dfg(nv, rho) for nv, rho in points])
    assert np.max(np.abs(got - want)) < 3e-3


# -- 3. limits -----------------------------------------------------------------------------

def test_smooth_metal_is_the_tinted_mirror(small_sky):
    colour = np.array([0.9, 0.6, 0.3])
    metal = Material("metal", base_colour=colour, roughness=0.0)
    mirror = Material("mirror", base_colour=colour)
    lighting = prepare_lighting(small_sky, [metal, mirror])
    assert lighting.cube_count == 0                   # roughness 0 is the map itself
    normals = all_normals(400)
    count = normals.shape[0]
    along = envmap.sample(small_sky, normals)[:, :3].astype(np.float64) * colour
    smooth = shade(metal, lighting, normals, normals, np.tile(colour, (count, 1)),
                   np.zeros(count), np.ones(count))
    tinted = shade(mirror, lighting, normals, normals)
    assert np.allclose(tinted, along, rtol=1e-5, atol=1e-7)
    assert np.max(np.abs(smooth - along) / np.maximum(along, 1e-6)) < 1e-3


def test_mirror_reflects_and_f0_adds_fresnel(small_sky):
    lighting = prepare_lighting(small_sky, [Material("mirror")])
    normals = all_normals(200)
    view = np.tile([0.0, 0.0, 1.0], (200, 1))
    n_dot_v = normals[:, 2]
    r = 2.0 * n_dot_v[:, None] * normals - view
    along = envmap.sample(small_sky, r)[:, :3].astype(np.float64)
    assert np.allclose(shade(Material("mirror"), lighting, normals, view), along, rtol=1e-5)
    fresnel = 0.04 + 0.96 * (1.0 - np.maximum(n_dot_v, 1e-4)) ** 5
    got = shade(Material("mirror", f0=0.04), lighting, normals, view)
    assert np.allclose(got, along * fresnel[:, None], rtol=1e-4, atol=1e-7)


def test_white_furnace(furnace):
    normals = all_normals(500)
    count = normals.shape[0]
    views = np.roll(normals, 7, axis=0)
    views = np.where((np.einsum("ij,ij->i", normals, views) > 0.05)[:, None], views, normals)
    ones, zeros = np.ones((count, 3)), np.zeros(count)
    diffuse = shade(Material("diffuse", base_colour=1.0), furnace, normals, views, ones,
                    np.ones(count), zeros)
    assert np.max(np.abs(diffuse - 1.0)) < 2e-3
    previous = np.full((count, 3), np.inf)
    frontal = np.einsum("ij,ij->i", normals, views) >= 0.5
    for rho in (0.0, 0.3, 0.7, 1.0):
        metal = shade(Material("metal", base_colour=1.0, roughness=0.3), furnace, normals,
                      views, ones, np.full(count, rho), np.ones(count))
        # F0 = 1 gives A + B: 1 for a smooth metal; single scattering loses energy as the
        # roughness grows (about half of it at roughness 1: no multiple scattering); not
        # monotonically at grazing n.v, where Smith's correlated masking is not monotone in alpha
        print(f"furnace, metal F0 = 1, roughness {rho}: {metal.min():.4f}-{metal.max():.4f}")
        assert np.all(metal <= 1.0 + 1e-3)
        assert np.all((metal <= previous + 1e-3)[frontal])
        if rho == 0.0:
            assert np.all(metal >= 0.999)
        previous = metal
        plastic = shade(Material("plastic", base_colour=1.0, roughness=0.3), furnace, normals,
                        views, ones, np.full(count, rho), zeros)
        assert np.all(plastic <= 1.0 + 2e-3) and np.all(plastic >= 0.9)


def test_grazing_and_back_facing_normals_stay_finite(furnace, small_sky):
    view = np.array([0.0, 0.0, 1.0])
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -1e-7], [0.0, 0.6, -0.8],
                        [0.0, 0.0, -1.0], [0.0, 1.0, 1e-7]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    count = normals.shape[0]
    views = np.tile(view, (count, 1))
    for lighting in (furnace, prepare_lighting(small_sky, [Material("plastic", roughness=0.5),
                                                           Material("metal", roughness=0.5)])):
        for kind in MATERIALS:
            material = Material(kind, roughness=0.0 if kind == "mirror" else 0.5)
            out = shade(material, lighting, normals, views)
            assert np.all(np.isfinite(out)) and np.all(out >= 0.0), kind


def test_no_samples_give_no_colours(furnace):
    for kind in MATERIALS:
        out = shade(Material(kind), furnace, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                    np.zeros(0), np.zeros(0))
        assert out.shape == (0, 3) and out.dtype == np.float32


def test_prepare_makes_only_the_levels_asked_for(monkeypatch):
    made: list[tuple[int, list[float]]] = []
    real = envmap.ibl.specular

    def counting(env, size=256, levels=None, roughness=None, **options):
        made.append((size, list(roughness)))
        return real(env, size, levels, roughness, **options)

    monkeypatch.setattr(envmap.ibl, "specular", counting)
    rng = np.random.default_rng(3)
    env = envmap.EnvironmentMap(rng.random((64, 128, 3)).astype(np.float32), "latlong")
    lighting = Lighting.prepare(env, [0.6, 0.3, 0.3, 0.0], needs_irradiance=False)
    assert sorted(r for _, rs in made for r in rs) == [0.3, 0.6]
    assert all(len(rs) == 1 for _, rs in made)
    assert lighting.roughness_levels == (0.0, 0.3, 0.6)
    assert lighting.cube_count == 2 and lighting.irradiance_cube is None
    faces = {level.roughness: level.face for level in lighting.levels}
    assert faces[0.6] <= faces[0.3]                    # rougher: fewer texels
    with pytest.raises(RenderError, match="irradiance"):
        lighting.irradiance(np.array([[0.0, 1.0, 0.0]]))
    # the same map and set again: the cached one, nothing made
    assert Lighting.prepare(env, (0.3, 0.6), needs_irradiance=False) is lighting
    assert len(made) == 2
    # another set: only its own levels
    other = Lighting.prepare(env, [0.3], needs_irradiance=True)
    assert other is not lighting and other.cube_count == 2 and len(made) == 3
    # textured roughness: a whole chain by the default mapping
    chain = Lighting.prepare(env, [], textured_roughness=True, needs_irradiance=False)
    wanted = envmap.ibl.level_roughness("filament", 6, 256)
    assert np.allclose(chain.roughness_levels, wanted)
    assert chain.cube_count == len(wanted) - 1


def test_the_cache_forgets_a_map_nobody_holds():
    import gc

    from envmap.lookdev import lighting as module

    env = envmap.EnvironmentMap(np.ones((16, 32, 3), np.float32), "latlong")
    lighting = Lighting.prepare(env, [0.5])
    assert env in module._CACHE
    del env
    gc.collect()
    assert len([key for key in module._CACHE if key.pixels is lighting.levels[0].cube.pixels]) == 0
    assert np.allclose(lighting.prefiltered(np.array([[0.0, 1.0, 0.0]]), 0.0), 1.0)


def test_prefiltered_interpolates_between_levels(metal_scene):
    _, _, lighting = metal_scene
    dirs = all_normals(300)
    level = lighting.prefiltered(dirs, np.full(300, 0.3))
    itself = lighting.prefiltered(dirs, 0.0)
    halfway = lighting.prefiltered(dirs, np.full(300, 0.15))
    assert np.allclose(halfway, 0.5 * (level + itself), rtol=1e-5, atol=1e-6)
    mixed = lighting.prefiltered(dirs, np.where(np.arange(300) % 2 == 0, 0.3, 0.0))
    assert np.allclose(mixed[::2], level[::2]) and np.allclose(mixed[1::2], itself[1::2])
    assert np.allclose(lighting.prefiltered(dirs, np.full(300, 0.9)), level)   # past the last
    # per-sample roughness (grouped by level) agrees with one roughness at a time
    values = np.random.default_rng(4).choice([0.0, 0.05, 0.15, 0.3, 0.9], 300)
    together = lighting.prefiltered(dirs, values)
    for value in np.unique(values):
        rows = values == value
        assert np.allclose(together[rows], lighting.prefiltered(dirs[rows], value), rtol=1e-5,
                           atol=1e-6)


# -- materials ------------------------------------------------------------------------------

def test_material_table_and_defaults():
    assert tuple(MATERIALS) == ("mirror", "metal", "plastic", "diffuse")
    assert Material("metal").metalness == 1.0 and Material("plastic").metalness == 0.0
    assert Material("plastic").f0 == 0.04 and Material("mirror").f0 is None
    assert Material("metal").base_colour == (0.8, 0.8, 0.8)
    assert not Material("metal").needs_irradiance and Material("plastic").needs_irradiance
    assert Material("metal", metalness=0.5).needs_irradiance
    assert hash(Material("metal", textures={"base": "a.png"})) == hash(
        Material("metal", textures={"base": "a.png"}))


@pytest.mark.parametrize("kind, options, message", [
    ("wood", {}, "unknown material 'wood'"),
    ("metal", {"roughness": 1.5}, "roughness must be in"),
    ("metal", {"roughness": "x"}, "roughness must be a number"),
    ("mirror", {"roughness": 0.2}, "roughness must be 0"),
    ("plastic", {"base_colour": (1, 2)}, "base_colour must be 3 numbers"),
    ("plastic", {"base_colour": (0.5, 0.5, 1.5)}, "base_colour must be in"),
    ("diffuse", {"metalness": 0.5}, "has no metalness"),
    ("diffuse", {"f0": 0.5}, "has no f0"),
    ("metal", {"textures": {"gloss": "g.png"}}, "unknown texture slot 'gloss'"),
    ("diffuse", {"textures": {"roughness": "r.png"}}, "roughness texture needs"),
    ("metal", {"texture_matrix": [1, 0, 0]}, "metal material: texture matrix: expected"),
    ("metal", {"texture_matrix": "spin=3"}, "texture matrix: expected"),
    ("metal", {"wrap": "tile"}, "unknown wrap 'tile'"),
])
def test_bad_materials_are_refused_in_one_line(kind, options, message):
    with pytest.raises(RenderError, match=message) as caught:
        Material(kind, **options)
    assert "\n" not in str(caught.value)


def test_parse_reads_command_line_and_toml_values():
    material = Material.parse("metal", **{"base-colour": "0.9, 0.6,0.3", "roughness": "0.25",
                                          "textures": ["base=wood.png", "normal = n.png"],
                                          "texture-matrix": " ".join(["2", "0", "0", "0.5"] * 4),
                                          "wrap": "mirror"})
    assert material.base_colour == (0.9, 0.6, 0.3) and material.roughness == 0.25
    assert dict(material.textures) == {"base": "wood.png", "normal": "n.png"}
    assert material.texture_matrix is not None and material.texture_matrix[3] == (2, 0, 0, 0.5)
    toml = Material.parse("plastic", base_colour=[0.1, 0.2, 0.3], metalness=0.0,
                          textures={"roughness": "r.png"}, f0=0.05)
    assert toml.textured_roughness and toml.f0 == 0.05
    assert Material.parse("plastic", base_colour=0.5).base_colour == (0.5, 0.5, 0.5)
    scaled = Material.parse("plastic", texture_matrix="scale=2,3")
    assert scaled.texture_matrix is not None and scaled.texture_matrix[1][1] == 3.0
    with pytest.raises(RenderError, match="unknown option 'colour'"):
        Material.parse("metal", colour="1,1,1")
    with pytest.raises(RenderError, match="SLOT=PATH"):
        Material.parse("metal", textures=["wood.png"])


# -- 4. a property ----------------------------------------------------------------------------

@settings(max_examples=15, deadline=None)
@given(kind=st.sampled_from(["metal", "plastic"]), colour=st.tuples(unit_interval, unit_interval,
                                                                   unit_interval),
       roughness=unit_interval, metalness=unit_interval, normal=unit_directions(),
       view=unit_directions())
def test_furnace_never_makes_energy(furnace, kind, colour, roughness, metalness, normal, view):
    """In a map of 1, no material with a base colour in [0, 1] reflects more than 1."""
    material = Material(kind, base_colour=colour, roughness=roughness)
    out = shade(material, furnace, normal[None], view[None], np.array([colour]),
                np.array([roughness]), np.array([metalness]))
    assert np.all(np.isfinite(out)) and np.all(out >= 0.0) and np.all(out <= 1.0 + 2e-3)


def test_a_roughness_texture_is_read_as_it_is_unless_a_roughness_is_given():
    from envmap.lookdev.materials import Material

    assert Material.parse("metal", textures={"roughness": "r.png"}).roughness == 1.0
    assert Material.parse("metal", textures={"roughness": "r.png"}, roughness=0.4).roughness == 0.4
    assert Material.parse("metal").roughness == 0.3

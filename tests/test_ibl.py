"""envmap.ibl against ground truth written here: analytic maps, dense integrals, brute force."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import envmap
import envmap.ibl as ibl
from envmap.errors import ArgumentError
from envmap.ibl import _reference as reference
from envmap.ibl._source import cube_directions
from envmap.ibl.exact import exact_sums

specular_module = sys.modules["envmap.ibl.specular"]


def linear_map(width: int, a=(0.3, -0.5, 0.2), layout: str = "latlong") -> envmap.EnvironmentMap:
    """L(d) = 1 + a.d (its irradiance and GGX blur are known in closed form)."""
    dirs, _ = envmap.texel_directions(layout, width)
    values = 1.0 + dirs @ np.asarray(a)
    return envmap.EnvironmentMap.from_array(values[..., None].astype(np.float32), layout)


def sunny_map(width: int, sun: float = 1e4) -> envmap.EnvironmentMap:
    """A smooth sky (1 + 0.5 y + 0.2 x) with a 2 x 2-texel sun of ``sun`` at 35 degrees up."""
    dirs, _ = envmap.texel_directions("latlong", width)
    values = 1.0 + 0.5 * dirs[..., 1] + 0.2 * dirs[..., 0]
    rgb = np.stack([values, 0.8 * values, 0.6 * values], axis=-1)
    row = int(width // 2 * (0.5 - 35 / 180))
    col = width // 3
    rgb[row:row + 2, col:col + 2] = sun
    return envmap.EnvironmentMap.from_array(rgb.astype(np.float32), "latlong")


def rel_errors(got: np.ndarray, want: np.ndarray) -> tuple[float, float]:
    rel = np.abs(got - want) / np.abs(want)
    return float(np.sqrt(np.mean(rel ** 2))), float(np.max(rel))


def ggx_mean_cosine(roughness: float, points: int = 200_000) -> float:
    """E[r.l] under the normalised lobe D(h) max(0, r.l), by a midpoint rule in t = (r.h)^2."""
    a2 = roughness ** 4
    t = 0.5 + (np.arange(points) + 0.5) / points * 0.5
    c = 2 * t - 1
    d = a2 / (np.pi * ((a2 - 1) * t + 1) ** 2)
    return float(np.sum(d * c * c) / np.sum(d * c))


# --- roughness mappings --------------------------------------------------------


def test_mappings_invert_each_engines_rule():
    count, size = 6, 256
    filament = ibl.level_roughness("filament", count, size)
    for level, rho in enumerate(filament):
        assert rho * (2 - rho) == pytest.approx(level / (count - 1), abs=1e-12)
    assert ibl.level_roughness("linear", 5, size) == pytest.approx([0, 0.25, 0.5, 0.75, 1])
    for level, rho in enumerate(ibl.level_roughness("unity", count, size)):
        assert rho * (1.7 - 0.7 * rho) == pytest.approx(level / (count - 1), abs=1e-12)
    for level, rho in enumerate(ibl.level_roughness("unreal", 9, size)):
        if rho < 1:
            from_1x1 = 1 - 1.2 * math.log2(rho)
            assert math.log2(size) - level == pytest.approx(from_1x1)
    babylon = ibl.level_roughness("babylon", count, size)
    assert babylon[0] == 0
    for level, rho in enumerate(babylon[1:], start=1):
        assert rho ** 2 == pytest.approx(min(1.0, 2 ** (level / 0.8) / size))


def test_every_preset_has_a_mapping_and_unknown_names_are_refused():
    assert set(ibl.PRESET_MAPPINGS) == set(envmap.PRESETS)
    assert set(ibl.PRESET_MAPPINGS.values()) <= set(ibl.MAPPINGS)
    assert ibl.mapping_for_preset("gltf") == "linear"
    assert ibl.mapping_for_preset("unity") == "unity"
    with pytest.raises(ArgumentError, match="filament"):
        ibl.get_mapping("phong")


# --- DFG -----------------------------------------------------------------------


def dense_dfg(cos_v: float, roughness: float, nodes: int = 300) -> tuple[float, float]:
    """Scale and bias by Gauss-Legendre over the half vector, tan(theta_h) = alpha tan(s).

    Written apart from envmap.ibl.dfg: a deterministic product rule in (s, phi)
    with the change of variables that resolves small roughness.
    """
    alpha = roughness ** 2
    a2 = alpha * alpha
    x, w = np.polynomial.legendre.leggauss(nodes)
    s = (x + 1) * np.pi / 4                                      # [0, pi/2)
    ws = w * np.pi / 4
    phi = (x + 1) * np.pi
    wp = w * np.pi
    theta = np.arctan(alpha * np.tan(s))
    dtheta = alpha / np.cos(s) ** 2 / (1 + (alpha * np.tan(s)) ** 2)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    weight = np.outer(ws * dtheta, wp)
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    v = np.array([math.sqrt(1 - cos_v ** 2), 0.0, cos_v])
    vh = h @ v
    l_vec = 2 * vh[..., None] * h - v
    nl = l_vec[..., 2]
    nh = h[..., 2]
    ok = (nl > 0) & (vh > 0)
    nlc = np.where(ok, nl, 1.0)
    d = a2 / (np.pi * ((a2 - 1) * nh ** 2 + 1) ** 2)
    g = 0.5 / (nlc * np.sqrt(cos_v ** 2 * (1 - a2) + a2) + cos_v * np.sqrt(nlc ** 2 * (1 - a2) + a2))
    # dl = 4 (v.h) dh, dh = sin(theta) dtheta dphi
    integrand = np.where(ok, d * g * nlc * 4 * vh * np.sin(th), 0.0) * weight
    fc = (1 - np.clip(vh, 0, 1)) ** 5
    return float(np.sum(integrand * (1 - fc))), float(np.sum(integrand * fc))


def test_dfg_table_matches_a_dense_integral_within_1e3():
    size = 16
    table = ibl.dfg_table(size)
    assert table.shape == (size, size, 2) and table.dtype == np.float32
    for j in (0, 3, 8, 15):            # roughness (j + 0.5) / size
        for i in (0, 2, 7, 15):        # n.v (i + 0.5) / size
            scale, bias = dense_dfg((i + 0.5) / size, (j + 0.5) / size)
            assert table[j, i, 0] == pytest.approx(scale, abs=1e-3)
            assert table[j, i, 1] == pytest.approx(bias, abs=1e-3)


def test_dfg_multiscatter_holds_bias_and_the_sum():
    single = ibl.dfg_table(8)
    multi = ibl.dfg_table(8, multiscatter=True)
    np.testing.assert_allclose(multi[..., 0], single[..., 1], atol=1e-6)
    np.testing.assert_allclose(multi[..., 1], single.sum(-1), atol=1e-6)


def test_dfg_kernel_matches_its_numpy_reference():
    from envmap.ibl.dfg import disk_points
    from envmap.kernels.ibl import dfg_integrate

    cos_v = np.array([0.05, 0.5, 0.95])
    alpha = np.array([0.01, 0.2, 1.0])
    points = disk_points(64)
    for multiscatter in (False, True):
        out = np.zeros((3, 3, 2))
        dfg_integrate(cos_v, alpha, points, multiscatter, out)
        np.testing.assert_allclose(out, reference.dfg_reference(cos_v, alpha, points,
                                                                multiscatter), rtol=1e-10)


# --- spherical harmonics -------------------------------------------------------


@pytest.mark.parametrize("layout, size", [("latlong", 512), ("faces", 128), ("mirrorball", 512)])
def test_sh_projection_of_an_sh_function_is_exact_to_1e4(layout, size):
    rng = np.random.default_rng(3)
    truth = rng.normal(size=16)
    truth[0] = 2.0
    dirs, _ = envmap.texel_directions(layout, size)
    values = ibl.sh_basis(3, dirs) @ truth
    env = envmap.EnvironmentMap.from_array(values[..., None].astype(np.float32), layout)
    got = ibl.sh_coefficients(env, 3)[:, 0]
    tolerance = 1e-4 if layout != "mirrorball" else 2e-3   # the ball's rim texels are partial
    assert np.max(np.abs(got - truth)) < tolerance * np.max(np.abs(truth))


def test_sh_basis_is_the_condon_shortley_real_basis():
    d = np.array([[0.48, 0.6, 0.64]])
    x, y, z = d[0]
    basis = ibl.sh_basis(2, d)[0]
    c1 = math.sqrt(3 / (4 * math.pi))
    c2 = 0.5 * math.sqrt(15 / math.pi)
    expected = [0.5 / math.sqrt(math.pi), -c1 * y, c1 * z, -c1 * x, c2 * x * y, -c2 * y * z,
                0.25 * math.sqrt(5 / math.pi) * (3 * z * z - 1), -c2 * x * z,
                0.5 * c2 * (x * x - y * y)]
    np.testing.assert_allclose(basis, expected, rtol=1e-12)


def test_sh_irradiance_of_an_order_two_map_equals_the_brute_force_sum():
    rng = np.random.default_rng(5)
    truth = rng.normal(size=9) * 0.3
    truth[0] = 3.0
    dirs, _ = envmap.texel_directions("latlong", 128)
    values = ibl.sh_basis(2, dirs) @ truth
    env = envmap.EnvironmentMap.from_array(values[..., None].astype(np.float32), "latlong")
    normals = cube_directions(4, "openexr")
    brute = exact_sums(normals, env, "cosine")[:, 0]
    np.testing.assert_allclose(ibl.sh_irradiance(truth, normals), brute, rtol=2e-4)


def test_sh_irradiance_of_constant_and_linear_maps():
    np.testing.assert_allclose(ibl.sh_irradiance(np.eye(9)[0] * math.sqrt(4 * math.pi),
                                                 np.array([[0, 1.0, 0]])), [1.0])
    env = linear_map(256)
    normals = cube_directions(3, "openexr")
    want = 1 + (2 / 3) * normals @ np.array([0.3, -0.5, 0.2])
    got = ibl.sh_irradiance(ibl.sh_coefficients(env), normals)[:, 0]
    np.testing.assert_allclose(got, want, rtol=1e-4)


def three_basis(d: np.ndarray) -> np.ndarray:
    """three.js SphericalHarmonics3's basis (no Condon-Shortley phase), written out."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([0.282095 + 0 * x, 0.488603 * y, 0.488603 * z, 0.488603 * x,
                     1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                     1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=-1)


def test_sh_conventions_reconstruct_the_same_functions():
    rng = np.random.default_rng(8)
    coeffs = rng.normal(size=(9, 3))
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    radiance = ibl.sh_basis(2, d) @ coeffs
    three = ibl.export_sh(coeffs, "threejs")
    np.testing.assert_allclose(three_basis(d) @ three, radiance, rtol=1e-5, atol=1e-5)
    irradiance = ibl.sh_irradiance(coeffs, d)
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    polys = np.stack([1 + 0 * x, y, z, x, y * x, y * z, 3 * z * z - 1, z * x, x * x - y * y], -1)
    np.testing.assert_allclose(polys @ ibl.export_sh(coeffs, "filament-shader"), irradiance,
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(three_basis(d) @ ibl.export_sh(coeffs, "gltf") / np.pi,
                               irradiance, rtol=1e-5, atol=1e-5)
    with pytest.raises(ArgumentError):
        ibl.export_sh(coeffs, "unity")


# --- irradiance ----------------------------------------------------------------


def test_exact_irradiance_of_a_linear_map_is_analytic():
    env = linear_map(256)
    cube = ibl.irradiance(env, 4, quality="exact")
    normals = cube_directions(4, "openexr").reshape(6, 4, 4, 3)
    want = 1 + (2 / 3) * normals @ np.array([0.3, -0.5, 0.2])
    np.testing.assert_allclose(cube.pixels[..., 0], want, rtol=1e-4)


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
def test_irradiance_is_within_half_a_percent_of_exact_with_a_1e4_sun(quality):
    env = sunny_map(256)
    exact = ibl.irradiance(env, 8, quality="exact").pixels
    got = ibl.irradiance(env, 8, quality=quality).pixels
    rms, worst = rel_errors(got.astype(np.float64), exact)
    assert rms < 0.005
    assert worst < 0.01


def test_irradiance_of_a_white_map_is_one_and_kernel_matches_reference():
    env = envmap.EnvironmentMap.from_array(np.ones((64, 128, 3), np.float32), "latlong")
    np.testing.assert_allclose(ibl.irradiance(env, 4).pixels, 1.0, rtol=1e-4)
    from envmap.ibl._source import texels
    from envmap.kernels.ibl import COSINE_LOBE, GGX_LOBE, lobe_sums

    src_dirs, values, omega = texels(sunny_map(32))
    out_dirs = cube_directions(2, "gl")
    for code, ggx in ((COSINE_LOBE, False), (GGX_LOBE, True)):
        out = np.zeros((out_dirs.shape[0], 3))
        lobe_sums(out_dirs, src_dirs, values, omega, 0.3, code, out)
        np.testing.assert_allclose(
            out, reference.lobe_sums_reference(out_dirs, src_dirs, values, omega, 0.3, ggx),
            rtol=1e-10)


# --- specular ------------------------------------------------------------------


def test_exact_specular_of_a_linear_map_is_analytic():
    env = linear_map(256)
    a = np.array([0.3, -0.5, 0.2])
    for rho in (0.3, 0.7, 1.0):
        r = cube_directions(2, "openexr")
        got = exact_sums(r, env, "ggx", rho)[:, 0]
        np.testing.assert_allclose(got, 1 + ggx_mean_cosine(rho) * (r @ a), rtol=2e-4)


def test_lobe_integral_closed_form():
    for rho in (0.05, 0.3, 0.7, 0.99, 1.0):
        a2 = rho ** 4
        # trapezoid in log(1 - t), which resolves the peak at t = 1 (width a^2)
        x = np.geomspace(1e-14, 0.5, 200_001)
        t = 1 - x
        f = (2 * t - 1) / ((a2 - 1) * t + 1) ** 2 * x                # d t = -x d log x
        numeric = 4 * a2 * np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(np.log(x)))
        assert specular_module.lobe_integral(rho) == pytest.approx(numeric, rel=1e-6)


def test_sampled_levels_are_seamless_and_have_no_special_directions():
    """A linear map blurs to a linear map: every texel, at cube edges and at +-Y too.

    A seam or a singular direction would stand out by per cents against the
    sampling's spread (0.3 % at most, 0.05 % RMS here).
    """
    a = np.array([0.3, -0.5, 0.2])
    env = linear_map(512, a)
    chain = ibl.specular(env, 32, levels=4, quality="balanced")
    for level in chain[1:]:
        rho = level.metadata["envmap:roughness"]
        r = cube_directions(level.pixels.shape[1], "openexr")
        want = 1 + ggx_mean_cosine(rho) * (r @ a)
        error = np.abs(level.pixels.reshape(-1) / want - 1)
        assert np.max(error) < 5e-3, rho
        assert np.sqrt(np.mean(error ** 2)) < 1e-3, rho
        poles = np.argsort(-np.abs(r[:, 1]))[:8]                   # nearest +-Y
        assert np.max(error[poles]) < 3 * np.sqrt(np.mean(error ** 2)) + 1e-3


@pytest.mark.parametrize("rho", [0.05, 0.106, 0.225, 0.6, 1.0])
def test_ggx_samples_integrate_the_lobe_and_tile_the_hemisphere(rho):
    """The weighted samples are a quadrature of the normalised lobe: its mean r.l against a
    dense midpoint rule written here; their footprints (share / pdf) add up to the
    hemisphere's 2 pi (a sample set whose footprints overlapped or left gaps would not)."""
    table = specular_module.ggx_samples(rho, 256, 0.0)
    cos_l, weight = table[:, 2], table[:, 3]
    assert np.all(cos_l > 0) and np.all(weight > 0)
    np.testing.assert_allclose(np.linalg.norm(table[:, :3], axis=1), 1.0, rtol=1e-12)
    mean = float(np.sum(weight * cos_l) / np.sum(weight))
    assert mean == pytest.approx(ggx_mean_cosine(rho), rel=2e-3)
    footprints = 4.0 ** table[:, 4]                        # share / pdf, in steradians
    assert np.sum(footprints) == pytest.approx(2 * np.pi, rel=0.05)


def test_gather_kernel_at_level_zero_matches_the_seamless_sampler():
    env = sunny_map(128, sun=20.0)
    split = specular_module.prepared_split(env, "balanced")
    table = specular_module.ggx_samples(0.3, 64, -50.0)     # every sample at level 0
    dirs = cube_directions(4, "openexr")
    from envmap.kernels.ibl import prefilter_gather

    pyramid = split.pyramid
    tables = split.cube.projection.tables(split.cube.image.shape[:2])
    out = np.zeros((dirs.shape[0], 3))
    prefilter_gather(pyramid.levels, pyramid.offsets, pyramid.sizes, tables.basis,
                     tables.axis_cell, dirs, table, True, out)
    want = reference.prefilter_level0_reference(split.cube, dirs, table, True)
    np.testing.assert_allclose(out, want, rtol=2e-3)


@pytest.mark.parametrize("channels", [1, 3, 5])
def test_gather_kernel_reads_each_sample_at_its_level_as_the_reference(channels):
    """Every lane count (1, 3, and 5 = one pass of 4 and one of 1), samples over every level."""
    rng = np.random.default_rng(7)
    dirs, _ = envmap.texel_directions("latlong", 128)
    base = 1.0 + 0.5 * dirs[..., 1:2] + 0.2 * dirs[..., 0:1]
    pixels = base * (1.0 + 0.3 * rng.random(dirs.shape[:2] + (channels,)))
    env = envmap.EnvironmentMap.from_array(pixels.astype(np.float32), "latlong")
    split = specular_module.prepared_split(env, "balanced")
    table = specular_module.ggx_samples(0.5, 64, 0.0)       # levels 2 .. 5 of a 32^2 cube
    out_dirs = cube_directions(4, "openexr")
    from envmap.kernels.ibl import prefilter_gather

    pyramid = split.pyramid
    tables = split.cube.projection.tables(split.cube.image.shape[:2])
    out = np.zeros((out_dirs.shape[0], channels))
    prefilter_gather(pyramid.levels, pyramid.offsets, pyramid.sizes, tables.basis,
                     tables.axis_cell, out_dirs, table, True, out)
    want = reference.prefilter_reference(pyramid, tables.basis, tables.axis_cell, out_dirs,
                                         table, True)
    np.testing.assert_allclose(out, want, rtol=1e-5)


@pytest.mark.parametrize("channels, normalise", [(1, True), (3, False), (5, True)])
def test_ggx_sums_kernel_matches_its_numpy_reference(channels, normalise):
    from envmap.kernels.ibl import GGX_LOBE, ggx_sums, lobe_sums

    rng = np.random.default_rng(3)
    out_dirs = rng.normal(size=(40, 3))
    out_dirs /= np.linalg.norm(out_dirs, axis=1, keepdims=True)
    src_dirs = rng.normal(size=(300, 3))
    src_dirs /= np.linalg.norm(src_dirs, axis=1, keepdims=True)
    values = rng.random((300, channels))
    omega = rng.random(300) * 0.04
    alpha = 0.2
    lanes = np.zeros((-(-channels // 4) * 4, 300))
    lanes[:channels] = values.T
    out = np.zeros((40, channels))
    ggx_sums(out_dirs, np.vstack([src_dirs.T, omega[None]]), lanes, alpha, normalise, out)
    want = reference.ggx_sums_reference(out_dirs, src_dirs, values, omega, alpha, normalise)
    np.testing.assert_allclose(out, want, rtol=1e-10)
    if normalise:                                   # the same lobe as the exact mode's kernel
        exact = np.zeros_like(out)
        lobe_sums(out_dirs, src_dirs, values, omega, alpha, GGX_LOBE, exact)
        np.testing.assert_allclose(out, exact, rtol=1e-10)


def test_face_chain_is_the_solid_angle_weighted_mean_of_the_texels_under_each():
    from envmap.projections.cube import cube_texel_solid_angles

    faces = np.random.default_rng(5).random((6, 16, 16, 2)).astype(np.float32)
    chain = specular_module.face_chain(faces)
    assert [level.shape[1] for level in chain] == [16, 8, 4, 2, 1]
    omega = cube_texel_solid_angles(16)
    for k, level in enumerate(chain):
        step = 1 << k
        w = omega.reshape(16 // step, step, 16 // step, step)
        v = faces.astype(np.float64).reshape(6, 16 // step, step, 16 // step, step, 2)
        want = (v * w[None, ..., None]).sum(axis=(2, 4)) / w.sum(axis=(1, 3))[None, ..., None]
        np.testing.assert_allclose(level, want, rtol=1e-6)


def test_full_levels_put_the_bright_remainder_back_where_it_was():
    """Each level of the full chain is the chain of the clamped cube with the remainder added
    into its level-0 texels (flux kept), built here the long way round."""
    from envmap.projections.cube import cube_texel_solid_angles

    env = sunny_map(256)
    split = specular_module.split_bright(env, "balanced")
    assert split.dirs.shape[0] > 0
    size = split.cube.size
    full = split.cube.pixels.astype(np.float64)
    face, row, col = split.texels
    np.add.at(full, (face, row, col),
              split.values * (split.omega / cube_texel_solid_angles(size)[row, col])[:, None])
    want = specular_module.face_chain(full.astype(np.float32))
    for k in range(len(want)):
        np.testing.assert_allclose(split.full_level(k), want[k], rtol=2e-5, atol=1e-6)
    source = env.flux()
    level = envmap.EnvironmentMap(split.full_level(2), "faces", "openexr")
    np.testing.assert_allclose(level.flux(), source, rtol=1e-4)


@pytest.fixture(scope="module")
def sunny():
    env = sunny_map(512)
    exact = ibl.specular(env, 32, levels=4, quality="exact")
    return env, exact


@pytest.mark.parametrize("quality, rms_bound", [("balanced", 0.01), ("best", 0.003)])
def test_specular_levels_against_the_exact_mode(sunny, quality, rms_bound):
    env, exact = sunny
    chain = ibl.specular(env, 32, levels=4, quality=quality)
    assert [lv.metadata["envmap:roughness"] for lv in chain] == pytest.approx(
        ibl.level_roughness("filament", 4, 32))
    for got, want in zip(chain[1:], exact[1:]):
        rms, worst = rel_errors(got.pixels.astype(np.float64), want.pixels.astype(np.float64))
        assert rms < rms_bound, (quality, got.metadata)
        assert worst < 20 * rms_bound, (quality, got.metadata)


def test_a_1e4_sun_makes_no_fireflies_and_moves_no_energy(sunny):
    """Sampled levels carry the exact mode's flux; no texel is far above its exact value."""
    env, exact = sunny
    chain = ibl.specular(env, 32, levels=4, quality="balanced")
    for got, want in zip(chain[1:], exact[1:]):
        np.testing.assert_allclose(got.flux(), want.flux(), rtol=5e-4)
        assert np.max(got.pixels / want.pixels) < 1.1


def test_every_level_keeps_the_flux_within_half_a_percent():
    """Level flux (LD x texel solid angle) against the source's, with a 1e4 sun.

    The GGX lobe with n = v = r is normalised, so the continuous blur keeps
    flux exactly; what is left is LD read at texel centres of faces coarser
    than the lobe (0.56 % at 16^2 faces and roughness 0.18, 0.01 % at 32^2).
    """
    env = sunny_map(512)
    source = env.flux()
    for level in ibl.specular(env, 64, levels=4, quality="balanced"):
        np.testing.assert_allclose(level.flux(), source, rtol=0.005)


def test_any_layout_gives_the_same_chain():
    env = sunny_map(256, sun=50.0)
    cross = env.convert("hcross", size=64, quality="best")
    a = ibl.specular(env, 16, levels=3, quality="best")
    b = ibl.specular(cross, 16, levels=3, quality="best", preset="openexr")
    for x, y in zip(a[1:], b[1:]):
        rms, _ = rel_errors(y.pixels.astype(np.float64), x.pixels.astype(np.float64))
        assert rms < 0.01


def test_given_roughness_and_presets_are_recorded():
    env = linear_map(64)
    chain = ibl.specular(env, 8, roughness=[0, 0.5, 1], preset="gl", quality="fast")
    assert [lv.pixels.shape[1] for lv in chain] == [8, 4, 2]
    assert [lv.metadata["envmap:roughness"] for lv in chain] == [0, 0.5, 1]
    assert {lv.metadata["envmap:roughness_mapping"] for lv in chain} == {"given"}
    assert [lv.metadata["envmap:ibl_method"] for lv in chain] == ["map", "summed 16x16",
                                                                  "summed 16x16"]
    assert {lv.preset for lv in chain} == {"gl"} and {lv.layout for lv in chain} == {"faces"}


def test_bad_arguments_are_refused():
    env = linear_map(64)
    with pytest.raises(ArgumentError, match="roughness"):
        ibl.specular(env, 8, roughness=[0, 1.5])
    with pytest.raises(ArgumentError, match="levels"):
        ibl.specular(env, 8, levels=9)
    with pytest.raises(ArgumentError, match="quality"):
        ibl.irradiance(env, 8, quality="perfect")
    with pytest.raises(ArgumentError, match="exact"):
        ibl.specular(linear_map(2048), 256, levels=2, quality="exact")

"""The analytic ground truth: its quadrature converges, keeps the flux, and its metrics behave."""

from __future__ import annotations

import math

import numpy as np
import pytest

import envmap
from envmap.testing import groundtruth as gt

# A size per projection at which the tests stay quick.
SMALL = {"latlong": 64, "faces": 16, "hcross": 16, "mirrorball": 32, "angular": 64}
# Larger sizes, for tests that evaluate only a few rows.
ROWS_SIZE = {"latlong": 256, "faces": 64, "mirrorball": 128, "angular": 256}


def _rows_through(direction, layout: str, size: int, half: int = 1) -> slice:
    """The rows of a layout image within `half` rows of a direction."""
    projection = envmap.get_projection(layout)
    shape = projection.image_shape(size)
    uv, _ = projection.to_uv(np.asarray(direction), shape)
    row = int(uv[1] * shape[0])
    return slice(max(0, row - half), min(shape[0], row + half + 1))


def _weights(layout: str, size: int) -> np.ndarray:
    """(H, W) solid angle x valid of the layout image ((6N, N) for ``faces``)."""
    omega = envmap.solid_angles(layout, size)
    _, valid = envmap.texel_directions(layout, size)
    return _image(omega * valid, size)


def _image(array: np.ndarray, size: int) -> np.ndarray:
    """A ``faces`` array (6, N, N, ...) as its (6N, N, ...) image; others unchanged."""
    if array.ndim >= 3 and array.shape[:3] == (6, size, size):
        return array.reshape((6 * size, size) + array.shape[3:])
    return array


# --- the environment ----------------------------------------------------------------


def test_the_parts_add_up_to_the_scene():
    dirs = np.random.default_rng(1).normal(size=(2000, 3))
    total = sum(gt.SCENE.only(part)(dirs) for part in gt.PARTS)
    np.testing.assert_allclose(gt.SCENE(dirs), total, rtol=1e-12)
    flux = sum(gt.analytic_flux(gt.SCENE.only(part)) for part in gt.PARTS)
    np.testing.assert_allclose(gt.analytic_flux(), flux, rtol=1e-12)


def test_only_refuses_unknown_parts():
    with pytest.raises(ValueError, match="unknown parts"):
        gt.SCENE.only("suns", "moons")


def test_the_scene_is_positive_hdr_and_ignores_the_length_of_directions():
    dirs = np.random.default_rng(2).normal(size=(200_000, 3))
    values = gt.SCENE(dirs)
    assert values.shape == (200_000, 3)
    assert values.min() > 0.1
    np.testing.assert_allclose(gt.SCENE(1e-20 * dirs[:10]), values[:10], rtol=1e-12)
    peak = gt.SCENE(gt.SCENE.suns[0].direction)
    assert 9e3 < peak[0] <= 1.01e4
    assert np.all(np.isfinite(gt.SCENE(np.zeros(3))))
    assert gt.SCENE(np.ones((2, 4, 3))).shape == (2, 4, 3)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        gt.SCENE(np.ones((4, 2)))


def test_suns_are_narrow_and_the_checker_is_sharp():
    widths = [sun.width_deg for sun in gt.SCENE.suns]
    assert max(widths) < 1.1 and min(widths) < 0.3
    assert gt.SCENE.checker.edge_width_deg < 0.2
    # a lobe's closed-form flux: 2 pi A (1 - e^(-2 kappa)) / kappa
    lobe = gt.Lobe((0.0, 1.0, 0.0), 2.0, (1.0, 1.0, 1.0))
    assert lobe.flux()[0] == pytest.approx(2 * np.pi * (1 - np.exp(-4.0)) / 2.0, rel=1e-14)


# --- quadrature ---------------------------------------------------------------------


@pytest.mark.parametrize("layout", sorted(ROWS_SIZE))
def test_quadrature_converges_at_fourth_order(layout):
    """k, 2k and 4k points per texel edge on rows through the brightest sun and the checker."""
    size = ROWS_SIZE[layout]
    rows = _rows_through(gt.SCENE.suns[0].direction, layout, size)
    weights = _weights(layout, size)[rows]
    values = [_image(gt.exact_texels(layout, size, samples=k, rows=rows), size)[rows]
              for k in (4, 8, 16)]
    coarse = gt.relative_l1(values[0], values[1], weights)
    fine = gt.relative_l1(values[1], values[2], weights)
    print(f"{layout}: |e4 - e8| = {coarse:.2e}, |e8 - e16| = {fine:.2e}")
    assert fine < coarse / 8
    assert fine < 1e-3


@pytest.mark.parametrize("layout", sorted(ROWS_SIZE))
def test_default_quadrature_is_far_below_the_errors_measured(layout):
    """Halving the default spacing changes the texels by < 5e-5, on the rows where
    the quadrature is hardest (the sun); the smallest conversion error in
    benchmarks/results/tradeoff.md is about 5e-3."""
    size = ROWS_SIZE[layout]
    rows = _rows_through(gt.SCENE.suns[0].direction, layout, size)
    default = _image(gt.exact_texels(layout, size, rows=rows), size)
    finer = _image(gt.exact_texels(layout, size, rows=rows,
                                   spacing_deg=gt.DEFAULT_SPACING_DEG / 2), size)
    change = gt.relative_l1(default[rows], finer[rows], _weights(layout, size)[rows])
    print(f"{layout}: default vs half spacing {change:.2e}")
    assert change < 5e-5


@pytest.mark.parametrize("layout", ["latlong", "hcross", "mirrorball", "angular"])
def test_texel_flux_equals_the_analytic_flux(layout):
    """sum(texel mean x texel solid angle) is the closed-form integral of the scene.

    The mirror ball's rim texels are cut by the disk's edge, which the
    quadrature resolves only to O(h^1.5); everywhere else the Gauss rule is
    far more accurate.
    """
    size = SMALL[layout]
    texels, omega = gt.exact_texels(layout, size, spacing_deg=0.15, return_solid_angles=True)
    error = np.abs(gt.flux_error(gt.flux(texels, omega), gt.analytic_flux())).max()
    print(f"{layout} {size}: flux error {error:.1e}")
    assert error < (5e-5 if layout == "mirrorball" else 1e-7)


# --- solid angles, against envmap's own -----------------------------------------------


@pytest.mark.parametrize("layout", ["latlong", "faces", "hcross", "vcross", "hstrip", "vstrip"])
def test_quadrature_solid_angles_match_envmap_exactly(layout):
    size = SMALL.get(layout, 16)
    constant = gt.AnalyticEnvironment(base=(1.0, 2.0, 3.0))
    texels, omega = gt.exact_texels(layout, size, samples=8, scene=constant,
                                    return_solid_angles=True)
    library = envmap.solid_angles(layout, size)
    # two Gauss points per half texel: O(h^4), about 2e-8 relative at 8 points
    np.testing.assert_allclose(omega, library, rtol=1e-7, atol=1e-15)
    assert omega.sum() == pytest.approx(4 * np.pi, rel=1e-9)
    lit = omega > 0
    np.testing.assert_allclose(texels[lit], np.broadcast_to([1.0, 2.0, 3.0], texels[lit].shape),
                               rtol=1e-12)
    assert np.all(texels[~lit] == 0)


@pytest.mark.parametrize("layout, rtol", [("mirrorball", 1e-12), ("angular", 1e-4)])
def test_disk_solid_angles_match_envmap_inside_the_disk(layout, rtol):
    """Texels wholly on the disk agree (envmap integrates the angular map's
    density with an 8 x 8 midpoint rule, good to ~4e-5); over the whole disk
    both sum to 4 pi, up to the rim texels cut by the disk's edge (envmap's
    8 x 8 rule there: 2.2e-5 for a 64-texel mirror ball)."""
    size = 64
    constant = gt.AnalyticEnvironment(base=(1.0, 1.0, 1.0))
    _, omega = gt.exact_texels(layout, size, samples=16, scene=constant, return_solid_angles=True)
    library = envmap.solid_angles(layout, size)
    corners = (np.arange(size + 1) / size) * 2 - 1
    outer = np.maximum(np.abs(corners[:-1]), np.abs(corners[1:]))
    inside = np.hypot(outer[None, :], outer[:, None]) < 1
    np.testing.assert_allclose(omega[inside], library[inside], rtol=rtol)
    print(f"{layout} {size}: sum of solid angles / 4 pi - 1: quadrature "
          f"{omega.sum() / (4 * np.pi) - 1:.1e}, envmap {library.sum() / (4 * np.pi) - 1:.1e}")
    assert omega.sum() == pytest.approx(4 * np.pi, rel=2e-5)
    assert library.sum() == pytest.approx(4 * np.pi, rel=1e-4)


def test_density_is_the_jacobian_of_each_projection():
    """Finite differences of the projections' directions give the same area element."""
    for layout, size in [("latlong", 32), ("faces", 8), ("mirrorball", 16), ("angular", 16)]:
        projection = envmap.get_projection(layout)
        shape = projection.image_shape(size)
        rng = np.random.default_rng(3)
        points = rng.uniform(0.05, 0.95, size=(200, 2)) * (shape[1], shape[0])
        step = 1e-5
        def direction(p, projection=projection, shape=shape):
            return projection.to_direction(p / (shape[1], shape[0]), shape)[0]
        _, valid = projection.to_direction(points / (shape[1], shape[0]), shape)
        du = (direction(points + [step, 0]) - direction(points - [step, 0])) / (2 * step)
        dv = (direction(points + [0, step]) - direction(points - [0, step])) / (2 * step)
        numeric = np.linalg.norm(np.cross(du, dv), axis=-1)
        density = gt.solid_angle_density(layout, points, shape)
        # skip the rim, where the difference quotient straddles the disk's edge
        keep = valid & (density > 0)
        if layout in ("mirrorball", "angular"):
            p = 2 * points[:, 0] / shape[1] - 1
            q = 1 - 2 * points[:, 1] / shape[0]
            keep &= np.hypot(p, q) < 0.95
        np.testing.assert_allclose(density[keep], numeric[keep], rtol=1e-5, err_msg=layout)


def test_quadrature_refuses_nonsense():
    with pytest.raises(ValueError, match="samples"):
        gt.exact_texels("latlong", 8, samples=0)
    with pytest.raises(ValueError, match="rule"):
        gt.quadrature_offsets(4, "simpson")
    np.testing.assert_allclose(gt.quadrature_offsets(4, "midpoint"), [0.125, 0.375, 0.625, 0.875])
    offsets = gt.quadrature_offsets(4)
    # two Gauss points per half: exact for cubics on each half
    assert np.mean(offsets ** 3) == pytest.approx(0.25, rel=1e-14)
    assert gt.default_samples("latlong", 2048) == gt.MIN_SAMPLES
    assert gt.default_samples("latlong", 64) == math.ceil(360 / 64 / gt.DEFAULT_SPACING_DEG)


def test_only_the_requested_rows_are_computed():
    rows = slice(3, 5)
    part = gt.exact_texels("latlong", 32, samples=4, rows=rows)
    whole = gt.exact_texels("latlong", 32, samples=4)
    np.testing.assert_array_equal(part[rows], whole[rows])
    assert np.all(part[:3] == 0) and np.all(part[5:] == 0)


# --- metrics ------------------------------------------------------------------------


def test_identical_arrays_score_perfectly():
    rng = np.random.default_rng(4)
    image = rng.uniform(0, 10, size=(8, 16, 3))
    weights = rng.uniform(0, 1, size=(8, 16))
    assert gt.relative_l1(image, image, weights) == 0.0
    assert gt.psnr_linear(image, image, weights) == math.inf
    assert gt.psnr_tonemapped(image, image) == math.inf
    np.testing.assert_array_equal(gt.flux_error(gt.flux(image, weights), gt.flux(image, weights)),
                                  0.0)
    zeros = np.zeros((4, 4, 3))
    assert gt.relative_l1(zeros, zeros) == 0.0


def test_metrics_give_known_values():
    reference = np.ones((4, 8, 3))
    assert gt.relative_l1(2 * reference, reference) == pytest.approx(1.0)
    assert gt.relative_l1(reference, np.zeros_like(reference)) == math.inf
    weights = np.zeros((4, 8))
    weights[0] = 1.0
    shifted = reference.copy()
    shifted[1:] += 5.0  # only in texels of weight 0
    assert gt.relative_l1(shifted, reference, weights) == 0.0
    # PSNR: peak 1, error 0.1 everywhere -> 20 dB
    assert gt.psnr_linear(reference + 0.1, reference) == pytest.approx(20.0)
    assert gt.psnr_linear(reference + 0.1, reference, peak=10.0) == pytest.approx(40.0)
    assert gt.tonemap(1.0) == pytest.approx(0.5 ** (1 / 2.2))
    assert gt.tonemap(-3.0) == 0.0
    assert gt.psnr_tonemapped(reference * 1e4, reference * 2e4) > 60  # both white on screen
    np.testing.assert_allclose(gt.flux_error([1.01, 0.98], [1.0, 1.0]), [0.01, -0.02])
    np.testing.assert_allclose(gt.flux(reference, np.full((4, 8), 0.5)), [16.0, 16.0, 16.0])

"""The orientation pattern: RGB = direction, through every layout and preset.

These tests pin the geometry of single taps, so they use ``quality="fast"``
(no mip prefilter, one sample per texel).  Bounds are derived, not tuned:

* nearest: a sample takes the texel that contains it, so the error is at
  most the angular distance from a texel's centre to its corner, half the
  texel's diagonal (``half_diagonal``), and on average less;
* bilinear: interpolating a smooth field f on a unit grid errs by at most
  ``(max|f_xx| + max|f_yy|) / 8``; for f = the direction field of the source
  layout, the second differences of its texel directions give that bound
  (``bilinear_bound``).  Across a cube edge, a tap is the neighbour face's
  texel nearest to where the tap falls on the extended face plane, which
  adds at most half a texel pitch of the cube (``EDGE_TAP``).
"""

from __future__ import annotations

import numpy as np
import pytest

import envmap
from envmap.projections import get_projection

LAYOUTS = ("latlong", "mirrorball", "angular", "faces", "hcross", "vcross", "hstrip", "vstrip")
WIDTH = 256
FLOAT32_ANGLE = 1e-6
"""Angle noise of decoding a float32 colour into a direction (radians)."""


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _decode(pixels):
    d = pixels.astype(np.float64) * 2 - 1
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _source_fields(layout, size, preset):
    """Texel directions of a layout, as a list of 2D fields that are smooth inside."""
    proj = get_projection(layout, preset)
    shape = proj.image_shape(size)
    dirs, valid = proj.texel_directions(shape)
    dirs = dirs.astype(np.float64)
    if layout == "latlong":
        return [np.concatenate([dirs[:, -1:], dirs, dirs[:, :1]], axis=1)], None
    if proj.kind == 3:
        tables = proj.tables(shape)
        n = tables.face_size
        return [dirs[r:r + n, c:c + n] for r, c in tables.origin], n
    return [np.where(valid[..., None], dirs, np.nan)], None


def bilinear_bound(layout, size, preset="openexr", region=None):
    """Upper bound (radians) of bilinear error when sampling this layout's direction field.

    ``region`` optionally masks (H, W) texels of a disk layout that can be sampled.
    """
    fields, _ = _source_fields(layout, size, preset)
    worst_x = worst_y = 0.0
    for f in fields:
        if region is not None:
            f = np.where(region[..., None], f, np.nan)
        dxx = np.linalg.norm(f[:, 2:] - 2 * f[:, 1:-1] + f[:, :-2], axis=-1)
        dyy = np.linalg.norm(f[2:] - 2 * f[1:-1] + f[:-2], axis=-1)
        worst_x = max(worst_x, np.nanmax(dxx))
        worst_y = max(worst_y, np.nanmax(dyy))
    return (worst_x + worst_y) / 8


def half_diagonal(layout, size, preset="openexr"):
    """Largest angle between a texel centre and its corners (radians)."""
    proj = get_projection(layout, preset)
    shape = proj.image_shape(size)
    height, width = shape
    centres, valid = proj.texel_directions(shape)
    worst = 0.0
    for du, dv in ((-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)):
        j, i = np.mgrid[0:height, 0:width]
        # corners pulled 1e-9 inside the texel so they stay in its cell
        uv = np.stack([(i + 0.5 + du * (1 - 1e-9)) / width,
                       (j + 0.5 + dv * (1 - 1e-9)) / height], -1)
        corners, ok = proj.to_direction(uv, shape)
        both = valid & ok
        worst = max(worst, _angle(centres[both], corners[both]).max())
    return worst


def edge_tap(layout, size):
    return 0.5 * 2.0 / size if get_projection(layout).kind == 3 else 0.0


@pytest.fixture(scope="module")
def pattern():
    dirs, _ = envmap.texel_directions("latlong", WIDTH)
    return envmap.EnvironmentMap.from_array((dirs + 1) / 2, "latlong"), dirs.astype(np.float64)


@pytest.mark.parametrize("preset", ["openexr", "gl"])
@pytest.mark.parametrize("layout", LAYOUTS)
def test_one_way_error_is_within_the_filter_bound(pattern, layout, preset):
    env, _ = pattern
    for filter_name in ("nearest", "bilinear"):
        out = envmap.convert(env, layout, filter=filter_name, preset=preset, quality="fast")
        dirs, valid = out.directions()
        err = _angle(_decode(out.pixels[valid]), dirs[valid].astype(np.float64))
        if filter_name == "nearest":
            bound = half_diagonal("latlong", WIDTH)
            # the mean distance to the centre of a square is 0.383 of its side
            assert err.mean() <= 0.383 * np.sqrt(2) * bound + FLOAT32_ANGLE
        else:
            bound = bilinear_bound("latlong", WIDTH)
        assert err.max() <= bound + FLOAT32_ANGLE, (filter_name, err.max(), bound)


@pytest.mark.parametrize("preset", ["openexr", "gl"])
@pytest.mark.parametrize("layout", LAYOUTS)
def test_round_trip_error_is_within_the_bound_in_texels(pattern, layout, preset):
    env, truth = pattern
    pitch = 2 * np.pi / WIDTH
    out = envmap.convert(env, layout, filter="bilinear", preset=preset, quality="fast")
    back = envmap.convert(out, "latlong", size=WIDTH, filter="bilinear", quality="fast")
    err = _angle(_decode(back.pixels), truth)
    region = None
    keep = np.ones(err.shape, dtype=bool)
    if layout == "mirrorball":
        # The ball squeezes everything near -Z into its rim, where its texels
        # stretch without bound; compare directions up to 150 degrees from +Z.
        keep = truth[..., 2] > np.cos(np.radians(150))
        n = out.size
        p = (np.arange(n) + 0.5) / n * 2 - 1
        radius = np.hypot(p[None, :], p[:, None])
        region = radius <= np.sin(np.radians(75)) + 3.0 / n
    bound = (bilinear_bound("latlong", WIDTH)
             + bilinear_bound(layout, out.size, preset, region)
             + edge_tap(layout, out.size) + 2 * FLOAT32_ANGLE)
    assert err[keep].max() <= bound, f"{err[keep].max() / pitch:.4f} > {bound / pitch:.4f} texels"
    assert err[keep].mean() <= bound

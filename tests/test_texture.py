"""Textures for look-development: pyramids, sRGB, texture matrices, wrap modes, trilinear sampling.

Every expected value comes from a plain float64 reference written here, apart
from the module: integer tap indices wrapped one by one, a box-filtered
pyramid built texel by texel, the level chosen per sample in a loop.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envmap.errors import ArgumentError, EnvmapError, ImageIOError
from envmap.lookdev import texture as texture_module
from envmap.lookdev.texture import (
    TEXTURE_SLOTS,
    WRAP_MODES,
    WRAPS,
    Texture,
    load_texture,
    parse_texture_matrix,
    sample,
    transform_uv,
)

# --- the reference -----------------------------------------------------------------------


def ref_wrap_index(k: int, n: int, wrap: str) -> int:
    """Texel index `k` of an axis of `n` texels, wrapped (one integer at a time)."""
    if wrap == "repeat":
        return k % n
    if wrap == "clamp":
        return min(max(k, 0), n - 1)
    m = k % (2 * n)  # mirror: the image, then the image reversed
    return m if m < n else 2 * n - 1 - m


def ref_bilinear(image: np.ndarray, u: float, v: float, wrap: str) -> np.ndarray:
    """Bilinear sample of an (h, w, C) image at (u, v), v up, texel centres at half-integers."""
    h, w = image.shape[:2]
    x = u * w - 0.5
    y = (1.0 - v) * h - 0.5
    j, i = math.floor(x), math.floor(y)
    fx, fy = x - j, y - i
    total = np.zeros(image.shape[2])
    for di, wy in ((0, 1.0 - fy), (1, fy)):
        for dj, wx in ((0, 1.0 - fx), (1, fx)):
            row = ref_wrap_index(i + di, h, wrap)
            col = ref_wrap_index(j + dj, w, wrap)
            total += wy * wx * image[row, col].astype(np.float64)
    return total


def ref_reduce(image: np.ndarray) -> np.ndarray:
    """One level down: each output texel is the area average of the input it covers."""
    h, w = image.shape[:2]
    m, n = max(1, h // 2), max(1, w // 2)
    out = np.zeros((m, n, image.shape[2]))
    for a in range(m):
        top, bottom = a * h / m, (a + 1) * h / m
        for b in range(n):
            left, right = b * w / n, (b + 1) * w / n
            total = np.zeros(image.shape[2])
            area = 0.0
            for i in range(h):
                wy = max(0.0, min(i + 1, bottom) - max(i, top))
                for j in range(w):
                    wx = max(0.0, min(j + 1, right) - max(j, left))
                    total += wy * wx * image[i, j]
                    area += wy * wx
            out[a, b] = total / area
    return out


def ref_pyramid(image: np.ndarray) -> list[np.ndarray]:
    levels = [image.astype(np.float64)]
    while levels[-1].shape[:2] != (1, 1):
        levels.append(ref_reduce(levels[-1]))
    return levels


def ref_sample(levels: list[np.ndarray], uv, dx, dy, wrap: str) -> np.ndarray:
    """Trilinear samples, one at a time."""
    h, w = levels[0].shape[:2]
    out = []
    for (u, v), (ax, ay), (bx, by) in zip(uv, dx, dy):
        rho = max(math.hypot(ax * w, ay * h), math.hypot(bx * w, by * h))
        lod = math.log2(rho) if rho > 0 else 0.0
        lod = min(max(lod, 0.0), len(levels) - 1)
        low = math.floor(lod)
        f = lod - low
        value = (1.0 - f) * ref_bilinear(levels[low], u, v, wrap)
        if f > 0:
            value += f * ref_bilinear(levels[min(low + 1, len(levels) - 1)], u, v, wrap)
        out.append(value)
    return np.array(out)


def srgb_decode(c: float) -> float:
    """IEC 61966-2-1, written out."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


RNG = np.random.default_rng(17)
IMAGE = RNG.random((5, 7, 3)).astype(np.float32)


@pytest.fixture(scope="module")
def small() -> Texture:
    return Texture.from_array(IMAGE)


def zeros(n: int) -> np.ndarray:
    return np.zeros((n, 2))


# --- vocabulary --------------------------------------------------------------------------


def test_names():
    assert WRAPS == ("repeat", "clamp", "mirror")
    assert tuple(WRAP_MODES) == WRAPS
    assert TEXTURE_SLOTS == ("base", "roughness", "normal")
    assert all(mode.description for mode in WRAP_MODES.values())


def test_unknown_wrap_names_the_choices(small):
    with pytest.raises(ArgumentError, match=r"repeat, clamp, mirror.*'tile'"):
        sample(small, [[0.5, 0.5]], zeros(1), zeros(1), wrap="tile")


# --- bilinear and wrap modes ---------------------------------------------------------------


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("shape", [(5, 7, 3), (4, 4, 1), (1, 6, 4), (3, 1, 2)])
def test_texel_centres_return_the_texels_exactly(wrap, shape):
    image = RNG.random(shape).astype(np.float32)
    texture = Texture.from_array(image)
    h, w = shape[:2]
    i, j = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    uv = np.stack([(j.ravel() + 0.5) / w, 1.0 - (i.ravel() + 0.5) / h], axis=1)
    got = sample(texture, uv, zeros(len(uv)), zeros(len(uv)), wrap)
    assert got.shape == (h * w, shape[2]) and got.dtype == np.float32
    np.testing.assert_array_equal(got, image.reshape(-1, shape[2]))


def test_texel_centres_are_exact_beside_much_larger_texels():
    image = np.array([[1e-30, 1.0, 3e-8], [1.0, 2e-12, 1.0]], dtype=np.float32)[..., None]
    texture = Texture.from_array(image)
    uv = np.array([[(j + 0.5) / 3 + k, 1.0 - (i + 0.5) / 2 - k]
                   for k in (-3, 0, 1, 250) for i in range(2) for j in range(3)])
    for wrap in WRAPS:
        got = sample(texture, uv, zeros(len(uv)), zeros(len(uv)), wrap)
        tiles = len(uv) // 6
        expected = np.tile(image.reshape(-1, 1), (tiles, 1))
        if wrap != "repeat":  # the other tiles are mirrored or clamped: check the image's own
            got, expected = got[6:12], expected[6:12]
        np.testing.assert_array_equal(got, expected)


def test_far_coordinates_keep_their_precision(small):
    uv = RNG.uniform(-0.5, 1.5, (100, 2)) + RNG.integers(-2000, 2000, (100, 2))
    for wrap in WRAPS:
        got = sample(small, uv, zeros(100), zeros(100), wrap)
        expected = np.array([ref_bilinear(IMAGE, u, v, wrap) for u, v in uv])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)


def test_corners_follow_v_up(small):
    # (0, 1) is the top-left corner: with clamp, the top-left texel
    got = sample(small, [[0.0, 1.0], [1.0, 0.0], [0.0, 0.0], [1.0, 1.0]], zeros(4), zeros(4),
                 "clamp")
    np.testing.assert_array_equal(got, IMAGE[[0, -1, -1, 0], [0, -1, 0, -1]])


SPECIAL = [-3.0, -2.0, -1.0, -0.75, -0.5, -1e-9, 0.0, 1e-9, 0.3, 0.5, 1.0 - 1e-12, 1.0,
           1.0 + 1e-12, 1.25, 2.0, 2.6, 3.0, 7.0 + 1 / 14]


@pytest.mark.parametrize("wrap", WRAPS)
def test_wrap_modes_match_the_reference_outside_the_unit_square(small, wrap):
    grid = np.array([(u, v) for u in SPECIAL for v in SPECIAL[::3]])
    rand = RNG.uniform(-3.0, 4.0, size=(300, 2))
    uv = np.concatenate([grid, rand])
    got = sample(small, uv, zeros(len(uv)), zeros(len(uv)), wrap)
    expected = np.array([ref_bilinear(IMAGE, u, v, wrap) for u, v in uv])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


def test_repeat_is_periodic_and_mirror_is_symmetric(small):
    uv = RNG.uniform(0.0, 1.0, size=(200, 2))
    base = sample(small, uv, zeros(200), zeros(200), "repeat")
    for shift in ((1.0, 0.0), (-2.0, 3.0), (5.0, -1.0)):
        shifted = sample(small, uv + shift, zeros(200), zeros(200), "repeat")
        np.testing.assert_allclose(shifted, base, rtol=0, atol=1e-6)
    mirror = sample(small, uv, zeros(200), zeros(200), "mirror")
    # reflected about u = 0, about u = 1, and every second tile the same again
    for image_of in (lambda p: p * (-1, 1), lambda p: (2.0 - p[:, :1], p[:, 1:]),
                     lambda p: p + (2.0, -4.0)):
        other = image_of(uv)
        other = np.hstack(other) if isinstance(other, tuple) else other
        np.testing.assert_allclose(sample(small, other, zeros(200), zeros(200), "mirror"),
                                   mirror, rtol=0, atol=1e-6)


@pytest.mark.parametrize("edge", [0.0, 1.0, 2.0, -1.0])
def test_mirror_is_continuous_across_tile_edges(small, edge):
    steps = np.array([-1e-3, -1e-6, 0.0, 1e-6, 1e-3])
    v = np.full(len(steps), 0.37)
    across_u = sample(small, np.stack([edge + steps, v], 1), zeros(5), zeros(5), "mirror")
    across_v = sample(small, np.stack([v, edge + steps], 1), zeros(5), zeros(5), "mirror")
    largest_slope = 7 * float(np.abs(IMAGE).max()) * 2  # texels per unit times a texel's change
    for values in (across_u, across_v):
        jumps = np.abs(np.diff(values, axis=0)).max(axis=1)
        assert np.all(jumps <= largest_slope * np.diff(steps) + 1e-6)
        # and at the edge itself, the two sides meet: the texel at the edge, mirrored
        np.testing.assert_allclose(values[1], values[3], atol=1e-5)


def test_clamp_reads_the_edge_texels(small):
    v = 1.0 - 2.5 / 5  # the centre of row 2
    uv = np.array([[-5.0, v], [-0.01, v], [1.01, v], [40.0, v]])
    got = sample(small, uv, zeros(4), zeros(4), "clamp")
    np.testing.assert_array_equal(got, IMAGE[2, [0, 0, -1, -1]])


@settings(max_examples=40, deadline=None)
@given(points=st.lists(st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0)),
                       min_size=1, max_size=20),
       wrap=st.sampled_from(WRAPS))
def test_zero_derivatives_give_the_reference_bilinear(points, wrap):
    uv = np.array(points, dtype=np.float64)
    texture = Texture.from_array(IMAGE)
    got = sample(texture, uv, zeros(len(uv)), zeros(len(uv)), wrap)
    expected = np.array([ref_bilinear(IMAGE, u, v, wrap) for u, v in uv])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)


def test_non_finite_coordinates_stay_inside_the_image(small):
    uv = np.array([[np.nan, 0.5], [np.inf, -np.inf], [1e300, -1e300]])
    for wrap in WRAPS:
        got = sample(small, uv, zeros(3), zeros(3), wrap)
        assert got.shape == (3, 3)


def test_shapes_are_checked(small):
    with pytest.raises(ArgumentError, match="uv"):
        sample(small, [0.5, 0.5], zeros(1), zeros(1))
    with pytest.raises(ArgumentError, match="one shape"):
        sample(small, [[0.5, 0.5]], zeros(2), zeros(1))
    assert sample(small, np.zeros((0, 2)), zeros(0), zeros(0)).shape == (0, 3)


# --- sRGB ----------------------------------------------------------------------------------


def test_srgb_decoding_of_floats_leaves_alpha_alone():
    pixels = np.array([[[0.0, 0.5, 1.0, 0.5], [0.04, 0.2, 0.9, 0.25]]], dtype=np.float32)
    texture = Texture.from_array(pixels, srgb=True)
    level = texture.levels[0]
    np.testing.assert_allclose(level[0, 0, :3], [0.0, 0.214041, 1.0], atol=1e-6)
    assert level[0, 0, 0] == 0.0 and level[0, 0, 2] == 1.0
    expected = [srgb_decode(float(c)) for c in pixels[0, 1, :3]]
    np.testing.assert_allclose(level[0, 1, :3], expected, rtol=1e-6)
    np.testing.assert_array_equal(level[0, :, 3], pixels[0, :, 3])
    assert texture.colour and not Texture.from_array(pixels).colour


@pytest.mark.parametrize(("dtype", "top"), [(np.uint8, 255), (np.uint16, 65535)])
def test_integer_codes_are_scaled_and_decoded(dtype, top):
    codes = np.array([[[0, 10 * top // 255, top // 2], [top, top // 3, top // 2]]], dtype=dtype)
    grey_alpha = np.array([[[top // 2, top // 2]]], dtype=dtype)
    rgba = np.concatenate([codes, np.full((1, 2, 1), top // 4, dtype=dtype)], axis=2)
    decoded = Texture.from_array(rgba, srgb=True).levels[0]
    expected = np.vectorize(lambda c: srgb_decode(c / top))(codes)
    np.testing.assert_allclose(decoded[..., :3], expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(decoded[..., 3], (top // 4) / top, rtol=1e-7)
    np.testing.assert_allclose(Texture.from_array(codes).levels[0], codes / top, rtol=1e-7)
    ya = Texture.from_array(grey_alpha, srgb=True).levels[0][0, 0]
    np.testing.assert_allclose(ya, [srgb_decode((top // 2) / top), (top // 2) / top], rtol=1e-6)


def test_srgb_half_is_0_214041():
    texture = Texture.from_array(np.full((1, 1, 3), 0.5), srgb=True)
    np.testing.assert_allclose(texture.levels[0], 0.214041140, rtol=1e-6)


def test_bad_arrays_are_refused():
    with pytest.raises(ArgumentError, match="int32"):
        Texture.from_array(np.zeros((2, 2, 3), dtype=np.int32))
    with pytest.raises(ArgumentError, match="shape"):
        Texture.from_array(np.zeros((2, 2, 3, 1)))
    with pytest.raises(ArgumentError, match="shape"):
        Texture.from_array(np.zeros((0, 2, 3)))
    with pytest.raises(ArgumentError, match="mip levels"):
        Texture(levels=(np.zeros((4, 4, 3), np.float32),))


# --- mip levels ------------------------------------------------------------------------------


def test_level_shapes_halve_down_to_one():
    texture = Texture.from_array(np.zeros((37, 23, 2), np.float32))
    assert [level.shape for level in texture.levels] == [
        (37, 23, 2), (18, 11, 2), (9, 5, 2), (4, 2, 2), (2, 1, 2), (1, 1, 2)]
    assert (texture.height, texture.width, texture.channels) == (37, 23, 2)
    assert all(not level.flags.writeable for level in texture.levels)


@pytest.mark.parametrize("shape", [(16, 16, 3), (7, 5, 3), (9, 1, 1)])
def test_a_constant_texture_stays_constant(shape):
    texture = Texture.from_array(np.full(shape, 0.3, np.float32))
    for level in texture.levels:
        np.testing.assert_allclose(level, 0.3, rtol=1e-6)
    n = 50
    uv = RNG.uniform(-2, 3, (n, 2))
    footprint = np.exp2(RNG.uniform(-1, 6, n))[:, None] * (1.0 / shape[1], 0.0)
    for wrap in WRAPS:
        np.testing.assert_allclose(sample(texture, uv, footprint, zeros(n), wrap), 0.3,
                                   rtol=1e-6)


def test_a_checkerboard_averages_to_one_half_far_away():
    i, j = np.indices((64, 64))
    board = ((i + j) % 2).astype(np.float32)[..., None]
    texture = Texture.from_array(board)
    for level in texture.levels[1:]:
        np.testing.assert_array_equal(level, 0.5)
    n = 20
    far = np.full((n, 2), (64 / 64, 0.0))  # a footprint of 64 texels: the last level
    got = sample(texture, RNG.uniform(-1, 2, (n, 2)), far, far)
    np.testing.assert_array_equal(got, 0.5)


@pytest.mark.parametrize("shape", [(37, 23, 2), (5, 7, 3), (3, 3, 1), (1, 9, 1), (15, 2, 4)])
def test_odd_sizes_keep_the_mean_and_match_the_box_reference(shape):
    image = RNG.random(shape).astype(np.float32)
    texture = Texture.from_array(image)
    mean = image.astype(np.float64).mean(axis=(0, 1))
    reference = ref_pyramid(image)
    for level, expected in zip(texture.levels, reference, strict=True):
        np.testing.assert_allclose(level.astype(np.float64).mean(axis=(0, 1)), mean, atol=1e-6)
        np.testing.assert_allclose(level, expected, atol=1e-6)


def test_levels_given_directly_are_used_as_they_are():
    levels = tuple(np.full((h, w, 1), float(k), np.float32)
                   for k, (h, w) in enumerate([(8, 8), (4, 4), (2, 2), (1, 1)]))
    texture = Texture(levels=levels)
    for mine, theirs in zip(texture.levels, levels):
        np.testing.assert_array_equal(mine, theirs)


# --- level selection and trilinear -----------------------------------------------------------


@pytest.fixture(scope="module")
def numbered() -> Texture:
    """A 16 x 16 texture whose level k holds the value k everywhere."""
    shapes = [(16, 16), (8, 8), (4, 4), (2, 2), (1, 1)]
    return Texture(levels=tuple(np.full((h, w, 1), float(k), np.float32)
                                for k, (h, w) in enumerate(shapes)))


@pytest.mark.parametrize(("dx", "dy", "lod"), [
    ((0.0, 0.0), (0.0, 0.0), 0.0),
    ((0.5, 0.0), (0.0, 0.5), 0.0),
    ((1.0, 0.0), (0.0, 1.0), 0.0),
    ((4.0, 0.0), (0.0, 1.0), 2.0),
    ((0.0, 1.0), (0.0, 4.0), 2.0),
    ((3.0, 4.0), (0.0, 0.0), math.log2(5.0)),
    ((2.0, 2.0), (1.0, 0.0), 1.5),
    ((1e6, 0.0), (0.0, 0.0), 4.0),
    ((np.nan, 0.0), (0.0, 0.0), 0.0),
])
def test_the_level_follows_the_longer_footprint(numbered, dx, dy, lod):
    texels = np.array([16.0, 16.0])
    got = sample(numbered, [[0.3, 0.6]], np.array([dx]) / texels, np.array([dy]) / texels)
    np.testing.assert_allclose(got, [[lod]], atol=1e-6)


@pytest.mark.parametrize("wrap", WRAPS)
def test_trilinear_matches_the_reference(wrap, monkeypatch):
    # small chunks: some share one level pair, others mix levels
    monkeypatch.setattr(texture_module, "CHUNK", 37)
    image = RNG.random((12, 20, 3)).astype(np.float32)
    texture = Texture.from_array(image)
    reference = ref_pyramid(image)
    n = 400
    uv = RNG.uniform(-2.0, 3.0, (n, 2))
    scale = np.exp2(RNG.uniform(-2.0, 6.0, (n, 1)))
    dx = RNG.normal(size=(n, 2)) * scale / (20, 12)
    dy = RNG.normal(size=(n, 2)) * scale / (20, 12)
    dx[:74] = dx[0]  # two chunks of one footprint
    dy[:74] = dy[0]
    dx[74:111] = dy[74:111] = 0.0  # a chunk of plain bilinear samples
    got = sample(texture, uv, dx, dy, wrap)
    expected = ref_sample(reference, uv, dx, dy, wrap)
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-6)


# --- texture matrices ---------------------------------------------------------------------------


def test_short_forms_are_their_matrices():
    scale = np.diag([2.0, 3.0, 1.0, 1.0])
    offset = np.eye(4)
    offset[:2, 3] = (0.25, -0.5)
    quarter = np.eye(4)
    quarter[:2, :2] = ((0.0, -1.0), (1.0, 0.0))
    np.testing.assert_array_equal(parse_texture_matrix("scale=2,3"), scale)
    np.testing.assert_array_equal(parse_texture_matrix("offset=0.25,-0.5"), offset)
    np.testing.assert_allclose(parse_texture_matrix("rotate=90"), quarter, atol=1e-15)
    # in the order written: the last step acts last
    np.testing.assert_allclose(parse_texture_matrix("scale=2,3; offset=0.25,-0.5;rotate=90"),
                               quarter @ offset @ scale, atol=1e-15)
    np.testing.assert_allclose(parse_texture_matrix("rotate=90;scale=2,3"), scale @ quarter,
                               atol=1e-15)
    np.testing.assert_allclose(parse_texture_matrix(["scale=2,3", "rotate=90"]),
                               quarter @ scale, atol=1e-15)
    moved = transform_uv(parse_texture_matrix("scale=2,2;offset=0.5,0"), [[1.0, 1.0]])
    np.testing.assert_array_equal(moved, [[2.5, 2.0]])


def test_sixteen_numbers_are_row_major():
    numbers = np.arange(16, dtype=np.float64).reshape(4, 4)
    text = " ".join(str(x) for x in numbers.ravel())
    np.testing.assert_array_equal(parse_texture_matrix(text), numbers)
    np.testing.assert_array_equal(parse_texture_matrix(text.replace(" ", ", ")), numbers)
    np.testing.assert_array_equal(parse_texture_matrix(list(numbers.ravel())), numbers)
    np.testing.assert_array_equal(parse_texture_matrix(numbers), numbers)


@pytest.mark.parametrize("text", ["", "1 2 3", "scale=2", "skew=1,2", "scale=a,b", "rotate=nan",
                                  "scale=1,1;3", "offset", "1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 x",
                                  "rotate=1,2"])
def test_bad_texture_matrices_say_what_was_expected(text):
    with pytest.raises(ArgumentError, match="texture matrix: expected") as caught:
        parse_texture_matrix(text)
    assert isinstance(caught.value, ValueError) and "\n" not in str(caught.value)


def test_bad_numeric_matrices_are_refused():
    for bad in ([1.0, 2.0], np.full((4, 4), np.inf), [[1, 2], [3, 4]]):
        with pytest.raises(ArgumentError, match="texture matrix"):
            parse_texture_matrix(bad)


def test_the_projective_divide():
    uv = np.array([[0.0, 0.0], [1.0, 0.5], [-2.0, 3.0]])
    matrix = np.eye(4)
    matrix[3] = (0.5, 0.25, 0.0, 2.0)
    w = 0.5 * uv[:, 0] + 0.25 * uv[:, 1] + 2.0
    np.testing.assert_allclose(transform_uv(matrix, uv), uv / w[:, None], rtol=1e-15)
    halved = np.diag([1.0, 1.0, 1.0, 2.0])
    np.testing.assert_array_equal(transform_uv(halved, uv), uv / 2)
    affine = parse_texture_matrix("scale=2,4;offset=1,1")
    np.testing.assert_array_equal(transform_uv(affine, uv), uv * (2, 4) + 1)
    with pytest.raises(ArgumentError, match="4 x 4"):
        transform_uv(np.eye(3), uv)


# --- files ---------------------------------------------------------------------------------------


def write_raw(path: Path, pixels: np.ndarray, dtype: str, colour_space: str | None = None) -> None:
    """Write pixels (codes for integer types) with OpenImageIO, untouched by envmap."""
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], dtype)
    if colour_space:
        spec.attribute("oiio:ColorSpace", colour_space)
    if pixels.shape[2] == 4:
        spec.alpha_channel = 3
        spec.attribute("oiio:UnassociatedAlpha", 1)
    output = oiio.ImageOutput.create(str(path))
    assert output is not None
    assert output.open(str(path), spec)
    assert output.write_image(pixels)
    assert output.close()


def test_an_8_bit_png_is_decoded_from_srgb(tmp_path):
    codes = RNG.integers(0, 256, (3, 4, 3)).astype(np.uint8)
    write_raw(tmp_path / "wood.png", codes, "uint8")
    texture = load_texture(tmp_path / "wood.png")
    expected = np.vectorize(lambda c: srgb_decode(c / 255))(codes)
    np.testing.assert_allclose(texture.levels[0], expected, rtol=1e-6, atol=1e-9)
    assert texture.colour and texture.source == str(tmp_path / "wood.png")
    data = load_texture(tmp_path / "wood.png", colour=False)
    np.testing.assert_allclose(data.levels[0], codes / 255, rtol=1e-7)
    assert not data.colour


def test_alpha_of_a_png_is_not_decoded(tmp_path):
    codes = np.array([[[200, 100, 50, 128], [10, 250, 0, 255]]], dtype=np.uint8)
    write_raw(tmp_path / "leaf.png", codes, "uint8")
    level = load_texture(tmp_path / "leaf.png").levels[0]
    alpha = codes[..., 3] / 255
    np.testing.assert_allclose(level[..., 3], alpha, rtol=1e-7)
    colour = np.vectorize(lambda c: srgb_decode(c / 255))(codes[..., :3])
    np.testing.assert_allclose(level[..., :3], colour * alpha[..., None], rtol=1e-6)


def test_a_png_that_says_linear_is_not_decoded(tmp_path):
    codes = RNG.integers(0, 256, (2, 2, 3)).astype(np.uint8)
    write_raw(tmp_path / "linear.png", codes, "uint8", colour_space="lin_rec709")
    texture = load_texture(tmp_path / "linear.png")
    np.testing.assert_allclose(texture.levels[0], codes / 255, rtol=1e-7)
    assert not texture.colour


def test_a_16_bit_tiff_is_decoded(tmp_path):
    codes = RNG.integers(0, 65536, (2, 3, 3)).astype(np.uint16)
    write_raw(tmp_path / "paint.tif", codes, "uint16")
    texture = load_texture(tmp_path / "paint.tif")
    expected = np.vectorize(lambda c: srgb_decode(c / 65535))(codes)
    np.testing.assert_allclose(texture.levels[0], expected, rtol=1e-6, atol=1e-9)


def test_a_float_exr_is_linear_as_stored(tmp_path):
    values = (RNG.random((4, 6, 3)) * 8).astype(np.float32)
    write_raw(tmp_path / "rough.exr", values, "float")
    for colour in (True, False):
        texture = load_texture(tmp_path / "rough.exr", colour=colour)
        np.testing.assert_array_equal(texture.levels[0], values)
        assert not texture.colour


def test_a_missing_file_is_one_line_naming_it(tmp_path):
    missing = tmp_path / "nowhere.png"
    with pytest.raises(ImageIOError) as caught:
        load_texture(missing)
    message = str(caught.value)
    assert isinstance(caught.value, EnvmapError)
    assert str(missing) in message and "\n" not in message


def test_a_corrupt_file_is_one_line_naming_it(tmp_path):
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    with pytest.raises(ImageIOError) as caught:
        load_texture(broken)
    assert str(broken) in str(caught.value) and "\n" not in str(caught.value)

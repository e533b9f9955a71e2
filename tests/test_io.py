"""Tests for envmap.io: formats, colour, alpha, envmap attribute, metadata, errors, atomicity."""

from __future__ import annotations

import errno
import os
import re
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import OpenEXR
import OpenImageIO as oiio
import pytest
from hypothesis import given
from hypothesis import strategies as st

import envmap.io._atomic as atomic_module
import envmap.io._write as write_module
from envmap.errors import EnvmapWarning, ImageIOError, OutputExistsError
from envmap.io import (
    SUPPORTED_EXTENSIONS,
    linear_to_srgb,
    read_image,
    srgb_to_linear,
    write_image,
    write_images,
)
from envmap.io._exr_attributes import mark_envmap

HALF_EPSILON = 2.0**-11
"""Relative rounding error of float16."""


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def _linear_codes(dtype: str, shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    """Linear values that are exactly the decoded value of random integer codes."""
    max_code = {"uint8": 255, "uint16": 65535}[dtype]
    codes = _rng(seed).integers(0, max_code + 1, size=shape)
    return srgb_to_linear(codes / max_code)


def _hdr_image(shape: tuple[int, int, int] = (8, 16, 3), seed: int = 0) -> np.ndarray:
    """Positive values spanning seven decades, like a sky with a sun."""
    return (10.0 ** _rng(seed).uniform(-3, 4, size=shape)).astype(np.float32)


def _oiio_raw(path: Path) -> tuple[np.ndarray, oiio.ImageSpec]:
    """Read a file's stored values with OpenImageIO, alpha as stored, no conversion."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    image_input = oiio.ImageInput.open(str(path), config)
    spec = image_input.spec()
    pixels = image_input.read_image(0, 0, 0, spec.nchannels, spec.format)
    image_input.close()
    return pixels, spec


def _exr_header(path: Path) -> dict:
    """The header of an OpenEXR file, as the OpenEXR library reads it."""
    with OpenEXR.File(str(path), header_only=True) as exr_file:
        return dict(exr_file.header())  # the File empties its own dict on close


def _listing(directory: Path) -> list[str]:
    return sorted(os.listdir(directory))


def _single_line_error(excinfo: pytest.ExceptionInfo) -> str:
    message = str(excinfo.value)
    assert "\n" not in message
    return message


# --- sRGB curve -----------------------------------------------------------------------


def test_srgb_half_code_decodes_to_known_value():
    assert float(srgb_to_linear(0.5)) == pytest.approx(0.214041140, rel=1e-7)


def test_srgb_8bit_code_128_decodes_to_known_value():
    assert float(srgb_to_linear(128 / 255)) == pytest.approx(0.2158605, rel=1e-6)


@pytest.mark.parametrize("encoded", [0.0, 0.01, 0.04, 0.04045, -0.02])
def test_srgb_linear_segment_divides_by_12_92(encoded):
    assert float(srgb_to_linear(encoded)) == pytest.approx(encoded / 12.92, rel=1e-7, abs=0)


def test_srgb_power_segment_starts_just_above_threshold():
    encoded = 0.0405
    expected = ((encoded + 0.055) / 1.055) ** 2.4
    assert float(srgb_to_linear(encoded)) == pytest.approx(expected, rel=1e-7)
    assert expected != pytest.approx(encoded / 12.92, rel=1e-7)


def test_srgb_ends_map_to_themselves():
    np.testing.assert_array_equal(srgb_to_linear([0.0, 1.0]), [0.0, 1.0])
    np.testing.assert_array_equal(linear_to_srgb([0.0, 1.0]), [0.0, 1.0])


def test_linear_to_srgb_linear_segment_multiplies_by_12_92():
    assert float(linear_to_srgb(0.003)) == pytest.approx(0.003 * 12.92, rel=1e-7)


def test_srgb_functions_return_float32_of_input_shape():
    values = np.full((2, 3, 4), 0.5)
    assert srgb_to_linear(values).dtype == np.float32
    assert linear_to_srgb(values).shape == (2, 3, 4)


@given(st.floats(min_value=0.0, max_value=1.0))
def test_linear_to_srgb_inverts_srgb_to_linear(encoded):
    assert float(linear_to_srgb(srgb_to_linear(encoded))) == pytest.approx(encoded, abs=2e-7)


@given(st.floats(min_value=0.0, max_value=1.0))
def test_srgb_to_linear_inverts_linear_to_srgb(linear):
    back = float(srgb_to_linear(linear_to_srgb(linear)))
    assert back == pytest.approx(linear, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("max_code", [255, 65535])
def test_every_integer_code_survives_decode_and_encode(max_code):
    codes = np.arange(max_code + 1)
    back = np.rint(linear_to_srgb(srgb_to_linear(codes / max_code)) * max_code)
    np.testing.assert_array_equal(back, codes)


# --- round trips per format -----------------------------------------------------------


def test_exr_half_round_trip_within_half_precision(tmp_path):
    pixels = _hdr_image()
    write_image(tmp_path / "sky.exr", pixels)
    image = read_image(tmp_path / "sky.exr")
    assert (image.file_format, image.source_dtype) == ("openexr", "half")
    np.testing.assert_allclose(image.pixels, pixels, rtol=HALF_EPSILON)


def test_exr_float_round_trip_is_exact(tmp_path):
    pixels = _hdr_image()
    write_image(tmp_path / "sky.exr", pixels, dtype="float")
    image = read_image(tmp_path / "sky.exr")
    assert image.source_dtype == "float"
    np.testing.assert_array_equal(image.pixels, pixels)


def test_hdr_round_trip_within_rgbe_precision(tmp_path):
    pixels = _hdr_image()
    write_image(tmp_path / "sky.hdr", pixels)
    image = read_image(tmp_path / "sky.hdr")
    assert image.file_format == "hdr"
    # RGBE shares one exponent per texel: the error scales with the largest channel.
    brightest = pixels.max(axis=2, keepdims=True)
    assert np.abs(image.pixels - pixels).max(initial=0) > 0
    assert (np.abs(image.pixels - pixels) / brightest).max() < 0.01


@pytest.mark.parametrize(
    ("name", "dtype"),
    [("sky.png", "uint8"), ("sky.png", "uint16"), ("sky.tif", "uint8"), ("sky.tif", "uint16")],
)
def test_integer_round_trip_of_decoded_codes_is_exact(tmp_path, name, dtype):
    pixels = _linear_codes(dtype, (8, 16, 3))
    write_image(tmp_path / name, pixels, dtype=dtype)
    image = read_image(tmp_path / name)
    assert image.source_dtype == dtype
    np.testing.assert_array_equal(image.pixels, pixels)


@pytest.mark.parametrize(("dtype", "step"), [("uint8", 1 / 255), ("uint16", 1 / 65535)])
def test_png_round_trip_error_is_within_half_a_code(tmp_path, dtype, step):
    pixels = _rng(1).random((8, 16, 3), dtype=np.float32)
    write_image(tmp_path / "sky.png", pixels, dtype=dtype)
    encoded_back = linear_to_srgb(read_image(tmp_path / "sky.png").pixels)
    np.testing.assert_allclose(encoded_back, linear_to_srgb(pixels), atol=step / 2 + 1e-6)


def test_png_stores_srgb_codes(tmp_path):
    write_image(tmp_path / "grey.png", np.full((2, 2, 3), 0.214041140, np.float32))
    codes, _ = _oiio_raw(tmp_path / "grey.png")
    np.testing.assert_array_equal(codes, 128)


def test_tiff_float_round_trip_is_exact(tmp_path):
    pixels = _hdr_image()
    write_image(tmp_path / "sky.tif", pixels, dtype="float")
    image = read_image(tmp_path / "sky.tif")
    assert (image.file_format, image.source_dtype) == ("tiff", "float")
    np.testing.assert_array_equal(image.pixels, pixels)


def test_jpeg_round_trip_is_close_on_a_smooth_image(tmp_path):
    ramp = np.linspace(0.0, 1.0, 64, dtype=np.float32)
    channels = np.broadcast_arrays(ramp[:, None], ramp[None, :], 0.5 * ramp[None, :])
    pixels = np.stack(channels, axis=-1)
    write_image(tmp_path / "sky.jpg", pixels)
    image = read_image(tmp_path / "sky.jpg")
    assert (image.file_format, image.source_dtype) == ("jpeg", "uint8")
    assert np.abs(linear_to_srgb(image.pixels) - linear_to_srgb(pixels)).mean() < 0.01


def test_jpeg_extension_is_accepted(tmp_path):
    write_image(tmp_path / "sky.jpeg", np.full((4, 4, 3), 0.5, np.float32))
    assert read_image(tmp_path / "sky.jpeg").file_format == "jpeg"


def test_extension_case_does_not_matter(tmp_path):
    write_image(tmp_path / "SKY.EXR", np.ones((2, 4, 3), np.float32))
    assert read_image(tmp_path / "SKY.EXR").file_format == "openexr"


def test_read_pixels_are_c_contiguous_float32_hwc(tmp_path):
    write_image(tmp_path / "sky.png", np.zeros((5, 7, 3), np.float32))
    pixels = read_image(tmp_path / "sky.png").pixels
    assert pixels.shape == (5, 7, 3)
    assert pixels.dtype == np.float32
    assert pixels.flags["C_CONTIGUOUS"]


def test_two_dimensional_pixels_write_one_channel(tmp_path):
    pixels = _linear_codes("uint8", (4, 6))
    write_image(tmp_path / "mask.png", pixels)
    image = read_image(tmp_path / "mask.png")
    assert image.channel_names == ("Y",)
    np.testing.assert_array_equal(image.pixels[..., 0], pixels)


def test_integer_write_clips_to_unit_range(tmp_path):
    with pytest.warns(EnvmapWarning, match="clipped"):
        write_image(tmp_path / "clip.png", np.array([[[-1.0, 0.5, 7.0]]], np.float32),
                    linear=True)
    codes, _ = _oiio_raw(tmp_path / "clip.png")
    np.testing.assert_array_equal(codes, [[[0, 128, 255]]])


@pytest.mark.parametrize(("name", "dtype"), [("sky.png", None), ("sky.png", "uint16"),
                                             ("sky.jpg", None), ("sky.tif", None),
                                             ("sky.tif", "uint8")])
def test_integer_write_warns_once_with_the_clipped_counts(tmp_path, name, dtype):
    pixels = np.array([[[-0.5, 0.5, 2.0], [-1e-3, 3.0, 40.0], [0.0, 1.0, 0.25]]], np.float32)
    with pytest.warns(EnvmapWarning) as record:
        write_image(tmp_path / name, pixels, dtype=dtype)
    assert len(record) == 1
    message = str(record[0].message)
    assert message.startswith(f"{tmp_path / name}: 2 values below 0 were clipped to 0 and "
                              "3 values above 1 were clipped to 1: ")
    assert "stores display values in [0, 1]" in message
    assert record[0].filename == __file__  # points at the caller


def test_integer_write_counts_clipped_alpha_and_nan(tmp_path):
    pixels = np.array([[[0.5, np.nan, 0.5, 1.0], [0.5, 0.5, 0.5, 1.5]]], np.float32)
    with pytest.warns(EnvmapWarning) as record:
        write_image(tmp_path / "sky.png", pixels)
    assert len(record) == 1
    assert "1 values above 1 were clipped to 1 and 1 NaN values were stored as 0" in \
        str(record[0].message)
    codes, _ = _oiio_raw(tmp_path / "sky.png")
    assert codes[0, 0, 1] == 0


@pytest.mark.parametrize("name", ["sky.png", "sky.jpg", "sky.tif"])
def test_integer_write_within_unit_range_does_not_warn(tmp_path, name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_image(tmp_path / name, np.linspace(0, 1, 12, dtype=np.float32).reshape(2, 2, 3))


@pytest.mark.parametrize(("name", "dtype"), [("sky.exr", "float"), ("sky.hdr", None),
                                             ("sky.tif", "float")])
def test_float_write_keeps_values_outside_unit_range_without_warning(tmp_path, name, dtype):
    pixels = np.array([[[-0.5, 0.5, 20.0]]], np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_image(tmp_path / name, pixels, dtype=dtype)


def test_no_clip_warning_for_a_file_that_cannot_be_created(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ImageIOError, match="File name too long"):
            write_image(tmp_path / ("x" * 250 + ".png"), np.full((1, 1, 3), 2.0, np.float32))
    assert _listing(tmp_path) == []


def test_clip_warning_as_error_writes_nothing(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnvmapWarning)
        with pytest.raises(EnvmapWarning, match="clipped"):
            write_image(tmp_path / "sky.png", np.full((1, 1, 3), 2.0, np.float32))
    assert _listing(tmp_path) == []


# --- linear flag ----------------------------------------------------------------------


def test_linear_true_reads_integer_codes_without_the_curve(tmp_path):
    write_image(tmp_path / "grey.png", np.full((2, 2, 3), 128 / 255, np.float32), linear=True)
    codes, _ = _oiio_raw(tmp_path / "grey.png")
    np.testing.assert_array_equal(codes, 128)
    as_linear = read_image(tmp_path / "grey.png", linear=True).pixels
    np.testing.assert_array_equal(as_linear, np.float32(128 / 255))
    assert read_image(tmp_path / "grey.png").pixels[0, 0, 0] == pytest.approx(0.2158605, rel=1e-6)


def test_linear_false_reads_integer_files_as_srgb(tmp_path):
    write_image(tmp_path / "grey.png", np.full((2, 2, 3), 0.5, np.float32))
    as_srgb = read_image(tmp_path / "grey.png", linear=False).pixels
    np.testing.assert_array_equal(as_srgb, read_image(tmp_path / "grey.png").pixels)


@pytest.mark.parametrize("linear", [None, False, True])
def test_float_files_are_never_transformed(tmp_path, linear):
    pixels = _hdr_image()
    write_image(tmp_path / "sky.exr", pixels, dtype="float", linear=linear)
    np.testing.assert_array_equal(read_image(tmp_path / "sky.exr", linear=linear).pixels, pixels)


# --- alpha ----------------------------------------------------------------------------


def _associated_rgba(shape: tuple[int, int] = (8, 16), seed: int = 0) -> np.ndarray:
    rng = _rng(seed)
    straight = rng.uniform(0.05, 1.0, size=(*shape, 3))
    alpha = rng.uniform(0.25, 1.0, size=(*shape, 1))
    return np.concatenate([straight * alpha, alpha], axis=-1).astype(np.float32)


@pytest.mark.parametrize(
    ("name", "dtype", "tolerance"),
    [
        ("sky.exr", "half", 1e-3),
        ("sky.exr", "float", 0.0),
        ("sky.tif", "float", 0.0),
        ("sky.png", "uint8", 2e-2),
        ("sky.png", "uint16", 1e-4),
        ("sky.tif", "uint16", 1e-4),
    ],
)
def test_alpha_round_trip_keeps_associated_pixels(tmp_path, name, dtype, tolerance):
    pixels = _associated_rgba()
    write_image(tmp_path / name, pixels, dtype=dtype)
    image = read_image(tmp_path / name)
    assert image.channel_names == ("R", "G", "B", "A")
    assert image.alpha_channel == 3
    np.testing.assert_allclose(image.pixels, pixels, atol=tolerance)


def test_png_stores_straight_srgb_colour_and_linear_alpha(tmp_path):
    # Associated linear colour 0.25 at alpha 0.5 is straight linear 0.5.
    write_image(tmp_path / "half.png", np.array([[[0.25, 0.25, 0.25, 0.5]]], np.float32))
    codes, spec = _oiio_raw(tmp_path / "half.png")
    assert spec.alpha_channel == 3
    np.testing.assert_array_equal(codes, [[[188, 188, 188, 128]]])


def test_integer_alpha_codes_are_never_encoded(tmp_path):
    alpha_codes = np.arange(256, dtype=np.float64).reshape(16, 16) / 255
    pixels = np.stack([alpha_codes * 0.5] * 3 + [alpha_codes], axis=-1).astype(np.float32)
    write_image(tmp_path / "ramp.png", pixels)
    codes, _ = _oiio_raw(tmp_path / "ramp.png")
    np.testing.assert_array_equal(codes[..., 3], np.arange(256).reshape(16, 16))
    alpha = read_image(tmp_path / "ramp.png").pixels[..., 3]
    np.testing.assert_array_equal(alpha, alpha_codes.astype(np.float32))


def test_associated_alpha_tiff_from_another_writer_is_linearised_correctly(tmp_path):
    # OpenImageIO's own TIFF writer stores associated alpha: straight sRGB code 188
    # (linear 0.5) at alpha 0.5 is stored as code 94.
    path = tmp_path / "assoc.tif"
    image_output = oiio.ImageOutput.create(str(path))
    image_output.open(str(path), oiio.ImageSpec(1, 1, 4, "uint8"))
    image_output.write_image(np.array([[[94, 94, 94, 128]]], np.uint8))
    image_output.close()
    assert _oiio_raw(path)[1].get_int_attribute("oiio:UnassociatedAlpha", 0) == 0
    image = read_image(path)
    np.testing.assert_allclose(image.pixels, [[[0.25, 0.25, 0.25, 0.5]]], atol=3e-3)


def test_alpha_channel_named_alpha_is_found_wherever_it_is(tmp_path):
    rgba = _associated_rgba()
    names = ("alpha", "R", "G", "B")
    write_image(tmp_path / "sky.exr", rgba[..., [3, 0, 1, 2]], channel_names=names, dtype="float")
    image = read_image(tmp_path / "sky.exr")
    # OpenImageIO lists EXR channels in its canonical order, RGB before alpha.
    assert image.channel_names[image.alpha_channel] == "alpha"
    by_name = {name: image.pixels[..., index] for index, name in enumerate(image.channel_names)}
    for index, name in enumerate(("R", "G", "B", "alpha")):
        np.testing.assert_array_equal(by_name[name], rgba[..., index])


def test_rgb_image_has_no_alpha(tmp_path):
    write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32))
    assert read_image(tmp_path / "sky.exr").alpha_channel is None


# --- the OpenEXR envmap attribute -----------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "exr_value"), [("latlong", OpenEXR.ENVMAP_LATLONG), ("cube", OpenEXR.ENVMAP_CUBE)]
)
def test_envmap_attribute_is_written_as_openexr_reads_it(tmp_path, kind, exr_value):
    pixels = _hdr_image((12, 2, 3))
    write_image(tmp_path / "env.exr", pixels, envmap_attribute=kind)
    assert _exr_header(tmp_path / "env.exr")["envmap"] == exr_value
    with OpenEXR.File(str(tmp_path / "env.exr")) as exr_file:
        assert exr_file.channels()["RGB"].pixels.shape == (12, 2, 3)
    image = read_image(tmp_path / "env.exr")
    assert image.envmap_attribute == kind
    np.testing.assert_allclose(image.pixels, pixels, rtol=HALF_EPSILON)


@pytest.mark.parametrize(
    ("exr_value", "kind"), [(OpenEXR.ENVMAP_LATLONG, "latlong"), (OpenEXR.ENVMAP_CUBE, "cube")]
)
def test_envmap_attribute_written_by_openexr_is_reported(tmp_path, exr_value, kind):
    path = tmp_path / "env.exr"
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "envmap": exr_value,
    }
    with OpenEXR.File(header, {"RGB": np.ones((12, 2, 3), np.float32)}) as exr_file:
        exr_file.write(str(path))
    image = read_image(path)
    assert image.envmap_attribute == kind
    assert not {"envmap", "textureformat"} & set(image.metadata)


def test_envmap_marked_exr_is_complete_when_close_returns(tmp_path):
    # Without the single-level hint, OpenImageIO waits for MIP levels and leaves the file empty.
    path = tmp_path / "env.exr"
    spec = oiio.ImageSpec(4, 2, 3, "half")
    mark_envmap(spec, "latlong")
    image_output = oiio.ImageOutput.create("openexr")
    assert image_output.open(str(path), spec)
    assert image_output.write_image(np.ones((2, 4, 3), np.float32))
    assert image_output.close()
    assert _exr_header(path)["envmap"] == OpenEXR.ENVMAP_LATLONG
    del image_output


def test_no_envmap_attribute_unless_asked(tmp_path):
    write_image(tmp_path / "plain.exr", np.ones((2, 4, 3), np.float32))
    assert "envmap" not in _exr_header(tmp_path / "plain.exr")
    assert read_image(tmp_path / "plain.exr").envmap_attribute is None


def test_envmap_attribute_is_ignored_by_formats_without_it(tmp_path):
    write_image(tmp_path / "env.png", np.ones((2, 4, 3), np.float32), envmap_attribute="latlong")
    assert read_image(tmp_path / "env.png").envmap_attribute is None


def test_unknown_envmap_attribute_is_refused(tmp_path):
    pixels = np.ones((2, 4, 3), np.float32)
    expected = r"env\.exr: .*'latlong', 'cube'.*got 'sphere'"
    with pytest.raises(ImageIOError, match=expected) as excinfo:
        write_image(tmp_path / "env.exr", pixels, envmap_attribute="sphere")
    _single_line_error(excinfo)
    assert _listing(tmp_path) == []


# --- compression ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "exr_value"),
    [
        (None, OpenEXR.ZIP_COMPRESSION),
        ("zip", OpenEXR.ZIP_COMPRESSION),
        ("piz", OpenEXR.PIZ_COMPRESSION),
        ("dwaa", OpenEXR.DWAA_COMPRESSION),
        ("none", OpenEXR.NO_COMPRESSION),
        ("rle", OpenEXR.RLE_COMPRESSION),
        ("b44", OpenEXR.B44_COMPRESSION),
    ],
)
def test_exr_compression_by_name(tmp_path, name, exr_value):
    write_image(tmp_path / "sky.exr", _hdr_image(), compression=name)
    assert _exr_header(tmp_path / "sky.exr")["compression"] == exr_value


def test_tiff_compression_by_name(tmp_path):
    write_image(tmp_path / "sky.tif", np.ones((2, 4, 3), np.float32), compression="lzw")
    _, spec = _oiio_raw(tmp_path / "sky.tif")
    assert spec.get_string_attribute("compression") == "lzw"


def test_unknown_compression_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.exr: .*compression 'lz4'.*'zip', .*'piz'"):
        write_image(tmp_path / "sky.exr", _hdr_image(), compression="lz4")


def test_compression_for_a_format_without_choice_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.png: .*compression 'zip'.*no compression choice"):
        write_image(tmp_path / "sky.png", np.ones((2, 4, 3), np.float32), compression="zip")


# --- metadata -------------------------------------------------------------------------


def test_exr_metadata_round_trip(tmp_path):
    metadata = {
        "ImageDescription": "a clear sky",
        "Copyright": "CC0",
        "studio:shot": "sh010",
        "studio:take": 3,
        "studio:exposure": 2.5,
        "studio:sun": (0.25, 0.5, 0.75),
        "studio:size": (2048, 1024),
    }
    write_image(tmp_path / "sky.exr", _hdr_image(), metadata=metadata)
    carried = read_image(tmp_path / "sky.exr").metadata
    assert {name: carried[name] for name in metadata} == metadata


def test_png_metadata_round_trip_keeps_strings(tmp_path):
    metadata = {"ImageDescription": "a clear sky", "Artist": "someone", "studio:shot": "sh010"}
    write_image(tmp_path / "sky.png", np.ones((2, 4, 3), np.float32), metadata=metadata)
    assert read_image(tmp_path / "sky.png").metadata == metadata


def test_metadata_survives_a_conversion_between_formats(tmp_path):
    pixels = np.ones((2, 4, 3), np.float32)
    write_image(tmp_path / "sky.tif", pixels, metadata={"Artist": "someone"})
    source = read_image(tmp_path / "sky.tif")
    write_image(tmp_path / "sky.exr", source.pixels, metadata=source.metadata)
    assert read_image(tmp_path / "sky.exr").metadata["Artist"] == "someone"


@pytest.mark.parametrize("name", ["sky.exr", "sky.tif", "sky.png", "sky.jpg", "sky.hdr"])
def test_technical_attributes_are_not_carried(tmp_path, name):
    write_image(tmp_path / name, np.ones((2, 4, 3), np.float32), envmap_attribute="latlong")
    metadata = read_image(tmp_path / name).metadata
    technical = re.compile(
        r"^(oiio:|openexr:|tiff:|png:|jpeg:|compression$|planarconfig$|textureformat$|"
        r"Orientation$|PixelAspectRatio$|screenWindow)"
    )
    assert [key for key in metadata if technical.match(key)] == []


def test_technical_metadata_on_write_does_not_override_options(tmp_path):
    metadata = {"compression": "none", "oiio:x": 1}
    write_image(tmp_path / "sky.exr", _hdr_image(), compression="piz", metadata=metadata)
    assert _exr_header(tmp_path / "sky.exr")["compression"] == OpenEXR.PIZ_COMPRESSION


def test_unsupported_metadata_value_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.exr: metadata 'studio:notes' .*got dict"):
        write_image(tmp_path / "sky.exr", _hdr_image(), metadata={"studio:notes": {"a": 1}})
    assert _listing(tmp_path) == []


# --- read errors ----------------------------------------------------------------------


def test_reading_a_missing_file_names_it(tmp_path):
    expected = r"nowhere\.exr: cannot read image: .*no such file"
    with pytest.raises(ImageIOError, match=expected) as excinfo:
        read_image(tmp_path / "nowhere.exr")
    _single_line_error(excinfo)


def test_reading_a_directory_names_it(tmp_path):
    (tmp_path / "folder.exr").mkdir()
    with pytest.raises(ImageIOError, match=r"folder\.exr: cannot read image: .*found a directory"):
        read_image(tmp_path / "folder.exr")


def test_reading_a_directory_without_extension_says_it_is_a_directory(tmp_path):
    (tmp_path / "maps").mkdir()
    with pytest.raises(ImageIOError) as excinfo:
        read_image(tmp_path / "maps")
    assert _single_line_error(excinfo) == (f"{tmp_path / 'maps'}: cannot read image: expected a "
                                           "file, found a directory")


def test_reading_an_unsupported_extension_lists_the_supported_ones(tmp_path):
    (tmp_path / "sky.bmp").write_bytes(b"BM")
    expected = r"sky\.bmp: cannot read image: .*'\.bmp'.*\.exr, \.hdr"
    with pytest.raises(ImageIOError, match=expected) as excinfo:
        read_image(tmp_path / "sky.bmp")
    _single_line_error(excinfo)


def test_reading_a_file_without_extension_is_refused(tmp_path):
    (tmp_path / "sky").write_bytes(b"")
    expected = r"sky: cannot read image: unsupported file type \(no extension\)"
    with pytest.raises(ImageIOError, match=expected):
        read_image(tmp_path / "sky")


def test_reading_a_file_that_is_not_an_image(tmp_path):
    (tmp_path / "fake.exr").write_bytes(b"this is not an image" * 8)
    expected = r"fake\.exr: cannot read image: expected a valid OpenEXR file.*\(OpenImageIO: "
    with pytest.raises(ImageIOError, match=expected) as excinfo:
        read_image(tmp_path / "fake.exr")
    _single_line_error(excinfo)


@pytest.mark.parametrize(
    ("name", "dtype"),
    [("sky.exr", "half"), ("sky.png", "uint8"), ("sky.jpg", "uint8"), ("sky.tif", "uint16"),
     ("sky.hdr", "float")],
)
def test_reading_a_truncated_file_fails(tmp_path, name, dtype):
    path = tmp_path / name
    write_image(path, _rng(2).random((64, 128, 3), dtype=np.float32), dtype=dtype)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    problem = r": cannot read image: file is truncated or corrupt \(OpenImageIO: .+\)$"
    expected = re.escape(name) + problem
    with pytest.raises(ImageIOError, match=expected) as excinfo:
        read_image(path)
    _single_line_error(excinfo)


def test_a_damaged_png_leaves_no_libpng_lines_on_stderr(tmp_path):
    """libpng prints its errors itself; only envmap's one-line error may reach the user."""
    path = tmp_path / "sky.png"
    write_image(path, _rng(2).random((16, 32, 3), dtype=np.float32))
    path.write_bytes(path.read_bytes()[:64])
    code = ("import sys\nfrom envmap.io import read_image\n"
            f"try:\n    read_image({str(path)!r})\n"
            "except OSError as error:\n    print(error)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=False)
    assert done.returncode == 0
    assert done.stderr == ""
    assert done.stdout.startswith(f"{path}: cannot read image: ")
    assert len(done.stdout.strip().splitlines()) == 1


def test_other_stderr_output_during_a_read_is_passed_on(capfd, tmp_path):
    import envmap.io._oiio as oiio_module

    with oiio_module._native_stderr_captured() as native:
        os.write(2, b"libpng warning: noise\nsomething else\n")
    assert native == ["libpng warning: noise"]
    assert capfd.readouterr().err == "something else\n"


def test_an_image_too_large_for_memory_is_refused_before_reading(tmp_path, monkeypatch):
    import envmap.limits
    from envmap.errors import ResourceError

    path = tmp_path / "sky.exr"
    write_image(path, np.ones((64, 128, 3), np.float32))
    monkeypatch.setattr(envmap.limits, "available_memory", lambda: 100_000)
    with pytest.raises(ResourceError) as excinfo:
        read_image(path)
    message = _single_line_error(excinfo)
    assert message.startswith(f"{path}: cannot read image: a 128x64 image with 3 channels "
                              "needs ")


def test_image_io_error_is_an_os_error():
    assert issubclass(ImageIOError, OSError)


# --- write errors ---------------------------------------------------------------------


def test_writing_an_unknown_extension_lists_the_supported_ones(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.webp: cannot write image: .*'\.webp'") as excinfo:
        write_image(tmp_path / "sky.webp", np.ones((2, 4, 3), np.float32))
    assert ", ".join(SUPPORTED_EXTENSIONS) in _single_line_error(excinfo)
    assert _listing(tmp_path) == []


@pytest.mark.parametrize(
    ("name", "dtype", "allowed"),
    [
        ("sky.jpg", "uint16", "'uint8'"),
        ("sky.hdr", "half", "'float'"),
        ("sky.exr", "uint8", "'half', 'float'"),
        ("sky.png", "float", "'uint8', 'uint16'"),
        ("sky.tif", "half", "'uint16', 'uint8', 'float'"),
    ],
)
def test_writing_an_unsupported_dtype_is_refused(tmp_path, name, dtype, allowed):
    expected = rf"{re.escape(name)}: .*dtype '{dtype}'; expected one of {allowed}$"
    with pytest.raises(ImageIOError, match=expected):
        write_image(tmp_path / name, np.ones((2, 4, 3), np.float32), dtype=dtype)
    assert _listing(tmp_path) == []


@pytest.mark.parametrize(
    ("name", "channels"),
    [("sky.jpg", 4), ("sky.jpg", 2), ("sky.hdr", 4), ("sky.hdr", 1), ("sky.png", 5)],
)
def test_writing_a_channel_count_the_format_cannot_store_is_refused(tmp_path, name, channels):
    with pytest.raises(ImageIOError, match=rf"{re.escape(name)}: .*with {channels} channels"):
        write_image(tmp_path / name, np.ones((2, 4, channels), np.float32))


@pytest.mark.parametrize("shape", [(4,), (2, 3, 4, 5), (0, 4, 3)])
def test_writing_pixels_of_the_wrong_shape_is_refused(tmp_path, shape):
    with pytest.raises(ImageIOError, match=r"sky\.exr: .*`pixels` must have shape"):
        write_image(tmp_path / "sky.exr", np.ones(shape, np.float32))


def test_writing_integer_pixels_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.png: .*linear float values.*got a uint8 array"):
        write_image(tmp_path / "sky.png", np.full((2, 4, 3), 255, np.uint8))


def test_writing_with_the_wrong_number_of_channel_names_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.exr: .*must name 3 channels; got 2"):
        write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32), channel_names=("R", "G"))


def test_writing_with_an_alpha_index_out_of_range_is_refused(tmp_path):
    with pytest.raises(ImageIOError, match=r"sky\.exr: .*`alpha_channel` .*\[0, 2\]; got 3"):
        write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32), alpha_channel=3)


def test_writing_into_a_missing_directory_names_it(tmp_path):
    target = tmp_path / "missing" / "sky.exr"
    expected = rf"sky\.exr: .*directory '{re.escape(str(target.parent))}' does not exist"
    with pytest.raises(ImageIOError, match=expected):
        write_image(target, np.ones((2, 4, 3), np.float32))
    assert _listing(tmp_path) == []


def test_writing_over_an_existing_file_needs_overwrite(tmp_path):
    target = tmp_path / "out.png"
    target.write_bytes(b"precious")
    expected = (r"out\.png: output exists; pass overwrite=True, or --overwrite on the command "
                r"line, to replace it")
    with pytest.raises(OutputExistsError, match=expected):
        write_image(target, np.ones((2, 4, 3), np.float32))
    assert target.read_bytes() == b"precious"
    assert _listing(tmp_path) == ["out.png"]


def test_a_caller_names_its_own_way_to_overwrite(tmp_path):
    target = tmp_path / "out.png"
    target.write_bytes(b"precious")
    with pytest.raises(OutputExistsError) as excinfo:
        atomic_module.check_targets([target], overwrite=False, overwrite_hint="use --overwrite")
    assert str(excinfo.value) == f"{target}: output exists; use --overwrite"


def test_overwrite_replaces_an_existing_file(tmp_path):
    target = tmp_path / "out.png"
    target.write_bytes(b"old")
    write_image(target, np.ones((2, 4, 3), np.float32), overwrite=True)
    assert read_image(target).pixels.shape == (2, 4, 3)
    assert _listing(tmp_path) == ["out.png"]


def test_writing_onto_a_directory_is_refused_even_with_overwrite(tmp_path):
    (tmp_path / "out.exr").mkdir()
    with pytest.raises(ImageIOError, match=r"out\.exr: .*found a directory"):
        write_image(tmp_path / "out.exr", np.ones((2, 4, 3), np.float32), overwrite=True)


def test_writing_onto_a_directory_without_extension_says_it_is_a_directory(tmp_path):
    (tmp_path / "out").mkdir()
    with pytest.raises(ImageIOError) as excinfo:
        write_image(tmp_path / "out", np.ones((2, 4, 3), np.float32))
    assert _single_line_error(excinfo) == (f"{tmp_path / 'out'}: cannot write image: expected a "
                                           "file path, found a directory")


def test_writing_into_a_file_as_directory_says_what_it_found(tmp_path):
    (tmp_path / "f").write_bytes(b"")
    with pytest.raises(ImageIOError, match=r"expected an output directory '.*f', found a file"):
        write_image(tmp_path / "f" / "sky.exr", np.ones((2, 4, 3), np.float32))
    assert _listing(tmp_path) == ["f"]


# --- atomicity ------------------------------------------------------------------------


def _failing_on_call(monkeypatch, module, name: str, failing_call: int) -> list:
    """Wrap module.name so that its `failing_call`-th call (1-based) raises; return the call log."""
    real = getattr(module, name)
    calls: list = []

    def wrapper(*args, **kwargs):
        calls.append(args)
        if len(calls) == failing_call:
            raise ImageIOError("injected failure")
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return calls


def test_temporary_file_is_hidden_next_to_the_target_with_its_extension(tmp_path, monkeypatch):
    calls = _failing_on_call(monkeypatch, write_module, "write_raw", failing_call=0)
    write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32))
    temporary = Path(calls[0][0])
    assert temporary.parent == tmp_path
    assert re.fullmatch(r"\.sky\.tmp-[0-9a-f]+\.exr", temporary.name)
    assert calls[0][1] == "openexr"
    assert _listing(tmp_path) == ["sky.exr"]


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    real_write = write_module.write_raw

    def write_then_fail(path, *args):
        real_write(path, *args)
        raise ImageIOError("injected failure after the temporary file was written")

    monkeypatch.setattr(write_module, "write_raw", write_then_fail)
    with pytest.raises(ImageIOError, match="injected"):
        write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32))
    assert _listing(tmp_path) == []


def test_openimageio_failure_is_reported_and_leaves_no_file(tmp_path, monkeypatch):
    # An OpenEXR spec that OpenImageIO refuses to open: a tile size of -1.
    real_spec = write_module._image_spec

    def broken_spec(*args):
        spec = real_spec(*args)
        spec.tile_width = spec.tile_height = -1
        return spec

    monkeypatch.setattr(write_module, "_image_spec", broken_spec)
    with pytest.raises(ImageIOError, match=r"sky\.exr: cannot write image: .*\(OpenImageIO: .+\)"):
        write_image(tmp_path / "sky.exr", np.ones((2, 4, 3), np.float32))
    assert _listing(tmp_path) == []


def test_written_file_gets_the_usual_permissions(tmp_path):
    umask = os.umask(0)
    os.umask(umask)
    write_image(tmp_path / "sky.png", np.ones((2, 4, 3), np.float32))
    assert (tmp_path / "sky.png").stat().st_mode & 0o777 == 0o666 & ~umask


def _faces(count: int = 6) -> dict:
    return {f"sky_{index}.exr": np.full((4, 4, 3), index, np.float32) for index in range(count)}


@pytest.mark.parametrize("as_pairs", [False, True])
def test_write_images_writes_every_file(tmp_path, as_pairs):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    write_images(list(faces.items()) if as_pairs else faces, envmap_attribute="cube", dtype="float")
    assert _listing(tmp_path) == sorted(path.name for path in faces)
    for path, pixels in faces.items():
        image = read_image(path)
        np.testing.assert_array_equal(image.pixels, pixels)
        assert image.envmap_attribute == "cube"


def test_write_images_writes_nothing_if_one_target_exists(tmp_path):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    (tmp_path / "sky_4.exr").write_bytes(b"precious")
    with pytest.raises(OutputExistsError, match=r"sky_4\.exr: output exists"):
        write_images(faces)
    assert _listing(tmp_path) == ["sky_4.exr"]
    assert (tmp_path / "sky_4.exr").read_bytes() == b"precious"


def test_write_images_with_overwrite_replaces_existing_targets(tmp_path):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    (tmp_path / "sky_4.exr").write_bytes(b"old")
    write_images(faces, overwrite=True)
    np.testing.assert_array_equal(read_image(tmp_path / "sky_4.exr").pixels, 4)


def test_write_images_leaves_nothing_if_one_write_fails(tmp_path, monkeypatch):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    _failing_on_call(monkeypatch, write_module, "write_raw", failing_call=5)
    with pytest.raises(ImageIOError, match="injected"):
        write_images(faces)
    assert _listing(tmp_path) == []


def test_write_images_removes_new_targets_if_a_rename_fails(tmp_path, monkeypatch):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    real_replace = os.replace
    renames: list = []

    def replace_then_fail(source, target):
        renames.append(target)
        if len(renames) == 4:
            raise PermissionError(13, "Permission denied")
        real_replace(source, target)

    monkeypatch.setattr(atomic_module.os, "replace", replace_then_fail)
    expected = r"sky_3\.exr: cannot write image: cannot rename .*Permission denied"
    with pytest.raises(ImageIOError, match=expected):
        write_images(faces)
    assert _listing(tmp_path) == []


def test_write_images_validates_every_item_before_writing(tmp_path):
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    faces[tmp_path / "sky_5.jpg"] = np.ones((4, 4, 3), np.float32)
    with pytest.raises(ImageIOError, match=r"sky_5\.jpg: .*dtype 'float'"):
        write_images(faces, dtype="float")
    assert _listing(tmp_path) == []


def test_write_images_refuses_the_same_target_twice(tmp_path):
    target = tmp_path / "a.exr"
    items = [(target, np.ones((2, 2, 3))), (str(target), np.zeros((2, 2, 3)))]
    with pytest.raises(ImageIOError, match=r"a\.exr: .*same file is given twice"):
        write_images(items)
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("raised", [KeyboardInterrupt, SystemExit])
def test_an_interrupted_write_leaves_no_file(tmp_path, monkeypatch, raised):
    real_write = write_module.write_raw

    def write_then_interrupt(path, *args):
        real_write(path, *args)
        assert any(name.startswith(".sky_") for name in os.listdir(tmp_path))  # staged
        raise raised()

    monkeypatch.setattr(write_module, "write_raw", write_then_interrupt)
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    with pytest.raises(raised):
        write_images(faces)
    assert _listing(tmp_path) == []


def test_a_signal_during_the_renames_comes_after_all_of_them(tmp_path, monkeypatch):
    """Ctrl-C between two renames of a cube's faces: all six land, then the interrupt."""
    faces = {tmp_path / name: pixels for name, pixels in _faces().items()}
    real_replace = os.replace
    renames: list = []

    def replace_and_signal(source, target):
        renames.append(target)
        real_replace(source, target)
        if len(renames) == 2:
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(atomic_module.os, "replace", replace_and_signal)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            write_images(faces)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(renames) == 6
    assert _listing(tmp_path) == sorted(path.name for path in faces)
    assert signal.getsignal(signal.SIGINT) is previous


def test_signal_handlers_are_restored_after_a_write(tmp_path):
    before = [signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)]
    write_image(tmp_path / "sky.exr", np.ones((2, 2, 3), np.float32))
    assert [signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)] == before


# --- full disks -------------------------------------------------------------------------


def _statvfs_with_free_blocks(free_blocks: int):
    real = os.statvfs

    def statvfs(path):
        stats = real(path)
        return os.statvfs_result((stats.f_bsize, stats.f_frsize, stats.f_blocks, free_blocks,
                                  free_blocks, stats.f_files, stats.f_ffree, stats.f_favail,
                                  stats.f_flag, stats.f_namemax))

    return statvfs


def _assert_disk_full(excinfo, target: Path) -> None:
    message = _single_line_error(excinfo)
    assert message.startswith(f"{target}: cannot write image: disk full: ")
    assert f"no space left on the device holding '{target.parent}'" in message
    assert excinfo.value.errno == errno.ENOSPC


@pytest.mark.parametrize("name", ["sky.exr", "sky.png", "sky.tif", "sky.hdr"])
def test_a_write_that_fails_on_a_full_device_says_disk_full(tmp_path, monkeypatch, name):
    """OpenImageIO's writers report a full disk as a failed write (PNG only in has_error)."""
    image_output_create = oiio.ImageOutput.create

    class FailingOutput:
        """An ImageOutput whose pixels do not all reach the disk, as on ENOSPC."""

        def __init__(self, real):
            self.real = real
            self.has_error = False

        def open(self, path, spec):
            return self.real.open(path, spec)

        def write_image(self, pixels):
            self.real.write_image(pixels)
            self.has_error = True  # PNG: True is returned, the error only recorded
            return name != "sky.exr"  # others: False

        def geterror(self):
            return "Write error at position 4096, could only write 0/128 bytes"

        def close(self):
            return self.real.close()

    monkeypatch.setattr(oiio.ImageOutput, "create",
                        lambda fmt: FailingOutput(image_output_create(fmt)))
    monkeypatch.setattr(atomic_module.os, "statvfs", _statvfs_with_free_blocks(0))
    with pytest.raises(ImageIOError) as excinfo:
        write_image(tmp_path / name, np.ones((4, 4, 3), np.float32))
    _assert_disk_full(excinfo, tmp_path / name)
    assert "could only write" in str(excinfo.value)
    assert _listing(tmp_path) == []


def test_a_failed_write_with_room_left_is_not_called_disk_full(tmp_path, monkeypatch):
    image_output_create = oiio.ImageOutput.create

    class FailingOutput:
        def __init__(self, real):
            self.real = real
            self.has_error = True

        def open(self, path, spec):
            return self.real.open(path, spec)

        def write_image(self, pixels):
            return True

        def geterror(self):
            return "some decoder trouble"

        def close(self):
            return self.real.close()

    monkeypatch.setattr(oiio.ImageOutput, "create",
                        lambda fmt: FailingOutput(image_output_create(fmt)))
    with pytest.raises(ImageIOError, match=r"cannot write the pixels \(OpenImageIO: some") as info:
        write_image(tmp_path / "sky.png", np.ones((4, 4, 3), np.float32))
    assert "disk full" not in str(info.value)
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("call", ["open", "replace"])
def test_enospc_from_the_system_says_disk_full(tmp_path, monkeypatch, call):
    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic_module.os, call, no_space)
    with pytest.raises(ImageIOError) as excinfo:
        write_image(tmp_path / "sky.exr", np.ones((4, 4, 3), np.float32))
    _assert_disk_full(excinfo, tmp_path / "sky.exr")
    monkeypatch.undo()
    assert _listing(tmp_path) == []


def test_a_jpeg_is_refused_before_writing_when_it_may_not_fit(tmp_path, monkeypatch):
    """libjpeg ends the process on a full disk, so the room is checked first."""
    monkeypatch.setattr(atomic_module.os, "statvfs", _statvfs_with_free_blocks(8))
    with pytest.raises(ImageIOError) as excinfo:
        write_image(tmp_path / "sky.jpg", np.ones((4, 4, 3), np.float32))
    _assert_disk_full(excinfo, tmp_path / "sky.jpg")
    monkeypatch.undo()
    assert _listing(tmp_path) == []


@pytest.fixture
def tiny_filesystem(tmp_path):
    """A 1 MiB tmpfs, where root may mount one; else the test is skipped."""
    mount = tmp_path / "tiny"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


@pytest.mark.parametrize("name", ["sky.exr", "sky.png", "sky.tif", "sky.hdr", "sky.jpg"])
def test_a_really_full_disk_says_disk_full_and_leaves_nothing(tiny_filesystem, name):
    pixels = _rng(3).random((512, 1024, 3), dtype=np.float32)
    with pytest.raises(ImageIOError) as excinfo:
        write_image(tiny_filesystem / name, pixels, dtype="float" if name == "sky.exr" else None,
                    compression="none" if name in ("sky.exr", "sky.tif") else None)
    _assert_disk_full(excinfo, tiny_filesystem / name)
    assert _listing(tiny_filesystem) == []


# --- float16 range --------------------------------------------------------------------


def test_half_output_clamps_to_65504_with_one_warning(tmp_path):
    pixels = np.array([[[1e5, -2e5, 7e4], [65504.0, np.inf, 1.0]]], np.float32)
    expected = (r"sky\.exr: 3 values beyond the float16 range were clamped to \+-65504; write "
                r"float samples \(dtype='float', or --dtype float on the command line\) to keep")
    with pytest.warns(EnvmapWarning, match=expected) as record:
        write_image(tmp_path / "sky.exr", pixels)
    assert len(record) == 1
    stored = read_image(tmp_path / "sky.exr").pixels
    np.testing.assert_array_equal(stored, [[[65504.0, -65504.0, 65504.0], [65504.0, np.inf, 1.0]]])


def test_half_clamp_warning_points_at_the_caller(tmp_path):
    with pytest.warns(EnvmapWarning) as record:
        write_image(tmp_path / "sky.exr", np.full((1, 1, 3), 1e6, np.float32))
    assert record[0].filename == __file__


def test_half_clamp_warning_as_error_writes_nothing(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnvmapWarning)
        with pytest.raises(EnvmapWarning):
            write_image(tmp_path / "sky.exr", np.full((1, 1, 3), 1e6, np.float32))
    assert _listing(tmp_path) == []


def test_float_output_keeps_large_values_without_warning(tmp_path):
    pixels = np.full((1, 1, 3), 1e6, np.float32)
    write_image(tmp_path / "sky.exr", pixels, dtype="float")
    np.testing.assert_array_equal(read_image(tmp_path / "sky.exr").pixels, pixels)


# --- package hygiene ------------------------------------------------------------------


def test_importing_envmap_io_does_not_import_numba():
    code = "import sys, envmap.io; sys.exit('numba' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0

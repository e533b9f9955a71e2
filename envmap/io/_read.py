"""Reading an image file into linear float32 pixels: :func:`read_image`."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
from numpy.typing import NDArray

from envmap.errors import ImageIOError
from envmap.io._colour import (
    MAX_CODE,
    associate_alpha,
    decode_codes,
    decode_colour,
    dissociate_alpha,
)
from envmap.io._exr_attributes import EnvmapKind, envmap_kind_of
from envmap.io._formats import format_for_path
from envmap.io._metadata import MetadataValue, carried_metadata
from envmap.io._oiio import RawImage, read_raw

__all__ = ["ImageData", "read_image", "channel_named_alpha"]

ALPHA_NAMES = ("a", "alpha")
"""Lower-case channel names taken to be alpha when the file does not say."""


@dataclass(frozen=True, eq=False)
class ImageData:
    """An image read from a file.

    Attributes
    ----------
    pixels : (H, W, C) float32 ndarray, C-contiguous
        Linear values. With an alpha channel, colour is associated
        (premultiplied) with alpha, as in OpenEXR.
    channel_names : tuple of str
        One name per channel ("R", "G", "B", "A", "Y", ...).
    alpha_channel : int or None
        Index of the alpha channel, or None when there is none.
    file_format : str
        "openexr", "hdr", "png", "jpeg" or "tiff".
    source_dtype : str
        The file's pixel type: "half", "float", "uint8", "uint16", ...
    metadata : dict of str to str, int, float or tuple
        The file's descriptive attributes, which :func:`write_image`
        accepts back; per-file technical ones are left out.
    envmap_attribute : {"latlong", "cube"} or None
        The environment-map kind the file declares (OpenEXR's ``envmap``
        header attribute), or None.
    """

    pixels: NDArray[np.float32]
    channel_names: tuple[str, ...]
    alpha_channel: int | None
    file_format: str
    source_dtype: str
    metadata: dict[str, MetadataValue] = field(default_factory=dict)
    envmap_attribute: EnvmapKind | None = None


def _check_is_file(path: Path) -> None:
    """Raise unless `path` is an existing file."""
    if path.is_dir():
        raise ImageIOError(f"{path}: cannot read image: expected a file, found a directory")
    if not path.exists():
        raise ImageIOError(f"{path}: cannot read image: expected an image file, found no such file")


def channel_named_alpha(names: tuple[str, ...]) -> int | None:
    """Return the index of the first channel named A or alpha (any case), or None."""
    return next((index for index, name in enumerate(names) if name.lower() in ALPHA_NAMES), None)


def _alpha_channel(raw: RawImage) -> int | None:
    """Return the alpha channel's index: the file's own, else a channel named A or alpha."""
    if raw.spec.alpha_channel >= 0:
        return raw.spec.alpha_channel
    return channel_named_alpha(tuple(raw.spec.channelnames))


def _integer_codes(raw: RawImage) -> NDArray[np.integer]:
    """The pixels of an 8- or 16-bit file, which OpenImageIO gives as integer codes."""
    if not np.issubdtype(raw.pixels.dtype, np.integer):  # pragma: no cover - read_raw's promise
        raise TypeError(f"expected integer codes, got {raw.pixels.dtype}")
    return cast("NDArray[np.integer]", raw.pixels)


def _decoded_codes(raw: RawImage, alpha_channel: int | None, srgb: bool) -> NDArray[np.float32]:
    """Return the integer file's pixels as float32 with straight alpha, colour decoded if `srgb`."""
    codes = _integer_codes(raw)
    if alpha_channel is None or raw.straight_alpha:
        return decode_codes(codes, raw.source_dtype, srgb=srgb, alpha_channel=alpha_channel)
    # Associated alpha on encoded values: dissociate before the curve, which
    # only applies to straight colour.
    associated = decode_codes(codes, raw.source_dtype, srgb=False, alpha_channel=None)
    straight = dissociate_alpha(associated, alpha_channel)
    return decode_colour(straight, alpha_channel) if srgb else straight


def _linear_pixels(raw: RawImage, alpha_channel: int | None, srgb: bool) -> NDArray[np.float32]:
    """Return the file's pixels as linear float32 with associated alpha."""
    if raw.source_dtype in MAX_CODE:
        pixels = _decoded_codes(raw, alpha_channel, srgb)
        straight = True
    else:
        pixels = raw.pixels.astype(np.float32, copy=False)
        straight = raw.straight_alpha
    if straight and alpha_channel is not None:
        pixels = associate_alpha(pixels, alpha_channel)
    return np.ascontiguousarray(pixels, dtype=np.float32)


def read_image(path: str | os.PathLike[str], *, linear: bool | None = None) -> ImageData:
    """Read an image file into linear float32 pixels.

    Parameters
    ----------
    path : str or PathLike
        An OpenEXR (.exr), Radiance HDR (.hdr), PNG (.png), JPEG (.jpg,
        .jpeg) or TIFF (.tif, .tiff) file. Only the first subimage, at full
        resolution, is read.
    linear : bool or None, optional
        How to interpret 8- and 16-bit integer files. None (the default)
        and False: they are sRGB-encoded, and their colour channels are
        decoded with the exact IEC 61966-2-1 curve. True: their codes are
        already linear and are only scaled to [0, 1]. Float files (OpenEXR,
        Radiance HDR, float TIFF) are linear and returned unchanged whatever
        `linear` is; ``linear=False`` does not sRGB-decode them. Alpha is
        never passed through the curve.

    Returns
    -------
    ImageData
        ``pixels`` is an (H, W, C) float32 C-contiguous array. Colour is
        associated with alpha: straight-alpha files (PNG, and TIFF written
        that way) are premultiplied after linearisation.

    Raises
    ------
    ImageIOError
        The path is missing or is a directory, its extension is not
        supported, or the file is not a valid image of its format, or is
        truncated or corrupt. The message is one line naming the file.

    Examples
    --------
    >>> image = read_image("sky.exr")  # doctest: +SKIP
    >>> image.pixels.shape, image.envmap_attribute  # doctest: +SKIP
    ((1024, 2048, 3), 'latlong')
    """
    path = Path(path)
    if path.is_dir():  # before the extension: a folder has none, and is no image
        raise ImageIOError(f"{path}: cannot read image: expected a file, found a directory")
    file_format = format_for_path(path, "read")
    _check_is_file(path)
    raw = read_raw(path, file_format.label)
    alpha_channel = _alpha_channel(raw)
    return ImageData(
        pixels=_linear_pixels(raw, alpha_channel, srgb=not linear),
        channel_names=tuple(raw.spec.channelnames),
        alpha_channel=alpha_channel,
        metadata=carried_metadata(raw.spec.extra_attribs),
        envmap_attribute=envmap_kind_of(raw.spec),
        file_format=raw.file_format,
        source_dtype=raw.source_dtype,
    )

"""sRGB transfer curve, integer code conversion and alpha association.

Integer image files (8 and 16 bits per channel) hold sRGB-encoded values;
envmap works on linear values. The curve is the exact piecewise one of
IEC 61966-2-1, and :func:`linear_to_srgb` is its exact inverse on both
pieces. Alpha is never passed through the curve.

Pixels in memory carry associated (premultiplied) alpha, as OpenEXR does.
Straight-alpha files are converted after linearisation on read and before
encoding on write, because associating alpha is only meaningful on linear
values.

References
----------
IEC 61966-2-1:1999, Multimedia systems and equipment - Colour measurement
and management - Part 2-1: Default RGB colour space - sRGB.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "srgb_to_linear",
    "linear_to_srgb",
    "decode_colour",
    "encode_colour",
    "decode_codes",
    "encode_codes",
    "associate_alpha",
    "dissociate_alpha",
]

SRGB_ENCODED_THRESHOLD = 0.04045
"""Encoded value at which the sRGB curve changes from the line to the power."""

SRGB_LINEAR_SLOPE = 12.92
"""Slope of the linear piece near black."""

SRGB_LINEAR_THRESHOLD = SRGB_ENCODED_THRESHOLD / SRGB_LINEAR_SLOPE
"""Linear value at which the curve changes piece (0.0031308049...).

IEC 61966-2-1 rounds it to 0.0031308; the unrounded value makes
:func:`linear_to_srgb` the exact inverse of :func:`srgb_to_linear`.
"""

SRGB_OFFSET = 0.055
"""Offset of the power piece."""

SRGB_GAMMA = 2.4
"""Exponent of the power piece."""

MAX_CODE = {"uint8": 255, "uint16": 65535}
"""Largest integer code of each integer data type envmap reads and writes."""


def _as_float(x: ArrayLike) -> NDArray[np.floating]:
    """Return `x` as a float array, float32 or wider, keeping float64 input's precision."""
    array = np.asarray(x)
    return array.astype(np.result_type(array.dtype, np.float32), copy=False)


def srgb_to_linear(x: ArrayLike) -> NDArray[np.float32]:
    """Decode sRGB-encoded values to linear ones.

    Parameters
    ----------
    x : (...) array_like of float
        Encoded values, nominally in [0, 1]. Values below the threshold,
        negative ones included, follow the linear piece. Computed in
        float64 for float64 input and in float32 otherwise.

    Returns
    -------
    (...) float32 ndarray
        ``x / 12.92`` where ``x <= 0.04045``, else
        ``((x + 0.055) / 1.055) ** 2.4``.

    Examples
    --------
    >>> float(srgb_to_linear(0.5))  # doctest: +ELLIPSIS
    0.214041...
    """
    encoded = _as_float(x)
    base = (np.maximum(encoded, SRGB_ENCODED_THRESHOLD) + SRGB_OFFSET) / (1 + SRGB_OFFSET)
    power = base**SRGB_GAMMA
    linear = np.where(encoded <= SRGB_ENCODED_THRESHOLD, encoded / SRGB_LINEAR_SLOPE, power)
    return linear.astype(np.float32)


def linear_to_srgb(x: ArrayLike) -> NDArray[np.float32]:
    """Encode linear values with the sRGB curve; the inverse of :func:`srgb_to_linear`.

    Parameters
    ----------
    x : (...) array_like of float
        Linear values, nominally in [0, 1]. Values below the threshold,
        negative ones included, follow the linear piece. Computed in
        float64 for float64 input and in float32 otherwise.

    Returns
    -------
    (...) float32 ndarray
        ``12.92 x`` where ``x <= 0.04045 / 12.92``, else
        ``1.055 x ** (1 / 2.4) - 0.055``.

    Examples
    --------
    >>> float(linear_to_srgb(0.214041140))  # doctest: +ELLIPSIS
    0.5...
    """
    linear = _as_float(x)
    root = np.maximum(linear, SRGB_LINEAR_THRESHOLD) ** (1 / SRGB_GAMMA)
    power = (1 + SRGB_OFFSET) * root - SRGB_OFFSET
    encoded = np.where(linear <= SRGB_LINEAR_THRESHOLD, linear * SRGB_LINEAR_SLOPE, power)
    return encoded.astype(np.float32)


@cache
def _decoding_table(dtype: str, srgb: bool) -> NDArray[np.float32]:
    """Return the float32 value of every integer code of `dtype`, read-only.

    Parameters
    ----------
    dtype : {"uint8", "uint16"}
        The integer type whose codes are tabulated.
    srgb : bool
        Whether the codes are sRGB-encoded (True) or linear (False).

    Returns
    -------
    (MAX_CODE[dtype] + 1,) float32 ndarray
        Entry ``k`` is the value of code ``k``.
    """
    normalised = np.arange(MAX_CODE[dtype] + 1, dtype=np.float64) / MAX_CODE[dtype]
    table = srgb_to_linear(normalised) if srgb else normalised.astype(np.float32)
    table.setflags(write=False)
    return table


def decode_colour(values: NDArray[np.float32], alpha_channel: int | None) -> NDArray[np.float32]:
    """Decode every channel but alpha with the sRGB curve.

    Parameters
    ----------
    values : (H, W, C) float32 ndarray
        sRGB-encoded values with straight alpha.
    alpha_channel : int or None
        Index of the alpha channel, copied unchanged.

    Returns
    -------
    (H, W, C) float32 ndarray
        Linear values, a new array.
    """
    linear = srgb_to_linear(values)
    if alpha_channel is not None:
        linear[..., alpha_channel] = values[..., alpha_channel]
    return linear


def encode_colour(values: NDArray[np.float32], alpha_channel: int | None) -> NDArray[np.float32]:
    """Encode every channel but alpha with the sRGB curve.

    Parameters
    ----------
    values : (H, W, C) float32 ndarray
        Linear values with straight alpha.
    alpha_channel : int or None
        Index of the alpha channel, copied unchanged.

    Returns
    -------
    (H, W, C) float32 ndarray
        Encoded values, a new array.
    """
    encoded = linear_to_srgb(values)
    if alpha_channel is not None:
        encoded[..., alpha_channel] = values[..., alpha_channel]
    return encoded


def decode_codes(
    codes: NDArray[np.integer], dtype: str, *, srgb: bool, alpha_channel: int | None
) -> NDArray[np.float32]:
    """Turn integer codes into float32 values in [0, 1].

    Parameters
    ----------
    codes : (H, W, C) uint8 or uint16 ndarray
        The integer pixels of a file.
    dtype : {"uint8", "uint16"}
        The type of `codes`.
    srgb : bool
        Decode every channel but alpha with the sRGB curve (True), or scale
        all codes linearly (False).
    alpha_channel : int or None
        Index of the alpha channel, which is always scaled linearly.

    Returns
    -------
    (H, W, C) float32 ndarray
        Values found in a table, so every code gets the correctly rounded
        float32 value of the curve.
    """
    values = _decoding_table(dtype, srgb)[codes]
    if srgb and alpha_channel is not None:
        values[..., alpha_channel] = _decoding_table(dtype, False)[codes[..., alpha_channel]]
    return values


def encode_codes(
    values: NDArray[np.float32], dtype: str, *, srgb: bool, alpha_channel: int | None
) -> NDArray[np.integer]:
    """Turn float values into integer codes: encode, clip to [0, 1], round.

    Parameters
    ----------
    values : (H, W, C) float32 ndarray
        Linear values with straight alpha.
    dtype : {"uint8", "uint16"}
        The integer type to produce.
    srgb : bool
        Encode every channel but alpha with the sRGB curve (True), or store
        all values linearly (False).
    alpha_channel : int or None
        Index of the alpha channel, which is never encoded.

    Returns
    -------
    (H, W, C) uint8 or uint16 ndarray
        ``round(clip(encoded, 0, 1) * max_code)``, rounding half to even.
    """
    encoded = encode_colour(values, alpha_channel) if srgb else values
    scaled = np.clip(encoded, 0.0, 1.0) * MAX_CODE[dtype]
    return np.rint(scaled).astype(dtype)


def associate_alpha(pixels: NDArray[np.float32], alpha_channel: int) -> NDArray[np.float32]:
    """Multiply every colour channel by alpha, in place.

    Parameters
    ----------
    pixels : (H, W, C) float32 ndarray
        Straight-alpha pixels; overwritten with associated ones.
    alpha_channel : int
        Index of the alpha channel.

    Returns
    -------
    (H, W, C) float32 ndarray
        `pixels`.
    """
    alpha = pixels[..., alpha_channel].copy()
    pixels *= alpha[..., np.newaxis]
    pixels[..., alpha_channel] = alpha
    return pixels


def dissociate_alpha(pixels: NDArray[np.float32], alpha_channel: int) -> NDArray[np.float32]:
    """Divide every colour channel by alpha, into a new array.

    Parameters
    ----------
    pixels : (H, W, C) float32 ndarray
        Associated-alpha pixels; left unchanged.
    alpha_channel : int
        Index of the alpha channel.

    Returns
    -------
    (H, W, C) float32 ndarray
        Straight-alpha pixels. Where alpha is 0 the colour is 0: a fully
        transparent texel has no colour in a straight-alpha file.
    """
    alpha = pixels[..., alpha_channel]
    covered = (alpha > 0)[..., np.newaxis]
    safe_alpha = np.where(alpha > 0, alpha, 1.0).astype(np.float32)[..., np.newaxis]
    straight = np.where(covered, pixels / safe_alpha, 0.0).astype(np.float32)
    straight[..., alpha_channel] = alpha
    return straight

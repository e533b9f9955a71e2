"""KTX 2.0 cube maps: float and packed-float pixels, mip chains, a Data Format Descriptor.

glTF viewers, Vulkan engines and three.js load cube maps from KTX2 files. The
layout follows the KTX 2.0 specification (Khronos, ``ktxspec.adoc``):

* the 12-byte identifier, nine ``uint32`` header fields (``vkFormat``,
  ``typeSize``, width, height, depth 0, layers 0, ``faceCount`` 6, ``levelCount``,
  no supercompression), the index (DFD, key/value data, no supercompression
  global data) and one (offset, length, uncompressed length) per level;
* a Data Format Descriptor with one basic block (Khronos Data Format
  Specification): RGBSDA colour model, BT.709 primaries, linear transfer;
* key/value data ``KTXorientation`` = ``rd`` and ``KTXwriter``;
* the levels, smallest first, each aligned to lcm(texel block size, 4); inside
  a level the faces +X -X +Y -Y +Z -Z (the GL table), rows top to bottom.

Pixel formats: ``R16G16B16A16_SFLOAT`` (``half``), ``R32G32B32A32_SFLOAT``
(``float``), and the 32-bit packed ``B10G11R11_UFLOAT_PACK32`` (``rg11b10``) and
``E5B9G9R9_UFLOAT_PACK32`` (``rgb9e5``), which hold colour without alpha and no
negative values: encoding clamps, and reports how many values it clamped.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ImageIOError
from ._atomic import staged_files
from .dds import check_levels, container_bytes

__all__ = ["Ktx2Cube", "KTX2_FORMATS", "write_ktx2", "read_ktx2", "encode_packed",
           "decode_packed"]

IDENTIFIER = bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
HEADER_BYTES = 80                      # identifier, 9 uint32, index (4 uint32 + 2 uint64)
LEVEL_INDEX_BYTES = 24                 # byteOffset, byteLength, uncompressedByteLength

VK_FORMAT_R16G16B16A16_SFLOAT = 97
VK_FORMAT_R32G32B32A32_SFLOAT = 109
VK_FORMAT_B10G11R11_UFLOAT_PACK32 = 122
VK_FORMAT_E5B9G9R9_UFLOAT_PACK32 = 123

# Khronos Data Format Specification, basic descriptor block
KHR_DF_VENDORID_KHRONOS = 0
KHR_DF_KHR_DESCRIPTORTYPE_BASICFORMAT = 0
KHR_DF_VERSIONNUMBER_1_3 = 2
KHR_DF_MODEL_RGBSDA = 1
KHR_DF_PRIMARIES_BT709 = 1
KHR_DF_TRANSFER_LINEAR = 1
KHR_DF_FLAG_ALPHA_STRAIGHT = 0
CHANNEL_R, CHANNEL_G, CHANNEL_B, CHANNEL_A = 0, 1, 2, 15
QUALIFIER_FLOAT, QUALIFIER_SIGNED, QUALIFIER_EXPONENT = 0x80, 0x40, 0x20
FLOAT_MINUS_ONE, FLOAT_ONE = 0xBF800000, 0x3F800000   # -1.0f and 1.0f, as bits

# the packed formats' largest finite values
MAX_F11 = (2.0 - 2.0 ** -6) * 2.0 ** 15     # 65024
MAX_F10 = (2.0 - 2.0 ** -5) * 2.0 ** 15     # 64512
RGB9E5_MANTISSA_BITS, RGB9E5_BIAS, RGB9E5_MAX_EXPONENT = 9, 15, 31
MAX_RGB9E5 = (2 ** 9 - 1) / 2 ** 9 * 2.0 ** (RGB9E5_MAX_EXPONENT - RGB9E5_BIAS)   # 65408


@dataclass(frozen=True)
class _Sample:
    """One sample of a DFD basic block (Khronos Data Format Specification §5.18)."""

    bit_offset: int
    bit_length: int
    channel: int
    lower: int
    upper: int


@dataclass(frozen=True)
class Ktx2Format:
    """One pixel format envmap writes into KTX2.

    Attributes
    ----------
    name : str
        The ``dtype`` users name it by.
    vk_format : int
        ``VkFormat`` value.
    type_size : int
        The header's ``typeSize``.
    block_bytes : int
        Bytes per texel.
    channels : int
        4 (RGBA) or 3 (packed RGB).
    samples : tuple of _Sample
        The DFD's samples.
    """

    name: str
    vk_format: int
    type_size: int
    block_bytes: int
    channels: int
    samples: tuple[_Sample, ...]


def _float_samples(bits: int) -> tuple[_Sample, ...]:
    signed_float = QUALIFIER_FLOAT | QUALIFIER_SIGNED
    return tuple(_Sample(k * bits, bits, channel | signed_float, FLOAT_MINUS_ONE, FLOAT_ONE)
                 for k, channel in enumerate((CHANNEL_R, CHANNEL_G, CHANNEL_B, CHANNEL_A)))


KTX2_FORMATS: dict[str, Ktx2Format] = {
    f.name: f for f in (
        Ktx2Format("half", VK_FORMAT_R16G16B16A16_SFLOAT, 2, 8, 4, _float_samples(16)),
        Ktx2Format("float", VK_FORMAT_R32G32B32A32_SFLOAT, 4, 16, 4, _float_samples(32)),
        Ktx2Format("rg11b10", VK_FORMAT_B10G11R11_UFLOAT_PACK32, 4, 4, 3, (
            _Sample(0, 11, CHANNEL_R | QUALIFIER_FLOAT, 0, FLOAT_ONE),
            _Sample(11, 11, CHANNEL_G | QUALIFIER_FLOAT, 0, FLOAT_ONE),
            _Sample(22, 10, CHANNEL_B | QUALIFIER_FLOAT, 0, FLOAT_ONE))),
        Ktx2Format("rgb9e5", VK_FORMAT_E5B9G9R9_UFLOAT_PACK32, 4, 4, 3, (
            _Sample(0, 9, CHANNEL_R, 0, 256),
            _Sample(27, 5, CHANNEL_R | QUALIFIER_EXPONENT, RGB9E5_BIAS, RGB9E5_MAX_EXPONENT),
            _Sample(9, 9, CHANNEL_G, 0, 256),
            _Sample(27, 5, CHANNEL_G | QUALIFIER_EXPONENT, RGB9E5_BIAS, RGB9E5_MAX_EXPONENT),
            _Sample(18, 9, CHANNEL_B, 0, 256),
            _Sample(27, 5, CHANNEL_B | QUALIFIER_EXPONENT, RGB9E5_BIAS, RGB9E5_MAX_EXPONENT))),
    )
}
"""``dtype`` -> the KTX2 pixel format written for it."""

_BY_VK = {f.vk_format: f for f in KTX2_FORMATS.values()}


@dataclass(frozen=True)
class Ktx2Cube:
    """A cube map read from a KTX2 file.

    Attributes
    ----------
    levels : list of (6, N, N, 4) float32 arrays
        Mip levels, largest first; faces in the GL table's order and
        orientation; RGBA (alpha 1 for the packed formats).
    dtype : str
        The pixel format's name (a key of :data:`KTX2_FORMATS`).
    metadata : dict of str to str
        The key/value data.
    """

    levels: list[NDArray[np.float32]]
    dtype: str
    metadata: dict[str, str]


# --- packed floats ---------------------------------------------------------------------


def _small_float(values: NDArray[np.float64], mantissa_bits: int) -> NDArray[np.uint32]:
    """Unsigned floats with a 5-bit exponent (bias 15) and ``mantissa_bits``, rounded to even.

    ``values`` are finite, in [0, largest finite value].
    """
    mantissa_scale = 2.0 ** mantissa_bits
    _, exponent = np.frexp(values)                 # values = f * 2^exponent, f in [0.5, 1)
    exponent = np.maximum(exponent - 1, -14)       # unbiased exponent, denormals at -14
    mantissa = np.rint(values / np.exp2(exponent) * mantissa_scale)   # ties to even
    normal = values >= 2.0 ** -14
    # a normal's mantissa holds the implicit one: subtract it; rounding up to 2.0 carries
    carry = normal & (mantissa >= 2 * mantissa_scale)
    exponent = np.where(carry, exponent + 1, exponent)
    mantissa = np.where(carry, mantissa_scale, mantissa)
    fraction = np.where(normal, mantissa - mantissa_scale, mantissa)
    field = np.where(normal | (mantissa >= mantissa_scale), exponent + 15, 0)
    fraction = np.where(~normal & (mantissa >= mantissa_scale), 0, fraction)
    return (field.astype(np.uint32) << mantissa_bits) | fraction.astype(np.uint32)


def _small_float_value(bits: NDArray[np.integer], mantissa_bits: int) -> NDArray[np.float32]:
    exponent = (bits >> mantissa_bits) & 0x1F
    mantissa = (bits & ((1 << mantissa_bits) - 1)).astype(np.float64)
    scale = 2.0 ** mantissa_bits
    value = np.where(exponent == 0, mantissa / scale * 2.0 ** -14,
                     (1 + mantissa / scale) * np.exp2(exponent.astype(np.float64) - 15))
    return value.astype(np.float32)


def _clamp(rgb: NDArray[np.float64], top: float) -> tuple[NDArray[np.float64], int]:
    """Clamp to [0, top] (NaN -> 0); the count of values changed."""
    clean = np.nan_to_num(rgb, nan=0.0, posinf=top, neginf=0.0)
    clamped = np.clip(clean, 0.0, top)
    changed = int(np.count_nonzero((clamped != rgb) | np.isnan(rgb)))
    return clamped, changed


def encode_packed(rgb: NDArray, name: str) -> tuple[NDArray[np.uint32], int]:
    """Pack (..., 3) linear RGB into ``rg11b10`` or ``rgb9e5`` words.

    Returns
    -------
    words : (...) uint32
    clamped : int
        How many values were outside the format's range (negative, NaN, or
        beyond its largest value) and were clamped.
    """
    values = np.asarray(rgb, dtype=np.float64)
    if name == "rg11b10":
        rg, clamped_rg = _clamp(values[..., :2], MAX_F11)
        b, clamped_b = _clamp(values[..., 2], MAX_F10)
        words = (_small_float(rg[..., 0], 6) | (_small_float(rg[..., 1], 6) << 11)
                 | (_small_float(b, 5) << 22))
        return words.astype(np.uint32), clamped_rg + clamped_b
    if name != "rgb9e5":
        raise ValueError(f"no packed format {name!r}")
    clean, clamped = _clamp(values, MAX_RGB9E5)
    largest = clean.max(axis=-1)
    n, bias = RGB9E5_MANTISSA_BITS, RGB9E5_BIAS
    with np.errstate(divide="ignore"):
        floor_log2 = np.floor(np.log2(np.where(largest > 0, largest, 1.0)))
    shared = np.maximum(-bias - 1, np.where(largest > 0, floor_log2, -bias - 1)) + 1 + bias
    top = np.floor(largest / np.exp2(shared - bias - n) + 0.5)
    shared = np.where(top >= 2 ** n, shared + 1, shared)
    mantissas = np.floor(clean / np.exp2(shared - bias - n)[..., None] + 0.5).astype(np.uint32)
    words = (mantissas[..., 0] | (mantissas[..., 1] << 9) | (mantissas[..., 2] << 18)
             | (shared.astype(np.uint32) << 27))
    return words.astype(np.uint32), clamped


def decode_packed(words: NDArray[np.uint32], name: str) -> NDArray[np.float32]:
    """(...) packed words -> (..., 3) float32 RGB."""
    words = np.asarray(words, dtype=np.uint32)
    if name == "rg11b10":
        return np.stack([_small_float_value(words & 0x7FF, 6),
                         _small_float_value((words >> 11) & 0x7FF, 6),
                         _small_float_value((words >> 22) & 0x3FF, 5)], axis=-1)
    exponent = (words >> 27).astype(np.float64)
    scale = np.exp2(exponent - RGB9E5_BIAS - RGB9E5_MANTISSA_BITS)
    channels = [((words >> shift) & 0x1FF).astype(np.float64) * scale for shift in (0, 9, 18)]
    return np.stack(channels, axis=-1).astype(np.float32)


# --- writing ------------------------------------------------------------------------------


def _dfd(pixel_format: Ktx2Format) -> bytes:
    samples = pixel_format.samples
    block_size = 24 + 16 * len(samples)
    words = [
        KHR_DF_VENDORID_KHRONOS | (KHR_DF_KHR_DESCRIPTORTYPE_BASICFORMAT << 17),
        KHR_DF_VERSIONNUMBER_1_3 | (block_size << 16),
        KHR_DF_MODEL_RGBSDA | (KHR_DF_PRIMARIES_BT709 << 8) | (KHR_DF_TRANSFER_LINEAR << 16)
        | (KHR_DF_FLAG_ALPHA_STRAIGHT << 24),
        0,                                              # texel block 1x1x1x1 (dimensions - 1)
        pixel_format.block_bytes,                       # bytesPlane0..3
        0,                                              # bytesPlane4..7
    ]
    body = struct.pack("<6I", *words)
    for sample in samples:
        body += struct.pack("<HBBBBBBII", sample.bit_offset, sample.bit_length - 1,
                            sample.channel, 0, 0, 0, 0, sample.lower, sample.upper)
    return struct.pack("<I", 4 + len(body)) + body


def _key_values(metadata: dict[str, str]) -> bytes:
    out = b""
    for key in sorted(metadata):                         # sorted by code point, as required
        pair = key.encode("utf-8") + b"\0" + metadata[key].encode("utf-8") + b"\0"
        out += struct.pack("<I", len(pair)) + pair
        out += bytes(-len(out) % 4)
    return out


def _align(offset: int, alignment: int) -> int:
    return offset + (-offset % alignment)


def _level_bytes(level: NDArray, pixel_format: Ktx2Format) -> tuple[bytes, int]:
    if pixel_format.channels == 4:
        dtype = np.dtype("<f2") if pixel_format.type_size == 2 else np.dtype("<f4")
        return np.ascontiguousarray(level, dtype=dtype).tobytes(), 0
    words, clamped = encode_packed(level[..., :3], pixel_format.name)
    return words.astype("<u4").tobytes(), clamped


def encode_ktx2(levels: Sequence[NDArray], dtype: str = "half", *, writer: str = "envmap",
                metadata: dict[str, str] | None = None,
                path: Path = Path("cube.ktx2")) -> tuple[bytes, int]:
    """The bytes of a KTX2 cube holding ``levels``, and how many values were clamped."""
    if dtype not in KTX2_FORMATS:
        raise ImageIOError(f"{path}: cannot write KTX2 with sample type {dtype}; expected one of "
                           f"{', '.join(KTX2_FORMATS)}")
    pixel_format = KTX2_FORMATS[dtype]
    size = check_levels(levels, path)
    dfd = _dfd(pixel_format)
    kvd = _key_values({**(metadata or {}), "KTXorientation": "rd", "KTXwriter": writer})
    dfd_offset = HEADER_BYTES + LEVEL_INDEX_BYTES * len(levels)
    kvd_offset = dfd_offset + len(dfd)
    data_start = kvd_offset + len(kvd)
    alignment = math.lcm(pixel_format.block_bytes, 4)
    payloads = []
    clamped = 0
    for level in levels:
        payload, changed = _level_bytes(np.asarray(level, dtype=np.float32), pixel_format)
        payloads.append(payload)
        clamped += changed
    offsets: list[int] = [0] * len(levels)
    position = data_start
    for index in reversed(range(len(levels))):          # smallest level first in the file
        position = _align(position, alignment)
        offsets[index] = position
        position += len(payloads[index])
    header = IDENTIFIER + struct.pack(
        "<9I", pixel_format.vk_format, pixel_format.type_size, size, size, 0, 0, 6,
        len(levels), 0)
    header += struct.pack("<4I2Q", dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0)
    index_bytes = b"".join(struct.pack("<3Q", offsets[k], len(payloads[k]), len(payloads[k]))
                           for k in range(len(levels)))
    out = bytearray(header + index_bytes + dfd + kvd)
    for index in reversed(range(len(levels))):
        out += bytes(offsets[index] - len(out))
        out += payloads[index]
    return bytes(out), clamped


def write_ktx2(path: str | Path, levels: Sequence[NDArray], dtype: str = "half", *,
               overwrite: bool = False, writer: str = "envmap",
               metadata: dict[str, str] | None = None) -> tuple[Path, int]:
    """Write a cube map as a KTX2 file, atomically.

    Parameters
    ----------
    path : str or Path
        The ``.ktx2`` file.
    levels : sequence of (6, N, N, 4) arrays
        Mip levels, largest first, each half the one before; faces +X -X +Y -Y
        +Z -Z oriented as the GL table says; straight RGBA (the packed
        formats drop alpha).
    dtype : {"half", "float", "rg11b10", "rgb9e5"}
        The pixel format.
    overwrite : bool
        Replace an existing file.
    writer : str
        The ``KTXwriter`` value.
    metadata : dict of str to str, optional
        More key/value pairs (envmap records ``envmap:preset``).

    Returns
    -------
    path : Path
        The file written.
    clamped : int
        Values a packed format could not hold (negative, NaN, too large),
        clamped; 0 for the float formats.
    """
    from ._atomic import check_targets

    target = Path(path)
    data, clamped = encode_ktx2(levels, dtype, writer=writer, metadata=metadata, path=target)
    check_targets([target], overwrite=overwrite)
    with staged_files([target]) as (temporary,):
        temporary.write_bytes(data)
    return target, clamped


# --- reading ------------------------------------------------------------------------------


def _fail(path: Path, expected: str, found: str) -> ImageIOError:
    return ImageIOError(f"{path}: cannot read KTX2: expected {expected}; found {found}")


def _read_key_values(data: bytes, offset: int, length: int) -> dict[str, str]:
    values: dict[str, str] = {}
    end = min(offset + length, len(data))
    while offset + 4 <= end:
        (pair_length,) = struct.unpack_from("<I", data, offset)
        pair = data[offset + 4:offset + 4 + pair_length]
        key, _, value = pair.partition(b"\0")
        values[key.decode("utf-8", "replace")] = value.rstrip(b"\0").decode("utf-8", "replace")
        offset = _align(offset + 4 + pair_length, 4)
    return values


def read_ktx2(path: str | Path) -> Ktx2Cube:
    """Read a cube map from a KTX2 file in one of :data:`KTX2_FORMATS`.

    Raises
    ------
    ImageIOError
        Naming the file, what was expected and what was found, for anything
        else (2D textures, arrays, supercompression, other formats, truncated
        or forged files).
    """
    path = Path(path)
    data = container_bytes(path, "KTX2")
    if len(data) < HEADER_BYTES or data[:12] != IDENTIFIER:
        raise _fail(path, "a KTX 2.0 identifier and an 80-byte header",
                    f"{len(data)} bytes starting {data[:12]!r}")
    (vk_format, _, width, height, depth, layers, faces, level_count,
     supercompression) = struct.unpack_from("<9I", data, 12)
    _, _, kvd_offset, kvd_length, _, _ = struct.unpack_from("<4I2Q", data, 48)
    if vk_format not in _BY_VK:
        names = ", ".join(f"{f.vk_format} ({f.name})" for f in KTX2_FORMATS.values())
        raise _fail(path, f"vkFormat {names}", f"vkFormat {vk_format}")
    if faces != 6 or depth != 0 or layers > 1 or width != height or width < 1:
        raise _fail(path, "one cube (6 faces of square 2D levels)",
                    f"{faces} faces, {width}x{height}, depth {depth}, {layers} layers")
    if supercompression != 0:
        raise _fail(path, "no supercompression", f"scheme {supercompression}")
    count = max(1, level_count)
    if count > width.bit_length():
        raise _fail(path, f"at most {width.bit_length()} levels for {width}-texel faces",
                    f"{count}")
    pixel_format = _BY_VK[vk_format]
    if len(data) < HEADER_BYTES + LEVEL_INDEX_BYTES * count:
        raise _fail(path, f"a level index of {count} entries", f"{len(data)} bytes (truncated)")
    levels = []
    for index in range(count):
        n = max(1, width >> index)
        offset, length, _ = struct.unpack_from("<3Q", data, HEADER_BYTES + index * 24)
        expected = 6 * n * n * pixel_format.block_bytes
        if length != expected or offset + length > len(data):
            raise _fail(path, f"level {index}: {expected} bytes within the file",
                        f"{length} bytes at {offset} of {len(data)}")
        chunk = data[offset:offset + length]
        if pixel_format.channels == 4:
            dtype = np.dtype("<f2") if pixel_format.type_size == 2 else np.dtype("<f4")
            level = np.frombuffer(chunk, dtype).reshape(6, n, n, 4).astype(np.float32)
        else:
            rgb = decode_packed(np.frombuffer(chunk, "<u4").reshape(6, n, n), pixel_format.name)
            level = np.concatenate([rgb, np.ones((6, n, n, 1), np.float32)], axis=-1)
        levels.append(level)
    metadata = _read_key_values(data, kvd_offset, kvd_length) if kvd_length else {}
    return Ktx2Cube(levels, pixel_format.name, metadata)

"""DirectDraw Surface (DDS) cube maps: six faces, float pixels, optional mip chains.

Engines built on Direct3D (Unreal, many in-house ones) load cube maps from DDS
files. OpenImageIO does not read float DDS, so envmap reads and writes them
itself, from Microsoft's published layout ("DDS_HEADER", "DDS_HEADER_DXT10",
"DDS file layout for cubic environment maps"):

* the magic ``"DDS "``, a 124-byte ``DDS_HEADER`` with its 32-byte pixel format,
  then, where the pixel format's FourCC is ``"DX10"``, the 20-byte
  ``DDS_HEADER_DXT10`` (``DXGI_FORMAT``, resource dimension, ``MISC_TEXTURECUBE``);
* pixel data face by face (+X -X +Y -Y +Z -Z, the GL / D3D table), each face
  with all its mip levels, largest first, rows top to bottom.

Written: ``R16G16B16A16_FLOAT`` and ``R32G32B32A32_FLOAT`` under a DX10 header,
or with ``legacy=True`` the FourCCs 113 (``D3DFMT_A16B16G16R16F``) and 116
(``D3DFMT_A32B32G32R32F``) that older readers know. Read: all four.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ImageIOError
from ._atomic import staged_files

__all__ = ["DdsCube", "write_dds", "read_dds", "DDS_DTYPES"]

MAGIC = b"DDS "
HEADER_SIZE = 124
PIXEL_FORMAT_SIZE = 32
DX10_SIZE = 20

# DDS_HEADER.dwFlags
DDSD_CAPS, DDSD_HEIGHT, DDSD_WIDTH, DDSD_PITCH = 0x1, 0x2, 0x4, 0x8
DDSD_PIXELFORMAT, DDSD_MIPMAPCOUNT = 0x1000, 0x20000
# DDS_PIXELFORMAT.dwFlags
DDPF_FOURCC = 0x4
# dwCaps, dwCaps2
DDSCAPS_COMPLEX, DDSCAPS_TEXTURE, DDSCAPS_MIPMAP = 0x8, 0x1000, 0x400000
DDSCAPS2_CUBEMAP = 0x200
DDSCAPS2_ALL_FACES = 0xFC00          # the six DDSCAPS2_CUBEMAP_POSITIVEX ... NEGATIVEZ bits
# DDS_HEADER_DXT10
DXGI_FORMAT_R32G32B32A32_FLOAT = 2
DXGI_FORMAT_R16G16B16A16_FLOAT = 10
D3D10_RESOURCE_DIMENSION_TEXTURE2D = 3
D3D11_RESOURCE_MISC_TEXTURECUBE = 0x4
DDS_ALPHA_MODE_STRAIGHT = 1
# legacy D3DFORMAT codes stored as the FourCC
D3DFMT_A16B16G16R16F = 113
D3DFMT_A32B32G32R32F = 116
FOURCC_DX10 = int.from_bytes(b"DX10", "little")

DDS_DTYPES: dict[str, tuple[np.dtype, int, int]] = {
    "half": (np.dtype("<f2"), DXGI_FORMAT_R16G16B16A16_FLOAT, D3DFMT_A16B16G16R16F),
    "float": (np.dtype("<f4"), DXGI_FORMAT_R32G32B32A32_FLOAT, D3DFMT_A32B32G32R32F),
}
"""Sample type -> (NumPy dtype, DXGI format, legacy FourCC); four channels, RGBA."""

_BY_DXGI = {dxgi: name for name, (_, dxgi, _) in DDS_DTYPES.items()}
_BY_FOURCC = {fourcc: name for name, (_, _, fourcc) in DDS_DTYPES.items()}


@dataclass(frozen=True)
class DdsCube:
    """A cube map read from a DDS file.

    Attributes
    ----------
    levels : list of (6, N, N, 4) float32 arrays
        Mip levels, largest first; faces +X -X +Y -Y +Z -Z in the GL table's
        orientation, RGBA as stored (straight alpha).
    dtype : str
        ``half`` or ``float``, the sample type in the file.
    legacy : bool
        Whether the file had a legacy FourCC instead of a DX10 header.
    """

    levels: list[NDArray[np.float32]]
    dtype: str
    legacy: bool


def _mip_sizes(size: int, count: int) -> list[int]:
    return [max(1, size >> level) for level in range(count)]


def check_levels(levels: Sequence[NDArray], path: Path) -> int:
    """Check a mip chain of (6, N, N, 4) levels halving down; return the face size."""
    if not levels:
        raise ImageIOError(f"{path}: cannot write a cube: no levels given")
    first = np.shape(levels[0])
    if len(first) != 4 or first[0] != 6 or first[1] != first[2] or first[3] != 4:
        raise ImageIOError(f"{path}: cannot write a cube: expected levels of shape (6, N, N, 4); "
                           f"got {first}")
    size = first[1]
    for level, (expected, array) in enumerate(zip(_mip_sizes(size, len(levels)), levels)):
        if np.shape(array) != (6, expected, expected, 4):
            raise ImageIOError(f"{path}: cannot write a cube: mip level {level} must have shape "
                               f"(6, {expected}, {expected}, 4); got {np.shape(array)}")
    return size


def _header(size: int, mips: int, dtype: str, legacy: bool) -> bytes:
    numpy_dtype, dxgi, fourcc = DDS_DTYPES[dtype]
    pitch = size * 4 * numpy_dtype.itemsize
    flags = DDSD_CAPS | DDSD_HEIGHT | DDSD_WIDTH | DDSD_PIXELFORMAT | DDSD_PITCH
    caps = DDSCAPS_TEXTURE | DDSCAPS_COMPLEX
    if mips > 1:
        flags |= DDSD_MIPMAPCOUNT
        caps |= DDSCAPS_MIPMAP
    pixel_format = struct.pack("<8I", PIXEL_FORMAT_SIZE, DDPF_FOURCC,
                               fourcc if legacy else FOURCC_DX10, 0, 0, 0, 0, 0)
    header = struct.pack("<7I", HEADER_SIZE, flags, size, size, pitch, 0, mips)
    header += bytes(4 * 11) + pixel_format
    header += struct.pack("<5I", caps, DDSCAPS2_CUBEMAP | DDSCAPS2_ALL_FACES, 0, 0, 0)
    out = MAGIC + header
    if not legacy:
        out += struct.pack("<5I", dxgi, D3D10_RESOURCE_DIMENSION_TEXTURE2D,
                           D3D11_RESOURCE_MISC_TEXTURECUBE, 1, DDS_ALPHA_MODE_STRAIGHT)
    return out


def encode_dds(levels: Sequence[NDArray], dtype: str = "half", *, legacy: bool = False,
               path: Path = Path("cube.dds")) -> bytes:
    """The bytes of a DDS cube file holding ``levels`` (see :func:`write_dds`)."""
    if dtype not in DDS_DTYPES:
        raise ImageIOError(f"{path}: cannot write DDS with sample type {dtype}; expected one of "
                           f"{', '.join(DDS_DTYPES)}")
    size = check_levels(levels, path)
    numpy_dtype = DDS_DTYPES[dtype][0]
    parts = [_header(size, len(levels), dtype, legacy)]
    for face in range(6):
        for level in levels:
            parts.append(np.ascontiguousarray(level[face], dtype=numpy_dtype).tobytes())
    return b"".join(parts)


def write_dds(path: str | Path, levels: Sequence[NDArray], dtype: str = "half", *,
              legacy: bool = False, overwrite: bool = False) -> Path:
    """Write a cube map as a DDS file, atomically.

    Parameters
    ----------
    path : str or Path
        The ``.dds`` file.
    levels : sequence of (6, N, N, 4) arrays
        Mip levels, largest first, each half the size of the one before
        (down to 1); faces +X -X +Y -Y +Z -Z oriented as the GL table says;
        straight (not premultiplied) RGBA.
    dtype : {"half", "float"}
        ``R16G16B16A16_FLOAT`` or ``R32G32B32A32_FLOAT``.
    legacy : bool
        Write the FourCC 113 / 116 instead of a DX10 header.
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    Path
        The file written.
    """
    from ._atomic import check_targets

    target = Path(path)
    data = encode_dds(levels, dtype, legacy=legacy, path=target)
    check_targets([target], overwrite=overwrite)
    with staged_files([target]) as (temporary,):
        temporary.write_bytes(data)
    return target


def _fail(path: Path, expected: str, found: str) -> ImageIOError:
    return ImageIOError(f"{path}: cannot read DDS: expected {expected}; found {found}")


def container_bytes(path: Path, label: str) -> bytes:
    """A cube container's bytes; a missing or unreadable file said in one line."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ImageIOError(f"{path}: cannot read {label}: no such file") from None
    except IsADirectoryError:
        raise ImageIOError(f"{path}: cannot read {label}: expected a file, found a directory"
                           ) from None
    except OSError as error:
        raise ImageIOError(f"{path}: cannot read {label}: {error.strerror or error}") from None


def read_dds(path: str | Path) -> DdsCube:
    """Read a float cube map from a DDS file (DX10 or legacy FourCC, with mips).

    Raises
    ------
    ImageIOError
        Naming the file, what was expected and what was found, for anything
        but a complete float RGBA cube (truncated files, 2D textures, other
        formats, forged sizes).
    """
    path = Path(path)
    data = container_bytes(path, "DDS")
    if len(data) < 4 + HEADER_SIZE or data[:4] != MAGIC:
        raise _fail(path, "a DDS file (magic 'DDS ' and a 124-byte header)",
                    f"{len(data)} bytes starting {data[:4]!r}")
    (size_field, _, height, width, _, _, mips) = struct.unpack_from("<7I", data, 4)
    pf_size, pf_flags, fourcc = struct.unpack_from("<3I", data, 4 + 72)
    caps, caps2 = struct.unpack_from("<2I", data, 4 + 104)
    if size_field != HEADER_SIZE or pf_size != PIXEL_FORMAT_SIZE:
        raise _fail(path, "header sizes 124 and 32", f"{size_field} and {pf_size}")
    if not caps2 & DDSCAPS2_CUBEMAP or caps2 & DDSCAPS2_ALL_FACES != DDSCAPS2_ALL_FACES:
        raise _fail(path, "a cube map with all six faces", f"caps2 0x{caps2:x}")
    if not pf_flags & DDPF_FOURCC:
        raise _fail(path, "a float format (FourCC DX10, 113 or 116)", "an uncompressed RGB mask")
    offset = 4 + HEADER_SIZE
    legacy = fourcc != FOURCC_DX10
    if legacy:
        if fourcc not in _BY_FOURCC:
            raise _fail(path, "FourCC 113 or 116", f"FourCC {fourcc}")
        dtype = _BY_FOURCC[fourcc]
    else:
        if len(data) < offset + DX10_SIZE:
            raise _fail(path, "a DX10 header", "the file ends")
        dxgi, _, misc, array_size, _ = struct.unpack_from("<5I", data, offset)
        offset += DX10_SIZE
        if dxgi not in _BY_DXGI:
            raise _fail(path, "DXGI_FORMAT R16G16B16A16_FLOAT (10) or R32G32B32A32_FLOAT (2)",
                        f"DXGI format {dxgi}")
        if not misc & D3D11_RESOURCE_MISC_TEXTURECUBE or array_size != 1:
            raise _fail(path, "one cube (MISC_TEXTURECUBE, array size 1)",
                        f"misc 0x{misc:x}, array size {array_size}")
        dtype = _BY_DXGI[dxgi]
    if width != height or width < 1:
        raise _fail(path, "square faces", f"{width}x{height}")
    count = max(1, mips) if caps & DDSCAPS_MIPMAP or mips > 1 else 1
    if count > width.bit_length():
        raise _fail(path, f"at most {width.bit_length()} mip levels for {width}-texel faces",
                    f"{count}")
    numpy_dtype = DDS_DTYPES[dtype][0]
    sizes = _mip_sizes(width, count)
    needed = offset + 6 * sum(n * n * 4 for n in sizes) * numpy_dtype.itemsize
    if len(data) < needed:
        raise _fail(path, f"{needed} bytes for six {width}x{width} faces and {count} levels",
                    f"{len(data)} (truncated)")
    levels = [np.empty((6, n, n, 4), np.float32) for n in sizes]
    for face in range(6):
        for level, n in enumerate(sizes):
            count_values = n * n * 4
            values = np.frombuffer(data, numpy_dtype, count_values, offset)
            levels[level][face] = values.reshape(n, n, 4)
            offset += count_values * numpy_dtype.itemsize
    return DdsCube(levels, dtype, legacy)

"""Make a corpus of damaged and awkward image files for the command-line fuzz tests.

    python tests/fuzz/make_corpus.py DIRECTORY [--long]

Every supported format (.exr .hdr .png .jpg .tif) gets:

- valid files with odd channel counts (1, 2, 4, 5 where the format stores them)
  and every bit depth it has, tiny (1x1, 1x2, 2x1) and ordinary sizes;
- truncations at several offsets (inside the magic number, the header, the
  pixel data, one byte short);
- flipped bytes at seeded random places, in the header and in the data;
- forged headers that declare giant sizes (2^30 and more texels a side);

the cube-map containers (.dds .ktx2) get valid cubes (DX10 and legacy DDS
headers, half and float texels, with and without mip levels), written here
byte by byte from the DDS and KTX 2.0 specifications' header tables, and the
same truncations, flips and forged sizes;

and the corpus has files with hostile names (spaces, unicode, a leading dash,
names close to the 255-byte limit, ``{face}``-like braces).  ``--long`` adds
more variants and one large image.  Nothing here is committed: the tests make
the corpus afresh in a temporary folder (see ``conftest.py``).

The files are written with OpenImageIO directly (not envmap), so a bug in
envmap's writer cannot hide one in its reader.
"""

from __future__ import annotations

import argparse
import random
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Case", "make_corpus", "flip_bytes", "truncate", "EXTENSIONS", "CONTAINER_EXTENSIONS",
           "dds_cube", "ktx2_cube"]

EXTENSIONS = (".exr", ".hdr", ".png", ".jpg", ".tif")
"""The image formats envmap reads and writes through OpenImageIO."""

CONTAINER_EXTENSIONS = (".dds", ".ktx2")
"""The cube-map containers envmap reads and writes itself."""

GIANT = 1 << 30
"""A side length no image of this corpus really has."""

_DTYPES = {
    ".exr": ("half", "float"),
    ".hdr": ("float",),
    ".png": ("uint8", "uint16"),
    ".jpg": ("uint8",),
    ".tif": ("uint8", "uint16", "float"),
}
_CHANNELS = {
    ".exr": (1, 2, 3, 4, 5),
    ".hdr": (3,),
    ".png": (1, 2, 3, 4),
    ".jpg": (1, 3),
    ".tif": (1, 2, 3, 4, 5),
}
_FORMAT_NAMES = {".exr": "openexr", ".hdr": "hdr", ".png": "png", ".jpg": "jpeg", ".tif": "tiff"}


@dataclass(frozen=True)
class Case:
    """One file of the corpus.

    Attributes
    ----------
    path : Path
        The file.
    kind : str
        What was done to it: ``valid``, ``truncated``, ``flipped``, ``forged``,
        ``name``, ``large``.
    extension : str
        The format its name says.
    note : str
        Details (offset, channels, dtype, ...), for test ids and reports.
    """

    path: Path
    kind: str
    extension: str
    note: str

    @property
    def id(self) -> str:
        return f"{self.kind}-{self.extension[1:]}-{self.note}"


def _pixels(height: int, width: int, channels: int, dtype: str, seed: int) -> np.ndarray:
    """A smooth sky with a bright spot, in the file's own type."""
    rng = np.random.default_rng(seed)
    y = np.mgrid[0:height, 0:width][0]
    base = 0.25 + 0.5 * np.sin(np.pi * (y + 0.5) / height)[..., None] * np.ones(channels)
    base = base + 0.05 * rng.random((height, width, channels))
    if dtype in ("half", "float"):
        base[height // 2, width // 2] = 20.0  # HDR values
        return base.astype(np.float32)
    top = 255 if dtype == "uint8" else 65535
    return np.clip(np.rint(base * top), 0, top).astype(dtype)


def _write(path: Path, pixels: np.ndarray, dtype: str, compression: str | None = None) -> None:
    import OpenImageIO as oiio

    height, width, channels = pixels.shape
    spec = oiio.ImageSpec(width, height, channels, dtype)
    if compression is not None:
        spec.attribute("compression", compression)
    output = oiio.ImageOutput.create(_FORMAT_NAMES[path.suffix])
    if output is None or not output.open(str(path), spec):
        raise RuntimeError(f"cannot write {path}: {oiio.geterror()}")
    try:
        if not output.write_image(pixels):
            raise RuntimeError(f"cannot write {path}: {output.geterror()}")
    finally:
        output.close()


def truncate(data: bytes, offset: int) -> bytes:
    """The first `offset` bytes of `data` (negative: all but the last -offset)."""
    return data[:offset]


def flip_bytes(data: bytes, rng: random.Random, count: int, start: int = 0) -> bytes:
    """`data` with `count` bytes at random places from `start` on XOR-ed with a random mask."""
    damaged = bytearray(data)
    for _ in range(count):
        where = rng.randrange(min(start, len(damaged) - 1), len(damaged))
        damaged[where] ^= rng.randrange(1, 256)
    return bytes(damaged)


# --- forged headers: the declared size, made giant --------------------------------------
# Each forger takes the size to declare; BIG is as large as each format allows
# (so the decoder gets as far as allocating), GIANT beyond every format's limit.

BIG = (65500, 32750)
"""A declared width and height within every format's limits: 25 GB of float RGB."""


def _forge_png(data: bytes, width: int, height: int) -> bytes:
    """IHDR width and height, with a correct CRC so the decoder believes them."""
    damaged = bytearray(data)
    assert damaged[12:16] == b"IHDR"
    damaged[16:24] = struct.pack(">II", width, height)
    damaged[29:33] = struct.pack(">I", zlib.crc32(bytes(damaged[12:29])) & 0xFFFFFFFF)
    return bytes(damaged)


def _forge_jpeg(data: bytes, width: int, height: int) -> bytes:
    """The frame header (SOF0) declares the size (at most 65535 a side)."""
    damaged = bytearray(data)
    at = damaged.find(b"\xff\xc0")
    assert at > 0
    damaged[at + 5:at + 9] = struct.pack(">HH", min(height, 0xFFFF), min(width, 0xFFFF))
    return bytes(damaged)


def _forge_hdr(data: bytes, width: int, height: int) -> bytes:
    """The resolution line says -Y height +X width."""
    head, _, rest = data.partition(b"\n-Y ")
    _, _, pixels = rest.partition(b"\n")
    return head + f"\n-Y {height} +X {width}\n".encode() + pixels


def _forge_exr(data: bytes, width: int, height: int) -> bytes:
    """dataWindow and displayWindow span width x height texels."""
    damaged = bytearray(data)
    for name in (b"dataWindow\x00box2i\x00", b"displayWindow\x00box2i\x00"):
        at = damaged.find(name)
        assert at > 0
        at += len(name) + 4  # the attribute's size
        damaged[at:at + 16] = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    return bytes(damaged)


def _forge_tiff(data: bytes, width: int, height: int) -> bytes:
    """ImageWidth and ImageLength as LONGs."""
    damaged = bytearray(data)
    order = "<" if damaged[:2] == b"II" else ">"
    (ifd,) = struct.unpack(order + "I", damaged[4:8])
    (count,) = struct.unpack(order + "H", damaged[ifd:ifd + 2])
    for index in range(count):
        at = ifd + 2 + 12 * index
        (tag,) = struct.unpack(order + "H", damaged[at:at + 2])
        if tag in (256, 257):
            damaged[at + 2:at + 12] = struct.pack(order + "HII", 4, 1,
                                                  width if tag == 256 else height)
    return bytes(damaged)



# --- cube-map containers, byte by byte from the specifications -------------------------

_DXGI = {"half": 10, "float": 2}
"""DXGI_FORMAT_R16G16B16A16_FLOAT and DXGI_FORMAT_R32G32B32A32_FLOAT."""

_D3DFMT = {"half": 113, "float": 116}
"""D3DFMT_A16B16G16R16F and D3DFMT_A32B32G32R32F, the legacy FourCCs."""

_VK = {"half": 97, "float": 109}
"""VK_FORMAT_R16G16B16A16_SFLOAT and VK_FORMAT_R32G32B32A32_SFLOAT."""


def _cube_levels(size: int, levels: int, dtype: str, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    kind = np.float16 if dtype == "half" else np.float32
    return [rng.uniform(0, 4, (6, size >> k, size >> k, 4)).astype(kind) for k in range(levels)]


def dds_cube(size: int, levels: int, dtype: str, *, legacy: bool = False, seed: int = 0) -> bytes:
    """A DDS cube map: "DDS ", DDS_HEADER (124 bytes), the DX10 header unless `legacy`,
    then each face with its mip chain (Microsoft, "DDS file layout for cubic environment maps")."""
    flags = 0x1 | 0x2 | 0x4 | 0x1000 | 0x20000            # CAPS HEIGHT WIDTH PIXELFORMAT MIPMAPCOUNT
    four_cc = _D3DFMT[dtype] if legacy else struct.unpack("<I", b"DX10")[0]
    pixel_format = struct.pack("<8I", 32, 0x4, four_cc, 0, 0, 0, 0, 0)   # DDPF_FOURCC
    caps = 0x8 | 0x1000 | (0x400000 if levels > 1 else 0)  # COMPLEX TEXTURE MIPMAP
    caps2 = 0x200 | 0xFC00                                   # CUBEMAP, all six faces
    header = struct.pack("<7I", 124, flags, size, size, 0, 0, levels) + bytes(44)
    header += pixel_format + struct.pack("<5I", caps, caps2, 0, 0, 0)
    data = b"DDS " + header
    if not legacy:
        data += struct.pack("<5I", _DXGI[dtype], 3, 0x4, 1, 0)   # TEXTURE2D, TEXTURECUBE
    chain = _cube_levels(size, levels, dtype, seed)
    for face in range(6):
        for level in chain:
            data += level[face].astype("<" + level.dtype.str[1:]).tobytes()
    return data


def ktx2_cube(size: int, levels: int, dtype: str, *, seed: int = 0) -> bytes:
    """A KTX 2.0 cube map: identifier, header, index, level index, then the levels from the
    smallest up (KTX 2.0 specification, section 3); no descriptor, key/values or supercompression."""
    identifier = b"\xabKTX 20\xbb\r\n\x1a\n"
    type_size = 2 if dtype == "half" else 4
    chain = _cube_levels(size, levels, dtype, seed)
    header_end = 12 + 9 * 4 + 4 * 4 + 2 * 8
    data_start = header_end + 24 * levels
    payloads = [level.astype("<" + level.dtype.str[1:]).tobytes() for level in chain]
    offsets, at = [0] * levels, data_start
    for index in reversed(range(levels)):                   # mip level levels-1 first
        offsets[index] = at
        at += len(payloads[index])
    data = identifier + struct.pack("<9I", _VK[dtype], type_size, size, size, 0, 0, 6, levels, 0)
    data += struct.pack("<4I2Q", 0, 0, 0, 0, 0, 0)
    for index in range(levels):
        data += struct.pack("<3Q", offsets[index], len(payloads[index]), len(payloads[index]))
    for index in reversed(range(levels)):
        data += payloads[index]
    return data


def _forge_levels(extension: str, data: bytes) -> bytes:
    """A mip level count far beyond what the faces have."""
    damaged = bytearray(data)
    at = 28 if extension == ".dds" else 40                  # dwMipMapCount, levelCount
    damaged[at:at + 4] = struct.pack("<I", 0xFFFFFFF0)
    return bytes(damaged)


def _forge_dds(data: bytes, width: int, height: int) -> bytes:
    """dwHeight and dwWidth of the DDS_HEADER."""
    damaged = bytearray(data)
    damaged[12:20] = struct.pack("<II", height & 0xFFFFFFFF, width & 0xFFFFFFFF)
    return bytes(damaged)


def _forge_ktx2(data: bytes, width: int, height: int) -> bytes:
    """pixelWidth and pixelHeight of the KTX2 header."""
    damaged = bytearray(data)
    damaged[20:28] = struct.pack("<II", width & 0xFFFFFFFF, height & 0xFFFFFFFF)
    return bytes(damaged)


_FORGERS: dict[str, Callable[[bytes, int, int], bytes]] = {
    ".exr": _forge_exr, ".hdr": _forge_hdr, ".png": _forge_png, ".jpg": _forge_jpeg,
    ".tif": _forge_tiff, ".dds": _forge_dds, ".ktx2": _forge_ktx2,
}

HOSTILE_STEMS = (
    "sky with spaces",
    "ciel_étoilé_天空",
    "-leading-dash",
    "--to",
    "braces_{face}",
    "{stem}_{size}",
    "odd{",
    "x" * 230,
)
"""Awkward file names (stems); the last leaves little room under the 255-byte limit."""


def _damage(add: Callable[[str, str, str, bytes], None], extension: str, data: bytes,
            rng: random.Random, long: bool) -> None:
    """Truncations, byte flips, forged sizes, an empty file and noise, made from `data`."""
    offsets = sorted({0, 1, 4, 8, 16, 64, len(data) // 3, len(data) // 2, len(data) - 1})
    if long:
        offsets = sorted(set(offsets) | {2, 32, 128, 256, 512, 2 * len(data) // 3,
                                          len(data) - 16})
    for offset in offsets:
        if 0 <= offset < len(data):
            add("truncated", extension, f"at{offset}", truncate(data, offset))
    for number in range(6 if long else 3):
        add("flipped", extension, f"head{number}",
            flip_bytes(data, rng, 1 + number, start=0)[:] if len(data) > 64 else data)
    for number in range(6 if long else 2):
        add("flipped", extension, f"data{number}",
            flip_bytes(data, rng, 4 * (number + 1), start=len(data) // 4))
    add("forged", extension, "giant", _FORGERS[extension](data, 2 * GIANT - 1, GIANT))
    add("forged", extension, "big", _FORGERS[extension](data, *BIG))
    add("forged", extension, "wide", _FORGERS[extension](data, BIG[0], 1))
    if extension in CONTAINER_EXTENSIONS:                   # cubes: square faces, so
        add("forged", extension, "square", _FORGERS[extension](data, GIANT, GIANT))
        add("forged", extension, "levels", _forge_levels(extension, data))
    # An almost-empty file and one of pure noise under the right name.
    add("truncated", extension, "empty", b"")
    add("flipped", extension, "noise", bytes(rng.randrange(256) for _ in range(512)))


def make_corpus(directory: str | Path, *, long: bool = False, seed: int = 2024) -> list[Case]:
    """Write the corpus into `directory` (created) and return its cases, in a fixed order."""
    root = Path(directory)
    root.mkdir(parents=True, exist_ok=True)
    rng = random.Random(seed)
    cases: list[Case] = []

    def add(kind: str, extension: str, note: str, data: bytes, stem: str | None = None) -> None:
        name = f"{stem or f'{kind}_{note}_{extension[1:]}'}{extension}"
        path = root / name
        path.write_bytes(data)
        cases.append(Case(path, kind, extension, note))

    scratch = root / ".scratch"
    scratch.mkdir(exist_ok=True)
    sizes = [(1, 1), (1, 2), (2, 1), (8, 16)] + ([(3, 4), (6, 8), (16, 96)] if long else [])
    for extension in EXTENSIONS:
        # Valid files: every channel count and bit depth, tiny and ordinary sizes.
        for dtype in _DTYPES[extension]:
            for channels in _CHANNELS[extension]:
                for height, width in (sizes if (channels == 3 or long) else sizes[-1:]):
                    source = scratch / f"v{extension}"
                    _write(source, _pixels(height, width, channels, dtype, len(cases)), dtype)
                    add("valid", extension, f"{dtype}_c{channels}_{width}x{height}",
                        source.read_bytes())
        # The damaged files start from one ordinary 64x32 RGB file.
        source = scratch / f"base{extension}"
        dtype = _DTYPES[extension][0]
        _write(source, _pixels(32, 64, 3, dtype, 7), dtype,
               "none" if extension in (".exr", ".tif") else None)
        _damage(add, extension, source.read_bytes(), rng, long)
    for extension, write in ((".dds", dds_cube), (".ktx2", ktx2_cube)):
        for dtype in ("half", "float"):
            for size, levels in ((1, 1), (4, 3)):
                add("valid", extension, f"{dtype}_cube{size}_mips{levels}",
                    write(size, levels, dtype, seed=len(cases)))
        if extension == ".dds":
            add("valid", extension, "legacy_half_cube4_mips3",
                dds_cube(4, 3, "half", legacy=True, seed=len(cases)))
        _damage(add, extension, write(8, 4, "half", seed=7), rng, long)
    # Hostile names on a valid lat-long (2:1) file, and a cube cross (4:3).
    source = scratch / "named.exr"
    _write(source, _pixels(8, 16, 3, "half", 99), "half")
    valid = source.read_bytes()
    for index, stem in enumerate(HOSTILE_STEMS):
        add("name", ".exr", f"n{index}", valid, stem=stem)
    if long:
        large = scratch / "large.exr"
        _write(large, _pixels(2048, 4096, 3, "half", 5), "half")
        add("large", ".exr", "4096x2048", large.read_bytes())
    for leftover in scratch.iterdir():
        leftover.unlink()
    scratch.rmdir()
    return cases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path)
    parser.add_argument("--long", action="store_true", help="more variants, one large image")
    parser.add_argument("--seed", type=int, default=2024)
    arguments = parser.parse_args()
    cases = make_corpus(arguments.directory, long=arguments.long, seed=arguments.seed)
    kinds: dict[str, int] = {}
    for case in cases:
        kinds[case.kind] = kinds.get(case.kind, 0) + 1
    print(f"{len(cases)} files in {arguments.directory}: "
          + ", ".join(f"{count} {kind}" for kind, count in kinds.items()))


if __name__ == "__main__":
    main()

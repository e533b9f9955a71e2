"""DDS and KTX2 cube maps: layout, pixel formats, mip chains, and independent readers.

The independent checks: the GL cube-map table of the specification
(``envmap.testing.reference``) for the faces' orientation; cmft, a C++ tool
that reads every DDS variant envmap writes; the ``ktx-parse`` and ``parse-dds``
npm packages under node; and float16 bit tables for the packed floats.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import envmap
from envmap.errors import ImageIOError
from envmap.io.dds import read_dds, write_dds
from envmap.io.ktx2 import KTX2_FORMATS, decode_packed, encode_packed, read_ktx2, write_ktx2
from envmap.sampling.mipmap import cube_mip_chain
from envmap.testing import reference

ROOT = Path(__file__).resolve().parent.parent
CMFT = ROOT.parent / "shared" / "tools" / "cmft" / "cmft"
LATLONG = ROOT / "samples" / "sky_latlong.exr"


def random_chain(size: int, seed: int = 0, low: float = 0.0, high: float = 50.0):
    rng = np.random.default_rng(seed)
    levels, n = [], size
    while n >= 1:
        levels.append(rng.uniform(low, high, (6, n, n, 4)).astype(np.float32))
        n //= 2
    return levels


def stored(levels, dtype: str):
    """What a float format keeps: float16 or float32 rounding (NumPy's, not envmap's)."""
    kind = np.float16 if dtype == "half" else np.float32
    return [level.astype(kind).astype(np.float32) for level in levels]


# --- round trips ----------------------------------------------------------------------


@pytest.mark.parametrize("dtype", ["half", "float"])
@pytest.mark.parametrize("legacy", [False, True])
def test_dds_round_trip_is_exact_to_the_format(tmp_path, dtype, legacy):
    levels = random_chain(8, low=-5)
    write_dds(tmp_path / "c.dds", levels, dtype, legacy=legacy)
    cube = read_dds(tmp_path / "c.dds")
    assert cube.dtype == dtype and cube.legacy == legacy and len(cube.levels) == 4
    for got, expected in zip(cube.levels, stored(levels, dtype)):
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("dtype", ["half", "float"])
def test_ktx2_float_round_trip_is_exact_to_the_format(tmp_path, dtype):
    levels = random_chain(16, seed=1, low=-5)
    _, clamped = write_ktx2(tmp_path / "c.ktx2", levels, dtype)
    cube = read_ktx2(tmp_path / "c.ktx2")
    assert clamped == 0 and cube.dtype == dtype and len(cube.levels) == 5
    assert cube.metadata == {"KTXorientation": "rd", "KTXwriter": "envmap"}   # written bare
    for got, expected in zip(cube.levels, stored(levels, dtype)):
        np.testing.assert_array_equal(got, expected)


def test_the_file_layout_follows_the_specifications(tmp_path):
    """Header fields and offsets, read with struct from the published layouts."""
    levels = random_chain(4)
    write_ktx2(tmp_path / "c.ktx2", levels, "half")
    data = (tmp_path / "c.ktx2").read_bytes()
    assert data[:12] == b"\xabKTX 20\xbb\r\n\x1a\n"
    fields = struct.unpack_from("<9I", data, 12)
    assert fields == (97, 2, 4, 4, 0, 0, 6, 3, 0)        # R16G16B16A16_SFLOAT, typeSize 2
    index = [struct.unpack_from("<3Q", data, 80 + 24 * k) for k in range(3)]
    assert [length for _, length, _ in index] == [6 * n * n * 8 for n in (4, 2, 1)]
    assert index[2][0] < index[1][0] < index[0][0]          # smallest level first
    assert all(offset % 8 == 0 for offset, _, _ in index)    # lcm(texel block 8, 4)
    assert index[0][0] + index[0][1] == len(data)
    write_dds(tmp_path / "c.dds", levels, "float")
    data = (tmp_path / "c.dds").read_bytes()
    assert data[:4] == b"DDS " and struct.unpack_from("<I", data, 4)[0] == 124
    assert data[84:88] == b"DX10"
    dxgi, dimension, misc, array_size = struct.unpack_from("<4I", data, 128)
    assert (dxgi, dimension, misc, array_size) == (2, 3, 4, 1)
    assert len(data) == 148 + 6 * sum(n * n * 16 for n in (4, 2, 1))


def test_faces_are_stored_in_the_gl_tables_order_and_orientation(tmp_path):
    """A direction-encoded map: texel (s, t) of face k holds the GL spec's direction there."""
    size = 16
    dirs, _ = envmap.texel_directions("faces", size, preset="openexr")
    env = envmap.EnvironmentMap.from_array(dirs.astype(np.float32), "faces")
    env.write(tmp_path / "d.ktx2", dtype="float")
    stored_faces = read_ktx2(tmp_path / "d.ktx2").levels[0][..., :3]
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres)
    gl = reference.gl_faces_in_envmap_frame()
    for face in range(6):
        expected = reference.strip_direction(gl, face, u, v)
        np.testing.assert_allclose(stored_faces[face], expected, atol=1e-6)


@pytest.mark.parametrize("layout", ["hcross", "vcross", "hstrip", "vstrip", "faces"])
@pytest.mark.parametrize("preset", ["openexr", "gl"])
def test_any_cube_layout_round_trips_through_a_container_texel_for_texel(tmp_path, layout,
                                                                        preset):
    source = envmap.convert(envmap.read(LATLONG), layout, size=8, preset=preset)
    source.write(tmp_path / "c.dds", dtype="float")
    back = envmap.read(tmp_path / "c.dds")
    assert (back.layout, back.preset) == ("faces", "gl")
    again = envmap.convert(back, layout, preset=preset)
    np.testing.assert_array_equal(again.pixels, source.pixels)


@pytest.mark.parametrize("preset", ["unity", "unreal", "threejs", "gltf", "godot"])
def test_an_engine_preset_goes_into_a_container_as_that_engines_faces(tmp_path, preset):
    source = envmap.convert(envmap.read(LATLONG), "faces", size=8, preset=preset)
    source.write(tmp_path / "c.ktx2", dtype="float")
    source.write(tmp_path / "c.dds", dtype="float")
    np.testing.assert_array_equal(read_ktx2(tmp_path / "c.ktx2").levels[0][..., :3],
                                  source.pixels)           # the preset's own faces, as stored
    assert envmap.read(tmp_path / "c.ktx2").preset == preset     # recorded in the key/values
    dds = envmap.read(tmp_path / "c.dds", preset=preset)          # DDS records nothing
    np.testing.assert_array_equal(dds.pixels, source.pixels)
    with pytest.raises(envmap.LayoutError, match="GL table"):
        envmap.read(tmp_path / "c.dds", preset="openexr")


# --- packed floats ----------------------------------------------------------------------


def _small_float_table(mantissa_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Every finite code of a 5-bit-exponent float and its value, through float16's bits.

    float16 has the same exponent (5 bits, bias 15); a code with m mantissa
    bits is float16's bit pattern shifted right by 10 - m.
    """
    codes = np.arange((31 << mantissa_bits), dtype=np.uint16)
    values = (codes << (10 - mantissa_bits)).view(np.float16).astype(np.float64)
    return codes, values


@pytest.mark.parametrize("channel, bits, shift, mask", [(0, 6, 0, 0x7FF), (1, 6, 11, 0x7FF),
                                                        (2, 5, 22, 0x3FF)])
def test_rg11b10_rounds_to_the_nearest_code(channel, bits, shift, mask):
    _, values = _small_float_table(bits)
    rng = np.random.default_rng(2)
    samples = np.concatenate([rng.uniform(0, values.max(), 4000), rng.uniform(0, 1e-4, 2000),
                              values, (values[1:] + values[:-1]) / 2])
    rgb = np.zeros((samples.size, 3))
    rgb[:, channel] = samples
    words, clamped = encode_packed(rgb, "rg11b10")
    got = (words >> shift) & mask
    distance = np.abs(values[None, :] - samples[:, None])
    nearest = distance.min(axis=1)
    chosen = np.abs(values[got.astype(np.int64)] - samples)
    assert clamped == 0
    np.testing.assert_array_equal(chosen, nearest)           # ties may go either way
    np.testing.assert_array_equal(decode_packed(words, "rg11b10")[:, channel],
                                  values[got.astype(np.int64)].astype(np.float32))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 65000, allow_nan=False), min_size=3, max_size=3))
def test_rgb9e5_keeps_each_channel_within_half_a_step_of_the_shared_exponent(rgb):
    words, clamped = encode_packed(np.array([rgb]), "rgb9e5")
    back = decode_packed(words, "rgb9e5")[0].astype(np.float64)
    exponent = int(words[0] >> 27)
    step = 2.0 ** (exponent - 15 - 9)                        # EXT_texture_shared_exponent
    assert clamped == 0
    assert np.all(np.abs(back - rgb) <= step / 2 * (1 + 1e-12))
    mantissas = [(int(words[0]) >> s) & 0x1FF for s in (0, 9, 18)]
    assert max(mantissas) >= 256 or exponent == 0            # the exponent is the smallest


def test_packed_formats_clamp_what_they_cannot_hold_and_say_how_many(tmp_path):
    levels = random_chain(2)
    levels[0][0, 0, 0, :3] = (-1.0, np.nan, 1e9)
    with pytest.warns(envmap.EnvmapWarning, match="3 values"):
        env = envmap.EnvironmentMap.from_array(levels[0][..., :3], "faces", preset="gl")
        env.write(tmp_path / "c.ktx2", dtype="rgb9e5")
    assert np.all(np.isfinite(envmap.read(tmp_path / "c.ktx2").pixels))


# --- mips -------------------------------------------------------------------------------


def test_the_mip_chain_keeps_the_flux_of_every_level():
    from envmap.projections.cube import cube_texel_solid_angles

    faces = random_chain(32, seed=3)[0]
    faces[2, 5, 7] = 1e4                                      # a sun
    chain = cube_mip_chain(faces)
    assert [level.shape[1] for level in chain] == [32, 16, 8, 4, 2, 1]
    fluxes = [(level.astype(np.float64) * cube_texel_solid_angles(level.shape[1])[..., None])
              .sum(axis=(0, 1, 2)) for level in chain]
    for flux in fluxes[1:]:
        np.testing.assert_allclose(flux, fluxes[0], rtol=2e-6)
    with pytest.raises(ValueError, match="power-of-two"):
        cube_mip_chain(np.zeros((6, 12, 12, 3)))


def test_the_cli_writes_a_cube_with_its_mip_chain(tmp_path):
    code = "import sys; from envmap_cli.main import cli; sys.exit(cli(prog_name='envmap'))"
    done = subprocess.run([sys.executable, "-c", code, "convert", str(LATLONG), "sky.ktx2",
                           "--to", "faces", "--size", "32", "--mips", "--dtype", "rg11b10"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    cube = read_ktx2(tmp_path / "sky.ktx2")
    assert cube.dtype == "rg11b10" and [level.shape[1] for level in cube.levels] == [
        32, 16, 8, 4, 2, 1]
    done = subprocess.run([sys.executable, "-c", code, "convert", str(LATLONG), "sky.png",
                           "--to", "hcross", "--mips"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2 and "--mips" in done.stderr
    assert not (tmp_path / "sky.png").exists()


# --- bad files --------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".dds", ".ktx2"])
def test_damaged_containers_are_refused_naming_the_file(tmp_path, suffix):
    path = tmp_path / f"c{suffix}"
    if suffix == ".dds":
        write_dds(path, random_chain(8), "half")
    else:
        write_ktx2(path, random_chain(8), "half")
    whole = path.read_bytes()
    for damaged in (whole[:100], whole[:-7], b"", b"x" * 200):
        path.write_bytes(damaged)
        with pytest.raises(ImageIOError, match=str(path.name)):
            envmap.read(path)
    forged = bytearray(whole)
    struct.pack_into("<I", forged, 12 if suffix == ".dds" else 20, 1 << 30)   # a giant width
    path.write_bytes(bytes(forged))
    with pytest.raises(ImageIOError):
        envmap.read(path)


def test_a_container_takes_only_cube_layouts(tmp_path):
    with pytest.raises(ImageIOError, match="cube layout"):
        envmap.read(LATLONG).write(tmp_path / "c.ktx2")
    assert not (tmp_path / "c.ktx2").exists()


# --- independent readers ----------------------------------------------------------------


@pytest.mark.skipif(not CMFT.exists(), reason="cmft is not beside the checkout")
@pytest.mark.parametrize("dtype", ["half", "float"])
@pytest.mark.parametrize("legacy", [False, True])
def test_cmft_reads_every_dds_envmap_writes(tmp_path, dtype, legacy):
    levels = random_chain(16, seed=4, low=-2, high=6000)
    write_dds(tmp_path / "in.dds", levels, dtype, legacy=legacy)
    done = subprocess.run([str(CMFT), "--input", "in.dds", "--filter", "none", "--outputNum",
                           "1", "--output0", "out", "--output0params", "dds,rgba32f,cubemap"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]
    back = read_dds(tmp_path / "out.dds")
    for got, expected in zip(back.levels, stored(levels, dtype)):
        np.testing.assert_array_equal(got, expected)


NODE_CHECK = r"""
import { read } from 'ktx-parse';
import parseDDS from 'parse-dds';
import { readFileSync, writeFileSync } from 'fs';
const [ktxPath, ddsPath, outDir] = process.argv.slice(2);
const ktx = read(new Uint8Array(readFileSync(ktxPath)));
ktx.levels.forEach((level, k) => writeFileSync(`${outDir}/ktx_${k}.bin`, level.levelData));
const buffer = readFileSync(ddsPath);
const arrayBuffer = buffer.buffer.slice(buffer.byteOffset, buffer.byteOffset + buffer.length);
const dds = parseDDS(arrayBuffer);
console.log(JSON.stringify({
  vkFormat: ktx.vkFormat, typeSize: ktx.typeSize, width: ktx.pixelWidth, faces: ktx.faceCount,
  levels: ktx.levels.length, keyValue: ktx.keyValue,
  samples: ktx.dataFormatDescriptor[0].samples.map(s => [s.bitOffset, s.bitLength, s.channelType]),
  colorModel: ktx.dataFormatDescriptor[0].colorModel,
  transfer: ktx.dataFormatDescriptor[0].transferFunction,
  dds: { format: dds.format, cubemap: dds.cubemap, shape: dds.shape,
         images: dds.images.map(i => [i.offset, i.length, i.shape[0]]) },
}));
"""


@pytest.fixture(scope="module")
def node_readers(tmp_path_factory):
    """ktx-parse and parse-dds installed from the npm registry into a scratch folder."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node and npm are not installed")
    folder = tmp_path_factory.mktemp("node")
    done = subprocess.run(["npm", "install", "--silent", "--no-audit", "--no-fund",
                           "ktx-parse@2", "parse-dds@1"], cwd=folder, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "npm_config_loglevel": "error"})
    if done.returncode != 0:
        pytest.skip(f"npm could not install the readers: {done.stderr.strip()[:200]}")
    (folder / "check.mjs").write_text(NODE_CHECK)
    return folder


@pytest.mark.parametrize("dtype", list(KTX2_FORMATS))
def test_independent_parsers_read_the_same_texels(tmp_path, node_readers, dtype):
    levels = random_chain(8, seed=5)
    write_ktx2(tmp_path / "c.ktx2", levels, dtype)
    write_dds(tmp_path / "c.dds", levels, "float")
    done = subprocess.run(["node", str(node_readers / "check.mjs"), str(tmp_path / "c.ktx2"),
                           str(tmp_path / "c.dds"), str(tmp_path)], cwd=node_readers,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    pixel_format = KTX2_FORMATS[dtype]
    assert (report["vkFormat"], report["typeSize"]) == (pixel_format.vk_format,
                                                        pixel_format.type_size)
    assert (report["width"], report["faces"], report["levels"]) == (8, 6, 4)
    assert report["keyValue"]["KTXorientation"] == "rd"
    assert report["colorModel"] == 1 and report["transfer"] == 1       # RGBSDA, linear
    assert [s[0] for s in report["samples"]] == [s.bit_offset for s in pixel_format.samples]
    for k, level in enumerate(levels):
        data = (tmp_path / f"ktx_{k}.bin").read_bytes()
        if dtype in ("half", "float"):
            kind = "<f2" if dtype == "half" else "<f4"
            assert data == level.astype(kind).tobytes()
        else:
            words = np.frombuffer(data, "<u4").reshape(6, level.shape[1], level.shape[1])
            back = decode_packed(words, dtype).astype(np.float64)
            rgb = level[..., :3].astype(np.float64)
            if dtype == "rg11b10":   # 6 or 5 mantissa bits: half a step is 2^-7 or 2^-6
                bound = rgb * np.array([2.0 ** -7, 2.0 ** -7, 2.0 ** -6])
            else:                    # one exponent for three 9-bit mantissas
                bound = np.broadcast_to(rgb.max(axis=-1, keepdims=True) * 2.0 ** -9, rgb.shape)
            assert np.all(np.abs(back - rgb) <= bound * (1 + 1e-9) + 1e-30)
    dds = report["dds"]
    assert dds["format"] == "rgba32f" and dds["cubemap"] and dds["shape"] == [8, 8]
    raw = (tmp_path / "c.dds").read_bytes()
    images = iter(dds["images"])
    for face in range(6):                                    # faces outer, mips inner
        for level in levels:
            offset, length, width = next(images)
            assert width == level.shape[1]
            assert raw[offset:offset + length] == level[face].astype("<f4").tobytes()


# --- tiled OpenEXR with mip levels ------------------------------------------------------


def _latlong_row_solid_angles(height: int, width: int) -> np.ndarray:
    """(H,) solid angle of a texel of each lat-long row: (2 pi / W)(sin top - sin bottom)."""
    edges = np.pi / 2 - np.pi * np.arange(height + 1) / height
    return 2 * np.pi / width * (np.sin(edges[:-1]) - np.sin(edges[1:]))


def _face_solid_angles(n: int) -> np.ndarray:
    """(n, n) solid angle of each texel of a cube face (Girard-style corner sums)."""
    edges = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(edges, edges)
    corner = np.arctan2(x * y, np.sqrt(x * x + y * y + 1))
    return corner[1:, 1:] - corner[:-1, 1:] - corner[1:, :-1] + corner[:-1, :-1]


def _exr_levels(path):
    """Every mip level of a file, as OpenImageIO reads it (float32)."""
    import OpenImageIO as oiio

    image = oiio.ImageInput.open(str(path))
    levels, level = [], 0
    while image.seek_subimage(0, level):
        levels.append(image.read_image("float"))
        level += 1
    image.close()
    return levels


def _tiles(path):
    import OpenEXR

    with OpenEXR.File(str(path)) as exr_file:        # the header lives while the file is open
        header = exr_file.parts[0].header
        return header["tiles"], header.get("envmap")


@pytest.mark.parametrize("width", [64, 48])
def test_a_lat_long_writes_as_a_tiled_openexr_with_openexrs_mip_chain(tmp_path, width):
    import OpenEXR

    from envmap.io.mipmaps import write as write_with_mips

    height = width // 2
    rng = np.random.default_rng(3)
    pixels = rng.uniform(0, 20, (height, width, 3)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(pixels, "latlong")
    path = tmp_path / "sky.exr"
    write_with_mips(env, path, mips=True, dtype="float")
    tiles, kind = _tiles(path)                     # the OpenEXR library's own reading
    assert tiles.mode == OpenEXR.MIPMAP_LEVELS and tiles.roundingMode == OpenEXR.ROUND_DOWN
    assert kind == OpenEXR.ENVMAP_LATLONG
    levels = _exr_levels(path)
    # ImfTiledMisc: floor(log2(max edge)) + 1 levels, each edge max(1, floor(edge / 2^k))
    count = int(np.floor(np.log2(width))) + 1
    assert [level.shape[:2] for level in levels] == [
        (max(1, height >> k), max(1, width >> k)) for k in range(count)]
    np.testing.assert_array_equal(levels[0], pixels)
    omega = _latlong_row_solid_angles(height, width)[:, None, None]
    # level 1: the solid-angle-weighted mean of each 2 x 2 block
    blocks = (pixels * omega).reshape(height // 2, 2, width // 2, 2, 3).sum(axis=(1, 3))
    weight = np.broadcast_to(omega, (height, width, 1)).reshape(
        height // 2, 2, width // 2, 2, 1).sum(axis=(1, 3))
    np.testing.assert_allclose(levels[1], blocks / weight, rtol=1e-5)
    # the last level is the mean over the sphere: the flux over 4 pi
    mean = (pixels * omega).sum(axis=(0, 1)) / (4 * np.pi)
    np.testing.assert_allclose(levels[-1][0, 0], mean, rtol=1e-5)
    back = envmap.read(path)                       # level 0, as any other lat-long
    assert back.layout == "latlong"
    np.testing.assert_array_equal(back.pixels, pixels)


def test_an_openexr_cube_writes_tiled_with_mip_levels_that_keep_each_face(tmp_path):
    import OpenEXR

    from envmap.io.mipmaps import write as write_with_mips

    n = 8
    rng = np.random.default_rng(4)
    faces = rng.uniform(0, 20, (6, n, n, 3)).astype(np.float32)
    env = envmap.EnvironmentMap.from_array(faces, "faces").convert("vstrip", preset="openexr")
    path = tmp_path / "cube.exr"
    write_with_mips(env, path, mips=True, dtype="float")
    tiles, kind = _tiles(path)
    assert tiles.mode == OpenEXR.MIPMAP_LEVELS and kind == OpenEXR.ENVMAP_CUBE
    levels = _exr_levels(path)
    assert [level.shape[:2] for level in levels] == [(48, 8), (24, 4), (12, 2), (6, 1), (3, 1),
                                                     (1, 1)]
    omega = _face_solid_angles(n)[None, ..., None]
    strip = env.pixels.reshape(6, n, n, 3)
    # the 1-texel faces: each face's solid-angle-weighted mean, the faces in their places
    per_face = (strip * omega).sum(axis=(1, 2)) / omega.sum()
    np.testing.assert_allclose(levels[3][:, 0], per_face, rtol=1e-5)
    np.testing.assert_allclose(levels[-1][0, 0], (strip * omega).sum(axis=(0, 1, 2)) / (4 * np.pi),
                               rtol=1e-5)
    back = envmap.read(path)
    assert (back.layout, back.preset) == ("vstrip", "openexr")
    np.testing.assert_array_equal(back.pixels, env.pixels)


def test_mip_levels_are_refused_where_they_cannot_go(tmp_path):
    from envmap.io.mipmaps import write as write_with_mips

    ball = envmap.EnvironmentMap.from_array(np.ones((8, 8, 3), np.float32), "mirrorball")
    with pytest.raises(ImageIOError, match=r"ball\.exr: .*lat-long or one cube image"):
        write_with_mips(ball, tmp_path / "ball.exr", mips=True)
    sky = envmap.EnvironmentMap.from_array(np.ones((8, 16, 3), np.float32), "latlong")
    with pytest.raises(ImageIOError, match=r"sky\.png: .*PNG holds one image"):
        write_with_mips(sky, tmp_path / "sky.png", mips=True)
    cube = envmap.EnvironmentMap.from_array(np.ones((6, 6, 6, 3), np.float32), "faces")
    with pytest.raises(ImageIOError, match=r"power of two, got 6"):
        write_with_mips(cube.convert("hstrip"), tmp_path / "cube.exr", mips=True)
    assert not list(tmp_path.iterdir())


def test_mips_into_a_tiled_exr_from_the_command_line_and_the_api(tmp_path):
    import OpenImageIO as oiio
    from click.testing import CliRunner
    from envmap_cli.main import cli

    sample = Path(__file__).resolve().parents[1] / "samples" / "sky_latlong.exr"
    out = tmp_path / "sky_mips.exr"
    result = CliRunner().invoke(cli, ["convert", str(sample), str(out), "--to", "latlong",
                                      "--size", "64", "--mips"])
    assert result.exit_code == 0, result.output
    image = oiio.ImageInput.open(str(out))
    shapes = []
    level = 0
    while image.seek_subimage(0, level):
        shapes.append((image.spec().width, image.spec().height))
        level += 1
    image.close()
    assert shapes == [(64, 32), (32, 16), (16, 8), (8, 4), (4, 2), (2, 1), (1, 1)]
    # the API writes the same chain; a layout a tiled EXR cannot hold is refused first
    env = envmap.read(str(sample))
    small = envmap.convert(env, "hstrip", size=16)
    written = small.write(tmp_path / "strip.exr", mips=True)
    assert written
    result = CliRunner().invoke(cli, ["convert", str(sample), str(tmp_path / "ball.exr"),
                                      "--to", "mirrorball", "--mips"])
    assert result.exit_code == 2 and "--mips" in result.output
    assert not (tmp_path / "ball.exr").exists()

"""Crosses and strips as each engine slices them.

A preset places its faces in a cross the way its program does (which cell
holds which face, which cells are turned). Each layout written with a preset
is read back here through that program's own slicing rule, transcribed below
with its citation and written apart from envmap.projections:

- Unity: the 6-frame decoder of the built-in ``Skybox/Panoramic`` shader
  (Lex-DRL/unity-builtin_shaders, DefaultResourcesExtra/Skybox-Panoramic.shader,
  ``ToCubeCoords`` and the face layouts of its vertex shader), the layouts the
  Unity Manual's "Cubemap texture Import Settings" lists for *6 Frames Layout*
  (crosses, and the sequence +x -x +y -y +z -z in a row or a column);
- cmft: the binary beside the checkout splits envmap's crosses into faces, and
  writes crosses envmap reads (its image.cpp ``imageCrossFromCubemap``: the row
  -X +Z +X -Z under +Y, -Y below, the vertical cross's -Z flipped in x and y).
"""

from __future__ import annotations

import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import envmap
from envmap.projections.presets import PRESETS
from envmap.testing import reference

ROOT = Path(__file__).resolve().parents[1]
CMFT = ROOT.parent / "shared" / "tools" / "cmft" / "cmft"

# Skybox-Panoramic.shader, vert(): per layout the centre of each face in face-sized units
# from the texture's bottom-left corner (x, y of the positive face, then of the negative
# one), layout.x > 0 marking the vertical cross, layout.yz = 1 / (columns, rows)
UNITY_FRAMES = {
    "hstrip": ((0.5, 0.5, 1.5, 0.5), (2.5, 0.5, 3.5, 0.5), (4.5, 0.5, 5.5, 0.5), (-1, 6, 1)),
    "hcross": ((2.5, 1.5, 0.5, 1.5), (1.5, 2.5, 1.5, 0.5), (1.5, 1.5, 3.5, 1.5), (-1, 4, 3)),
    "vcross": ((2.5, 2.5, 0.5, 2.5), (1.5, 3.5, 1.5, 1.5), (1.5, 2.5, 1.5, 0.5), (1, 3, 4)),
    "vstrip": ((0.5, 5.5, 0.5, 4.5), (0.5, 3.5, 0.5, 2.5), (0.5, 1.5, 0.5, 0.5), (-1, 1, 6)),
}


def unity_six_frames_uv(d: np.ndarray, layout: str) -> np.ndarray:
    """(..., 2) texture (u, v), v up from the bottom row, where Unity's 6-frame decoder
    (ToCubeCoords) reads direction d (Unity's frame) in a ``layout`` image."""
    face_x, face_y, face_z, (vertical, columns, rows) = UNITY_FRAMES[layout]
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    a = np.abs(d)
    on_x = (a[..., 0] > np.maximum(a[..., 1], a[..., 2])).astype(float)
    on_y = (a[..., 1] > np.maximum(a[..., 0], a[..., 2])).astype(float)
    on_z = (a[..., 2] > np.maximum(a[..., 0], a[..., 1])).astype(float)
    # tcAndLen = mul(absdir, float3x3(coords.zyx, coords.xzy, float3(-coords.xy, coords.z)))
    tc0 = on_x * z + on_y * x - on_z * x
    tc1 = on_x * y + on_y * z - on_z * y
    length = on_x * x + on_y * y + on_z * z
    tc0, tc1 = tc0 / length, tc1 / length
    positive = length > 0
    # flip-flop: positive faces absdir.yx - 0.5; negative ones (absdir.z, 0) - 0.5 in the
    # vertical cross, else (0, absdir.z) - 0.5
    if vertical > 0:
        negative = (on_z, np.zeros_like(on_z))
    else:
        negative = (np.zeros_like(on_z), on_z)
    tc0 = tc0 * (np.where(positive, on_y, negative[0]) - 0.5)
    tc1 = tc1 * (np.where(positive, on_x, negative[1]) - 0.5)
    centre = [sum(w * np.float64(f[i]) for w, f in ((on_x, face_x), (on_y, face_y),
                                                   (on_z, face_z))) for i in range(4)]
    u = (tc0 + np.where(positive, centre[0], centre[2])) / columns
    v = (tc1 + np.where(positive, centre[1], centre[3])) / rows
    return np.stack([u, v], -1)


def direction_faces(size: int, preset: str) -> envmap.EnvironmentMap:
    """Faces whose texels hold their own direction (envmap's frame), alpha 1."""
    dirs, _ = envmap.texel_directions("faces", size, preset=preset)
    pixels = np.concatenate([dirs, np.ones(dirs.shape[:-1] + (1,))], -1).astype(np.float32)
    return envmap.EnvironmentMap.from_array(pixels, "faces", preset=preset)


@pytest.mark.parametrize("layout", list(UNITY_FRAMES))
def test_unity_slices_the_layout_written_for_it_as_envmap_placed_it(layout):
    """Every texel of a unity cross or strip lies where Unity's decoder reads the direction
    it holds: Unity's d (= M^T of envmap's) lands on the texel's own centre."""
    size = 16
    image = envmap.convert(direction_faces(size, "openexr"), layout, preset="unity").pixels
    height, width = image.shape[:2]
    inside = image[..., 3] > 0
    assert inside.sum() == 6 * size * size
    rows, cols = np.nonzero(inside)
    d_env = image[rows, cols, :3].astype(np.float64)
    d_env /= np.linalg.norm(d_env, axis=-1, keepdims=True)
    d_unity = d_env @ PRESETS["unity"].matrix          # M^T d for each row: M is orthogonal
    uv = unity_six_frames_uv(d_unity, layout)
    np.testing.assert_allclose(uv[:, 0] * width, cols + 0.5, atol=1e-4)
    np.testing.assert_allclose((1.0 - uv[:, 1]) * height, rows + 0.5, atol=1e-4)


def test_unitys_cross_shows_envmap_plus_x_in_front_and_is_not_envmaps():
    faces = direction_faces(4, "openexr")
    unity = envmap.convert(faces, "hcross", preset="unity").pixels
    ours = envmap.convert(faces, "hcross").pixels
    front = unity[4:8, 4:8, :3].mean(axis=(0, 1))
    np.testing.assert_allclose(front / np.linalg.norm(front), [1, 0, 0], atol=1e-6)
    assert not np.array_equal(unity, ours)


def test_the_presets_command_draws_the_presets_cross():
    from click.testing import CliRunner
    from envmap_cli.main import cli

    shown = CliRunner().invoke(cli, ["presets", "unity"]).output
    assert "[ -Z ][ +X ][ +Z ][ -X ]" in shown            # Unity's +Z (envmap's +X) in front
    shown = CliRunner().invoke(cli, ["presets", "openexr"]).output
    assert "[ +X ][ +Z ][ -X ][ -Z ]" in shown


def test_a_studio_preset_names_its_cross(tmp_path):
    from envmap.projections.presets import load_preset

    path = tmp_path / "studio.toml"
    path.write_text("faces = 'gl'\nmatrix = [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]\n")
    faces = direction_faces(4, "gl")
    gl = envmap.convert(faces, "vcross", preset="unity").pixels
    assert load_preset(str(path)).crosses == "gl"
    path = tmp_path / "unity_like.toml"               # (a new file: presets are cached)
    path.write_text("faces = 'gl'\nmatrix = [[0, 0, 1], [0, 1, 0], [1, 0, 0]]\n")
    np.testing.assert_array_equal(envmap.convert(faces, "vcross", preset=str(path)).pixels, gl)
    path = tmp_path / "openexr_cross.toml"
    path.write_text("faces = 'gl'\nmatrix = [[0, 0, 1], [0, 1, 0], [1, 0, 0]]\n"
                    "crosses = 'openexr'\n")
    assert not np.array_equal(envmap.convert(faces, "vcross", preset=str(path)).pixels, gl)


@pytest.mark.parametrize("name", ["unity", "cmft", "gl", "openexr", "godot"])
@pytest.mark.parametrize("layout", ["hcross", "vcross", "hstrip", "vstrip"])
def test_preset_then_from_preset_gives_the_cube_back_texel_for_texel(tmp_path, name, layout):
    """The command line: --to LAYOUT --preset NAME, then --from-preset NAME back to faces."""
    from click.testing import CliRunner
    from envmap_cli.main import cli

    faces = envmap.convert(envmap.read("samples/sky_latlong.exr"), "faces", size=16)
    vstrip = tmp_path / "in.exr"
    envmap.convert(faces, "vstrip").write(vstrip)
    out, back = tmp_path / f"{layout}.exr", tmp_path / "back.exr"
    runner = CliRunner()
    done = runner.invoke(cli, ["convert", str(vstrip), str(out), "--to", layout,
                               "--preset", name])
    assert done.exit_code == 0, done.output
    written = envmap.read(out)
    assert written.preset == name                        # recorded in the file
    done = runner.invoke(cli, ["convert", str(out), str(back), "--from", layout,
                               "--from-preset", name, "--to", "vstrip", "--preset", "openexr"])
    assert done.exit_code == 0, done.output
    np.testing.assert_array_equal(envmap.read(back).pixels, envmap.read(vstrip).pixels)


# --- cmft, an independent reader and writer of crosses ------------------------------------


def write_float_dds(path: Path, image: np.ndarray) -> None:
    """A 2D RGBA float DDS (the DX10 header, DXGI_FORMAT_R32G32B32A32_FLOAT = 2), from the
    published layout (Microsoft, "DDS_HEADER" and "DDS_HEADER_DXT10")."""
    height, width, _ = image.shape
    flags = 0x1 | 0x2 | 0x4 | 0x8 | 0x1000            # CAPS HEIGHT WIDTH PITCH PIXELFORMAT
    header = struct.pack("<4s7I44x", b"DDS ", 124, flags, height, width, width * 16, 0, 1)
    pixel_format = struct.pack("<2I4s5I", 32, 0x4, b"DX10", 0, 0, 0, 0, 0)
    caps = struct.pack("<4I4x", 0x1000, 0, 0, 0)
    dx10 = struct.pack("<5I", 2, 3, 0, 1, 0)           # format, TEXTURE2D, misc, array, misc2
    path.write_bytes(header + pixel_format + caps + dx10
                     + np.ascontiguousarray(image, dtype="<f4").tobytes())


def read_float_dds(path: Path, faces: int) -> np.ndarray:
    """(faces, H, W, 4) float32 level 0 of an RGBA float DDS, legacy (FourCC 116) or DX10."""
    data = path.read_bytes()
    height, width = struct.unpack_from("<2I", data, 12)
    offset = 148 if data[84:88] == b"DX10" else 128
    count = faces * height * width * 4
    return np.frombuffer(data, "<f4", count, offset).reshape(faces, height, width, 4)


def run_cmft(cwd: Path, source: str, output: str, params: str) -> None:
    done = subprocess.run([str(CMFT), "--input", source, "--filter", "none", "--outputNum", "1",
                           "--output0", output, "--output0params", params],
                          cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:]


def gl_faces_in_cmft_frame_as_envmap() -> np.ndarray:
    """(6, 3, 3) F, R, U of cmft's faces (the GL / KTX table, cubemaputils.h) mapped by M."""
    matrix = PRESETS["cmft"].matrix
    faces = np.zeros((6, 3, 3))
    for axis, (sc, tc) in reference.GL_TABLE.items():
        faces[axis] = [matrix @ reference.AXES[axis], matrix @ np.array(sc, float),
                       -(matrix @ np.array(tc, float))]
    return faces


@pytest.mark.skipif(not CMFT.exists(), reason="cmft is not beside the checkout")
@pytest.mark.parametrize("layout", ["hcross", "vcross", "hstrip"])
def test_cmft_splits_a_cross_written_with_the_cmft_preset_into_its_own_faces(tmp_path, layout):
    """envmap writes the layout; cmft cuts it into a cube: each of cmft's faces, texel for
    texel, holds the direction the GL table gives there in cmft's frame (seen through M)."""
    size = 8
    image = envmap.convert(direction_faces(size, "openexr"), layout, preset="cmft").pixels
    write_float_dds(tmp_path / "in.dds", image)
    run_cmft(tmp_path, "in.dds", "out", "dds,rgba32f,cubemap")
    cube = read_float_dds(tmp_path / "out.dds", 6)
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, centres)
    table = gl_faces_in_cmft_frame_as_envmap()
    for face in range(6):
        expected = reference.strip_direction(table, face, u, v)
        np.testing.assert_allclose(cube[face, ..., :3], expected, atol=1e-6)
    # and the same texels as envmap's own faces with the preset, exactly
    np.testing.assert_array_equal(
        cube[..., :3], envmap.convert(envmap.EnvironmentMap.from_array(image, layout,
                                                                       preset="cmft"),
                                      "faces", preset="cmft").pixels[..., :3])


@pytest.mark.skipif(not CMFT.exists(), reason="cmft is not beside the checkout")
@pytest.mark.parametrize("layout", ["hcross", "vcross"])
def test_a_cross_cmft_writes_reads_back_with_from_preset_cmft(tmp_path, layout):
    size = 8
    faces = direction_faces(size, "cmft")
    write_float_dds(tmp_path / "strip.dds", envmap.convert(faces, "hstrip").pixels)
    run_cmft(tmp_path, "strip.dds", "cross", f"dds,rgba32f,{layout}")
    rows, cols = (3, 4) if layout == "hcross" else (4, 3)
    data = (tmp_path / "cross.dds").read_bytes()
    assert struct.unpack_from("<2I", data, 12) == (rows * size, cols * size)
    cross = read_float_dds(tmp_path / "cross.dds", 1)[0]
    env = envmap.EnvironmentMap.from_array(np.ascontiguousarray(cross), layout, preset="cmft")
    back = envmap.convert(env, "faces", preset="cmft").pixels
    np.testing.assert_array_equal(back, faces.pixels)

"""What a bilinear lat-long -> cube conversion could cost on this machine.

    python benchmarks/bound.py [--face N]

Micro-benchmarks, each in ns per output texel of a lat-long 4N x 2N -> six
N^2 faces conversion (N = 1024 by default), for 1 thread and for all threads:

* ``copy``: streaming bandwidth (numpy and numba copies of a 1 GB array);
* ``gather``: the memory part alone -- every output texel reads its 4 taps x 3
  channels at the source positions the real conversion uses (precomputed) and
  writes 3 floats; and the same with random tap positions (the worst case);
* ``math``: the arithmetic part alone -- per texel the face direction (one
  sqrt), a 3x3 rotation, atan2 x 2 + hypot, the floors and bilinear weights,
  no source reads;
* ``fused``: a minimal single-pass kernel doing both (float64 maths as in
  envmap, fastmath off), checked against ``envmap.convert``; plus variants that
  add one of the costs envmap's generic kernel has (an integer ``%`` per tap,
  accumulating into the output array instead of registers);
* ``gather tiled``: the real gather walked in 16 x 128 output tiles, as
  envmap's direct gather walks it;
* ``envmap plan`` / ``envmap gather``: envmap's two stages -- computing the
  sampling plan of the geometry (what a first call pays) and the warm
  gather through it (what every later call pays);
* ``envmap stages``: envmap's one-pass compiled pieces in kernels of this file --
  texel directions; + source coordinates; + ``resolve_tap`` per tap (blend
  inline); + ``add_tap``; the whole ``sample_weighted``.

Writes ``benchmarks/results/bound.json``.
"""

from __future__ import annotations

import argparse
import math
import sys

import _common as common
import numba
import numpy as np
from numba import njit, prange

# canonical faces (docs/conventions.md §4, OpenEXR): rows F, R, U for +X -X +Y -Y +Z -Z
BASIS = np.array([
    [[1, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[-1, 0, 0], [0, 0, -1], [0, 1, 0]],
    [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
    [[0, 0, 1], [-1, 0, 0], [0, 1, 0]],
    [[0, 0, -1], [1, 0, 0], [0, 1, 0]],
], dtype=np.float64)

FLAGS = {"cache": False, "nogil": True, "fastmath": False}


# --- streaming ----------------------------------------------------------------


@njit(parallel=True, **FLAGS)
def _copy(src, dst):
    for i in prange(src.size):
        dst[i] = src[i]


# --- memory part: gathers at given tap positions ------------------------------


@njit(**FLAGS)
def _gather_texel(flat, height, width, tap, weight, t, out):
    """out[t] = the bilinear blend of 4 taps x 3 channels at tap[t], weight[t]."""
    base = tap[t]
    wx = weight[t, 0]
    wy = weight[t, 1]
    j = base // width
    i = base - j * width
    i1 = i + 1 if i + 1 < width else 0
    j1 = j + 1 if j + 1 < height else height - 1
    w00 = (1.0 - wx) * (1.0 - wy)
    w01 = wx * (1.0 - wy)
    w10 = (1.0 - wx) * wy
    w11 = wx * wy
    a = 3 * (j * width + i)
    b = 3 * (j * width + i1)
    c = 3 * (j1 * width + i)
    d = 3 * (j1 * width + i1)
    for ch in range(3):
        out[t, ch] = (w00 * flat[a + ch] + w01 * flat[b + ch] + w10 * flat[c + ch]
                      + w11 * flat[d + ch])


@njit(parallel=True, **FLAGS)
def _gather(src, tap, weight, out):
    """out[t] = sum of 4 taps x 3 channels; tap[t] = flat index of the top-left tap."""
    height, width, _ = src.shape
    flat = src.reshape(-1)
    for t in prange(tap.shape[0]):
        _gather_texel(flat, height, width, tap, weight, t, out)


@njit(parallel=True, **FLAGS)
def _gather_tiled(src, tap, weight, out, face, tile_rows, tile_columns):
    """:func:`_gather` over the (6 face, face) output in tiles instead of rows."""
    height, width, _ = src.shape
    flat = src.reshape(-1)
    rows = 6 * face
    across = (face + tile_columns - 1) // tile_columns
    down = (rows + tile_rows - 1) // tile_rows
    for tile in prange(down * across):
        r0 = (tile // across) * tile_rows
        c0 = (tile % across) * tile_columns
        for r in range(r0, min(r0 + tile_rows, rows)):
            for c in range(c0, min(c0 + tile_columns, face)):
                _gather_texel(flat, height, width, tap, weight, r * face + c, out)


# --- arithmetic part ------------------------------------------------------------


@njit(parallel=True, **FLAGS)
def _math(basis, rot, face, width, height, sums):
    """Per texel: direction, rotation, lat-long coordinates and weights; no reads."""
    rows = 6 * face
    for r in prange(rows):
        k = r // face
        v = (r - k * face + 0.5) / face
        b = 2.0 * v - 1.0
        acc = 0.0
        for c in range(face):
            a = 2.0 * (c + 0.5) / face - 1.0
            x = basis[k, 0, 0] + a * basis[k, 1, 0] - b * basis[k, 2, 0]
            y = basis[k, 0, 1] + a * basis[k, 1, 1] - b * basis[k, 2, 1]
            z = basis[k, 0, 2] + a * basis[k, 1, 2] - b * basis[k, 2, 2]
            n = math.sqrt(x * x + y * y + z * z)
            x /= n
            y /= n
            z /= n
            sx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z
            sy = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z
            sz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z
            lon = math.atan2(sx, sz)
            lat = math.atan2(sy, math.hypot(sx, sz))
            col = (0.5 - lon / (2.0 * math.pi)) * width - 0.5
            row = (0.5 - lat / math.pi) * height - 0.5
            i0 = math.floor(col)
            j0 = math.floor(row)
            tx = col - i0
            ty = row - j0
            acc += (1.0 - tx) * (1.0 - ty) + tx * ty + i0 + j0
        sums[r] = acc


@njit(**FLAGS)
def _atan2_loop(n):
    acc = 0.0
    for i in range(n):
        acc += math.atan2(1.0 + i * 1e-9, 0.5)
    return acc


@njit(**FLAGS)
def _hypot_loop(n):
    acc = 0.0
    for i in range(n):
        acc += math.hypot(1.0 + i * 1e-9, 0.5)
    return acc


@njit(**FLAGS)
def _sqrt_loop(n):
    acc = 0.0
    for i in range(n):
        acc += math.sqrt(1.0 + i * 1e-9)
    return acc


@njit(**FLAGS)
def _empty_loop(n):
    acc = 0.0
    for i in range(n):
        acc += 1.0 + i * 1e-9
    return acc


# --- both: a minimal fused kernel and variants ------------------------------------


@njit(parallel=True, **FLAGS)
def _fused(src, basis, rot, out, modulo, accumulate_in_out):
    """Lat-long -> faces, bilinear, periodic in u, clamped rows.

    ``modulo``: wrap every tap with an integer ``%`` (as a generic kernel does)
    instead of a compare.  ``accumulate_in_out``: add each tap into ``out``
    (zero-filled) instead of a register.
    """
    height, width, channels = src.shape
    face = out.shape[1]
    rows = 6 * face
    for r in prange(rows):
        k = r // face
        rr = r - k * face
        b = 2.0 * (rr + 0.5) / face - 1.0
        for c in range(face):
            a = 2.0 * (c + 0.5) / face - 1.0
            x = basis[k, 0, 0] + a * basis[k, 1, 0] - b * basis[k, 2, 0]
            y = basis[k, 0, 1] + a * basis[k, 1, 1] - b * basis[k, 2, 1]
            z = basis[k, 0, 2] + a * basis[k, 1, 2] - b * basis[k, 2, 2]
            n = math.sqrt(x * x + y * y + z * z)
            x /= n
            y /= n
            z /= n
            sx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z
            sy = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z
            sz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z
            lon = math.atan2(sx, sz)
            lat = math.atan2(sy, math.hypot(sx, sz))
            col = (0.5 - lon / (2.0 * math.pi)) * width - 0.5
            row = (0.5 - lat / math.pi) * height - 0.5
            fi = math.floor(col)
            fj = math.floor(row)
            tx = col - fi
            ty = row - fj
            i0 = int(fi)
            j0 = int(fj)
            if modulo:
                i1 = (i0 + 1) % width
                i0 = i0 % width
            else:
                if i0 < 0:
                    i0 += width
                i1 = i0 + 1
                if i1 >= width:
                    i1 -= width
            j1 = min(j0 + 1, height - 1)
            j0 = max(j0, 0)
            w00 = (1.0 - tx) * (1.0 - ty)
            w01 = tx * (1.0 - ty)
            w10 = (1.0 - tx) * ty
            w11 = tx * ty
            if accumulate_in_out:
                for ch in range(channels):
                    out[k, rr, c, ch] += w00 * src[j0, i0, ch]
                for ch in range(channels):
                    out[k, rr, c, ch] += w01 * src[j0, i1, ch]
                for ch in range(channels):
                    out[k, rr, c, ch] += w10 * src[j1, i0, ch]
                for ch in range(channels):
                    out[k, rr, c, ch] += w11 * src[j1, i1, ch]
            else:
                for ch in range(channels):
                    out[k, rr, c, ch] = (w00 * src[j0, i0, ch] + w01 * src[j0, i1, ch]
                                         + w10 * src[j1, i0, ch] + w11 * src[j1, i1, ch])


# --- envmap's own kernel pieces, stage by stage ----------------------------------


def envmap_stages():
    """Kernels that run envmap's compiled pieces one stage at a time.

    Built from ``envmap.kernels`` at run time; returns None when those
    internals have changed shape (the rest of this script does not need them).
    """
    try:
        from envmap.kernels.filters import add_tap, sample_weighted
        from envmap.kernels.geometry import image_point, texel_direction
        from envmap.kernels.taps import resolve_tap
    except ImportError:
        return None

    @njit(parallel=True, **FLAGS)
    def taps(kind, basis, grid, face, src_kind, src, src_basis, src_origin, src_axis_cell,
             src_face, out, use_add_tap):
        """Coordinates, then envmap's resolve_tap per tap; blend inline or with add_tap."""
        height, width, channels = out.shape
        for r in prange(height):
            for c in range(width):
                x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, basis,
                                              grid, face)
                col, row, k = image_point(src_kind, x, y, z, src.shape[0], src.shape[1],
                                          src_basis, src_origin, src_axis_cell, src_face)
                fx = col - 0.5
                fy = row - 0.5
                i0 = int(math.floor(fx))
                j0 = int(math.floor(fy))
                tx = fx - i0
                ty = fy - j0
                for dj in range(2):
                    wy = ty if dj == 1 else 1.0 - ty
                    for di in range(2):
                        wx = tx if di == 1 else 1.0 - tx
                        tr, tc, _ = resolve_tap(src_kind, i0 + di, j0 + dj, src.shape[0],
                                                src.shape[1], k, src_basis, src_origin,
                                                src_axis_cell, src_face)
                        if use_add_tap:
                            add_tap(src, tr, tc, wx * wy, out, r, c)
                        else:
                            for ch in range(channels):
                                out[r, c, ch] += wx * wy * src[tr, tc, ch]

    @njit(parallel=True, **FLAGS)
    def directions(kind, height, width, basis, grid, face, sums):
        for r in prange(height):
            acc = 0.0
            for c in range(width):
                x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, basis,
                                              grid, face)
                acc += x + y + z
            sums[r] = acc

    @njit(parallel=True, **FLAGS)
    def coordinates(kind, height, width, basis, grid, face, rot, src_kind, src_h, src_w,
                    src_basis, src_origin, src_axis_cell, src_face, sums):
        for r in prange(height):
            acc = 0.0
            for c in range(width):
                x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, basis,
                                              grid, face)
                tx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z
                ty = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z
                tz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z
                col, row, k = image_point(src_kind, tx, ty, tz, src_h, src_w, src_basis,
                                          src_origin, src_axis_cell, src_face)
                acc += col + row + k
            sums[r] = acc

    @njit(parallel=True, **FLAGS)
    def sampled(kind, basis, grid, face, rot, src_kind, src, src_basis, src_origin,
                src_axis_cell, src_face, out):
        height, width, channels = out.shape
        for r in prange(height):
            for c in range(width):
                x, y, z, ok = texel_direction(kind, c + 0.5, r + 0.5, height, width, basis,
                                              grid, face)
                tx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z
                ty = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z
                tz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z
                col, row, k = image_point(src_kind, tx, ty, tz, src.shape[0], src.shape[1],
                                          src_basis, src_origin, src_axis_cell, src_face)
                w = sample_weighted(src, src_kind, col, row, k, 1, src_basis, src_origin,
                                    src_axis_cell, src_face, 1.0, out, r, c)
                for ch in range(channels):
                    out[r, c, ch] /= w

    return directions, coordinates, sampled, taps


def measure_stages(face: int) -> dict[str, float] | None:
    """ns per texel of envmap's direction, coordinate and sampling stages (cumulative)."""
    import envmap
    from envmap.projections import get_projection

    kernels = envmap_stages()
    if kernels is None:
        return None
    directions, coordinates, sampled, taps = kernels
    try:
        width = 4 * face
        src = common.latlong_scene(width)
        source = get_projection("latlong", "openexr")
        target = get_projection("faces", "openexr")
        st = source.tables(src.shape[:2])
        height_d, width_d = target.image_shape(face)
        tt = target.tables((height_d, width_d))
        rot = np.eye(3)
        texels = height_d * width_d
        per = 1e9 / texels
        sums = np.empty(height_d)
        out = {}
        out["directions_ns"] = best(lambda: directions(target.kind, height_d, width_d, tt.basis,
                                                       tt.grid, tt.face_size, sums)) * per
        out["plus_coordinates_ns"] = best(lambda: coordinates(
            target.kind, height_d, width_d, tt.basis, tt.grid, tt.face_size, rot, source.kind,
            src.shape[0], src.shape[1], st.basis, st.origin, st.axis_cell, st.face_size,
            sums)) * per
        dst = np.zeros((height_d, width_d, 3), np.float32)
        out["plus_sampling_ns"] = best(lambda: (dst.fill(0.0), sampled(
            target.kind, tt.basis, tt.grid, tt.face_size, rot, source.kind, src, st.basis,
            st.origin, st.axis_cell, st.face_size, dst))) * per
        for name, use_add in (("coordinates_resolve_tap_ns", False),
                              ("coordinates_resolve_tap_add_tap_ns", True)):
            out[name] = best(lambda: (dst.fill(0.0), taps(
                target.kind, tt.basis, tt.grid, tt.face_size, source.kind, src, st.basis,
                st.origin, st.axis_cell, st.face_size, dst, use_add))) * per
        dst.fill(0.0)
        sampled(target.kind, tt.basis, tt.grid, tt.face_size, rot, source.kind, src, st.basis,
                st.origin, st.axis_cell, st.face_size, dst)
        ref = envmap.convert(envmap.EnvironmentMap.from_array(src, "latlong"), "faces",
                             size=face, **common.plain_bilinear()).pixels
        out["stages_vs_envmap_mad"] = float(np.abs(dst.reshape(ref.shape) - ref).mean())
        return out
    except Exception as error:  # internals changed: report, do not fail the script
        print(f"note: envmap stage timing skipped ({type(error).__name__}: {error})")
        return None


# --- driver ---------------------------------------------------------------------


def tap_positions(face: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat top-left tap index and (tx, ty) of every output texel of the real conversion."""
    import envmap

    dirs, _ = envmap.texel_directions("faces", face)
    d = dirs.reshape(-1, 3).astype(np.float64)
    height = width // 2
    lon = np.arctan2(d[:, 0], d[:, 2])
    lat = np.arctan2(d[:, 1], np.hypot(d[:, 0], d[:, 2]))
    col = (0.5 - lon / (2 * np.pi)) * width - 0.5
    row = (0.5 - lat / np.pi) * height - 0.5
    i0 = np.floor(col)
    j0 = np.floor(row)
    weight = np.stack([col - i0, row - j0], axis=1)
    i0 = i0.astype(np.int64) % width
    j0 = np.clip(j0.astype(np.int64), 0, height - 1)
    return j0 * width + i0, weight


def best(function, repeats: int = 5, parallel: bool = True) -> float:
    """Median wall time; with ``CPU_METRIC`` set, median CPU time / threads instead.

    ``parallel``: the function runs on numba's threads (else on one thread).
    """
    stats = common.timed(function, repeats=repeats, warmup=1)
    if CPU_METRIC:
        return stats["cpu_median_s"] / (numba.get_num_threads() if parallel else 1)
    return stats["median_s"]


CPU_METRIC = False


def measure(face: int, threads: int) -> dict[str, float]:
    numba.set_num_threads(threads)
    texels = 6 * face * face
    width = 4 * face
    height = width // 2
    per = 1e9 / texels
    out: dict[str, float] = {}

    src = common.latlong_scene(width)
    tap, weight = tap_positions(face, width)
    dst = np.empty((texels, 3), dtype=np.float32)
    out["gather_real_ns"] = best(lambda: _gather(src, tap, weight, dst)) * per
    out["gather_real_tiled_ns"] = best(
        lambda: _gather_tiled(src, tap, weight, dst, face, 16, 128)) * per
    rng = np.random.default_rng(1)
    random_tap = rng.integers(0, height * width, size=texels)
    out["gather_random_ns"] = best(lambda: _gather(src, random_tap, weight, dst)) * per
    del tap, weight, random_tap, dst

    rot = np.eye(3)
    sums = np.empty(6 * face)
    out["math_ns"] = best(lambda: _math(BASIS, rot, face, width, height, sums)) * per

    faces = np.empty((6, face, face, 3), dtype=np.float32)
    out["fused_ns"] = best(lambda: _fused(src, BASIS, rot, faces, False, False)) * per
    out["fused_modulo_ns"] = best(lambda: _fused(src, BASIS, rot, faces, True, False)) * per
    out["fused_accumulate_ns"] = best(lambda: (faces.fill(0.0),
                                               _fused(src, BASIS, rot, faces, False, True))) * per
    out["zero_fill_ns"] = best(lambda: faces.fill(0.0)) * per
    out["fused_fresh_output_ns"] = best(
        lambda: _fused(src, BASIS, rot, np.empty((6, face, face, 3), np.float32), False,
                       False)) * per

    # envmap's two stages on the same geometry: planning, and the warm gather
    import envmap
    from envmap.kernels.plan import gather_direct, gather_tile_count
    from envmap.sampling.plan import compute_plan_rows

    source, target = envmap.get_projection("latlong"), envmap.get_projection("faces")
    shape = target.image_shape(face)
    out["envmap_plan_ns"] = best(
        lambda: compute_plan_rows(source, src.shape, target, shape, rot, 0, shape[0])) * per
    plan = compute_plan_rows(source, src.shape, target, shape, rot, 0, shape[0])
    flat = src.reshape(-1)
    tile_sums = np.empty(gather_tile_count(*shape), dtype=np.float32)
    out["envmap_gather_ns"] = best(
        lambda: gather_direct(flat, width, plan.taps, plan.fractions, 0,
                              faces.reshape(shape + (3,)), tile_sums)) * per
    return out


def check_fused(face: int = 128) -> float:
    """Mean |fused - envmap.convert| on a small map (they must compute the same thing)."""
    import envmap

    width = 4 * face
    src = common.latlong_scene(width)
    faces = np.empty((6, face, face, 3), dtype=np.float32)
    _fused(src, BASIS, np.eye(3), faces, False, False)
    env = envmap.EnvironmentMap.from_array(src, "latlong")
    ref = envmap.convert(env, "faces", size=face, **common.plain_bilinear()).pixels
    return float(np.abs(faces - ref).mean())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--face", type=int, default=1024)
    parser.add_argument("--metric", choices=("wall", "cpu"), default="wall",
                        help="wall time, or process CPU time / threads (steadier on a busy "
                             "machine)")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="S",
                        help="wait up to S seconds for idle CPUs first (default 300)")
    args = parser.parse_args(argv)
    quiet = common.wait_for_quiet(args.wait_quiet)
    face = args.face
    global CPU_METRIC
    CPU_METRIC = args.metric == "cpu"
    threads = numba.get_num_threads()
    load_before = common.os.getloadavg()

    # streaming bandwidth
    n = 256 * 1024 * 1024  # 1 GiB of float32
    a = np.ones(n, dtype=np.float32)
    b = np.ones(n, dtype=np.float32)
    numpy_copy = best(lambda: np.copyto(b, a), repeats=5, parallel=False)
    numba.set_num_threads(threads)
    numba_copy = best(lambda: _copy(a, b), repeats=5)
    numba.set_num_threads(1)
    numba_copy_1 = best(lambda: _copy(a, b), repeats=5)
    numba.set_num_threads(threads)
    bandwidth = {"numpy_copy_GBps": 2 * a.nbytes / numpy_copy / 1e9,
                 "numba_copy_GBps": 2 * a.nbytes / numba_copy / 1e9,
                 "numba_copy_1thread_GBps": 2 * a.nbytes / numba_copy_1 / 1e9}
    del a, b

    # single operations, serial
    count = 20_000_000
    empty = best(lambda: _empty_loop(count), parallel=False) / count * 1e9
    ops = {"atan2_ns": best(lambda: _atan2_loop(count), parallel=False) / count * 1e9 - empty,
           "hypot_ns": best(lambda: _hypot_loop(count), parallel=False) / count * 1e9 - empty,
           "sqrt_ns": best(lambda: _sqrt_loop(count), parallel=False) / count * 1e9 - empty,
           "loop_ns": empty}

    results = {"1": measure(face, 1), str(threads): measure(face, threads)}
    stages = {}
    for t in (1, threads):
        numba.set_num_threads(t)
        stages[str(t)] = measure_stages(face)
    numba.set_num_threads(threads)
    check = check_fused()

    # envmap itself on the same conversion
    import envmap

    env = envmap.EnvironmentMap.from_array(common.latlong_scene(4 * face), "latlong")
    kwargs = common.plain_bilinear()
    envmap.convert(envmap.EnvironmentMap.from_array(common.latlong_scene(256), "latlong"),
                   "faces", size=64, **kwargs)
    texels = 6 * face * face
    envmap_ns = {}
    for t in (1, threads):
        numba.set_num_threads(t)
        envmap_ns[str(t)] = best(lambda: envmap.convert(env, "faces", size=face, **kwargs)) / texels * 1e9
    numba.set_num_threads(threads)

    # bytes per output texel at the natural size: read 4/3 source texels, write one
    # (plus the write-allocate read of the output line)
    bytes_per_texel = 12 * (4 / 3) + 12 + 12
    memory_floor = {f"{t}_threads_ns": bytes_per_texel / bw
                    for t, bw in (("1", bandwidth["numba_copy_1thread_GBps"]),
                                  (str(threads), bandwidth["numba_copy_GBps"]))}
    data = {"quiet": quiet, "metric": args.metric, "face": face, "threads": threads, "bandwidth": bandwidth, "ops_serial": ops,
            "per_texel": results, "fused_vs_envmap_mad": check,
            "envmap_stages": stages, "envmap_ns": envmap_ns,
            "bytes_per_texel": bytes_per_texel, "memory_floor_ns": memory_floor,
            "loadavg_before": load_before, "loadavg_after": common.os.getloadavg()}
    path = common.write_json("bound", data)

    print(f"streaming copy: numpy {bandwidth['numpy_copy_GBps']:.1f} GB/s, numba "
          f"{bandwidth['numba_copy_GBps']:.1f} GB/s ({threads} threads), "
          f"{bandwidth['numba_copy_1thread_GBps']:.1f} GB/s (1 thread)")
    print("serial ns per call: " + ", ".join(f"{k[:-3]} {v:.1f}" for k, v in ops.items()))
    print(f"memory floor at {bytes_per_texel:.0f} B/texel: "
          + ", ".join(f"{v:.2f} ns ({k.split('_')[0]} thr)" for k, v in memory_floor.items()))
    keys = list(results["1"])
    rows = [[k[:-3]] + [f"{results[t][k]:.1f}" for t in results] for k in keys]
    if all(stages.get(t) for t in results):
        for key in ("directions_ns", "plus_coordinates_ns", "coordinates_resolve_tap_ns",
                    "coordinates_resolve_tap_add_tap_ns", "plus_sampling_ns"):
            rows.append([f"envmap {key[:-3].replace('_', ' ')}"]
                        + [f"{stages[t][key]:.1f}" for t in results])
    rows.append(["envmap.convert"] + [f"{envmap_ns[t]:.1f}" for t in results])
    print(common.format_table(["ns per output texel"] + [f"{t} thr" for t in results], rows))
    print(f"fused kernel vs envmap.convert: mean |diff| {check:.2e}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Kernels of image-based lighting: lobe sums over texels, importance-sampled
prefiltering, and the split-sum DFG integral.

* :func:`lobe_sums`: for each output direction, the sum over every source
  texel of a lobe (clamped cosine, or GGX with n = v = r) times the texel's
  value and solid angle, in float64 (the exact mode, and irradiance from a
  small prefiltered cube);
* :func:`prefilter_gather`: GGX importance sampling with filtered importance
  sampling: each sample reads the source cube's pyramid (faces with a
  one-texel seamless border) at the mip level whose texel matches the
  sample's solid angle (Krivanek & Colbert);
* :func:`ggx_sums`: the GGX lobe sums of :func:`lobe_sums` in a form that runs
  on SIMD lanes (the summed levels and the bright remainder; the exact mode
  keeps :func:`lobe_sums`);
* :func:`dfg_integrate`: the scale and bias of F0 in the split sum.

The NumPy references they are checked against are in
``envmap.ibl._reference``.
"""

from __future__ import annotations

import math

from .geometry import cube_face_uv
from .jit import jit, jit_blend, jit_parallel, jit_parallel_blend, prange

COSINE_LOBE = 0
"""Lobe code of :func:`lobe_sums`: max(0, n.l) / pi (irradiance as E / pi)."""
GGX_LOBE = 1
"""Lobe code of :func:`lobe_sums`: D_GGX(h) max(0, r.l), normalised by its own sum."""

GGX_SUM_LOBE = 2
"""Lobe code of :func:`lobe_sums`: sum L D_GGX(h) max(0, r.l) omega, not normalised."""

POWER_LOBE = 3
"""Lobe code of :func:`lobe_sums`: max(0, r.l)^p normalised by its own sum (``alpha`` is p;
the Phong-type lobes of other prefilters, to score them on their own terms)."""

GOLDEN_FRACTION = 0.6180339887498949
"""Fractional part of the golden ratio: texel n's sample set turns by 2 pi frac(n x this)."""


@jit
def ggx_d(cos_h, alpha2):
    """GGX normal distribution D(h) = a^2 / (pi ((a^2 - 1) cos^2 + 1)^2)."""
    denom = (alpha2 - 1.0) * cos_h * cos_h + 1.0
    return alpha2 / (math.pi * denom * denom)


@jit
def tangent_frame(x, y, z):
    """Two unit vectors completing the unit (x, y, z) to a right-handed frame.

    Duff et al. (2017): no division by a small number anywhere on the sphere.
    """
    sign = 1.0 if z >= 0.0 else -1.0
    a = -1.0 / (sign + z)
    b = x * y * a
    return (1.0 + sign * x * x * a, sign * b, -sign * x), (b, sign + y * y * a, -y)


@jit_parallel
def lobe_sums(out_dirs, src_dirs, src_values, src_omega, alpha, lobe, out):
    """Brute-force lobe integrals over every source texel, in float64.

    Parameters
    ----------
    out_dirs : (N, 3) float64
        Unit output directions (the normal n, or r = n = v).
    src_dirs : (M, 3) float64
        Unit directions of the source texels' centres.
    src_values : (M, C) float64
        Their values (non-finite ones must be removed by the caller).
    src_omega : (M,) float64
        Their solid angles (0 for texels off the sphere).
    alpha : float
        GGX alpha = roughness^2 (> 0; unused for the cosine lobe).
    lobe : int
        :data:`COSINE_LOBE` (out = sum L max(0, n.l) omega / pi) or
        :data:`GGX_LOBE` (out = sum L D max(0, r.l) omega / sum D max(0, r.l) omega)
        or :data:`GGX_SUM_LOBE` (the numerator alone) or :data:`POWER_LOBE`
        (out = sum L c^alpha omega / sum c^alpha omega, c = max(0, r.l)).
    out : (N, C) float64
        Written.
    """
    alpha2 = alpha * alpha
    channels = out.shape[1]
    for n in prange(out_dirs.shape[0]):
        x = out_dirs[n, 0]
        y = out_dirs[n, 1]
        z = out_dirs[n, 2]
        for ch in range(channels):
            out[n, ch] = 0.0
        total = 0.0
        for m in range(src_dirs.shape[0]):
            c = x * src_dirs[m, 0] + y * src_dirs[m, 1] + z * src_dirs[m, 2]
            if c <= 0.0:
                continue
            if lobe == POWER_LOBE:
                weight = c ** alpha * src_omega[m]
            elif lobe != COSINE_LOBE:
                weight = ggx_d(math.sqrt(0.5 * (1.0 + c)), alpha2) * c * src_omega[m]
            else:
                weight = c * src_omega[m]
            total += weight
            for ch in range(channels):
                out[n, ch] += weight * src_values[m, ch]
        scale = 1.0
        if lobe == COSINE_LOBE:
            scale = 1.0 / math.pi
        elif lobe == GGX_LOBE or lobe == POWER_LOBE:
            scale = 1.0 / total if total > 0.0 else 0.0
        for ch in range(channels):
            out[n, ch] *= scale


LN2 = math.log(2.0)
"""ln 2."""


@jit
def log2_near_one(m):
    """log2(m) for m in [1/sqrt(3), 1] (a cube direction's largest |component|), to 5e-5.

    ``ln m = 2 atanh(z) = 2 (z + z^3 / 3 + z^5 / 5)``, z = (m - 1) / (m + 1),
    |z| <= 0.27: a third of the time of ``math.log2`` in the sampling loop.
    """
    z = (m - 1.0) / (m + 1.0)
    z2 = z * z
    return 2.0 * z * (1.0 + z2 * (1.0 / 3.0 + z2 * (1.0 / 5.0))) / LN2


LANES = 4
"""Channels one pass of :func:`prefilter_gather` and :func:`ggx_sums` accumulates in registers
(more channels take more passes; fewer leave lanes unused)."""


@jit_blend
def bordered_bilinear(levels, offset, size, k, col, row, first, lanes, channels):
    """A bilinear sample of face k of one bordered level: channels first .. first + lanes - 1.

    A bordered level is (6, size + 2, size + 2, C) flattened from ``offset``:
    each face with a one-texel border holding what its neighbours show
    there, so a sample anywhere on the face, (col, row) in [0, size], reads
    four texels of one array.  Returns :data:`LANES` values (0 past ``lanes``).
    """
    edge = size + 2
    x = col + 0.5
    y = row + 0.5
    i0 = min(int(math.floor(x)), size)
    j0 = min(int(math.floor(y)), size)
    fx = x - i0
    fy = y - j0
    top = offset + ((k * edge + j0) * edge + i0) * channels + first
    bottom = top + edge * channels
    w00 = (1.0 - fx) * (1.0 - fy)
    w01 = fx * (1.0 - fy)
    w10 = (1.0 - fx) * fy
    w11 = fx * fy
    right = channels
    v0 = (w00 * levels[top] + w01 * levels[top + right]
          + w10 * levels[bottom] + w11 * levels[bottom + right])
    v1 = 0.0
    v2 = 0.0
    v3 = 0.0
    if lanes > 1:
        v1 = (w00 * levels[top + 1] + w01 * levels[top + right + 1]
              + w10 * levels[bottom + 1] + w11 * levels[bottom + right + 1])
    if lanes > 2:
        v2 = (w00 * levels[top + 2] + w01 * levels[top + right + 2]
              + w10 * levels[bottom + 2] + w11 * levels[bottom + right + 2])
    if lanes > 3:
        v3 = (w00 * levels[top + 3] + w01 * levels[top + right + 3]
              + w10 * levels[bottom + 3] + w11 * levels[bottom + right + 3])
    return v0, v1, v2, v3


@jit_parallel_blend
def prefilter_gather(levels, offsets, sizes, basis, axis_cell, out_dirs, samples, jitter, out):
    """GGX-prefiltered values by importance sampling from a bordered cube pyramid.

    Parameters
    ----------
    levels : (M,) float32
        Every level of the source cube, each (6, s + 2, s + 2, C) with a
        one-texel seamless border, flattened one after another.
    offsets, sizes : (L,) int64
        Start and face edge (without border) of each level; sizes halve.
    basis, axis_cell : (6, 3, 3) float64, (6,) int64
        The cube's tables (``faces``, storage order).
    out_dirs : (N, 3) float64
        Unit output directions r (= n = v).
    samples : (S, 5) float64
        Per sample, in the frame whose z is r: the light direction (lx, ly,
        lz), its weight (n.l times its share of the lobe, > 0), and 0.5
        log2 of its footprint (share / pdf, a solid angle) plus the lod
        bias.  Its mip level takes off 0.5 log2 of the level-0 texel's
        solid angle at the hit point, (2 / s0)^2 m^3 with m
        the direction's largest |component|, and is rounded to the nearest
        level, read bilinearly.
    jitter : bool
        Turn texel n's sample set about r by 2 pi frac(n x golden ratio).
    out : (N, C) float64
        Written: sum L(l) weight / sum weight.

    Notes
    -----
    The sums run in registers, :data:`LANES` channels a pass (measured: half
    the time of adding into ``out`` sample by sample); the geometry helpers
    keep their strict flags, only this loop's blending may be reordered.
    Each sample reads one level, the nearest to its footprint, not two
    (trilinear): measured against the exact mode, the same error for 30 %
    less time (a sample's footprint is a choice within a factor of 2 anyway).
    """
    channels = out.shape[1]
    top_level = sizes.shape[0] - 1.0
    texel_lod = math.log2(sizes[0] / 2.0)
    for n in prange(out_dirs.shape[0]):
        x = out_dirs[n, 0]
        y = out_dirs[n, 1]
        z = out_dirs[n, 2]
        t, b = tangent_frame(x, y, z)
        cos_turn = 1.0
        sin_turn = 0.0
        if jitter:
            turn = 2.0 * math.pi * ((n * GOLDEN_FRACTION) % 1.0)
            cos_turn = math.cos(turn)
            sin_turn = math.sin(turn)
        for first in range(0, channels, LANES):
            lanes = min(LANES, channels - first)
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            total = 0.0
            for s in range(samples.shape[0]):
                u = samples[s, 0] * cos_turn - samples[s, 1] * sin_turn
                v = samples[s, 0] * sin_turn + samples[s, 1] * cos_turn
                w = samples[s, 2]
                lx = t[0] * u + b[0] * v + x * w
                ly = t[1] * u + b[1] * v + y * w
                lz = t[2] * u + b[2] * v + z * w
                major = max(abs(lx), max(abs(ly), abs(lz)))
                lod = samples[s, 4] + texel_lod - 1.5 * log2_near_one(major)
                base = int(math.floor(min(max(lod, 0.0), top_level) + 0.5))
                k, fu, fv = cube_face_uv(lx, ly, lz, basis, axis_cell)
                size = sizes[base]
                v0, v1, v2, v3 = bordered_bilinear(levels, offsets[base], size, k, fu * size,
                                                   fv * size, first, lanes, channels)
                weight = samples[s, 3]
                a0 += weight * v0
                a1 += weight * v1
                a2 += weight * v2
                a3 += weight * v3
                total += weight
            scale = 1.0 / total if total > 0.0 else 0.0
            out[n, first] = a0 * scale
            if lanes > 1:
                out[n, first + 1] = a1 * scale
            if lanes > 2:
                out[n, first + 2] = a2 * scale
            if lanes > 3:
                out[n, first + 3] = a3 * scale


@jit_parallel_blend
def ggx_sums(out_dirs, sources, values, alpha, normalise, out):
    """GGX lobe sums over a list of texels: the fast form of :func:`lobe_sums`' GGX lobes.

    With c = r.l and (r.h)^2 = (1 + c) / 2, the lobe D(h) max(0, c) is
    ``a^2 / pi x max(0, c) / q^2`` with ``q = a^2 + (1 - a^2) (1 - c) / 2``:
    no square root, no branch, so the inner loop runs on SIMD lanes (its
    float64 sums may be reordered; measured 0.7 ns a pair against 4 ns).

    Parameters
    ----------
    out_dirs : (N, 3) float64
        Unit output directions r.
    sources : (4, M) float64
        Rows x, y, z of the texels' unit directions, and their solid angles.
    values : (G, M) float64
        Their values, channel by channel, G a multiple of :data:`LANES`
        (zero rows past the channels).
    alpha : float
        GGX alpha = roughness^2 (> 0).
    normalise : bool
        True: out = sum L D c Omega / sum D c Omega (as :data:`GGX_LOBE`);
        False: out = sum L D c Omega (as :data:`GGX_SUM_LOBE`).
    out : (N, C) float64
        Written, C <= G.
    """
    alpha2 = alpha * alpha
    half = 0.5 * (1.0 - alpha2)
    channels = out.shape[1]
    for n in prange(out_dirs.shape[0]):
        x = out_dirs[n, 0]
        y = out_dirs[n, 1]
        z = out_dirs[n, 2]
        for first in range(0, channels, LANES):
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            total = 0.0
            for m in range(sources.shape[1]):
                c = x * sources[0, m] + y * sources[1, m] + z * sources[2, m]
                q = alpha2 + half * (1.0 - c)
                weight = max(c, 0.0) * sources[3, m] / (q * q)
                total += weight
                a0 += weight * values[first, m]
                a1 += weight * values[first + 1, m]
                a2 += weight * values[first + 2, m]
                a3 += weight * values[first + 3, m]
            if normalise:
                scale = 1.0 / total if total > 0.0 else 0.0
            else:
                scale = alpha2 / math.pi
            out[n, first] = a0 * scale
            if first + 1 < channels:
                out[n, first + 1] = a1 * scale
            if first + 2 < channels:
                out[n, first + 2] = a2 * scale
            if first + 3 < channels:
                out[n, first + 3] = a3 * scale


@jit
def sample_visible_normal(vx, vz, alpha, p1, p2):
    """A GGX half vector drawn from the visible normals of v = (vx, 0, vz) (Heitz 2018).

    ``(p1, p2)`` is a point of the unit disk (sqrt(u1) (cos, sin)(2 pi u2)).
    Returns (hx, hy, hz), unit, with pdf G1(v) max(0, v.h) D(h) / n.v.
    """
    sx = alpha * vx
    sz = vz
    norm = math.sqrt(sx * sx + sz * sz)
    sx /= norm
    sz /= norm
    # T1 = (0, 1, 0) (v lies in the xz plane), T2 = cross(Vh, T1)
    t2x = -sz
    t2z = sx
    blend = 0.5 * (1.0 + sz)
    p2 = (1.0 - blend) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + blend * p2
    p3 = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p2 * t2x + p3 * sx
    ny = p1
    nz = p2 * t2z + p3 * sz
    hx = alpha * nx
    hy = alpha * ny
    hz = max(0.0, nz)
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    return hx / norm, hy / norm, hz / norm


@jit_parallel
def dfg_integrate(cos_v, alpha, points, multiscatter, out):
    """The split sum's DFG terms by sampling GGX's visible normals, in float64.

    With Smith's height-correlated visibility V = 0.5 / (n.l sqrt(n.v^2 (1 -
    a^2) + a^2) + n.v sqrt(n.l^2 (1 - a^2) + a^2)), G1(v) = 2 n.v / (n.v +
    sqrt(a^2 + (1 - a^2) n.v^2)) and Schlick's Fresnel weight
    Fc = (1 - v.h)^5, each sample h drawn from the visible normals (pdf
    G1(v) v.h D / n.v) gives the bounded weight w = 4 V n.l n.v / G1(v).

    Parameters
    ----------
    cos_v : (I,) float64
        n.v of each column.
    alpha : (J,) float64
        GGX alpha of each row.
    points : (S, 2) float64
        Points of the unit disk, sqrt(u1) (cos, sin)(2 pi u2) of points
        (u1, u2) in [0, 1)^2.
    multiscatter : bool
        False: channels (scale, bias) = mean((1 - Fc) w), mean(Fc w).
        True: channels (bias, scale + bias) = mean(Fc w), mean(w), as
        energy compensation reads them.
    out : (J, I, 2) float64
        Written.
    """
    count = points.shape[0]
    for j in prange(alpha.shape[0]):
        a = alpha[j]
        a2 = a * a
        for i in range(cos_v.shape[0]):
            nv = cos_v[i]
            vx = math.sqrt(1.0 - nv * nv)
            lambda_v = math.sqrt(a2 + (1.0 - a2) * nv * nv)
            g1 = 2.0 * nv / (nv + lambda_v)
            first = 0.0
            second = 0.0
            for s in range(count):
                hx, _, hz = sample_visible_normal(vx, nv, a, points[s, 0], points[s, 1])
                vh = vx * hx + nv * hz
                nl = 2.0 * vh * hz - nv
                if nl <= 0.0 or vh <= 0.0:
                    continue
                vis = 0.5 / (nl * lambda_v + nv * math.sqrt(nl * nl * (1.0 - a2) + a2))
                w = 4.0 * vis * nl * nv / g1
                fc = (1.0 - vh) ** 5
                if multiscatter:
                    first += fc * w
                    second += w
                else:
                    first += (1.0 - fc) * w
                    second += fc * w
            out[j, i, 0] = first / count
            out[j, i, 1] = second / count

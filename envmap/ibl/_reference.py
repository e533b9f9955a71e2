"""Plain NumPy references of the kernels in :mod:`envmap.kernels.ibl` (for the tests)."""

from __future__ import annotations

import numpy as np

__all__ = ["lobe_sums_reference", "ggx_sums_reference", "prefilter_level0_reference",
           "prefilter_reference", "dfg_reference"]


def lobe_sums_reference(out_dirs: np.ndarray, src_dirs: np.ndarray, values: np.ndarray,
                        omega: np.ndarray, alpha: float, ggx: bool) -> np.ndarray:
    """(N, C) float64: :func:`~envmap.kernels.ibl.lobe_sums`, vectorised."""
    c = out_dirs @ src_dirs.T                                          # (N, M)
    positive = np.maximum(c, 0.0)
    if not ggx:
        return (positive * omega) @ values / np.pi
    a2 = alpha * alpha
    cos_h2 = 0.5 * (1.0 + c)
    d = a2 / (np.pi * ((a2 - 1.0) * cos_h2 + 1.0) ** 2)
    weights = d * positive * omega
    return weights @ values / weights.sum(axis=1, keepdims=True)


def ggx_sums_reference(out_dirs: np.ndarray, src_dirs: np.ndarray, values: np.ndarray,
                       omega: np.ndarray, alpha: float, normalise: bool) -> np.ndarray:
    """(N, C) float64: :func:`~envmap.kernels.ibl.ggx_sums`, from D(h) with h itself.

    h = normalize(r + l) is formed and D(r.h) evaluated as defined, so this
    shares nothing with the kernel's rewritten weight but the definition.
    """
    h = out_dirs[:, None, :] + src_dirs[None, :, :]                        # (N, M, 3)
    norm = np.linalg.norm(h, axis=-1)
    cos_h = np.einsum("nj,nmj->nm", out_dirs, h) / np.maximum(norm, 1e-300)
    a2 = alpha * alpha
    d = a2 / (np.pi * ((a2 - 1.0) * cos_h ** 2 + 1.0) ** 2)
    weights = d * np.maximum(out_dirs @ src_dirs.T, 0.0) * omega
    sums = weights @ values
    return sums / weights.sum(axis=1, keepdims=True) if normalise else sums


def _frame(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sign = np.where(r[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + r[:, 2])
    b = r[:, 0] * r[:, 1] * a
    t = np.stack([1.0 + sign * r[:, 0] ** 2 * a, sign * b, -sign * r[:, 0]], axis=1)
    s = np.stack([b, sign + r[:, 1] ** 2 * a, -r[:, 1]], axis=1)
    return t, s


def _sample_directions(out_dirs: np.ndarray, samples: np.ndarray, jitter: bool) -> np.ndarray:
    """(N, S, 3) each output direction's sample directions, as the gather kernel makes them.

    A sample's (x, y, z) are in the output direction's tangent frame
    (:func:`_frame`); with ``jitter`` output n turns its samples about itself by
    2 pi frac(n phi) (phi the golden ratio's fraction).
    """
    golden = 0.6180339887498949
    n = np.arange(out_dirs.shape[0])
    turn = 2.0 * np.pi * ((n * golden) % 1.0) if jitter else np.zeros(out_dirs.shape[0])
    cos_t, sin_t = np.cos(turn)[:, None], np.sin(turn)[:, None]
    u = samples[None, :, 0] * cos_t - samples[None, :, 1] * sin_t       # (N, S)
    v = samples[None, :, 0] * sin_t + samples[None, :, 1] * cos_t
    t, s = _frame(out_dirs)
    return (t[:, None] * u[..., None] + s[:, None] * v[..., None]
            + out_dirs[:, None] * samples[None, :, 2, None])


def prefilter_level0_reference(env, out_dirs: np.ndarray, samples: np.ndarray,
                               jitter: bool) -> np.ndarray:
    """(N, C): :func:`~envmap.kernels.ibl.prefilter_gather` with every sample read at level 0.

    ``env`` is the source cube; each sample is a bilinear look-up through
    :func:`envmap.sample` (the seamless sampler), weighted by its n.l.
    """
    from ..convert import sample

    light = _sample_directions(out_dirs, samples, jitter)                 # (N, S, 3)
    values = sample(env, light).astype(np.float64)                       # (N, S, C)
    weights = samples[:, 3]
    return (values * weights[None, :, None]).sum(axis=1) / weights.sum()


def prefilter_reference(pyramid, basis: np.ndarray, axis_cell: np.ndarray,
                        out_dirs: np.ndarray, samples: np.ndarray, jitter: bool) -> np.ndarray:
    """(N, C): :func:`~envmap.kernels.ibl.prefilter_gather`, vectorised over every sample.

    ``pyramid`` is the :class:`~envmap.ibl.specular.BorderedPyramid` the kernel
    reads.  A sample's level is ``samples[:, 4] + log2(s0 / 2) - 1.5 log2(m)``
    (m its largest |component|, ``np.log2``) clamped to the chain and
    rounded to the nearest; its face is that of its largest component and it
    is read bilinearly from that level's bordered face.
    """
    light = _sample_directions(out_dirs, samples, jitter).reshape(-1, 3)
    sizes = np.asarray(pyramid.sizes)
    lod = (np.broadcast_to(samples[None, :, 4], (out_dirs.shape[0], samples.shape[0])).ravel()
           + np.log2(sizes[0] / 2.0) - 1.5 * np.log2(np.abs(light).max(axis=1)))
    level = np.floor(np.clip(lod, 0, sizes.size - 1) + 0.5).astype(np.int64)
    axis = np.argmax(np.abs(light), axis=1)
    negative = light[np.arange(light.shape[0]), axis] < 0
    face = np.asarray(axis_cell)[2 * axis + negative]
    frame = np.asarray(basis)[face]                                        # (K, 3, 3)
    along = np.einsum("kj,kj->k", light, frame[:, 0])
    fu = 0.5 * (np.einsum("kj,kj->k", light, frame[:, 1]) / along + 1.0)
    fv = 0.5 * (-np.einsum("kj,kj->k", light, frame[:, 2]) / along + 1.0)
    channels = pyramid.levels.size // int(np.sum(6 * (sizes + 2) ** 2))
    values = np.zeros((light.shape[0], channels))
    for k in np.unique(level):
        pick = level == k
        size = int(sizes[k])
        edge = size + 2
        start = int(pyramid.offsets[k])
        grid = pyramid.levels[start:start + 6 * edge * edge * channels].reshape(
            6, edge, edge, channels).astype(np.float64)
        x = fu[pick] * size + 0.5
        y = fv[pick] * size + 0.5
        i0 = np.minimum(np.floor(x).astype(np.int64), size)
        j0 = np.minimum(np.floor(y).astype(np.int64), size)
        fx, fy = (x - i0)[:, None], (y - j0)[:, None]
        f = face[pick]
        values[pick] = ((1 - fx) * (1 - fy) * grid[f, j0, i0] + fx * (1 - fy) * grid[f, j0, i0 + 1]
                        + (1 - fx) * fy * grid[f, j0 + 1, i0] + fx * fy * grid[f, j0 + 1, i0 + 1])
    weights = samples[:, 3]
    values = values.reshape(out_dirs.shape[0], samples.shape[0], channels)
    return (values * weights[None, :, None]).sum(axis=1) / weights.sum()


def dfg_reference(cos_v: np.ndarray, alpha: np.ndarray, points: np.ndarray,
                  multiscatter: bool) -> np.ndarray:
    """(J, I, 2) float64: :func:`~envmap.kernels.ibl.dfg_integrate`, vectorised."""
    a = alpha[:, None, None]
    a2 = a * a
    nv = cos_v[None, :, None]
    vx = np.sqrt(1.0 - nv * nv)
    # visible normals (Heitz 2018) of v = (vx, 0, nv)
    sx, sz = a * vx, nv + 0 * a
    norm = np.sqrt(sx * sx + sz * sz)
    sx, sz = sx / norm, sz / norm
    p1 = points[None, None, :, 0]                                     # unit-disk points
    p2 = points[None, None, :, 1]
    blend = 0.5 * (1.0 + sz)
    p2 = (1.0 - blend) * np.sqrt(np.maximum(0.0, 1.0 - p1 * p1)) + blend * p2
    p3 = np.sqrt(np.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    hx, hy, hz = a * (-p2 * sz + p3 * sx), a * p1, np.maximum(0.0, p2 * sx + p3 * sz)
    norm = np.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hz = hx / norm, hz / norm
    vh = vx * hx + nv * hz
    nl = 2.0 * vh * hz - nv
    ok = (nl > 0) & (vh > 0)
    nl_c = np.where(ok, nl, 1.0)
    lambda_v = np.sqrt(a2 + (1.0 - a2) * nv * nv)
    g1 = 2.0 * nv / (nv + lambda_v)
    vis = 0.5 / (nl_c * lambda_v + nv * np.sqrt(nl_c * nl_c * (1.0 - a2) + a2))
    w = np.where(ok, 4.0 * vis * nl_c * nv / g1, 0.0)
    fc = (1.0 - np.clip(vh, 0, 1)) ** 5
    if multiscatter:
        first, second = fc * w, w
    else:
        first, second = (1.0 - fc) * w, fc * w
    count = points.shape[0]
    return np.stack([first.sum(-1) / count, second.sum(-1) / count], axis=-1)

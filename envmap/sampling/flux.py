"""Strong minification by exact box filtering: every source texel split among the output's.

When an output texel covers hundreds of source texels, sampling it (k x k
samples, even from a mip level) aliases concentrated light: a sun of one
source texel reaches the output through tent weights whose sum over the
output texels is not one, and 16-64x minifications lost up to 1.6 % of a
map's flux that way.  Here the work is turned around: each source texel
gives its solid angle to the output texels its footprint overlaps, in the
proportions of the overlap, and an output texel is the mean of what it was
given: ``out_o = sum_s A_os L_s / sum_s A_os``.  Constant maps stay constant,
and a texel's flux is passed on wholly, up to how far ``sum_s A_os`` is from
the output texel's own solid angle (the overlaps' accuracy: 1e-5 and less).

A source texel's footprint on the output is, at these ratios, a small
parallelogram (its centre and the images of its two axes, from the
directions of its edges' midpoints); its split among the (at most) 2 x 2
output texels it reaches is the product of the two axes' shares, each the
distribution function of a sum of two uniform variables (a trapezoid's).
Texels whose footprint crosses a cube cell's edge or a disk's rim, or comes
near a lat-long output's pole, are split by
:data:`FINE_SUBSAMPLES` x :data:`FINE_SUBSAMPLES` sub-samples instead.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..conventions import ANGULAR, CUBE, LATLONG, MIRRORBALL
from ..projections import Projection

__all__ = ["resample_by_flux", "FLUX_MINIFICATION", "MAX_SOURCE_TEXELS"]

FLUX_MINIFICATION = 16.0
"""Least minification taken by flux: output texels 16 source texels wide or
more (sizes compared as equivalent lat-long widths, ``envmap.convert.natural_size``)."""
MAX_SOURCE_TEXELS = 2**25
"""Largest source taken this way (its texels are visited a chunk at a time)."""
CHUNK_TEXELS = 2**18
"""Source texels mapped at a time (about 400 bytes each)."""
FINE_SUBSAMPLES = 8
"""Sub-samples per axis of a texel whose footprint is not a plain parallelogram."""
POLE_FOOTPRINTS = 4.0
"""Footprints nearer a lat-long output's pole than this many times their height
are sub-sampled (the meridians fan out there)."""


def resample_by_flux(image: np.ndarray, source: Projection, target: Projection,
                     shape: tuple[int, int], src_from_dst: np.ndarray, alpha: int,
                     fill: float, report: Callable[[int], None]) -> np.ndarray:
    """Each output texel's mean of the source texels overlapping it, by solid angle.

    Parameters
    ----------
    image : (Hs, Ws, C) float32
        The source pixels.
    source, target : Projection
    shape : (Hd, Wd)
        The output image shape.
    src_from_dst : (3, 3) float64
        Rotation from the output's frame to the source's.
    alpha, fill
        Alpha channel (-1: none); the value of texels that see nothing (0 in alpha).
    report : callable
        ``report(rows)`` with the output's row count when done.

    Returns
    -------
    (Hd, Wd, C) float32
    """
    height, width = shape
    src_height, src_width = image.shape[:2]
    channels = image.shape[2]
    src_omega = source.solid_angles((src_height, src_width)).reshape(-1)
    texels = np.flatnonzero(src_omega > 0)
    dst_from_src = np.ascontiguousarray(src_from_dst.T)
    pixels = image.reshape(-1, channels)
    sums = np.zeros((height * width, channels))
    weights = np.zeros(height * width)
    face = target.size_of(shape) if target.kind == CUBE else 0

    def to_output(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Output texel coordinates (..., 2) of source image points (u, v) (..., 2)."""
        dirs, valid = source.to_direction(points, (src_height, src_width))
        uv, seen = target.to_uv(dirs @ dst_from_src.T, shape)
        ok = valid & seen
        return np.where(ok[..., None], uv * (width, height), 0.0), ok

    def deposit(out_texel: np.ndarray, share: np.ndarray, texel: np.ndarray) -> None:
        weights[:] += np.bincount(out_texel, weights=share, minlength=height * width)
        for ch in range(channels):
            sums[:, ch] += np.bincount(out_texel, weights=share * pixels[texel, ch],
                                       minlength=height * width)

    for first in range(0, texels.size, CHUNK_TEXELS):
        chunk = texels[first:first + CHUNK_TEXELS]
        j, i = np.divmod(chunk, src_width)
        # the centre and the midpoints of the left, right, top and bottom edges
        offsets = np.array([(0.5, 0.5), (0.0, 0.5), (1.0, 0.5), (0.5, 0.0), (0.5, 1.0)])
        points = np.empty((chunk.size, 5, 2))
        points[..., 0] = (i[:, None] + offsets[None, :, 0]) / src_width
        points[..., 1] = (j[:, None] + offsets[None, :, 1]) / src_height
        at, valid = to_output(points)
        centre = at[:, 0]
        axis_u = at[:, 2] - at[:, 1]
        axis_v = at[:, 4] - at[:, 3]
        if target.kind == LATLONG:
            # the output's seam: axes unwrapped, centre kept
            for axis in (axis_u, axis_v):
                axis[:, 0] -= width * np.round(axis[:, 0] / width)
        half_x = 0.5 * (np.abs(axis_u[:, 0]) + np.abs(axis_v[:, 0]))
        half_y = 0.5 * (np.abs(axis_u[:, 1]) + np.abs(axis_v[:, 1]))
        plain = valid.all(axis=1) & _plain_footprints(target, shape, face, centre, half_x,
                                                      half_y)
        omega = src_omega[chunk]
        # plain parallelograms: the 2 x 2 output texels around their centres
        col = np.floor(centre[:, 0] - half_x).astype(np.int64)
        row = np.floor(centre[:, 1] - half_y).astype(np.int64)
        left = _share_below(col + 1 - centre[:, 0], 0.5 * np.abs(axis_u[:, 0]),
                            0.5 * np.abs(axis_v[:, 0]))
        above = _share_below(row + 1 - centre[:, 1], 0.5 * np.abs(axis_u[:, 1]),
                             0.5 * np.abs(axis_v[:, 1]))
        for dr, dc, part in ((0, 0, left * above), (0, 1, (1 - left) * above),
                             (1, 0, left * (1 - above)), (1, 1, (1 - left) * (1 - above))):
            take = plain & (part > 0)
            r = row[take] + dr
            c = col[take] + dc
            if target.kind == LATLONG:
                c %= width
            deposit(r * width + c, omega[take] * part[take], chunk[take])
        fine = np.flatnonzero(~plain)
        if fine.size:
            _deposit_subsamples(fine, i, j, omega, chunk, to_output, src_width, src_height,
                                width, height, deposit)
    seen = weights > 0
    out = np.empty((height * width, channels), dtype=np.float32)
    out[seen] = sums[seen] / weights[seen, None]
    out[~seen] = fill
    if alpha >= 0:
        out[~seen, alpha] = 0.0
    # slivers of the sphere no footprint reached (on a disk's rim): their neighbours' mean
    dst_omega = target.solid_angles(shape).reshape(-1)
    support = target.support_mask(shape).reshape(-1)
    _borrow_neighbours(out, np.flatnonzero(support & ~seen), seen, dst_omega, width)
    report(height)
    return out.reshape(height, width, channels)


def _plain_footprints(target, shape, face, centre, half_x, half_y) -> np.ndarray:
    """Which footprints (centre (n, 2), half extents (n,)) lie within one cube cell, away
    from a disk's rim and a lat-long output's poles, and cross at most one grid line a way."""
    height, width = shape
    ok = (half_x < 0.5) & (half_y < 0.5)
    low_x, high_x = centre[:, 0] - half_x, centre[:, 0] + half_x
    low_y, high_y = centre[:, 1] - half_y, centre[:, 1] + half_y
    if target.kind == CUBE:
        cell_x = np.floor(centre[:, 0] / face)
        cell_y = np.floor(centre[:, 1] / face)
        ok &= ((low_x >= cell_x * face) & (high_x <= (cell_x + 1) * face)
               & (low_y >= cell_y * face) & (high_y <= (cell_y + 1) * face))
    elif target.kind in (MIRRORBALL, ANGULAR):
        # the whole parallelogram on the disk (a rim texel's solid angle is its part
        # on the disk only)
        radius = np.hypot(2 * centre[:, 0] / width - 1, 1 - 2 * centre[:, 1] / height)
        reach = 2 * np.hypot(half_x / width, half_y / height)
        ok &= radius + reach < 1 - 1e-9
    else:
        ok &= (low_y >= POLE_FOOTPRINTS * half_y) & (high_y <= height - POLE_FOOTPRINTS * half_y)
    return ok


def _share_below(t: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """P(X < t) for X the sum of uniform variables on [-p, p] and [-q, q] (arrays).

    The distribution function of a trapezoid: quadratic on the ramps, linear
    between them.
    """
    wide = np.maximum(p, q)
    narrow = np.minimum(p, q)
    outer = wide + narrow
    inner = wide - narrow
    safe_wide = np.maximum(wide, 1e-300)
    safe_product = np.maximum(8.0 * wide * narrow, 1e-300)
    middle = 0.5 + t / (2.0 * safe_wide)
    low_ramp = (t + outer) ** 2 / safe_product
    high_ramp = 1.0 - (outer - t) ** 2 / safe_product
    share = np.where(t <= -inner, low_ramp, np.where(t >= inner, high_ramp, middle))
    share = np.where(narrow <= 1e-12 * np.maximum(wide, 1e-300), np.clip(middle, 0, 1), share)
    return np.clip(np.where(t <= -outer, 0.0, np.where(t >= outer, 1.0, share)), 0.0, 1.0)


def _deposit_subsamples(fine, i, j, omega, chunk, to_output, src_width, src_height, width,
                        height, deposit) -> None:
    """Split the listed texels by FINE_SUBSAMPLES^2 sub-samples each (edges, rims, poles)."""
    n = FINE_SUBSAMPLES
    offsets = (np.arange(n) + 0.5) / n
    sub_u, sub_v = (a.reshape(-1) for a in np.meshgrid(offsets, offsets))
    per_batch = max(1, CHUNK_TEXELS // (n * n))
    for first in range(0, fine.size, per_batch):
        pick = fine[first:first + per_batch]
        points = np.empty((pick.size, n * n, 2))
        points[..., 0] = (i[pick, None] + sub_u[None, :]) / src_width
        points[..., 1] = (j[pick, None] + sub_v[None, :]) / src_height
        at, valid = to_output(points)
        # a disk's rim texel whose sub-samples all miss the disk carries nothing (its
        # share of the sphere is below 1e-9 of it)
        counts = valid.sum(axis=1)
        share = np.where(counts > 0, omega[pick] / np.maximum(counts, 1), 0.0)
        col = np.clip(np.floor(at[..., 0]).astype(np.int64), 0, width - 1)
        row = np.clip(np.floor(at[..., 1]).astype(np.int64), 0, height - 1)
        texel = np.broadcast_to(chunk[pick, None], valid.shape)
        deposit((row * width + col)[valid], np.broadcast_to(share[:, None], valid.shape)[valid],
                texel[valid])


def _borrow_neighbours(out: np.ndarray, empty: np.ndarray, seen: np.ndarray,
                       omega: np.ndarray, width: int) -> None:
    """Give each listed texel of ``out`` (n, C) the solid-angle-weighted mean of its
    reached 3 x 3 neighbours."""
    height = out.shape[0] // width
    for texel in empty:
        row, col = divmod(int(texel), width)
        total = np.zeros(out.shape[1])
        weight = 0.0
        for r in range(max(row - 1, 0), min(row + 2, height)):
            for c in range(max(col - 1, 0), min(col + 2, width)):
                if seen[r * width + c]:
                    total += omega[r * width + c] * out[r * width + c]
                    weight += omega[r * width + c]
        if weight > 0:
            out[texel] = total / weight

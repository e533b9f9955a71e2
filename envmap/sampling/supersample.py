"""Supersampled bilinear conversions through plan entries, a batch of texels at a time.

The stages are in :mod:`envmap.kernels.supersample`.  For each band of
destination rows the texels are grouped by their sample count k, and each
group is cut into batches of about :data:`BATCH_SAMPLES` samples that a pool
of threads works through (the kernels and NumPy's arc tangents release the
GIL): directions of the batch's samples, their plan entries, their means.
Nothing is kept between calls: unlike one-tap plans, these would be k^2
times the size of the output.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..projections import Projection
from .plan import LATLONG, latlong_angles, plan_entries

__all__ = ["resample_supersampled", "BATCH_SAMPLES"]

BATCH_SAMPLES = 2**15
"""Samples per batch (scratch: 48 bytes each, per thread; more when one texel
has more samples than that)."""
PIECE_TEXELS = 2**18
"""Texels whose counts are taken and grouped at a time (a few bytes each)."""


def resample_supersampled(image: np.ndarray, source: Projection, target: Projection,
                          shape: tuple[int, int], src_from_dst: np.ndarray, supersample: int,
                          adaptive: np.ndarray, alpha: int, fill: float,
                          bands: Sequence[tuple[int, int]], report: Callable[[int], None],
                          threads: int, metric: bool = False) -> np.ndarray:
    """Means of k x k bilinear samples per texel, without mip levels.

    Parameters
    ----------
    image : (Hs, Ws, C) float32
        The source pixels.
    source, target : Projection
    shape : (Hd, Wd)
        The destination image shape.
    src_from_dst : (3, 3) float64
        Rotation from destination to source frame.
    supersample : int
        k for every texel, or 0 for the adaptive count of each.
    adaptive : (3,) float64
        (density, fewest, most) of the adaptive count.
    alpha, fill
        Alpha channel (-1: none) and the value of texels that see nothing.
    bands : sequence of (start, stop)
        Row bands to fill (rows outside stay 0); ``report(rows)`` after each.
    threads : int
        Worker threads.
    metric : bool
        Solid-angle weights (qualities ``balanced`` and ``best``), as the
        one-pass kernel's.

    Returns
    -------
    (Hd, Wd, C) float32
        The same samples and weights as ``envmap.kernels.resample.resample``
        with ``filter_code=1``, ``use_mip=False`` and the same ``metric``, up
        to the plan's 2^-16 texel steps of sample positions.
    """
    from ..kernels import supersample as kernels
    from ..kernels.layout import layout_of

    height, width = shape
    channels = image.shape[2]
    src_tables = source.tables(image.shape[:2])
    dst_tables = target.tables((height, width))
    src_layout = layout_of(source.kind, image.shape, src_tables)
    dst_layout = layout_of(target.kind, (height, width), dst_tables)
    out = np.zeros((height, width, channels), dtype=np.float32)
    scratch = threading.local()
    terms = _latlong_terms(target, height, width, supersample, adaptive)

    tap_roots = _solid_angle_roots(source, src_tables, image.shape[:2], metric)

    most = supersample if supersample > 0 else int(adaptive[2])
    capacity = max(BATCH_SAMPLES, most * most)  # a batch holds at least one texel

    def scratch_for(samples: int):
        if getattr(scratch, "xyz", None) is None:
            scratch.xyz = np.empty((capacity, 3))
            scratch.angles = np.empty((2, capacity))
            scratch.taps = np.empty((1, capacity), dtype=np.int32)
            scratch.fractions = np.empty((1, capacity, 2), dtype=np.uint16)
        return (scratch.xyz[:samples], scratch.angles[:, :samples], scratch.taps[:, :samples],
                scratch.fractions[:, :samples])

    def count_batch(batch: tuple[np.ndarray, np.ndarray]) -> None:
        texels, counts = batch
        xyz, angles, _, _ = scratch_for(texels.size)
        columns, rows = terms[1]
        kernels.subsample_directions(dst_layout, src_from_dst, texels, 1, False, columns, rows,
                                     xyz)
        if source.kind == LATLONG:
            latlong_angles(xyz, angles)
        kernels.sample_counts_of_points(
            src_layout, dst_layout, xyz, angles[0], angles[1], texels, float(adaptive[0]),
            int(adaptive[1]), int(adaptive[2]), counts)

    def run_batch(batch: tuple[int, np.ndarray]) -> None:
        count, texels = batch
        xyz, angles, taps, fractions = scratch_for(texels.size * count * count)
        columns, rows = terms[count]
        kernels.subsample_directions(dst_layout, src_from_dst, texels, count, True, columns,
                                     rows, xyz)
        plan_entries(source, image.shape, src_tables, xyz, angles, 0, 1, taps, fractions)
        kernels.average_subsamples(image, src_layout, taps[0], fractions[0], count, texels,
                                   alpha, fill, out, metric, tap_roots, dst_layout,
                                   terms[count][1])

    rows_per_piece = max(1, PIECE_TEXELS // width)
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        for start, stop in bands:
            for first in range(start, stop, rows_per_piece):
                last = min(first + rows_per_piece, stop)
                texels = np.arange(first * width, last * width, dtype=np.int64)
                counts = np.full(texels.size, supersample, dtype=np.uint16)
                if supersample == 0:
                    list(pool.map(count_batch, [
                        (texels[i:i + BATCH_SAMPLES], counts[i:i + BATCH_SAMPLES])
                        for i in range(0, texels.size, BATCH_SAMPLES)]))
                list(pool.map(run_batch, _batches(counts, texels)))
            report(stop - start)
    return out


def _latlong_terms(target, height, width, supersample, adaptive) -> dict:
    """k -> (sub-column, sub-row) sine/cosine tables of a lat-long target, for every k used."""
    from ..kernels.supersample import latlong_subsample_terms

    counts = [1, supersample] if supersample > 0 else range(1, int(adaptive[2]) + 1)
    terms = {}
    for count in counts:
        if target.kind == LATLONG:
            columns = np.empty((width * count, 2))
            rows = np.empty((height * count, 2))
            latlong_subsample_terms(height, width, count, columns, rows)
        else:
            columns = rows = np.empty((0, 2))
        terms[count] = (columns, rows)
    return terms


def _solid_angle_roots(source, tables, shape, metric) -> np.ndarray:
    """The tap weights of metric samples (``solid_angle_roots``); a dummy without ``metric``."""
    from ..kernels.layout import layout_of
    from ..kernels.supersample import solid_angle_roots

    if not metric:
        return np.zeros((1, 1))
    height = shape[0]
    rows = height if source.kind == LATLONG else tables.face_size
    roots = np.empty((rows, 1 if source.kind == LATLONG else tables.face_size))
    solid_angle_roots(layout_of(source.kind, shape, tables), roots)
    return roots


def _batches(counts: np.ndarray, texels: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(k, flat texel indices) batches of at most :data:`BATCH_SAMPLES` samples."""
    batches = []
    for count in np.unique(counts):
        chosen = texels[counts == count]
        per_batch = max(1, BATCH_SAMPLES // int(count) ** 2)
        batches += [(int(count), chosen[i:i + per_batch])
                    for i in range(0, chosen.size, per_batch)]
    return batches

"""Supersampled bilinear conversions: stencil plans, and staged samples where they do not apply.

Into a lat-long or cube layout (faces of :data:`FOOTPRINT_MIN_WIDTH` / 4 or
more), each texel's k x k samples are planned once per geometry as a stencil
(:class:`StencilPlan`, ``envmap.kernels.footprints``): the texel is mapped by
its corners, its samples' taps and solid-angle weights summed into a window
of source texels with uint16 weights (or, beside a lat-long's poles, across
its seam and across a cube's edges, a list of taps: a sparse stencil).  The
plan is cached like a one-tap plan (``envmap.sampling.plan.cached_plan``), or
made and dropped band by band when too large; a conversion then blends the
windows.

The texels the stencils leave (next to lat-long poles), and every texel of a
disk or small destination, take the *staged* samples of
:mod:`envmap.kernels.supersample`: the texels are grouped by their sample
count k, and each group is cut into batches of about :data:`BATCH_SAMPLES`
samples that a pool of threads works through (the kernels and NumPy's arc
tangents release the GIL): directions of the batch's samples, their plan
entries, their means.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..conventions import CUBE
from ..kernels.codes import NO_CELL
from ..projections import Projection, get_layout
from .buffers import output_buffer
from .plan import LATLONG, cached_plan, latlong_angles, plan_entries

__all__ = ["resample_supersampled", "BATCH_SAMPLES"]

BATCH_SAMPLES = 2**15
"""Samples per batch (scratch: 48 bytes each, per thread; more when one texel
has more samples than that)."""
PIECE_TEXELS = 2**18
"""Texels whose counts are taken and grouped at a time (a few bytes each)."""
FOOTPRINT_TARGETS = (LATLONG, CUBE)
"""Destinations whose texels are sampled through their corners' footprints
(``envmap.kernels.footprints``); disks keep the staged samples (their rim rule)."""
FOOTPRINT_MIN_WIDTH = 128
"""Smallest destination (as the width of a lat-long of its texels' size: faces
of 32) sampled through footprints: texels of at most 2.8 degrees, where the
patch's positions are within 1e-3 texel of the exact ones (3e-3 at faces of 8;
tests/test_footprints.py).  Smaller ones are cheap exactly."""
STENCIL_BYTES_PER_TEXEL = 20
"""About what a stencil plan holds per texel (a base, a shape, some 7 weights)."""
FOOTPRINT_ROWS = 16
"""Destination rows per footprint task (a thread's share of a piece)."""
SPARSE_TAPS_PER_TEXEL = 16
"""Room for sparse stencils' taps per texel of a footprint task (6 bytes each;
texels past it are left to the staged path)."""


def resample_supersampled(image: np.ndarray, source: Projection, target: Projection,
                          shape: tuple[int, int], src_from_dst: np.ndarray, supersample: int,
                          adaptive: np.ndarray, alpha: int, fill: float,
                          bands: Sequence[tuple[int, int]], report: Callable[[int], None],
                          threads: int, metric: bool = False, cache: bool = True
                          ) -> np.ndarray:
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
    equivalent_width = get_layout(target.name).equivalent_width(target.size_of(shape))
    by_footprints = (target.kind in FOOTPRINT_TARGETS
                     and equivalent_width >= FOOTPRINT_MIN_WIDTH)
    whole_output = sum(stop - start for start, stop in bands) == height
    if by_footprints and whole_output:
        # every texel is written (stencils, fills, the staged ones zeroed first)
        out = output_buffer((height, width, channels))
    else:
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

    def stage(pool, texels: np.ndarray) -> None:
        counts = np.full(texels.size, supersample, dtype=np.uint16)
        if supersample == 0:
            list(pool.map(count_batch, [
                (texels[i:i + BATCH_SAMPLES], counts[i:i + BATCH_SAMPLES])
                for i in range(0, texels.size, BATCH_SAMPLES)]))
        list(pool.map(run_batch, _batches(counts, texels)))

    footprints = _Footprints(image, source, target, shape, src_from_dst, supersample,
                             adaptive, metric, tap_roots, src_layout,
                             dst_layout) if by_footprints else None
    rows_per_piece = max(1, PIECE_TEXELS // width)
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        whole = None
        if footprints is not None and cache:
            key = ("stencils", supersample, tuple(adaptive), metric)
            whole = cached_plan(source, image.shape, target, shape, src_from_dst, key,
                                STENCIL_BYTES_PER_TEXEL,
                                lambda: footprints.plan(pool, 0, height, max(1, threads)))
        for start, stop in bands:
            for first in range(start, stop, rows_per_piece):
                last = min(first + rows_per_piece, stop)
                if footprints is None:
                    stage(pool, np.arange(first * width, last * width, dtype=np.int64))
                    continue
                if whole is not None:
                    plan = whole.rows(first, last)
                else:
                    plan = footprints.plan(pool, first, last, max(1, threads))
                footprints.apply(plan, first, out, alpha, fill)
                if plan.staged.size:
                    out.reshape(-1, channels)[plan.staged] = 0.0
                    stage(pool, plan.staged)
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


_ROOTS: dict[tuple, np.ndarray] = {}
"""The last few sources' ``solid_angle_roots``, by kind, shape and face size (never
written once made; left writable, as a read-only array would compile the kernels again)."""
_ROOTS_KEPT = 2
_ROOTS_LOCK = threading.Lock()


def _solid_angle_roots(source, tables, shape, metric) -> np.ndarray:
    """The tap weights of metric samples (``solid_angle_roots``); a dummy without ``metric``.

    Kept for the last :data:`_ROOTS_KEPT` source geometries: a cube's take
    (N, N) square roots (10 ms for faces of 1024), paid again by every
    conversion of the same source otherwise.
    """
    from ..kernels.layout import layout_of
    from ..kernels.supersample import solid_angle_roots

    if not metric:
        return np.zeros((1, 1))
    height = shape[0]
    rows = height if source.kind == LATLONG else tables.face_size
    columns = 1 if source.kind == LATLONG else tables.face_size
    key = (source.kind, tuple(shape[:2]), rows, columns)
    with _ROOTS_LOCK:
        roots = _ROOTS.get(key)
    if roots is None:
        roots = np.empty((rows, columns))
        solid_angle_roots(layout_of(source.kind, shape, tables), roots)
        with _ROOTS_LOCK:
            _ROOTS[key] = roots
            while len(_ROOTS) > _ROOTS_KEPT:
                del _ROOTS[next(iter(_ROOTS))]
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


@dataclass(frozen=True)
class StencilPlan:
    """Where and with what weights each destination texel reads its source.

    Attributes
    ----------
    bases : (H, W) int32
        Flat index (row * Ws + column) of each texel's window's top-left
        texel, or ``FILL_TEXEL`` / ``STAGED_TEXEL``
        (``envmap.kernels.footprints``).
    shapes : (H, W) uint8
        (window height - 1) * 16 + (window width - 1).
    weights : (m,) uint16
        The windows' weights in steps of 1 / 65535, row by row.
    tile_offsets : (H, ceil(W / TILE_COLUMNS)) int64
        Where the weights of texel (row, t * TILE_COLUMNS) begin.
    staged : (K,) int64
        Flat indices of the texels the staged path computes.
    sparse : (S,) int64
        Flat indices of the texels with sparse stencils (``SPARSE_TEXEL``).
    sparse_starts : (S + 1,) int64
        Where each one's taps begin in ``sparse_taps`` (and the last ends).
    sparse_taps, sparse_weights : (n,) int32, (n,) uint16
        Their flat source texels and weights in steps of 1 / 65535.
    """

    bases: np.ndarray
    shapes: np.ndarray
    weights: np.ndarray
    tile_offsets: np.ndarray
    staged: np.ndarray
    sparse: np.ndarray
    sparse_starts: np.ndarray
    sparse_taps: np.ndarray
    sparse_weights: np.ndarray

    @property
    def nbytes(self) -> int:
        """Memory the plan holds."""
        return int(sum(a.nbytes for a in (self.bases, self.shapes, self.weights,
                                          self.tile_offsets, self.staged, self.sparse,
                                          self.sparse_starts, self.sparse_taps,
                                          self.sparse_weights)))

    def rows(self, first: int, last: int) -> StencilPlan:
        """The plan of rows [first, last) of a whole plan (views; the weights whole)."""
        width = self.bases.shape[1]
        low, high = np.searchsorted(self.staged, [first * width, last * width])
        start, stop = np.searchsorted(self.sparse, [first * width, last * width])
        return StencilPlan(self.bases[first:last], self.shapes[first:last], self.weights,
                           self.tile_offsets[first:last], self.staged[low:high],
                           self.sparse[start:stop], self.sparse_starts[start:stop + 1],
                           self.sparse_taps, self.sparse_weights)


class _Footprints:
    """Stencil plans of a lat-long or cube destination, and their blend.

    The stages of ``envmap.kernels.footprints``: the corners of a piece of
    rows, their arc tangents on a lat-long source, then each texel's stencil;
    the texels the stencils leave (beside lat-long poles, across seams and
    cube edges) go to the staged path.
    """

    def __init__(self, image, source, target, shape, src_from_dst, supersample, adaptive,
                 metric, tap_roots, src_layout, dst_layout) -> None:
        height, width = shape
        self.image, self.source, self.target = image, source, target
        self.src_from_dst = src_from_dst
        self.supersample, self.adaptive = supersample, adaptive
        self.metric, self.tap_roots = metric, tap_roots
        self.src_layout, self.dst_layout = src_layout, dst_layout
        self.height, self.width = height, width
        if target.kind == LATLONG:
            self.face = height
            self.columns = width + 1
            self.corner_rows = height + 1
            self.lon_table = _sin_cos(np.pi * (1.0 - 2.0 * np.arange(width + 1) / width))
            self.lat_table = _sin_cos(np.pi * (0.5 - np.arange(height + 1) / height))
        else:
            self.face = dst_layout.face_size
            self.columns = width + dst_layout.grid.shape[1]
            self.corner_rows = height + dst_layout.grid.shape[0]
            self.lon_table = self.lat_table = np.empty((1, 2))
        self.src_sines = _sin_cos(np.pi * np.arange(image.shape[0] + 1) / image.shape[0])
        self.dst_sines = _sin_cos(np.pi * np.arange(height + 1) / height)

    def corner_row(self, row: int) -> int:
        """The first corner row of destination row ``row``."""
        return row + (row // self.face if self.target.kind == CUBE else 0)

    def plan(self, pool, first: int, last: int, threads: int) -> StencilPlan:
        """The stencils of destination rows [first, last) (rows and offsets from ``first``)."""
        from ..kernels import footprints as kernels

        # the corners of rows [first, last), and a row of them either side for
        # the curvature (where the image has one)
        low = max(self.corner_row(first) - 1, 0)
        high = min(self.corner_row(last - 1) + 2, self.corner_rows - 1)
        count = (high - low + 1) * self.columns
        xyz = np.empty((count, 3))
        angles = np.empty((2, count))
        cols = np.empty(count)
        rows_ = np.empty(count)
        faces = np.zeros(count, dtype=np.int64)
        latlong_source = self.source.kind == LATLONG
        step = max(1, -(-(high - low + 1) // threads))

        def corners(chunk: int) -> None:
            stop = min(chunk + step, high - low + 1)
            lo, hi = chunk * self.columns, stop * self.columns
            kernels.corner_directions(self.dst_layout, self.src_from_dst, low + chunk,
                                      self.columns, self.lon_table, self.lat_table, xyz[lo:hi])
            if latlong_source:
                lon, lat = latlong_angles(xyz[lo:hi], angles[:, lo:hi])
                np.multiply(lon, -self.image.shape[1] / (2.0 * np.pi), out=cols[lo:hi])
                cols[lo:hi] += 0.5 * self.image.shape[1]
                np.multiply(lat, -self.image.shape[0] / np.pi, out=rows_[lo:hi])
                rows_[lo:hi] += 0.5 * self.image.shape[0]
                faces[lo:hi][np.isnan(lon)] = NO_CELL
            else:
                kernels.cube_corner_points(self.src_layout, xyz[lo:hi], cols[lo:hi],
                                           rows_[lo:hi], faces[lo:hi])

        list(pool.map(corners, range(0, high - low + 1, step)))
        density, fewest, most = (float(self.adaptive[0]), int(self.adaptive[1]),
                                 int(self.adaptive[2]))
        rows = last - first
        bases = np.empty((rows, self.width), dtype=np.int32)
        shapes = np.empty((rows, self.width), dtype=np.uint8)
        ends = np.empty(rows, dtype=np.int64)  # each task's, from its own start

        taps_per_texel = 4 * max(self.supersample, most) ** 2

        def stencils(task: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            start, stop = task
            texels = (stop - start) * self.width
            weights = np.empty(texels * kernels.MAX_CELLS, dtype=np.uint16)
            scratch = np.empty(kernels.MAX_CELLS)
            sparse_taps = np.empty(texels * SPARSE_TAPS_PER_TEXEL, dtype=np.int32)
            sparse_weights = np.empty(texels * SPARSE_TAPS_PER_TEXEL, dtype=np.uint16)
            used, sparse_used = kernels.footprint_stencils(
                self.src_layout, self.dst_layout, self.src_from_dst, cols, rows_, faces, low,
                self.columns, start, stop, self.supersample, density, fewest, most,
                self.metric, self.tap_roots, self.src_sines, self.dst_sines,
                bases[start - first:stop - first], shapes[start - first:stop - first],
                weights, ends[start - first:stop - first], scratch, sparse_taps,
                sparse_weights, np.empty(taps_per_texel, dtype=np.int64),
                np.empty(taps_per_texel))
            return (weights[:used].copy(), sparse_taps[:sparse_used].copy(),
                    sparse_weights[:sparse_used].copy())

        tasks = [(a, min(a + FOOTPRINT_ROWS, last)) for a in range(first, last, FOOTPRINT_ROWS)]
        pieces = list(pool.map(stencils, tasks))

        def joined(part: int, dtype) -> np.ndarray:
            return (np.concatenate([piece[part] for piece in pieces]) if pieces
                    else np.empty(0, dtype=dtype))

        flat_bases = bases.reshape(-1)
        staged = np.flatnonzero(flat_bases == kernels.STAGED_TEXEL) + first * self.width
        sparse = np.flatnonzero(flat_bases == kernels.SPARSE_TEXEL)
        sparse_starts = np.zeros(sparse.size + 1, dtype=np.int64)
        np.cumsum(shapes.reshape(-1)[sparse], out=sparse_starts[1:])
        return StencilPlan(bases, shapes, joined(0, np.uint16), _tile_offsets(bases, shapes),
                           staged, sparse + first * self.width, sparse_starts,
                           joined(1, np.int32), joined(2, np.uint16))

    def apply(self, plan: StencilPlan, first: int, out: np.ndarray, alpha: int,
              fill: float) -> None:
        """Blend ``plan`` (of rows from ``first``) of the source into ``out``."""
        from ..kernels import footprints as kernels

        kernels.apply_stencils(self.image.reshape(-1), self.image.shape[1], plan.bases,
                               plan.shapes, plan.weights, plan.tile_offsets, first, alpha,
                               float(fill), out)
        if plan.sparse.size:
            kernels.apply_sparse(self.image.reshape(-1, self.image.shape[2]), plan.sparse,
                                 plan.sparse_starts, plan.sparse_taps, plan.sparse_weights,
                                 out.reshape(-1, out.shape[2]))


def _tile_offsets(bases: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """(H, ceil(W / TILE_COLUMNS)) int64: where each tile row's weights begin."""
    from ..kernels.footprints import TILE_COLUMNS

    cells = ((shapes & 15).astype(np.int64) + 1) * ((shapes >> 4).astype(np.int64) + 1)
    cells[bases < 0] = 0
    ends = np.cumsum(cells.reshape(-1)).reshape(cells.shape)
    starts = ends - cells
    return np.ascontiguousarray(starts[:, ::TILE_COLUMNS])


def _sin_cos(angles: np.ndarray) -> np.ndarray:
    """(n, 2) float64 of (sin, cos) of ``angles``."""
    return np.ascontiguousarray(np.stack([np.sin(angles), np.cos(angles)], axis=1))

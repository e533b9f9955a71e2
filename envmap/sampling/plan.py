"""Cached sampling plans: the geometry of a conversion, computed once.

A plan holds, for every destination texel, where it samples the source
(continuous source coordinates and, where it can, the first tap).  It depends only on the
layouts, sizes, presets and rotation, so a pipeline that converts many maps
of the same geometry computes it once and afterwards only filters.  Plans are
kept in a small least-recently-used cache bounded in bytes; a conversion whose
plan would not fit is planned and gathered in bands, keeping memory flat.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..conventions import LATLONG
from ..projections import Projection

__all__ = ["SamplingPlan", "plan_for", "cached_plan", "plan_is_cacheable", "clear_plans", "PLAN_CACHE_BYTES",
           "BAND_TEXELS"]

PLAN_BYTES_PER_TEXEL = 8
"""An int32 tap code and two uint16 fractions (plus the short list of leftovers)."""
PLAN_CACHE_BYTES = 512 * 2**20
"""Most bytes that cached plans may hold together: two supersampled plans of
4096 x 2048 <-> 1024^2 faces (115-145 MB each), or many one-tap ones."""
BAND_TEXELS = 2**20
"""Texels per band when a plan is too large to cache."""


@dataclass(frozen=True)
class SamplingPlan:
    """Where each destination texel samples its source.

    Attributes
    ----------
    taps : (H, W) int32
        Flat index (row * Ws + column) of the top-left bilinear tap where all
        four lie inside the image or the sampled cube cell; an encoding of
        that tap (<= -2) where the general seamless filter must run; -1 where
        the texel sees no direction (see ``envmap.kernels.plan``).
    fractions : (H, W, 2) uint16
        The sample's position past the top-left tap, in 1 / 65536 texel.
    leftovers : (K,) int64
        Flat indices (row * W + column) of the texels with a negative tap
        code: the few the direct gather leaves to the seamless filters (at
        lat-long seams and poles, cube-cell edges, disks and outside them).
    """

    taps: np.ndarray
    fractions: np.ndarray
    leftovers: np.ndarray

    @property
    def nbytes(self) -> int:
        """Memory the plan holds."""
        return int(self.taps.nbytes + self.fractions.nbytes + self.leftovers.nbytes)

    def rows(self, start: int, stop: int) -> SamplingPlan:
        """The plan of rows [start, stop) (views; leftovers relative to ``start``)."""
        width = self.taps.shape[1]
        first, last = np.searchsorted(self.leftovers, [start * width, stop * width])
        return SamplingPlan(self.taps[start:stop], self.fractions[start:stop],
                            self.leftovers[first:last] - start * width)


_CACHE: OrderedDict[tuple, Any] = OrderedDict()
"""Plans by geometry: :class:`SamplingPlan` and the supersampled kinds' (``nbytes`` each)."""
_LOCK = threading.Lock()


def clear_plans() -> None:
    """Forget every cached plan."""
    with _LOCK:
        _CACHE.clear()


def _key(source, source_shape, target, target_shape, rotation) -> tuple:
    return (source.name, getattr(source, "preset", None), tuple(source_shape[:2]),
            target.name, getattr(target, "preset", None), tuple(target_shape[:2]),
            np.asarray(rotation, dtype=np.float64).tobytes())


CHUNK_TEXELS = 2**15
"""Destination texels per chunk of plan computation (scratch: 40 bytes each)."""


def compute_plan_rows(source: Projection, source_shape, target: Projection, target_shape,
                      src_from_dst: np.ndarray, row_start: int, row_stop: int) -> SamplingPlan:
    """The plan of destination rows [row_start, row_stop).

    Rows are planned in chunks of about :data:`CHUNK_TEXELS` texels by a pool
    of worker threads (the kernels release the GIL): a compiled pass finds
    each texel's direction in the source frame, then one turns directions
    into plan entries.  On a lat-long source the two arctangents per texel
    are taken between them by NumPy, whose vectorised ``arctan2`` is several
    times faster than a scalar one (the formulas are those of
    ``envmap.kernels.geometry.latlong_uv``).
    """
    from ..kernels import plan as kernels
    from ..kernels.layout import layout_of

    height, width = target_shape[:2]
    src_tables = source.tables(source_shape[:2])
    dst_tables = target.tables((height, width))
    dst_layout = layout_of(target.kind, (height, width), dst_tables)
    rows = row_stop - row_start
    taps = np.empty((rows, width), dtype=np.int32)
    fractions = np.empty((rows, width, 2), dtype=np.uint16)
    if target.kind == LATLONG:
        columns_table = np.empty((width, 3))
        rows_table = np.empty((height, 3))
        kernels.latlong_axis_tables(height, width, columns_table, rows_table)
    else:
        columns_table = rows_table = np.empty((0, 3))
    chunk_rows = max(1, CHUNK_TEXELS // width)
    chunks = [(first, min(first + chunk_rows, rows)) for first in range(0, rows, chunk_rows)]
    scratch = threading.local()

    def plan_chunk(chunk: tuple[int, int]) -> None:
        first, stop = chunk
        if getattr(scratch, "xyz", None) is None:
            scratch.xyz = np.empty((chunk_rows * width, 3))
            scratch.angles = np.empty((2, chunk_rows * width))
        count = (stop - first) * width
        xyz = scratch.xyz[:count]
        kernels.plan_directions(dst_layout, columns_table, rows_table, src_from_dst,
                                row_start + first, row_start + stop, xyz)
        plan_entries(source, source_shape, src_tables, xyz, scratch.angles[:, :count], first,
                     stop, taps, fractions)

    workers = min(len(chunks), _plan_threads(rows * width))
    if workers <= 1:
        for chunk in chunks:
            plan_chunk(chunk)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(plan_chunk, chunks))
    return SamplingPlan(taps, fractions, np.flatnonzero(taps.reshape(-1) < 0))


def plan_entries(source: Projection, source_shape, src_tables, xyz: np.ndarray,
                 angles: np.ndarray, first: int, stop: int, taps: np.ndarray,
                 fractions: np.ndarray) -> None:
    """Plan entries of rows [first, stop) of ``taps``/``fractions`` from their directions.

    ``xyz`` ((stop - first) * W, 3) float64 source-frame directions (NaN: none),
    row by row; ``angles`` (2, >= len(xyz)) float64 scratch.  On a lat-long
    source the two arctangents per direction are NumPy's (vectorised), then
    ``plan_taps_from_angles``; elsewhere ``plan_taps``.
    """
    from ..kernels import plan as kernels
    from ..kernels.layout import layout_of

    src_layout = layout_of(source.kind, source_shape, src_tables)
    if source.kind == LATLONG:
        lon, lat = latlong_angles(xyz, angles)
        kernels.plan_taps_from_angles(src_layout, lon, lat, first, stop, taps, fractions)
    else:
        kernels.plan_taps(src_layout, xyz, first, stop, taps, fractions)


def latlong_angles(xyz: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Longitude ``atan2(x, z)`` and latitude of directions, into ``angles`` (2, >= n).

    ``xyz`` (n, 3) float64 unit vectors (NaN rows give NaN); the formulas of
    ``envmap.kernels.geometry.latlong_uv`` with NumPy's vectorised
    ``arctan2``.  Returns the views ``angles[0, :n]``, ``angles[1, :n]``.
    """
    count = xyz.shape[0]
    lon, lat = angles[0, :count], angles[1, :count]
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    # sqrt(x^2 + z^2) for hypot (in ``lat``, with ``lon`` as scratch): the
    # directions are unit vectors, far from overflow, and below 1e-154 the
    # latitude is +-90 degrees anyway
    np.multiply(x, x, out=lat)
    np.multiply(z, z, out=lon)
    lat += lon
    np.sqrt(lat, out=lat)
    np.arctan2(y, lat, out=lat)
    np.arctan2(x, z, out=lon)
    return lon, lat


def _plan_threads(texels: int) -> int:
    """Threads for planning: as many as the compiled kernels may use, one for small plans."""
    import numba

    from ..kernels.jit import NS_PER_PLANNED_TEXEL, PARALLEL_MIN_NS

    return numba.get_num_threads() if texels * NS_PER_PLANNED_TEXEL >= PARALLEL_MIN_NS else 1


def plan_is_cacheable(target_shape) -> bool:
    """Whether the plan of a destination this large may be kept (half the cache at most)."""
    height, width = target_shape[:2]
    return PLAN_BYTES_PER_TEXEL * height * width <= PLAN_CACHE_BYTES // 2


def cached_plan(source: Projection, source_shape, target: Projection, target_shape,
                src_from_dst: np.ndarray, variant: tuple, bytes_per_texel: int, build):
    """A geometry's plan of some kind from the cache, built by ``build()`` if needed.

    ``variant`` tells plans of one geometry apart (their kind and settings);
    ``bytes_per_texel`` estimates a plan's size: a plan that would take more
    than half the cache is not kept (None: the caller plans in bands).  The
    plan (any object with ``nbytes``) must not be changed once built.
    """
    height, width = target_shape[:2]
    if bytes_per_texel * height * width > PLAN_CACHE_BYTES // 2:
        return None
    key = _key(source, source_shape, target, target_shape, src_from_dst) + variant
    with _LOCK:
        plan = _CACHE.get(key)
        if plan is not None:
            _CACHE.move_to_end(key)
            return plan
    plan = build()
    with _LOCK:
        _CACHE[key] = plan
        while sum(p.nbytes for p in _CACHE.values()) > PLAN_CACHE_BYTES:
            _CACHE.popitem(last=False)
    return plan


def plan_for(source: Projection, source_shape, target: Projection, target_shape,
             src_from_dst: np.ndarray) -> SamplingPlan | None:
    """The cached plan of a geometry, computing it if needed; None if too large to cache."""

    def build() -> SamplingPlan:
        plan = compute_plan_rows(source, source_shape, target, target_shape, src_from_dst, 0,
                                 target_shape[0])
        for array in (plan.taps, plan.fractions, plan.leftovers):
            array.setflags(write=False)
        return plan

    plan: SamplingPlan | None = cached_plan(source, source_shape, target, target_shape,
                                            src_from_dst, (), PLAN_BYTES_PER_TEXEL, build)
    return plan

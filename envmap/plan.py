"""Cached sampling plans: the geometry of a conversion, computed once.

A plan holds, for every destination texel, where it samples the source
(continuous source coordinates and, where it can, the first tap).  It depends only on the
layouts, sizes, presets and rotation, so a pipeline that converts many maps
of the same geometry computes it once and afterwards only filters.  Plans are
kept in a small least-recently-used cache bounded in bytes; a conversion whose
plan would not fit is planned and gathered in bands, keeping memory flat.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from threading import Lock

import numpy as np

from .projections import Projection

__all__ = ["SamplingPlan", "plan_for", "clear_plans", "PLAN_CACHE_BYTES", "BAND_TEXELS"]

PLAN_BYTES_PER_TEXEL = 8
"""An int32 tap code and two uint16 fractions (plus the short list of leftovers)."""
PLAN_CACHE_BYTES = 256 * 2**20
"""Most bytes that cached plans may hold together."""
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


_CACHE: OrderedDict[tuple, SamplingPlan] = OrderedDict()
_LOCK = Lock()


def clear_plans() -> None:
    """Forget every cached plan."""
    with _LOCK:
        _CACHE.clear()


def _key(source, source_shape, target, target_shape, rotation) -> tuple:
    return (source.name, getattr(source, "preset", None), tuple(source_shape[:2]),
            target.name, getattr(target, "preset", None), tuple(target_shape[:2]),
            np.asarray(rotation, dtype=np.float64).tobytes())


def compute_plan_rows(source: Projection, source_shape, target: Projection, target_shape,
                      src_from_dst: np.ndarray, row_start: int, row_stop: int) -> SamplingPlan:
    """The plan of destination rows [row_start, row_stop)."""
    from .kernels.plan import plan_coordinates

    height, width = target_shape[:2]
    src_tables = source.tables(source_shape[:2])
    dst_tables = target.tables((height, width))
    rows = row_stop - row_start
    taps = np.zeros((rows, width), dtype=np.int32)
    fractions = np.zeros((rows, width, 2), dtype=np.uint16)
    plan_coordinates(source.kind, int(source_shape[0]), int(source_shape[1]), src_tables.basis,
                     src_tables.origin, src_tables.axis_cell, src_tables.face_size,
                     target.kind, height, width, dst_tables.basis, dst_tables.grid,
                     dst_tables.face_size, src_from_dst, row_start, taps, fractions)
    return SamplingPlan(taps, fractions, np.flatnonzero(taps.reshape(-1) < 0))


def plan_for(source: Projection, source_shape, target: Projection, target_shape,
             src_from_dst: np.ndarray) -> SamplingPlan | None:
    """The cached plan of a geometry, computing it if needed; None if too large to cache."""
    height, width = target_shape[:2]
    if PLAN_BYTES_PER_TEXEL * height * width > PLAN_CACHE_BYTES // 2:
        return None
    key = _key(source, source_shape, target, target_shape, src_from_dst)
    with _LOCK:
        plan = _CACHE.get(key)
        if plan is not None:
            _CACHE.move_to_end(key)
            return plan
    plan = compute_plan_rows(source, source_shape, target, target_shape, src_from_dst, 0,
                             height)
    for array in (plan.taps, plan.fractions, plan.leftovers):
        array.setflags(write=False)
    with _LOCK:
        _CACHE[key] = plan
        while sum(p.nbytes for p in _CACHE.values()) > PLAN_CACHE_BYTES:
            _CACHE.popitem(last=False)
    return plan

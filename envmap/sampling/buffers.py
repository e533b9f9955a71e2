"""Output memory kept for the next conversion of the same size.

A fresh output array costs its first touch: the system maps and zeroes every
page of it as the kernel first writes there, about a quarter of a warm
lat-long 4096 -> six 1024^2 faces conversion on this machine (the arrays are
far above the size the C allocator recycles, so each one is new memory).  A
pipeline converting many maps of one geometry pays it on every map.  This
module keeps the most recent output buffer (of one shape, up to 256 MB) and
hands it out again once nothing else refers to it: the caller got a new
result, dropped the old one, and the memory is reused instead of remapped.
:func:`clear_buffers` lets it go.

A buffer is reused only when this module holds the sole reference to it
(any result, view or slice of it the caller still holds keeps it out of
reach), so a result a caller keeps is never overwritten.  That test reads
CPython's reference count: NumPy collapses every view's ``base`` to the array
that owns the memory, so no weak reference or buffer export can tell whether a
view survives.  On other Python implementations nothing is reused.
"""

from __future__ import annotations

import sys
import threading
from collections import OrderedDict

import numpy as np

__all__ = ["output_buffer", "clear_buffers", "KEPT_SHAPES", "KEPT_BYTES"]

KEPT_SHAPES = 1
"""Most output shapes whose latest buffer is kept: one, so that what is kept
after its result is dropped is at most one output's memory."""
KEPT_BYTES = 256 * 2**20
"""Largest buffer kept (bytes); larger outputs are always fresh memory."""

_KEPT: OrderedDict[tuple, np.ndarray] = OrderedDict()
_LOCK = threading.Lock()
# references to a kept buffer while only this module holds it: the
# dictionary's, the local name's, and getrefcount's own argument
_UNUSED_REFERENCES = 3
_COUNTS_REFERENCES = sys.implementation.name == "cpython"
"""Whether ``sys.getrefcount`` counts every reference (CPython's reference counting)."""


def output_buffer(shape: tuple[int, ...], dtype=np.float32) -> np.ndarray:
    """An uninitialised array of ``shape``: the kept one if it is free, else new memory.

    Parameters
    ----------
    shape : tuple of int
    dtype : numpy dtype, default float32

    Returns
    -------
    ndarray
        Contents undefined; the caller writes every element.
    """
    shape = tuple(int(n) for n in shape)
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    if nbytes > KEPT_BYTES or not _COUNTS_REFERENCES:
        return np.empty(shape, dtype)
    key = (shape, dtype.str)
    with _LOCK:
        kept = _KEPT.get(key)
        if kept is not None and sys.getrefcount(kept) == _UNUSED_REFERENCES:
            _KEPT.move_to_end(key)
            return kept
        del kept
        fresh = np.empty(shape, dtype)
        _KEPT[key] = fresh
        _KEPT.move_to_end(key)
        while len(_KEPT) > KEPT_SHAPES:
            _KEPT.popitem(last=False)
        return fresh


def clear_buffers() -> None:
    """Let go of every kept buffer (their memory returns once no result uses it)."""
    with _LOCK:
        _KEPT.clear()

"""The one place where numba decorators and their flags are applied.

Kernels elsewhere are written as plain Python and decorated with :func:`jit`
or :func:`jit_parallel`.  Setting ``NUMBA_DISABLE_JIT=1`` runs every kernel as
plain Python (slow, but useful for coverage and debugging).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypedDict, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])


class _Flags(TypedDict):
    cache: bool
    nogil: bool
    fastmath: bool | set[str]


JIT_FLAGS: _Flags = {"cache": True, "nogil": True, "fastmath": False}
"""Flags of every compiled kernel.  ``fastmath`` stays off: it would let LLVM
reorder the cancellation-sensitive formulas near the poles and the ball rim."""

GATHER_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
"""Fast-math flags of kernels that only blend values (no geometry): they may
fuse and reorder the weighted sums.  ``nnan``/``ninf`` stay off, so NaN and
Inf input keep their meaning (``nan="keep"``)."""

BLEND_FLAGS: _Flags = {**JIT_FLAGS, "fastmath": GATHER_FASTMATH}
"""Flags of the kernels and helpers that only blend texels."""


def jit(function: F) -> F:
    """Compile ``function`` as a serial nopython kernel.

    The result is a numba dispatcher, called as ``function`` is (typed as it,
    so that callers are checked against the kernel's Python signature).
    """
    return cast(F, numba.njit(function, **JIT_FLAGS))


def jit_parallel(function: F) -> F:
    """Compile ``function`` as a kernel whose ``prange`` loops run in parallel."""
    return cast(F, numba.njit(function, parallel=True, **JIT_FLAGS))


def jit_parallel_blend(function: F) -> F:
    """Compile a parallel kernel that only blends texels, with :data:`GATHER_FASTMATH`.

    Measured on the lat-long -> cube gather: about twice as fast as strict
    IEEE ordering, with results within a float32 rounding of it.
    """
    return cast(F, numba.njit(function, parallel=True, **BLEND_FLAGS))


def jit_blend(function: F) -> F:
    """Compile a serial helper of the blending kernels, with :data:`GATHER_FASTMATH`.

    A helper inlined into a :func:`jit_parallel_blend` kernel keeps its own
    flags: compiled strictly, its lerps would not fuse (measured: 10 % of the
    lat-long -> cube gather).
    """
    return cast(F, numba.njit(function, **BLEND_FLAGS))


prange = numba.prange
"""Parallel range for use inside :func:`jit_parallel` kernels."""

PARALLEL_MIN_NS = 5_000_000
"""Least serial work (estimated, in ns) for which a parallel kernel uses every thread.

A parallel call waits at its end for every worker thread; on a machine busy
with other work (or with several envmap processes, as in a batch) a worker
may not be scheduled for a time slice, and then every call costs 12-16 ms
however small (measured: six 64^2 faces, 16 ms with two threads, 0.25 ms
with one; six 512^2 faces, 26-39 ms against 17 ms).  Work that one thread
does in under 5 ms runs on one thread: at most a few ms lost on idle cores."""

NS_PER_GATHER = 10.0
"""Serial cost of one planned bilinear texel (measured 8-10 ns)."""
NS_PER_SCANNED_VALUE = 0.5
"""Serial cost of checking one float for NaN/Inf."""
NS_PER_PLANNED_TEXEL = 35.0
"""Serial cost of planning one texel (measured 23-35 ns)."""
NS_PER_SAMPLE = 200.0
"""Serial cost of one sample of the one-pass kernel (measured 160-260 ns)."""


@contextmanager
def threads_for(work_ns: float) -> Iterator[None]:
    """Run the parallel kernels called inside on one thread when the work is small.

    Parameters
    ----------
    work_ns : float
        Estimated serial cost of the calls inside, in ns (see
        :data:`PARALLEL_MIN_NS` and the ``NS_PER_*`` figures).
    """
    if work_ns >= PARALLEL_MIN_NS:
        yield
        return
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def cache_is_warm(function: Any) -> bool:
    """Whether a compiled kernel's on-disk cache already holds an entry.

    False on the first run after installing (or after an upgrade), when the
    first call must compile: callers use it to tell the user why they wait.
    """
    source = Path(function.py_func.__code__.co_filename)
    pattern = f"{source.stem}.{function.py_func.__name__}-*.nbi"
    if os.environ.get("NUMBA_CACHE_DIR"):
        places = [Path(os.environ["NUMBA_CACHE_DIR"])]
    else:
        places = [source.parent / "__pycache__"]
    return any(next(place.rglob(pattern), None) is not None
               for place in places if place.is_dir())

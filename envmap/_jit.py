"""The one place where numba decorators and their flags are applied.

Kernels elsewhere are written as plain Python and decorated with :func:`jit`
or :func:`jit_parallel`.  Setting ``NUMBA_DISABLE_JIT=1`` runs every kernel as
plain Python (slow, but useful for coverage and debugging).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, TypeVar

import numba

F = TypeVar("F", bound=Callable)

JIT_FLAGS: dict[str, bool] = {"cache": True, "nogil": True, "fastmath": False}
"""Flags of every compiled kernel.  ``fastmath`` stays off: it would let LLVM
reorder the cancellation-sensitive formulas near the poles and the ball rim."""


def jit(function: F) -> F:
    """Compile ``function`` as a serial nopython kernel."""
    return numba.njit(**JIT_FLAGS)(function)


def jit_parallel(function: F) -> F:
    """Compile ``function`` as a kernel whose ``prange`` loops run in parallel."""
    return numba.njit(parallel=True, **JIT_FLAGS)(function)


GATHER_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
"""Fast-math flags of kernels that only blend values (no geometry): they may
fuse and reorder the weighted sums.  ``nnan``/``ninf`` stay off, so NaN and
Inf input keep their meaning (``nan="keep"``)."""


def jit_parallel_blend(function: F) -> F:
    """Compile a parallel kernel that only blends texels, with :data:`GATHER_FASTMATH`.

    Measured on the lat-long -> cube gather: about twice as fast as strict
    IEEE ordering, with results within a float32 rounding of it.
    """
    flags = {**JIT_FLAGS, "fastmath": GATHER_FASTMATH}
    return numba.njit(parallel=True, **flags)(function)


prange = numba.prange
"""Parallel range for use inside :func:`jit_parallel` kernels."""


def cache_is_warm(function) -> bool:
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

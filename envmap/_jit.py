"""The one place where numba decorators and their flags are applied.

Kernels elsewhere are written as plain Python and decorated with :func:`jit`
or :func:`jit_parallel`.  Setting ``NUMBA_DISABLE_JIT=1`` runs every kernel as
plain Python (slow, but useful for coverage and debugging).
"""

from __future__ import annotations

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


prange = numba.prange
"""Parallel range for use inside :func:`jit_parallel` kernels."""

"""The one place where numba decorators and their flags are applied.

Kernels elsewhere are written as plain Python and decorated with :func:`jit`
or :func:`jit_parallel`.  Setting ``NUMBA_DISABLE_JIT=1`` runs every kernel as
plain Python (slow, but useful for coverage and debugging).

Where compiled kernels are cached (docs/startup.md): in ``NUMBA_CACHE_DIR``
when it is set; otherwise beside the sources, in the ``__pycache__``
directories of ``envmap/kernels`` and ``envmap/render``, when the package
directory is writable; otherwise (a read-only installation) importing this
module sets ``NUMBA_CACHE_DIR`` to :func:`user_cache_dir`,
``$XDG_CACHE_HOME/envmap/numba`` (``~/.cache/envmap/numba``), so that the
cache is in one known place.  ``envmap warm-up`` fills the cache and
``envmap warm-up --print-cache-dir`` prints where it is.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, MutableMapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypedDict, TypeVar, cast

CACHE_DIR_VARIABLE = "NUMBA_CACHE_DIR"
"""numba's setting of the directory its caches go to (read when numba is imported)."""

PACKAGE_DIR = Path(__file__).resolve().parent.parent
"""The ``envmap`` package directory, whose ``__pycache__`` directories hold the cache by default."""


def user_cache_dir(environ: Mapping[str, str] = os.environ) -> Path:
    """The per-user cache directory of envmap's kernels: ``$XDG_CACHE_HOME/envmap/numba``.

    ``~/.cache/envmap/numba`` when ``XDG_CACHE_HOME`` is unset or empty.
    """
    base = environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "envmap" / "numba"


def writable_cache_beside(source_dir: Path) -> bool:
    """Whether numba can cache beside sources in ``source_dir`` (its ``__pycache__``).

    Tested as numba tests it: create the directory and a temporary file in it.
    """
    try:
        cache = source_dir / "__pycache__"
        cache.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=cache).close()
    except OSError:
        return False
    return True


def choose_cache_dir(environ: MutableMapping[str, str] = os.environ,
                     package_dir: Path = PACKAGE_DIR,
                     numba_imported: bool | None = None) -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` to :func:`user_cache_dir` when the package is read-only.

    Only when the variable is unset and numba has not been imported yet
    (numba reads it once, at import).  Returns the directory set, or None
    when nothing was changed.

    Parameters
    ----------
    environ : mutable mapping
        The environment to read and change (``os.environ``).
    package_dir : Path
        The package whose kernel modules' ``__pycache__`` would hold the cache.
    numba_imported : bool, optional
        Whether numba is already imported (default: look in ``sys.modules``).
    """
    if numba_imported is None:
        numba_imported = "numba" in sys.modules
    if environ.get(CACHE_DIR_VARIABLE) or numba_imported:
        return None
    if all(writable_cache_beside(package_dir / sub) for sub in ("kernels", "render")):
        return None
    chosen = user_cache_dir(environ)
    environ[CACHE_DIR_VARIABLE] = str(chosen)
    return chosen


def import_numba() -> Any:
    """Import numba and its array functions without their SciPy probe.

    When numba's array functions are first loaded (at import here, or at a
    process's first kernel call otherwise) they import SciPy's linear algebra
    only to learn whether ``np.convolve`` and ``np.correlate`` may call BLAS:
    0.2-0.3 s of every process start (benchmarks/startup.py), for functions no
    envmap kernel uses.  With SciPy hidden for that one import, numba takes its
    loop version of those two; ``np.dot`` and ``np.linalg`` still find SciPy
    when a kernel that uses them is compiled.  Nothing changes when SciPy is
    already imported.

    Returns
    -------
    module
        numba.
    """
    modules: MutableMapping[str, Any] = sys.modules
    hide = "scipy" not in modules
    if hide:
        modules["scipy"] = None                   # an import of SciPy now raises ImportError
    try:
        import numba
        import numba.np.arraymath  # loaded now, while SciPy is hidden
    finally:
        if hide and modules.get("scipy", 0) is None:
            del modules["scipy"]
    return numba


choose_cache_dir()

numba = import_numba()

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


def cache_path(function: Any) -> Path | None:
    """The directory numba caches a compiled kernel in (None when it cannot cache it).

    Asked of numba itself (the dispatcher's ``stats``), so it is right
    whichever rule chose the place (see the module notes).
    """
    stats = getattr(function, "stats", None)
    path = getattr(stats, "cache_path", None)
    return Path(path) if path else None


def cache_is_warm(function: Any) -> bool:
    """Whether a compiled kernel's on-disk cache already holds an entry.

    False on the first run after installing (or after an upgrade), when the
    first call must compile: callers use it to tell the user why they wait.
    """
    place = cache_path(function)
    if place is None or not place.is_dir():
        return False
    source = Path(function.py_func.__code__.co_filename)
    pattern = f"{source.stem}.{function.py_func.__name__}-*.nbi"
    return next(place.glob(pattern), None) is not None

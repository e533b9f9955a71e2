"""Limits checked before the work: memory, sample counts.

An operation estimates what it will need from its sizes alone and refuses,
with a message naming the sizes and the memory available, before it
allocates anything or starts a long loop.
"""

from __future__ import annotations

import os

from .errors import ArgumentError, ResourceError

__all__ = ["MAX_SUPERSAMPLE", "MAX_SAMPLES", "MAX_SIZE", "available_memory", "check_memory",
           "check_supersample", "format_bytes"]

MAX_SUPERSAMPLE = 256
"""Largest ``supersample`` (samples per texel and axis) accepted: 65536 samples a texel."""

MAX_SIZE = 1 << 20
"""Largest ``size`` (a lat-long's width, a face or disk edge) accepted on the command line."""

MAX_SAMPLES = 1 << 36
"""Most samples one conversion may take (about 10 minutes of one core's work)."""

MEMORY_SHARE = 0.8
"""Share of the available memory one operation may plan to use."""


def available_memory() -> int:
    """Bytes of memory available to a new allocation (MemAvailable on Linux).

    Falls back to the physical memory when /proc/meminfo cannot be read.
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # not POSIX: no limit known
        return 1 << 62


def format_bytes(count: float) -> str:
    """'1.3 TiB', '560 MiB': a byte count for messages."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(count) < 1024 or unit == "PiB":
            return f"{count:.0f} {unit}" if unit == "B" else f"{count:.1f} {unit}"
        count /= 1024
    raise AssertionError("unreachable")


def check_memory(needed: int, what: str) -> None:
    """Refuse an operation that would need more than the memory available.

    Parameters
    ----------
    needed : int
        Bytes the operation will allocate, estimated from its sizes.
    what : str
        The operation and its sizes, for the message ("a 100000x50000
        lat-long with 3 channels").

    Raises
    ------
    ResourceError
        When ``needed`` exceeds :data:`MEMORY_SHARE` of :func:`available_memory`.
    """
    available = available_memory()
    if needed > MEMORY_SHARE * available:
        raise ResourceError(f"{what} needs {format_bytes(needed)} of memory; "
                            f"{format_bytes(available)} is available")


def check_supersample(supersample: int, texels: int) -> None:
    """Refuse a sample count beyond :data:`MAX_SUPERSAMPLE` or a total beyond :data:`MAX_SAMPLES`.

    Raises
    ------
    ArgumentError
        For a ``supersample`` beyond the bound, or a conversion whose texels
        x supersample^2 exceed :data:`MAX_SAMPLES`.
    """
    if supersample > MAX_SUPERSAMPLE:
        raise ArgumentError(f"`supersample` must be at most {MAX_SUPERSAMPLE} "
                            f"({MAX_SUPERSAMPLE ** 2} samples a texel); got {supersample}")
    samples = texels * supersample * supersample
    if samples > MAX_SAMPLES:
        raise ArgumentError(
            f"{texels} texels x {supersample}x{supersample} samples is {samples:.3g} samples, "
            f"more than {MAX_SAMPLES:.3g} (hours of work); use a smaller --supersample or "
            "--quality best")

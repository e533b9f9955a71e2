"""Scans over whole images."""

from __future__ import annotations

from .jit import jit_parallel, prange

EXPONENT_BITS = 0x7F800000
"""The exponent bits of an IEEE float32: all set exactly in NaN and Inf."""


@jit_parallel
def count_non_finite(bits, counts):
    """Count NaN/Inf values per row of a float32 image seen as bits.

    Parameters
    ----------
    bits : (H, W * C) uint32
        The image's rows, viewed as their IEEE bit patterns
        (``image.reshape(H, -1).view(np.uint32)``): a value is NaN or Inf
        exactly when its exponent bits are all set, a test on integers that
        the compiler vectorises.
    counts : (H,) int64
        Filled with the count of each row; counting per row avoids a boolean
        mask the size of the image.
    """
    for r in prange(bits.shape[0]):
        found = 0
        for i in range(bits.shape[1]):
            found += (bits[r, i] & EXPONENT_BITS) == EXPONENT_BITS
        counts[r] = found

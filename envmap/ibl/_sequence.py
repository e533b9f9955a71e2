"""Low-discrepancy points: the Hammersley set, the same on every run."""

from __future__ import annotations

import numpy as np

__all__ = ["hammersley"]

RADICAL_BITS = 32
"""Bits of the base-2 radical inverse (van der Corput)."""


def hammersley(count: int) -> np.ndarray:
    """The ``count``-point Hammersley set in [0, 1)^2.

    Returns
    -------
    (count, 2) float64
        Column 0 is (i + 0.5) / count, column 1 the radical inverse of i.
    """
    index = np.arange(count, dtype=np.uint64)
    bits = index.copy()
    reversed_bits = np.zeros_like(bits)
    for _ in range(RADICAL_BITS):
        reversed_bits = (reversed_bits << np.uint64(1)) | (bits & np.uint64(1))
        bits >>= np.uint64(1)
    second = reversed_bits.astype(np.float64) / float(2 ** RADICAL_BITS)
    first = (index.astype(np.float64) + 0.5) / count
    return np.stack([first, second], axis=1)

"""Hypothesis strategies shared by the tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

finite = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_directions(draw) -> np.ndarray:
    """Unit vectors, biased towards the extremes: axes, edges, corners, near-axis."""
    special = st.sampled_from(
        [
            (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0),
            (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (1.0, -1.0, 1.0),
            (-1.0, -1.0, -1.0), (0.0, 1.0, -1.0), (1e-30, 1.0, 0.0), (1e-30, 0.0, -1.0),
            (5e-324, 0.0, -1.0), (1e-8, 1e-8, -1.0), (-1e-300, 1.0, 1e-300),
        ]
    )
    vector = draw(st.one_of(special, st.tuples(finite, finite, finite)))
    v = np.array(vector, dtype=np.float64)
    scale = np.max(np.abs(v))
    if scale == 0:
        v = np.array([0.0, 0.0, 1.0])
    else:
        v = v / scale
        v = v / np.linalg.norm(v)
    return v


unit_interval = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)

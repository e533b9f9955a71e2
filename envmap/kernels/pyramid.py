"""Mip pyramids: building a level from the one below.

A pyramid is held as four arrays (``envmap.sampling.mipmap.Pyramid``):
``levels`` (M,) float32, every level's pixels flattened one after another;
``offsets`` (L,) int64, the start of each level; ``dims`` (L, 3) int64, its
(height, width, face size); ``origins`` (L, 6, 2) int64, its cube cell
origins (zeros for other projections).  The filters read them back
(:func:`envmap.kernels.filters.sample_mip`).
"""

from __future__ import annotations

from .jit import jit_parallel, prange


@jit_parallel
def downsample(src, weights, out, out_weights):
    """One pyramid step: each output texel is the weighted mean of a 2 x 2 block.

    Parameters
    ----------
    src : (H, W, C) float32
    weights : (H, W) float64
        Solid angle of each texel times its validity (0 off a disk or in an
        empty cross cell), so that flux is kept and invalid texels never leak.
    out : (H / 2, W / 2, C) float32
    out_weights : (H / 2, W / 2) float64
        Sum of the block's weights.
    """
    height, width, channels = out.shape
    for r in prange(height):
        for c in range(width):
            total = 0.0
            for dj in range(2):
                for di in range(2):
                    total += weights[2 * r + dj, 2 * c + di]
            out_weights[r, c] = total
            for ch in range(channels):
                value = 0.0
                if total > 0.0:
                    for dj in range(2):
                        for di in range(2):
                            w = weights[2 * r + dj, 2 * c + di]
                            if w > 0.0:
                                value += w * src[2 * r + dj, 2 * c + di, ch]
                    value /= total
                out[r, c, ch] = value


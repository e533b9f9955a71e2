"""Sampling machinery shared by conversions, look-ups and the renderer.

Quality levels, sampling plans (one tap per texel), staged supersampling,
solid-angle-weighted mip pyramids and the reuse of output buffers.  These
modules drive the compiled kernels of :mod:`envmap.kernels`; they know
projections but not files, the CLI or the container's I/O.
"""

"""Compiled per-texel kernels.  Nothing here validates input: the API does.

Importing this package imports numba; keep it out of start-up paths.
"""

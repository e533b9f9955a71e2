"""Synthetic content: the analytic scenes the samples are made from, and meshes.

* :mod:`envmap.data.scenes`: the sky scene and the orientation pattern.
* :mod:`envmap.data.shapes`: torus knots, icospheres and patches.

Nothing in the library imports this package.
"""

"""Aids for testing and scoring envmap, written apart from the code they check.

* :mod:`envmap.testing.reference`: slow, obvious NumPy versions of the
  projections, the cube tables and the filters, from docs/conventions.md.
* :mod:`envmap.testing.groundtruth`: an analytic environment known in every
  direction, exact texel means and the accuracy metrics.
* :mod:`envmap.testing.raytrace`: the mirror-sphere ray tracer.

Nothing in the library imports this package.
"""

"""Batch conversion of many environment maps: recipes, resumable runs, local or Dask workers.

>>> from envmap import pipeline
>>> result = pipeline.run("recipe.toml", ["maps/"], "out/", jobs=4)  # doctest: +SKIP
>>> print(result.summary())  # doctest: +SKIP
12 converted, 0 skipped, 0 failed in 9.8 s (48 outputs written, 73.5 maps/min)

- :func:`run` -- convert inputs as a recipe says; returns a :class:`BatchResult`.
- :class:`Recipe`, :func:`load_recipe` -- what to make of each input (TOML);
  :class:`IblSpec` -- one ``[[ibl]]`` table (image-based lighting of every input).
- :func:`load_manifest` -- read the JSON manifest a batch keeps (:class:`Manifest`).
- :func:`expand_inputs` -- the inputs a list of files, folders and globs names.
- :func:`hash_file` -- the streamed content hash used to tell inputs apart.
- :class:`Progress` -- what the ``progress`` callback of :func:`run` receives.
- :class:`PipelineError`, :class:`RecipeError`, :class:`ManifestError`,
  :class:`TemplateError`, :class:`BatchInterrupted` -- what can go wrong.

The command line is ``envmap batch``; ``docs/batch.md`` describes both,
the recipe format and running on a multi-node Dask cluster.

Importing this package imports neither numba nor dask.
"""

from __future__ import annotations

from .errors import ManifestError, PipelineError, RecipeError, TemplateError
from .hashing import hash_file
from .inputs import InputItem, expand_inputs
from .manifest import InputRecord, Manifest, OutputRecord, load_manifest
from .naming import DEFAULT_NAME, NAME_TOKENS
from .recipe import IblSpec, InputOptions, InputRule, OutputSpec, Recipe, load_recipe
from .runner import BatchInterrupted, BatchResult, Progress, run

__all__ = [
    "run",
    "Recipe",
    "OutputSpec",
    "IblSpec",
    "InputRule",
    "InputOptions",
    "load_recipe",
    "load_manifest",
    "Manifest",
    "InputRecord",
    "OutputRecord",
    "BatchResult",
    "Progress",
    "expand_inputs",
    "InputItem",
    "hash_file",
    "DEFAULT_NAME",
    "NAME_TOKENS",
    "PipelineError",
    "RecipeError",
    "ManifestError",
    "TemplateError",
    "BatchInterrupted",
]

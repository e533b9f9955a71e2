"""The pipeline's errors; they live in :mod:`envmap.errors` with all the others."""

from __future__ import annotations

from envmap.errors import ManifestError, PipelineError, RecipeError, TemplateError

__all__ = ["PipelineError", "RecipeError", "ManifestError", "TemplateError"]

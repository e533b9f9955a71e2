"""Errors of the batch pipeline.

Both derive from :class:`envmap.errors.EnvmapError`, so the command line
reports them as one line ``envmap: error: ...`` with exit status 2, like
every other mistake a user can make.
"""

from __future__ import annotations

from envmap.errors import EnvmapError

__all__ = ["PipelineError", "RecipeError", "ManifestError"]


class PipelineError(EnvmapError, ValueError):
    """A batch cannot start: bad inputs, colliding outputs, a missing dependency..."""


class RecipeError(PipelineError):
    """A recipe is invalid.

    The message starts with ``FILE:LINE:`` when the recipe came from a file
    and the line is known, and names the offending key.

    Attributes
    ----------
    source : str or None
        The recipe file, if any.
    line : int or None
        1-based line of the offending key or table.
    key : str or None
        Dotted name of the key, e.g. ``outputs[2].size``.
    """

    def __init__(self, message: str, *, source: str | None = None, line: int | None = None,
                 key: str | None = None) -> None:
        self.source = source
        self.line = line
        self.key = key
        where = ""
        if source is not None:
            where = f"{source}:{line}: " if line is not None else f"{source}: "
        super().__init__(where + message)


class ManifestError(PipelineError):
    """A manifest file exists but cannot be used (not JSON, wrong format, locked)."""

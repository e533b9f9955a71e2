"""Exceptions and warnings raised by envmap.

Every error that a user can cause derives from :class:`EnvmapError`, so a
pipeline can catch one type.  Each also derives from the builtin that best
describes it (``ValueError``, ``OSError``), so generic handlers keep working.
Messages follow one template: what was given (the file, when there is one),
what was expected, and what was found.
"""

from __future__ import annotations

__all__ = [
    "EnvmapError",
    "LayoutError",
    "ImageIOError",
    "OutputExistsError",
    "EnvmapWarning",
]


class EnvmapError(Exception):
    """Root of every error envmap raises for bad input."""


class LayoutError(EnvmapError, ValueError):
    """An image does not fit the layout asked for, or its layout is unknown."""


class ImageIOError(EnvmapError, OSError):
    """A file could not be read or written."""


class OutputExistsError(ImageIOError):
    """The output file exists and overwriting was not allowed."""


class EnvmapWarning(UserWarning):
    """A result was produced but something about it deserves attention."""

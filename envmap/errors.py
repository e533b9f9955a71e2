"""Every exception and warning envmap raises, in one place.

Every error that a user can cause derives from :class:`EnvmapError`, so a
pipeline can catch one type.  Each also derives from the builtin that best
describes it: errors in arguments and in the content of inputs are also
``ValueError``s, errors reading or writing files are also ``OSError``s.
Messages follow one template: what was given (the file, when there is one),
what was expected, and what was found.

Hierarchy::

    EnvmapError
    ├── ArgumentError (ValueError)      an option or argument out of its domain
    │   ├── LayoutError                 a shape or layout that does not fit
    │   ├── RotationError               a rotation envmap does not accept
    │   ├── CameraError                 a camera that cannot see the mesh
    │   ├── MeshError                   a mesh that cannot be rendered
    │   ├── RenderError                 render options that do not fit together
    │   ├── PhotoError                  a photograph the capture steps cannot use
    │   └── PipelineError               a batch that cannot start
    │       ├── RecipeError             an invalid recipe (FILE:LINE: key ...)
    │       ├── ManifestError           an unusable manifest
    │       └── TemplateError           a name template or rendered name
    ├── ImageIOError (OSError)          a file that cannot be read or written
    │   └── OutputExistsError           the output exists, overwriting not allowed
    └── ResourceError (MemoryError)     an operation that would not fit in memory
    BatchInterrupted (KeyboardInterrupt)  a batch stopped by Ctrl-C or SIGTERM
    EnvmapWarning (UserWarning)         a result that deserves attention
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "EnvmapError",
    "ArgumentError",
    "LayoutError",
    "RotationError",
    "CameraError",
    "MeshError",
    "RenderError",
    "PhotoError",
    "PipelineError",
    "RecipeError",
    "ManifestError",
    "TemplateError",
    "ImageIOError",
    "OutputExistsError",
    "ResourceError",
    "BatchInterrupted",
    "EnvmapWarning",
]


class EnvmapError(Exception):
    """Root of every error envmap raises for bad input."""


class ArgumentError(EnvmapError, ValueError):
    """An argument or option is outside its domain (a size, a name, a count)."""


class LayoutError(ArgumentError):
    """An image does not fit the layout asked for, or its layout is unknown."""


class RotationError(ArgumentError):
    """A rotation was given in a form envmap does not accept."""


class CameraError(ArgumentError):
    """A camera cannot be built or cannot see the mesh."""


class MeshError(ArgumentError):
    """A mesh cannot be read or rendered."""


class RenderError(ArgumentError):
    """Render options that do not fit together or do not fit the inputs."""


class PhotoError(ArgumentError):
    """A photograph of a mirror ball cannot be used (no ball, a ball cut by the frame, a bracket)."""


class PipelineError(ArgumentError):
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


class TemplateError(PipelineError):
    """A name template or a rendered name is not acceptable; the message says why."""


class ImageIOError(EnvmapError, OSError):
    """A file could not be read or written."""


class OutputExistsError(ImageIOError):
    """The output file exists and overwriting was not allowed."""


class ResourceError(EnvmapError, MemoryError):
    """An operation would need more memory than the machine has; refused before the work."""


class BatchInterrupted(KeyboardInterrupt):
    """A batch was interrupted (Ctrl-C, SIGTERM); ``result`` says what was done.

    The manifest was saved first, so a rerun goes on from there.
    """

    def __init__(self, result: Any) -> None:
        super().__init__("batch interrupted")
        self.result = result


class EnvmapWarning(UserWarning):
    """A result was produced but something about it deserves attention."""

"""Turning the INPUTS of a batch (files, folders, globs, ``{face}`` patterns) into a list.

- A file named directly is an input whatever it is; if it is not an image
  the batch reports it as failed.
- A folder contributes the files directly inside it, a glob the files it
  matches (``**`` recurses).  Among those, hidden files are ignored and
  files that are not images (by extension) are listed as skipped, with the
  reason.
- Six files ``NAMEpx.EXT`` ... ``NAMEnz.EXT`` found together become one
  input, the face set ``NAME{face}.EXT``; a ``{face}`` pattern can also be
  named directly.
- A path that does not exist, or a glob that matches nothing, stops the
  batch before it starts (:class:`~envmap.pipeline.errors.PipelineError`).
- The same file reached twice is one input.
"""

from __future__ import annotations

import glob as globbing
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from envmap.conventions import FACE_NAMES
from envmap.environment import FACE_TOKEN

from .errors import PipelineError

__all__ = ["InputItem", "expand_inputs", "image_extensions"]

_GLOB_CHARS = re.compile(r"[*?\[]")
_FACE_FILE = re.compile(
    r"^(?P<prefix>.*)(?P<face>" + "|".join(FACE_NAMES) + r")(?P<suffix>\.[^./]+)$")


def image_extensions() -> tuple[str, ...]:
    """Extensions envmap reads (lower case, with the dot)."""
    from envmap.io import SUPPORTED_EXTENSIONS

    return SUPPORTED_EXTENSIONS


@dataclass(frozen=True)
class InputItem:
    """One input of a batch.

    Attributes
    ----------
    path : str
        The file as found (or a ``{face}`` pattern for six face files).
    key : str
        Its absolute path: the input's identity in the manifest.
    files : tuple of str
        The absolute paths of its files (six for a face set).
    dir : str
        Its folder relative to the folder or glob it was found through
        (``.`` when named directly): the ``{dir}`` token.
    skip_reason : str or None
        Why a file found through a folder or glob is not converted.
    error : str or None
        Why a file named directly cannot be converted.
    """

    path: str
    key: str
    files: tuple[str, ...]
    dir: str = "."
    skip_reason: str | None = None
    error: str | None = None


def _absolute(path: str) -> str:
    return os.path.normpath(os.path.abspath(path))


def _glob_root(pattern: str) -> str:
    """The folder part of a glob before its first wildcard."""
    parts = Path(pattern).parts
    root: list[str] = []
    for part in parts[:-1]:
        if _GLOB_CHARS.search(part):
            break
        root.append(part)
    return os.path.join(*root) if root else "."


def _relative_dir(path: str, root: str) -> str:
    relative = os.path.relpath(os.path.dirname(_absolute(path)), _absolute(root))
    return "." if relative in (".", "") else relative.replace(os.sep, "/")


def _not_an_image(path: str) -> str:
    suffix = os.path.splitext(path)[1]
    found = f"extension {suffix!r}" if suffix else "no extension"
    return (f"not an image file ({found}); envmap reads "
            + ", ".join(image_extensions()))


def _face_set(pattern: str) -> tuple[str, ...]:
    return tuple(pattern.replace(FACE_TOKEN, name) for name in FACE_NAMES)


def _found(paths: Iterable[str], root: str) -> list[InputItem]:
    """Items for the files found through a folder or glob (sorted, faces grouped)."""
    images: list[str] = []
    items: list[InputItem] = []
    for path in sorted(paths):
        if os.path.basename(path).startswith(".") or not os.path.isfile(path):
            continue
        if os.path.splitext(path)[1].lower() in image_extensions():
            images.append(path)
        else:
            items.append(InputItem(path, _absolute(path), (_absolute(path),),
                                   _relative_dir(path, root), skip_reason=_not_an_image(path)))
    groups: dict[tuple[str, str], set[str]] = {}
    for path in images:
        match = _FACE_FILE.match(path)
        if match:
            groups.setdefault((match["prefix"], match["suffix"]), set()).add(match["face"])
    grouped: set[str] = set()
    for (prefix, suffix), faces in groups.items():
        if faces == set(FACE_NAMES):
            pattern = prefix + FACE_TOKEN + suffix
            files = _face_set(pattern)
            grouped.update(files)
            items.append(InputItem(pattern, _absolute(pattern),
                                   tuple(_absolute(f) for f in files),
                                   _relative_dir(pattern, root)))
    for path in images:
        if path not in grouped:
            items.append(InputItem(path, _absolute(path), (_absolute(path),),
                                   _relative_dir(path, root)))
    return items


def expand_inputs(inputs: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
                  exclude: Iterable[str] = ()) -> list[InputItem]:
    """The inputs of a batch, in order, each once.

    Parameters
    ----------
    inputs : path, glob or iterable of them
        Files, folders, globs and ``{face}`` patterns.
    exclude : iterable of str
        Absolute paths never to take as inputs when found through a folder or
        glob (the batch's own outputs and manifest).

    Raises
    ------
    PipelineError
        A path does not exist, a glob matches nothing, or a ``{face}``
        pattern misses some of its six files.
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    excluded = {os.path.normcase(_absolute(path)) for path in exclude}
    items: list[InputItem] = []
    for given in (os.fspath(path) for path in inputs):
        if not given:
            raise PipelineError("an input must not be an empty string")
        if FACE_TOKEN in given:
            files = _face_set(given)
            missing = [f for f in files if not os.path.isfile(f)]
            if missing:
                raise PipelineError(f"{given}: a {FACE_TOKEN} pattern names six files; "
                                    f"missing {', '.join(missing)}")
            items.append(InputItem(given, _absolute(given), tuple(map(_absolute, files))))
        elif os.path.isdir(given):
            entries = [os.path.join(given, name) for name in os.listdir(given)]
            found = [item for item in _found(entries, given)
                     if os.path.normcase(item.key) not in excluded]
            items.extend(found)
        elif os.path.exists(given):
            error = None
            if os.path.splitext(given)[1].lower() not in image_extensions():
                error = _not_an_image(given)
            items.append(InputItem(given, _absolute(given), (_absolute(given),), error=error))
        elif _GLOB_CHARS.search(given):
            matches = globbing.glob(given, recursive=True)
            if not matches:
                raise PipelineError(f"{given}: no file matches this pattern")
            found = [item for item in _found(matches, _glob_root(given))
                     if os.path.normcase(item.key) not in excluded]
            items.extend(found)
        else:
            raise PipelineError(f"{given}: no such file or folder")
    unique: dict[str, InputItem] = {}
    for item in items:
        key = os.path.normcase(item.key)
        # A file named directly counts as named, even when a folder listed it first.
        if key not in unique or (unique[key].skip_reason and not item.skip_reason):
            unique[key] = item
    return list(unique.values())

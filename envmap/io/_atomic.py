"""All-or-nothing file output: write to hidden temporary files, then rename.

Each target gets a temporary file in its own directory (so the final
``os.replace`` is a rename within one file system), named
``.<stem>.tmp-<random><suffix>``: hidden, and with the target's extension.
Only when every temporary file is complete are they renamed onto their
targets. If anything fails, every temporary file is removed, and so is any
target this call had already created, so no partial output is left behind.
A target that existed before and was already replaced cannot be restored;
that needs a failure between two renames in one directory.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator, Sequence
from pathlib import Path

from envmap.errors import ImageIOError, OutputExistsError

__all__ = ["check_targets", "staged_files"]


def _check_target(target: Path, overwrite: bool) -> None:
    """Raise if `target` cannot or may not be written."""
    directory = target.parent
    if not directory.is_dir():
        raise ImageIOError(
            f"{target}: cannot write image: output directory '{directory}' does not exist"
        )
    if target.is_dir():
        raise ImageIOError(f"{target}: cannot write image: expected a file path, found a directory")
    if target.exists() and not overwrite:
        raise OutputExistsError(
            f"{target}: output exists; pass --overwrite (overwrite=True) to replace it"
        )


def check_targets(targets: Sequence[Path], *, overwrite: bool) -> None:
    """Check every target before anything is written.

    Parameters
    ----------
    targets : sequence of Path
        The files to be written.
    overwrite : bool
        Whether existing files may be replaced.

    Raises
    ------
    ImageIOError
        A target's directory is missing, a target is a directory, or two
        targets are the same file.
    OutputExistsError
        A target exists and `overwrite` is False.
    """
    seen: set[str] = set()
    for target in targets:
        _check_target(target, overwrite)
        resolved = os.path.normcase(os.path.abspath(target))
        if resolved in seen:
            raise ImageIOError(f"{target}: cannot write image: the same file is given twice")
        seen.add(resolved)


def _temporary_path(target: Path) -> Path:
    """Create an empty hidden file next to `target` and return its path.

    ``O_EXCL`` never reuses an existing name, and mode 0o666 lets the umask
    decide the permissions, as for any new file (``tempfile.mkstemp``'s
    0o600 would survive the rename).
    """
    temporary = target.with_name(f".{target.stem}.tmp-{secrets.token_hex(8)}{target.suffix}")
    try:
        os.close(os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as error:
        raise ImageIOError(
            f"{target}: cannot write image: cannot create a file in '{target.parent}' "
            f"({error.strerror})"
        ) from error
    return temporary


def _remove_quietly(path: Path) -> None:
    """Delete `path` if it is there; cleanup must not hide the first error."""
    with contextlib.suppress(OSError):
        path.unlink()


def _rename_all(temporaries: Sequence[Path], targets: Sequence[Path]) -> None:
    """Rename each temporary file onto its target; undo new targets on failure."""
    preexisting = [target.exists() for target in targets]
    renamed = 0
    try:
        for temporary, target in zip(temporaries, targets):
            os.replace(temporary, target)
            renamed += 1
    except OSError as error:
        for target, existed in zip(targets[:renamed], preexisting):
            if not existed:
                _remove_quietly(target)
        raise ImageIOError(
            f"{targets[renamed]}: cannot write image: cannot rename the finished file "
            f"into place ({error.strerror})"
        ) from error


@contextlib.contextmanager
def staged_files(targets: Sequence[Path]) -> Iterator[list[Path]]:
    """Yield one temporary path per target; rename them all onto the targets on success.

    Parameters
    ----------
    targets : sequence of Path
        The files to produce, already checked with :func:`check_targets`.

    Yields
    ------
    list of Path
        Empty hidden files, one next to each target, for the caller to
        fill. If the ``with`` block raises, they are all deleted and the
        targets are left untouched.

    Raises
    ------
    ImageIOError
        A temporary file cannot be created, or a rename fails.
    """
    temporaries: list[Path] = []
    try:
        for target in targets:
            temporaries.append(_temporary_path(target))
        yield temporaries
        _rename_all(temporaries, targets)
    finally:
        for temporary in temporaries:
            _remove_quietly(temporary)

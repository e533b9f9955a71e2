"""All-or-nothing file output: write to hidden temporary files, then rename.

Each target gets a temporary file in its own directory (so the final
``os.replace`` is a rename within one file system), named
``.<stem>.tmp-<random><suffix>``: hidden, and with the target's extension.
Only when every temporary file is complete are they renamed onto their
targets. If anything fails or interrupts the write (an error,
``KeyboardInterrupt``, ``SystemExit``), every temporary file is removed, and
so is any target this call had already created, so no partial output is left
behind. A target that existed before and was already replaced cannot be
restored; that needs a failure between two renames in one directory.

Creating the temporary files, renaming them and removing them are short steps
that a signal must not cut in half (a rename done for three faces of six, a
temporary file created but not yet recorded): while they run in the main
thread, SIGINT and SIGTERM are held back and delivered as soon as the step is
over.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from envmap.errors import ImageIOError, OutputExistsError

__all__ = [
    "check_targets",
    "staged_files",
    "free_bytes",
    "disk_full",
    "disk_full_error",
    "OVERWRITE_HINT",
]

OVERWRITE_HINT = "pass overwrite=True, or --overwrite on the command line, to replace it"
"""How to replace an existing output, in words that suit Python and the command line."""

FULL_BELOW = 64 * 1024
"""A write that failed with less free space than this (bytes) ran out of space."""

_HELD_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM") if hasattr(signal, name)
)
"""Signals held back while temporary files are created, renamed or removed."""

_SignalHandler = Callable[[int, FrameType | None], Any] | int | signal.Handlers | None


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the duration of the block, then deliver them.

    Only the main thread can change signal handlers (and Python runs every
    handler there); elsewhere the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        received.append(signum)

    previous: dict[int, _SignalHandler] = {}
    try:
        for signum in _HELD_SIGNALS:
            previous[signum] = signal.signal(signum, hold)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(received):
            signal.raise_signal(signum)  # now handled as it would have been


def free_bytes(directory: str | os.PathLike[str]) -> int | None:
    """Bytes this process may still write on the file system holding `directory`.

    None when the system cannot say (no ``statvfs``, or the call fails).
    """
    try:
        stats = os.statvfs(directory)
    except (OSError, AttributeError):  # pragma: no cover - no statvfs (Windows)
        return None
    privileged = hasattr(os, "geteuid") and os.geteuid() == 0
    blocks = stats.f_bfree if privileged else stats.f_bavail  # root may use the reserve
    return blocks * stats.f_frsize


def disk_full(directory: str | os.PathLike[str]) -> bool:
    """Whether the file system holding `directory` has (next to) no space left.

    Used to tell a full disk from other write failures when the writer (an
    OpenImageIO plug-in) does not report the system error itself: after a
    write fails for want of space, less than one of its blocks is left.
    """
    free = free_bytes(directory)
    return free is not None and free < FULL_BELOW


def disk_full_error(target: str | os.PathLike[str], directory: str | os.PathLike[str],
                    detail: str = "") -> ImageIOError:
    """The error for a write that ran out of space: it names the file and the full device."""
    error = ImageIOError(
        f"{os.fspath(target)}: cannot write image: disk full: expected room for the file, "
        f"found no space left on the device holding '{os.fspath(directory)}'{detail}"
    )
    error.errno = errno.ENOSPC
    return error


def _check_target(target: Path, overwrite: bool, overwrite_hint: str) -> None:
    """Raise if `target` cannot or may not be written."""
    directory = target.parent
    if directory.exists() and not directory.is_dir():
        raise ImageIOError(
            f"{target}: cannot write image: expected an output directory '{directory}', "
            "found a file"
        )
    if not directory.is_dir():
        raise ImageIOError(
            f"{target}: cannot write image: output directory '{directory}' does not exist"
        )
    if target.is_dir():
        raise ImageIOError(f"{target}: cannot write image: expected a file path, found a directory")
    if target.exists() and not overwrite:
        raise OutputExistsError(f"{target}: output exists; {overwrite_hint}")


def check_targets(targets: Sequence[Path], *, overwrite: bool,
                  overwrite_hint: str = OVERWRITE_HINT) -> None:
    """Check every target before anything is written.

    Parameters
    ----------
    targets : sequence of Path
        The files to be written.
    overwrite : bool
        Whether existing files may be replaced.
    overwrite_hint : str, optional
        How the caller's user replaces an existing file, for the message
        (the command line: ``"use --overwrite"``). Default: words for both
        Python and the command line.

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
        _check_target(target, overwrite, overwrite_hint)
        resolved = os.path.normcase(os.path.abspath(target))
        if resolved in seen:
            raise ImageIOError(f"{target}: cannot write image: the same file is given twice")
        seen.add(resolved)


def _os_error(target: Path, doing: str, error: OSError) -> ImageIOError:
    """The error for a failed system call on the way to `target`."""
    if error.errno == errno.ENOSPC:
        return disk_full_error(target, target.parent)
    reason = error.strerror or str(error)
    failure = ImageIOError(f"{target}: cannot write image: {doing} ({reason})")
    failure.errno = error.errno
    return failure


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
        raise _os_error(target, f"cannot create a file in '{target.parent}'", error) from error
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
        raise _os_error(
            targets[renamed], "cannot rename the finished file into place", error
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
        fill. If the ``with`` block raises anything, ``KeyboardInterrupt``
        and ``SystemExit`` included, they are all deleted and the targets
        are left untouched.

    Raises
    ------
    ImageIOError
        A temporary file cannot be created, or a rename fails.
    """
    temporaries: list[Path] = []
    try:
        with _signals_held():
            for target in targets:
                temporaries.append(_temporary_path(target))
        yield temporaries
        with _signals_held():
            _rename_all(temporaries, targets)
    finally:
        with _signals_held():
            for temporary in temporaries:
                _remove_quietly(temporary)

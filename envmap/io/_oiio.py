"""Pixel reading and writing through OpenImageIO, with every failure checked.

OpenImageIO reports failure by returning None or False and leaving a message
for ``geterror()``; some readers (JPEG) return partial pixels and only set
``has_error``. Each step here checks both and raises :class:`ImageIOError`
with one line that names the file. Every pending message is collected, so
none is printed when the interpreter exits.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import OpenImageIO as oiio
from numpy.typing import NDArray

from envmap.errors import ImageIOError
from envmap.io._atomic import disk_full, disk_full_error, free_bytes
from envmap.io._colour import MAX_CODE

__all__ = ["RawImage", "read_raw", "write_raw"]

UNASSOCIATED_ALPHA = "oiio:UnassociatedAlpha"
"""OpenImageIO hint and flag: alpha is straight (not premultiplied) in the file."""


@dataclass(frozen=True)
class RawImage:
    """Pixels and description of a file, as OpenImageIO gives them.

    Attributes
    ----------
    pixels : (H, W, C) ndarray
        uint8 or uint16 codes for integer files, float32 values otherwise.
    spec : oiio.ImageSpec
        The file's spec (channel names, alpha channel, attributes).
    file_format : str
        OpenImageIO's format name ("openexr", "png", ...).
    source_dtype : str
        The file's pixel type ("half", "float", "uint8", ...).
    straight_alpha : bool
        Whether `pixels` hold straight (unassociated) alpha.
    """

    pixels: NDArray[np.generic]
    spec: oiio.ImageSpec
    file_format: str
    source_dtype: str
    straight_alpha: bool


def _one_line(message: str) -> str:
    """Join a multi-line OpenImageIO message into one line."""
    return "; ".join(line.strip() for line in message.splitlines() if line.strip())


def _oiio_detail(*messages: str) -> str:
    """Format OpenImageIO's messages as a parenthesised suffix, or nothing."""
    joined = "; ".join(filter(None, (_one_line(message) for message in messages)))
    return f" (OpenImageIO: {joined})" if joined else ""


def _read_error(path: str | os.PathLike[str], problem: str, *messages: str) -> ImageIOError:
    """Build the error for a file that could not be read."""
    detail = _oiio_detail(*messages)
    return ImageIOError(f"{os.fspath(path)}: cannot read image: {problem}{detail}")


def _write_error(path: str | os.PathLike[str], problem: str, *messages: str) -> ImageIOError:
    """Build the error for a file that could not be written."""
    detail = _oiio_detail(*messages)
    return ImageIOError(f"{os.fspath(path)}: cannot write image: {problem}{detail}")


def _open_input(path: str | os.PathLike[str], label: str) -> oiio.ImageInput:
    """Open `path` for reading, asking for alpha as the file stores it."""
    config = oiio.ImageSpec()
    config.attribute(UNASSOCIATED_ALPHA, 1)
    image_input = oiio.ImageInput.open(os.fspath(path), config)
    if image_input is None:
        problem = f"expected a valid {label} file, found unreadable data"
        raise _read_error(path, problem, oiio.geterror())
    return image_input


NATIVE_PREFIXES = ("libpng ",)
"""Lines the decoders' C libraries print on stderr themselves (libpng's errors and warnings)."""


@contextlib.contextmanager
def _native_stderr_captured() -> Iterator[list[str]]:
    """Collect what C libraries write to file descriptor 2 during the block.

    libpng prints its errors straight to stderr besides reporting them to
    OpenImageIO, which would put a second line beside envmap's one-line
    message.  Its lines are collected for the caller (to add to an error
    message, or drop); anything else written meanwhile is passed on to the
    real stderr afterwards.  Only in the main thread, where envmap's readers
    run (other threads may be writing to stderr at the same time).
    """
    lines: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield lines
        return
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no stderr at all
        yield lines
        return
    with tempfile.TemporaryFile() as capture:
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        os.dup2(capture.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            text = capture.read().decode("utf-8", errors="replace")
            others: list[str] = []
            for line in text.splitlines():
                (lines if line.startswith(NATIVE_PREFIXES) else others).append(line)
            if others:
                with contextlib.suppress(OSError):
                    os.write(2, ("\n".join(others) + "\n").encode())


def _check_memory(path: str | os.PathLike[str], spec: oiio.ImageSpec) -> None:
    """Refuse, before allocating, an image too large for this machine's memory.

    Reading takes the file's pixels as float32 and one converted copy.
    OpenImageIO already refuses headers that claim far more than their file
    could hold; this also covers large images that are really there.
    """
    from envmap.errors import ResourceError
    from envmap.limits import check_memory

    width, height, channels = int(spec.width), int(spec.height), int(spec.nchannels)
    try:
        check_memory(2 * 4 * width * height * channels,
                     f"a {width}x{height} image with {channels} channels")
    except ResourceError as error:
        raise ResourceError(f"{os.fspath(path)}: cannot read image: {error}") from None


def read_raw(path: str | os.PathLike[str], label: str) -> RawImage:
    """Read the first subimage of `path` at full resolution, with its stderr noise captured.

    See :func:`_read_raw`.
    """
    native: list[str] = []
    try:
        with _native_stderr_captured() as native:
            return _read_raw(path, label)
    except ImageIOError as error:
        message = str(error)
        # libpng's lines mostly repeat what OpenImageIO reported; add the others.
        news = [line for line in native
                if line.split(":", 1)[-1].strip() not in message]
        if news:
            raise ImageIOError(f"{message}; {_one_line(chr(10).join(news))}") from None
        raise


def _read_raw(path: str | os.PathLike[str], label: str) -> RawImage:
    """Read the first subimage of `path` at full resolution.

    Parameters
    ----------
    path : str or PathLike
        An existing file.
    label : str
        The format its extension names ("OpenEXR", ...), for messages.

    Returns
    -------
    RawImage
        Integer codes for uint8/uint16 files, float32 for the rest.

    Raises
    ------
    ImageIOError
        The file cannot be opened, or its pixels cannot all be read
        (truncated or corrupt data).
    ResourceError
        The image would not fit in memory.
    """
    image_input = _open_input(path, label)
    try:
        spec = image_input.spec()
        _check_memory(path, spec)
        source_dtype = str(spec.format)
        read_type = source_dtype if source_dtype in MAX_CODE else "float"
        pixels = image_input.read_image(0, 0, 0, spec.nchannels, read_type)
        if pixels is None or image_input.has_error:
            raise _read_error(
                path, "file is truncated or corrupt", image_input.geterror(), oiio.geterror()
            )
        return RawImage(
            pixels=np.ascontiguousarray(pixels.reshape(spec.height, spec.width, spec.nchannels)),
            spec=spec,
            file_format=image_input.format_name(),
            source_dtype=source_dtype,
            straight_alpha=spec.get_int_attribute(UNASSOCIATED_ALPHA, 0) == 1,
        )
    finally:
        image_input.close()


JPEG_HEADROOM = 1 << 20
"""Bytes allowed beyond twice the pixel data when checking room for a JPEG (header, metadata)."""


def _check_room_for_jpeg(path: str | os.PathLike[str], pixels: NDArray[np.generic],
                         target: str | os.PathLike[str]) -> None:
    """Refuse a JPEG that might not fit: libjpeg ends the whole process on a full disk.

    A JPEG of 8-bit pixels is never more than about 1.3 times their size
    (noise at OpenImageIO's quality); twice that, plus room for metadata, is
    required to be free before the file is started.
    """
    directory = os.path.dirname(os.path.abspath(path))
    free = free_bytes(directory)
    needed = 2 * pixels.nbytes + JPEG_HEADROOM
    if free is not None and free < needed:
        raise disk_full_error(target, directory, f" ({free} bytes free; a JPEG of this size "
                              f"may need up to {needed})")


def _failed_write(path: str | os.PathLike[str], target: str | os.PathLike[str], problem: str,
                  *messages: str) -> ImageIOError:
    """The error for a failed write step: "disk full" when the device has no space left."""
    directory = os.path.dirname(os.path.abspath(path))
    if disk_full(directory):
        return disk_full_error(target, directory, _oiio_detail(*messages))
    return _write_error(target, problem, *messages)


BENIGN_CLOSE_MESSAGES = frozenset({"failed TIFFWriteCustomDirectory() of the Exif data"})
"""Messages OpenImageIO leaves when closing every file of a format, complete ones included."""


def _real_trouble(message: str, path: str | os.PathLike[str]) -> bool:
    """Whether a message left by ``close`` means the file is incomplete.

    OpenImageIO's TIFF writer reports a failed Exif directory on every file
    it closes; that alone is no failure, unless the device is full.
    """
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    if not lines:
        return False
    if any(line not in BENIGN_CLOSE_MESSAGES for line in lines):
        return True
    return disk_full(os.path.dirname(os.path.abspath(path)))


def write_raw(
    path: str | os.PathLike[str],
    file_format: str,
    spec: oiio.ImageSpec,
    pixels: NDArray[np.generic],
    target: str | os.PathLike[str],
    levels: Sequence[NDArray[np.generic]] = (),
) -> None:
    """Write `pixels` to `path` in `file_format`, whatever its extension.

    OpenImageIO's plug-ins do not all report a failed write the same way:
    some return False, others (PNG) return True and only leave a message
    (``has_error``). Both count as failures here, so a truncated file is
    never taken for a complete one.

    Parameters
    ----------
    path : str or PathLike
        The file to create (a temporary name next to `target`).
    file_format : str
        OpenImageIO's format name; passed explicitly so the temporary
        name's extension does not matter.
    spec : oiio.ImageSpec
        Size, channels, pixel type and attributes of the file.
    pixels : (H, W, C) ndarray
        Values in the type of ``spec.format`` (codes) or float32.
    target : str or PathLike
        The file the user asked for, named in error messages.
    levels : sequence of (h, w, C) ndarray
        Mip levels after level 0 (``spec`` must ask for a mip-mapped file),
        each appended with OpenImageIO's ``AppendMIPLevel``.

    Raises
    ------
    ImageIOError
        OpenImageIO could not create, open, write or finish the file; when
        the device is full, the message says "disk full" and the error's
        ``errno`` is ``ENOSPC``.
    """
    if file_format == "jpeg":
        _check_room_for_jpeg(path, pixels, target)
    image_output = oiio.ImageOutput.create(file_format)
    if image_output is None:
        raise _write_error(target, f"OpenImageIO has no {file_format!r} writer", oiio.geterror())
    try:
        if not image_output.open(os.fspath(path), spec):
            raise _failed_write(path, target, "cannot create the file", image_output.geterror())
        if not image_output.write_image(pixels) or image_output.has_error:
            raise _failed_write(path, target, "cannot write the pixels", image_output.geterror())
        for level in levels:
            level_spec = oiio.ImageSpec(spec)
            level_spec.width, level_spec.height = int(level.shape[1]), int(level.shape[0])
            level_spec.full_width, level_spec.full_height = level_spec.width, level_spec.height
            if (not image_output.open(os.fspath(path), level_spec, "AppendMIPLevel")
                    or not image_output.write_image(level) or image_output.has_error):
                raise _failed_write(path, target, "cannot write a mip level",
                                    image_output.geterror())
        closed = image_output.close()
        message = image_output.geterror() if image_output.has_error else ""
        if not closed or _real_trouble(message, path):
            raise _failed_write(path, target, "cannot finish the file", message)
    finally:
        image_output.close()
        # A traceback keeps this frame alive; drop the output object now so
        # the file is released before the caller removes or renames it.
        del image_output

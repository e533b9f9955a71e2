"""The file formats envmap reads and writes, chosen by file extension.

Each :class:`FileFormat` records what one format can hold: its pixel data
types, how many channels, and which compression names it accepts. The tables
here are the single source for validation and for the lists quoted in error
messages.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from envmap.errors import ImageIOError

__all__ = ["FileFormat", "FILE_FORMATS", "SUPPORTED_EXTENSIONS", "DISPLAY_EXTENSIONS", "CUBE_EXTENSIONS",
           "format_for_path"]


@dataclass(frozen=True)
class FileFormat:
    """What one image file format can store.

    Attributes
    ----------
    name : str
        OpenImageIO's name for the format ("openexr", "png", ...); it is
        also the ``file_format`` reported by ``read_image``.
    label : str
        The name people use for it in messages ("OpenEXR", "PNG", ...).
    dtypes : tuple of str
        Pixel data types it can be written with, default first.
    channel_counts : tuple of int or None
        Channel counts it can store; None means any number.
    compressions : tuple of str
        Compression names accepted on write, default first; empty when the
        format offers no choice.
    cube : bool
        A cube-map container (DDS, KTX2): one file holding six faces in the
        GL table's order and orientation, with optional mip levels; read and
        written by envmap itself, not OpenImageIO.
    """

    name: str
    label: str
    dtypes: tuple[str, ...]
    channel_counts: tuple[int, ...] | None
    compressions: tuple[str, ...] = ()
    cube: bool = False

    @property
    def stores_alpha(self) -> bool:
        """Whether the format can hold an alpha channel beside colour."""
        return self.channel_counts is None or 4 in self.channel_counts

    def stores_display(self, dtype: str | None = None) -> bool:
        """Whether a write with ``dtype`` (default: the format's) stores display values.

        Integer sample types hold sRGB-encoded display values in [0, 1]; float
        ones hold linear values of any range.
        """
        return (dtype or self.default_dtype).startswith("uint")

    @property
    def default_dtype(self) -> str:
        """The data type used when the caller does not choose one."""
        return self.dtypes[0]

    @property
    def default_compression(self) -> str | None:
        """The compression used when the caller does not choose one."""
        return self.compressions[0] if self.compressions else None


_OPENEXR = FileFormat(
    name="openexr",
    label="OpenEXR",
    dtypes=("half", "float"),
    channel_counts=None,
    compressions=(
        "zip", "none", "rle", "zips", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab",
    ),
)
_HDR = FileFormat(name="hdr", label="Radiance HDR", dtypes=("float",), channel_counts=(3,))
_PNG = FileFormat(name="png", label="PNG", dtypes=("uint8", "uint16"), channel_counts=(1, 2, 3, 4))
_JPEG = FileFormat(name="jpeg", label="JPEG", dtypes=("uint8",), channel_counts=(1, 3))
_TIFF = FileFormat(
    name="tiff",
    label="TIFF",
    dtypes=("uint16", "uint8", "float"),
    channel_counts=None,
    compressions=("zip", "none", "lzw", "packbits"),
)

_DDS = FileFormat(name="dds", label="DDS", dtypes=("half", "float"), channel_counts=(1, 2, 3, 4),
                  cube=True)
_KTX2 = FileFormat(name="ktx2", label="KTX2", dtypes=("half", "float", "rg11b10", "rgb9e5"),
                   channel_counts=(1, 2, 3, 4), cube=True)

FILE_FORMATS: dict[str, FileFormat] = {
    ".exr": _OPENEXR,
    ".hdr": _HDR,
    ".png": _PNG,
    ".jpg": _JPEG,
    ".jpeg": _JPEG,
    ".tif": _TIFF,
    ".tiff": _TIFF,
    ".dds": _DDS,
    ".ktx2": _KTX2,
}
"""File extension (lower case, with the dot) -> the format it selects."""

SUPPORTED_EXTENSIONS: tuple[str, ...] = tuple(sorted(FILE_FORMATS))
"""Every extension ``read_image`` and ``write_image`` accept."""

CUBE_EXTENSIONS: tuple[str, ...] = tuple(
    extension for extension, file_format in FILE_FORMATS.items() if file_format.cube)
"""Extensions of the cube-map containers (one file, six faces, mip levels)."""

DISPLAY_EXTENSIONS: tuple[str, ...] = tuple(
    extension for extension, file_format in FILE_FORMATS.items() if file_format.stores_display())
"""Extensions whose default sample type stores display (sRGB, [0, 1]) values."""


def format_for_path(path: str | os.PathLike[str], action: str) -> FileFormat:
    """Return the format selected by the extension of `path`.

    Parameters
    ----------
    path : str or PathLike
        The image file.
    action : str
        "read" or "write", for the error message.

    Raises
    ------
    ImageIOError
        The extension is not one of :data:`SUPPORTED_EXTENSIONS`.
    """
    suffix = Path(path).suffix
    try:
        return FILE_FORMATS[suffix.lower()]
    except KeyError:
        found = f"extension {suffix!r}" if suffix else "no extension"
        raise ImageIOError(
            f"{os.fspath(path)}: cannot {action} image: unsupported file type "
            f"({found}); expected one of {', '.join(SUPPORTED_EXTENSIONS)}"
        ) from None

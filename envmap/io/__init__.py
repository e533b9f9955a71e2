"""Image file input and output for envmap, through OpenImageIO.

Pixels in memory are linear float32, shaped (H, W, C), with colour
associated (premultiplied) with alpha. 8- and 16-bit integer files are
sRGB-encoded and converted on the way in and out; float files (OpenEXR,
Radiance HDR, float TIFF) are linear. Writes are atomic.

- :func:`read_image` -- read a file into an :class:`ImageData`.
- :func:`write_image` -- write one file.
- :func:`write_images` -- write several files, all or none (cube faces).
- :func:`srgb_to_linear`, :func:`linear_to_srgb` -- the IEC 61966-2-1 curve.
- :data:`SUPPORTED_EXTENSIONS` -- the extensions both directions accept.
- :data:`FILE_FORMATS`, :func:`format_for_path` -- the format registry: what
  each format stores (channels, dtypes, display or linear values).
- :func:`check_targets`, :func:`staged_files` -- checks of output paths before
  the work, and atomic writes (temporary names renamed when complete).

Whole maps: :mod:`envmap.io.read_map` (``envmap.read``) and
:mod:`envmap.io.write_map` (``envmap.write``).

OpenEXR's standard ``envmap`` header attribute is read into
``ImageData.envmap_attribute`` and written with ``envmap_attribute=``.
"""

from __future__ import annotations

from envmap.io._atomic import check_targets, staged_files
from envmap.io._colour import linear_to_srgb, srgb_to_linear
from envmap.io._formats import (
    CUBE_EXTENSIONS,
    DISPLAY_EXTENSIONS,
    FILE_FORMATS,
    SUPPORTED_EXTENSIONS,
    FileFormat,
    format_for_path,
)
from envmap.io._read import ImageData, read_image
from envmap.io._write import write_image, write_images

__all__ = [
    "ImageData",
    "read_image",
    "write_image",
    "write_images",
    "srgb_to_linear",
    "linear_to_srgb",
    "SUPPORTED_EXTENSIONS",
    "FILE_FORMATS",
    "DISPLAY_EXTENSIONS",
    "CUBE_EXTENSIONS",
    "FileFormat",
    "format_for_path",
    "check_targets",
    "staged_files",
]

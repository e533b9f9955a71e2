"""Which file attributes travel with an image, and how they go to and from OpenImageIO.

Descriptive attributes (``ImageDescription``, ``Artist``, ``Copyright``,
``DateTime``, camera ``Exif:*`` values, a studio's own keys) are carried
over. Attributes that describe how one file is encoded are not: the writer
sets those itself, and copying them would describe the wrong file. They are
OpenImageIO's directives (``oiio:*``), format-specific technical keys
(``openexr:*``, ``tiff:*``, ``png:*``, ``jpeg:*``), compression, layout,
resolution, orientation, colour-space and ICC data (pixels are linearised),
and the environment-map marker, which has its own field.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import TypeGuard

import OpenImageIO as oiio

from envmap.errors import ImageIOError
from envmap.io._exr_attributes import SINGLE_LEVEL_HINT, TEXTUREFORMAT

__all__ = ["MetadataValue", "carried_metadata", "add_metadata"]

MetadataValue = str | int | float | tuple
"""A value a metadata entry can hold: a string, a number or a tuple of them."""

TECHNICAL_PREFIXES = ("oiio:", "openexr:", "tiff:", "png:", "jpeg:", "hdr:", "iccprofile")
"""Lower-case name prefixes of attributes that describe one file's encoding."""

TECHNICAL_NAMES = frozenset(
    name.lower()
    for name in (
        "compression",
        "planarconfig",
        "Orientation",
        "PixelAspectRatio",
        "XResolution",
        "YResolution",
        "ResolutionUnit",
        "screenWindowCenter",
        "screenWindowWidth",
        "Exif:PixelXDimension",
        "Exif:PixelYDimension",
        "Exif:ColorSpace",
        "envmap",
        "wrapmodes",
        "fovcot",
        TEXTUREFORMAT,
        SINGLE_LEVEL_HINT[0],
    )
)
"""Lower-case names of attributes that describe one file's encoding."""


def is_technical(name: str) -> bool:
    """Return whether attribute `name` describes one file's encoding."""
    lowered = name.lower()
    return lowered in TECHNICAL_NAMES or lowered.startswith(TECHNICAL_PREFIXES)


def _is_carried_value(value: object) -> TypeGuard[MetadataValue]:
    """Return whether `value` is a string, a number or a non-empty tuple of one kind."""
    if isinstance(value, (str, int, float)):
        return True
    if isinstance(value, tuple) and value:
        return all(isinstance(item, str) for item in value) or all(
            isinstance(item, (int, float)) for item in value
        )
    return False


def carried_metadata(attributes: Iterable[oiio.ParamValue]) -> dict[str, MetadataValue]:
    """Return the attributes of a file that make sense to carry over.

    Parameters
    ----------
    attributes : iterable of oiio.ParamValue
        ``ImageSpec.extra_attribs`` of an opened file.

    Returns
    -------
    dict of str to str, int, float or tuple
        Name -> value, in the file's order, technical attributes left out.
    """
    return {
        attribute.name: attribute.value
        for attribute in attributes
        if not is_technical(attribute.name) and _is_carried_value(attribute.value)
    }


def _tuple_type(name: str, value: tuple, path: str | os.PathLike[str]) -> oiio.TypeDesc:
    """Return the OpenImageIO array type that stores tuple `value`."""
    if all(isinstance(item, str) for item in value):
        base = "string"
    elif all(isinstance(item, int) for item in value):
        base = "int"
    elif all(isinstance(item, (int, float)) for item in value):
        base = "float"
    else:
        raise ImageIOError(
            f"{os.fspath(path)}: metadata {name!r} must be a tuple of strings or of numbers; "
            f"got {value!r}"
        )
    return oiio.TypeDesc(f"{base}[{len(value)}]")


def add_metadata(
    spec: oiio.ImageSpec, metadata: Mapping[str, MetadataValue], path: str | os.PathLike[str]
) -> None:
    """Store `metadata` in `spec`, leaving technical attributes out.

    Parameters
    ----------
    spec : oiio.ImageSpec
        The spec of the file about to be written; modified in place.
    metadata : mapping of str to str, int, float or tuple
        Attributes to store. A format keeps what it can: OpenEXR keeps
        everything, PNG keeps strings, TIFF and JPEG keep their standard
        tags, Radiance HDR keeps nothing.
    path : str or PathLike
        The target file, for error messages.

    Raises
    ------
    ImageIOError
        A value is not a string, a number or a tuple of them.
    """
    for name, value in metadata.items():
        if is_technical(name):
            continue
        if isinstance(value, tuple) and value:
            spec.attribute(name, _tuple_type(name, value, path), value)
        elif isinstance(value, (str, int, float)):
            spec.attribute(name, value)
        else:
            raise ImageIOError(
                f"{os.fspath(path)}: metadata {name!r} must be a string, a number or a "
                f"tuple of them; got {type(value).__name__}"
            )

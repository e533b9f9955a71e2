"""The standard OpenEXR ``envmap`` header attribute, through OpenImageIO.

OpenEXR marks an environment map with a header attribute named ``envmap``
of type ``Envmap`` (``ENVMAP_LATLONG = 0``, ``ENVMAP_CUBE = 1``;
``ImfEnvmapAttribute.h``). OpenImageIO reaches it in both directions, under
its own name:

- On read, an ``envmap`` attribute becomes the ImageSpec attribute
  ``textureformat`` = ``"LatLong Environment"`` or ``"CubeFace
  Environment"`` (with ``oiio:sampleborder = 1``, and for lat-long
  ``oiio:updirection = "y"``); ``envmap`` itself is not listed.
- On write, ``textureformat`` with one of those values inserts the
  ``envmap`` attribute. The same value also makes OpenImageIO expect a MIP
  chain: ``ImageOutput.close()`` then leaves the file open, and unwritten,
  until the output object is destroyed. Setting ``openexr:levelmode = 0``
  (``ONE_LEVEL``) keeps it a plain single-level file that ``close()``
  finishes. OpenImageIO also stores both hints in the header as custom
  attributes (``textureformat``, ``openexr:levelmode``); ``read_image``
  leaves them out of the metadata.

OpenImageIO thus reaches the attribute both ways, and envmap uses the
OpenEXR library only in its tests, to check what OpenEXR itself reads.
"""

from __future__ import annotations

from typing import Literal

import OpenImageIO as oiio

__all__ = ["EnvmapKind", "ENVMAP_KINDS", "envmap_kind_of", "mark_envmap", "mark_mipmapped",
           "exr_level_shapes", "MIP_TILE"]

EnvmapKind = Literal["latlong", "cube"]
"""The values of OpenEXR's ``envmap`` attribute, by envmap's names."""

ENVMAP_KINDS: dict[str, str] = {
    "latlong": "LatLong Environment",
    "cube": "CubeFace Environment",
}
"""envmap's name of each ``envmap`` value -> OpenImageIO's ``textureformat``."""

TEXTUREFORMAT = "textureformat"
"""The ImageSpec attribute through which OpenImageIO carries ``envmap``."""

SINGLE_LEVEL_HINT = ("openexr:levelmode", 0)
"""OpenImageIO hint that keeps an environment-map EXR a single-level file."""

MIPMAP_LEVELS = 1
"""OpenEXR's ``LevelMode`` MIPMAP_LEVELS (ImfTileDescription.h)."""

ROUND_DOWN = 0
"""OpenEXR's ``LevelRoundingMode`` ROUND_DOWN: level k is max(1, floor(size / 2^k))."""

MIP_TILE = 64
"""Tile edge of tiled, mip-mapped OpenEXR files."""

PLAIN_TEXTURE = "Plain Texture"
"""OpenImageIO's ``textureformat`` of a mip-mapped image that is not an environment map."""


def envmap_kind_of(spec: oiio.ImageSpec) -> EnvmapKind | None:
    """Return the environment-map kind a file declares, if any.

    Parameters
    ----------
    spec : oiio.ImageSpec
        The spec of an opened file.

    Returns
    -------
    {"latlong", "cube"} or None
        "latlong" or "cube" for an OpenEXR file with the ``envmap``
        attribute (and for a texture that OpenImageIO's ``maketx`` marked
        the same way); None otherwise.
    """
    textureformat = spec.get_string_attribute(TEXTUREFORMAT, "")
    for kind, value in ENVMAP_KINDS.items():
        if textureformat.lower() == value.lower():
            return kind  # type: ignore[return-value]
    return None


def mark_envmap(spec: oiio.ImageSpec, kind: EnvmapKind) -> None:
    """Make an OpenEXR write carry the ``envmap`` attribute.

    Parameters
    ----------
    spec : oiio.ImageSpec
        The spec of the file about to be written; modified in place.
    kind : {"latlong", "cube"}
        The value to store.
    """
    spec.attribute(TEXTUREFORMAT, ENVMAP_KINDS[kind])
    spec.attribute(*SINGLE_LEVEL_HINT)


def mark_mipmapped(spec: oiio.ImageSpec, kind: EnvmapKind | None) -> None:
    """Make an OpenEXR write tiled, with OpenEXR's full chain of mip levels (rounded down).

    Parameters
    ----------
    spec : oiio.ImageSpec
        The spec of level 0; modified in place.
    kind : {"latlong", "cube"} or None
        The ``envmap`` attribute to store with it, if any.
    """
    spec.tile_width = spec.tile_height = MIP_TILE
    spec.attribute(TEXTUREFORMAT, ENVMAP_KINDS[kind] if kind is not None else PLAIN_TEXTURE)
    spec.attribute("openexr:levelmode", MIPMAP_LEVELS)
    spec.attribute("openexr:roundingmode", ROUND_DOWN)


def exr_level_shapes(height: int, width: int) -> list[tuple[int, int]]:
    """(height, width) of every level of OpenEXR's MIPMAP_LEVELS, ROUND_DOWN chain.

    Level k is max(1, floor(edge / 2^k)) on each axis, down to 1 x 1
    (ImfTiledMisc.cpp ``calculateNumXLevels``: floor(log2(max edge)) + 1 levels).
    """
    count = max(height, width).bit_length()
    return [(max(1, height >> k), max(1, width >> k)) for k in range(count)]

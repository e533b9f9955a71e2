"""Textures for look-development previews: mip pyramids, texture matrices, wrapping, filtering.

Conventions
-----------
Texture coordinates ``(u, v)``: ``u`` runs to the right and ``v`` *up*, as in
OpenGL and OBJ files: ``(0, 0)`` is the bottom-left corner of the image and
``(1, 1)`` its top-right corner (trimesh already flips glTF's ``v`` when it
loads a file).  Texel (row ``i``, column ``j``) of an ``H x W`` image has its
centre at ``u = (j + 0.5) / W``, ``v = 1 - (i + 0.5) / H``; every mip level
follows the same rule with its own size.

Pixels are linear float32 ``(H, W, C)``.  Colour textures stored in sRGB are
decoded with the exact IEC 61966-2-1 curve when they are made; alpha (the last
channel of a 2- or 4-channel texture) never passes through the curve.

Mip levels
----------
Level 0 is the image; each next level halves both sizes, rounding down and
never below 1 (``max(1, n // 2)``), down to 1 x 1.  Each texel of the next
level is the box average of the region of the level before it that it covers:
a plain 2 x 2 average for even sizes; for an odd size ``n`` reduced to
``m = n // 2``, output texel ``j`` covers ``[j n / m, (j + 1) n / m)`` input
texels, so the boundary texels count with the fraction of them that lies
inside.  Every input texel's weights add up to the same total, so each level
keeps the mean of the image.

Texture matrix
--------------
A 4 x 4 matrix acting on column vectors ``(u, v, 0, 1)``; after it, ``u`` and
``v`` are divided by the fourth coordinate ``w`` and only they are kept
(:func:`parse_texture_matrix`, :func:`transform_uv`).

Filtering
---------
:func:`sample` is trilinear: the footprint of a sample, in level-0 texels,
is ``rho = max(|duv_dx * (W, H)|, |duv_dy * (W, H)|)`` (Euclidean lengths of
the change of ``uv`` to the neighbouring sample in x and in y), its level
``lod = log2(rho)`` clamped to ``[0, last level]``, and the result is the
linear blend of bilinear samples in the two nearest levels.  The wrap mode
(:data:`WRAPS`) says which texels the taps outside ``[0, 1]`` read:
``repeat`` tiles the image, ``clamp`` reads the edge texels, ``mirror`` tiles
it mirrored every other time.  A sample within :data:`SNAP` of a texel centre
(a quarter of a millionth of a texel) reads that texel alone, so texel centres
return their texels exactly.

Alpha
-----
Files come with colour associated (premultiplied) with alpha, as
:mod:`envmap.io` reads them, which is what filtering a cut-out needs;
:meth:`Texture.from_array` takes the values as they are given.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from numpy.typing import ArrayLike, NDArray

from envmap.errors import ArgumentError
from envmap.io import read_image, srgb_to_linear
from envmap.limits import check_memory

__all__ = [
    "WrapMode",
    "WRAP_MODES",
    "WRAPS",
    "TEXTURE_SLOTS",
    "Texture",
    "load_texture",
    "parse_texture_matrix",
    "transform_uv",
    "sample",
]

TEXTURE_SLOTS: tuple[str, ...] = ("base", "roughness", "normal")
"""What a texture can give a material: base colour, roughness, a normal map."""

Float64s = NDArray[np.float64]
Scalar = float | Float64s
"""A level's size, one number for all samples or one per sample."""

Float32s = NDArray[np.float32]

TapRule = Callable[[Float64s, Scalar], tuple[Float64s, Float32s]]
"""``(t, n) -> (first, weight)``: the texels a bilinear sample reads along one axis.

``t`` is the coordinate in image sizes from the image's first edge (``u``, or
``1 - v`` for rows) and ``n`` the level's size along that axis.  The sample is
``(1 - weight) I[first] + weight I[first + 1]``; ``first`` is an exact integer
held as float64, in ``[0, n]``: the texel after the last is read from the
stored copy of the first (see :class:`Texture`), so ``first + 1`` needs no
wrapping, and where a rule clamps it gives that texel no weight.  Rules work
element by element on any shapes that broadcast (both axes at once: ``t`` of
(2, n), ``n`` of (2, 1) or (2, n)) and leave ``t`` as it is.
"""

SNAP = 2.0**-22
"""Texels: a sample this close to a texel centre reads that texel alone, so texel centres
return the texels exactly (float32 weights could not resolve closer anyway)."""


def _snapped(fraction: Float64s) -> Float32s:
    """Weights of the next texel from ``fraction`` = distance past the first + SNAP, in [0, 1].

    Within SNAP of either texel the weight is exactly 0 (or rounds to 1);
    in between it is ``(distance - SNAP) / (1 - 2 SNAP)``.
    """
    weight = fraction.astype(np.float32)
    weight -= np.float32(2.0 * SNAP)
    np.maximum(weight, np.float32(0.0), out=weight)
    weight *= np.float32(1.0 / (1.0 - 2.0 * SNAP))
    return weight


def _repeat_taps(t: Float64s, n: Scalar) -> tuple[Float64s, Float32s]:
    """Taps of the image tiled without end: indices taken modulo `n`."""
    shifted = t - (0.5 - SNAP) / n
    whole = np.floor(shifted)
    shifted -= whole  # the fraction, in [0, 1]
    shifted *= n  # in [0, n]
    first = np.floor(shifted, out=whole)
    shifted -= first
    return first, _snapped(shifted)


def _clamp_to_edges(x: Float64s, n: Scalar) -> tuple[Float64s, Float32s]:
    """Taps at ``x`` texels past the first centre, plus SNAP, clamped to the edge texels."""
    np.maximum(x, SNAP, out=x)
    np.minimum(x, n - 1.0 + SNAP, out=x)
    first = np.floor(x)
    x -= first
    return first, _snapped(x)


def _clamp_taps(t: Float64s, n: Scalar) -> tuple[Float64s, Float32s]:
    """Taps of the image continued by its edge texels."""
    x = t * n
    x -= 0.5 - SNAP
    return _clamp_to_edges(x, n)


def _mirror_taps(t: Float64s, n: Scalar) -> tuple[Float64s, Float32s]:
    """Taps of the image tiled mirrored every other time (period ``2 n``).

    Reflecting the position into ``[0, n]`` (a triangle wave) and clamping the
    taps reads the same texels with the same weights as mirroring each tap's
    index, ``k mod 2n`` and ``2n - 1 - (k mod 2n)`` past ``n``.
    """
    folded = t * 0.5
    whole = np.floor(folded)
    folded -= whole  # in [0, 1]: two tiles
    folded *= 2.0 * n
    folded -= n
    np.abs(folded, out=folded)
    x = np.subtract(n - 0.5 + SNAP, folded, out=folded)  # the reflection, past the first centre
    return _clamp_to_edges(x, n)


@dataclass(frozen=True)
class WrapMode:
    """How texture coordinates outside ``[0, 1]`` read the image.

    Attributes
    ----------
    name : str
        As users type it.
    taps : callable
        ``(t, n) -> (first, weight)``: the texel a bilinear sample at ``t``
        (in image sizes) reads first along one axis of size ``n``, and the
        weight of the one after it (:data:`TapRule`).
    description : str
        One line for help texts.
    """

    name: str
    taps: TapRule
    description: str


WRAP_MODES: dict[str, WrapMode] = {
    mode.name: mode for mode in (
        WrapMode("repeat", _repeat_taps, "tile the texture (the fractional part of u and v)"),
        WrapMode("clamp", _clamp_taps, "continue the edge texels beyond the texture"),
        WrapMode("mirror", _mirror_taps, "tile the texture, mirrored every other tile"),
    )
}
"""Every wrap mode, by name; the first is the default."""

WRAPS: tuple[str, ...] = tuple(WRAP_MODES)
"""The wrap modes' names: ``("repeat", "clamp", "mirror")``."""


def _wrap_mode(wrap: str) -> WrapMode:
    """Return the wrap mode called `wrap`, or raise ArgumentError naming the choices."""
    mode = WRAP_MODES.get(wrap)
    if mode is None:
        raise ArgumentError(f"wrap: expected one of {', '.join(WRAPS)}, found {wrap!r}")
    return mode


# --- the texture and its pyramid -----------------------------------------------------


INTEGER_SCALES = {np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535}
"""Largest code of each integer pixel type a texture is made from; codes are scaled by it."""

FAST_CHANNELS = {3: 4}
"""Channel counts stored padded in the sampled buffer (RGB as RGBA): NumPy gathers 16-byte
texels several times faster than 12-byte ones."""


def _level_shapes(height: int, width: int) -> tuple[tuple[int, int], ...]:
    """The (height, width) of every mip level of an image, level 0 first, down to 1 x 1.

    Parameters
    ----------
    height, width : int
        Level 0's size, at least 1.

    Returns
    -------
    tuple of (int, int)
        ``1 + floor(log2(max(height, width)))`` sizes; each is
        ``(max(1, h // 2), max(1, w // 2))`` of the one before.
    """
    shapes = [(height, width)]
    while shapes[-1] != (1, 1):
        h, w = shapes[-1]
        shapes.append((max(1, h // 2), max(1, w // 2)))
    return tuple(shapes)


def _alpha_channel(channels: int) -> int | None:
    """The alpha channel of a texture: the last of grey + alpha or RGBA, else none."""
    return channels - 1 if channels in (2, 4) else None


def _reduce_axis(level: NDArray[np.float32], axis: int) -> NDArray[np.float32]:
    """Box-reduce `level` along `axis` to ``max(1, n // 2)`` texels, keeping its mean.

    Odd sizes: output texel ``j`` covers ``[j n / m, (j + 1) n / m)`` of the
    input, at most three texels, weighted by the length of them inside.
    """
    n = level.shape[axis]
    if n == 1:
        return level
    m = n // 2
    if n % 2 == 0:
        pairs = level.reshape(level.shape[:axis] + (m, 2) + level.shape[axis + 1:])
        total = pairs.sum(axis=axis + 1, dtype=np.float32)
        total *= np.float32(0.5)
        return total
    starts = np.arange(m, dtype=np.float64) * n / m
    ends = np.arange(1, m + 1, dtype=np.float64) * n / m
    first = np.floor(starts).astype(np.intp)
    shape = [1] * level.ndim
    shape[axis] = m
    reduced = np.zeros(level.shape[:axis] + (m,) + level.shape[axis + 1:], dtype=np.float32)
    for offset in range(3):  # a box of n / m < 3 texels touches at most three
        index = first + offset
        inside = np.minimum(index + 1, ends) - np.maximum(index, starts)
        weight = (np.maximum(inside, 0.0) * m / n).astype(np.float32).reshape(shape)
        reduced += np.take(level, np.minimum(index, n - 1), axis=axis) * weight
    return reduced


def _packed_layout(shapes: Sequence[tuple[int, int]]) -> tuple[int, ...]:
    """The first texel of every level's block in the packed buffer, and the total, last.

    A level of h x w texels takes a block of (h + 1) x (w + 1): its texels,
    then a copy of its first column on the right and of its first row below.
    """
    offsets = [0]
    for h, w in shapes:
        offsets.append(offsets[-1] + (h + 1) * (w + 1))
    return tuple(offsets)


@dataclass(frozen=True, eq=False)
class Texture:
    """An image ready to be sampled: its mip pyramid, linear float32.

    Attributes
    ----------
    levels : tuple of (h, w, C) float32 ndarray
        The mip pyramid, read-only; level 0 is the image, each next level
        its box reduction (``max(1, n // 2)`` in each direction), down to
        1 x 1 (see the module's notes for odd sizes).
    source : str or None
        The file it was read from, if any.
    colour : bool
        Whether its colour channels were linearised from sRGB.

    Notes
    -----
    :func:`sample` reads one buffer that holds every level, each followed by
    a copy of its first column and first row (so the texel after the last
    needs no wrapping), RGB stored as RGBA (NumPy gathers 16-byte texels
    several times faster than 12-byte ones). Levels given to the
    constructor are checked and copied into it; :meth:`from_array` and
    :func:`load_texture` build the pyramid in it directly.
    """

    levels: tuple[NDArray[np.float32], ...]
    source: str | None = None
    colour: bool = False
    _texels: NDArray[np.float32] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        levels = tuple(np.asarray(level) for level in self.levels)
        if not levels:
            raise ArgumentError("texture: expected at least one mip level, found none")
        first = levels[0]
        if first.ndim != 3 or min(first.shape) < 1 or first.dtype != np.float32:
            raise ArgumentError(f"texture: expected level 0 as an (H, W, C) float32 array, "
                                f"found shape {first.shape} of {first.dtype}")
        height, width, channels = first.shape
        shapes = _level_shapes(height, width)
        found = [level.shape for level in levels]
        expected = [(h, w, channels) for h, w in shapes]
        if found != expected or any(level.dtype != np.float32 for level in levels):
            raise ArgumentError(f"texture: expected float32 mip levels of shapes {expected}, "
                                f"found {found}")
        texels, views = _pack(levels)
        object.__setattr__(self, "levels", views)
        object.__setattr__(self, "_texels", texels)

    @classmethod
    def _of_buffer(cls, texels: Float32s, views: tuple[Float32s, ...], source: str | None,
                   colour: bool) -> Texture:
        """A texture of a buffer :func:`_allocate` made and :func:`_build` filled (no copy)."""
        texture = object.__new__(cls)
        for name, value in (("levels", views), ("source", source), ("colour", colour),
                            ("_texels", texels)):
            object.__setattr__(texture, name, value)
        return texture

    @property
    def height(self) -> int:
        """Level 0's height in texels."""
        return int(self.levels[0].shape[0])

    @property
    def width(self) -> int:
        """Level 0's width in texels."""
        return int(self.levels[0].shape[1])

    @property
    def channels(self) -> int:
        """Channels per texel."""
        return int(self.levels[0].shape[2])

    @classmethod
    def from_array(cls, array: ArrayLike, *, srgb: bool = False,
                   source: str | None = None) -> Texture:
        """Make a texture (its whole pyramid) from an image.

        Parameters
        ----------
        array : (H, W) or (H, W, C) array_like
            uint8 or uint16 codes (scaled to [0, 1] by 255 or 65535) or float
            values. A 2-D array is one channel. Values are taken as they are
            otherwise: alpha is not associated here (files read by
            :func:`load_texture` come with associated alpha).
        srgb : bool, optional
            Decode the colour channels with the exact sRGB curve
            (``c / 12.92`` up to 0.04045, ``((c + 0.055) / 1.055) ** 2.4``
            above). Alpha, the last channel of 2- and 4-channel images, is
            only scaled.
        source : str or None, optional
            Where the image came from, for messages.

        Returns
        -------
        Texture
            ``colour`` is `srgb`.

        Raises
        ------
        ArgumentError
            The array is not 2-D or 3-D, is empty, or is neither uint8,
            uint16 nor float.
        ResourceError
            The pyramid would not fit in memory.
        """
        pixels = np.asarray(array)
        if pixels.ndim == 2:
            pixels = pixels[:, :, np.newaxis]
        where = f"{source}: " if source else ""
        if pixels.ndim != 3 or 0 in pixels.shape:
            raise ArgumentError(f"{where}texture: expected an (H, W) or (H, W, C) image, "
                                f"found shape {np.shape(array)}")
        scale = INTEGER_SCALES.get(pixels.dtype)
        if scale is None and not np.issubdtype(pixels.dtype, np.floating):
            raise ArgumentError(f"{where}texture: expected uint8, uint16 or float pixels, "
                                f"found {pixels.dtype}")
        alpha = _alpha_channel(pixels.shape[2])
        colour = slice(0, alpha)  # every channel but alpha
        if scale is not None:
            codes = np.arange(scale + 1, dtype=np.float64) / scale
            table = np.stack([codes.astype(np.float32),
                              srgb_to_linear(codes) if srgb else codes.astype(np.float32)])
            curve = np.zeros(pixels.shape[2], dtype=np.intp)
            curve[colour] = 1
            linear = table[curve, pixels]  # per channel: its row of the table
        else:
            linear = pixels.astype(np.float32)  # a copy: the texture owns its texels
            if srgb:
                linear[:, :, colour] = srgb_to_linear(linear[:, :, colour])
        return _build(linear, source=source, colour=srgb)


def _allocate(shapes: Sequence[tuple[int, int]], channels: int
              ) -> tuple[Float32s, tuple[Float32s, ...]]:
    """A zeroed packed buffer for levels of `shapes`, and the (h, w, channels) views of them.

    Raises ResourceError, before allocating, when it would not fit in memory.
    """
    offsets = _packed_layout(shapes)
    stored = FAST_CHANNELS.get(channels, channels)
    height, width = shapes[0]
    check_memory(2 * offsets[-1] * stored * 4,  # the buffer and the level being reduced
                 f"the mip pyramid of a {width}x{height} texture with {channels} channels")
    texels = np.zeros((offsets[-1], stored), dtype=np.float32)
    views = tuple(_block(texels, start, h, w)[:h, :w, :channels]
                  for start, (h, w) in zip(offsets, shapes))
    return texels, views


def _block(texels: Float32s, start: int, h: int, w: int) -> Float32s:
    """The (h + 1, w + 1, stored channels) block of one level."""
    return texels[start:start + (h + 1) * (w + 1)].reshape(h + 1, w + 1, texels.shape[1])


def _pack(levels: Sequence[Float32s]) -> tuple[Float32s, tuple[Float32s, ...]]:
    """Copy `levels` into one packed buffer; return it and the views of it."""
    shapes = [level.shape[:2] for level in levels]
    texels, views = _allocate(shapes, levels[0].shape[2])
    for view, level in zip(views, levels):
        np.copyto(view, level)
        view.flags.writeable = False
    _fill_edges(texels, shapes)
    return texels, views


def _fill_edges(texels: Float32s, shapes: Sequence[tuple[int, int]]) -> None:
    """Fill every level's extra column and row with copies of its first column and row."""
    for start, (h, w) in zip(_packed_layout(shapes), shapes):
        block = _block(texels, start, h, w)
        block[:h, w] = block[:h, 0]
        block[h] = block[0]


def _build(image: Float32s, *, source: str | None, colour: bool) -> Texture:
    """Build the pyramid of a float32 (H, W, C) image straight into its packed buffer."""
    height, width, channels = image.shape
    shapes = _level_shapes(height, width)
    texels, views = _allocate(shapes, channels)
    np.copyto(views[0], image)
    for before, after in zip(views, views[1:]):
        np.copyto(after, _reduce_axis(_reduce_axis(before, 1), 0))
    _fill_edges(texels, shapes)
    for view in views:
        view.flags.writeable = False
    return Texture._of_buffer(texels, views, source, colour)


INTEGER_SOURCES = frozenset({"uint8", "uint16"})
"""File pixel types that envmap.io reads as codes and sRGB-decodes unless asked not to."""


@cache
def _colour_config() -> oiio.ColorConfig:
    """OpenImageIO's colour configuration, made once."""
    return oiio.ColorConfig()


def _declares_linear(path: Path) -> bool:
    """Whether the file's colour-space attribute names a linear (or non-colour data) space.

    Only called on a file already read successfully.
    """
    image_input = oiio.ImageInput.open(os.fspath(path))
    if image_input is None:  # pragma: no cover - the file was just read
        oiio.geterror()
        return False
    try:
        name = image_input.spec().get_string_attribute("oiio:ColorSpace")
    finally:
        image_input.close()
    if not name:
        return False
    config = _colour_config()
    resolved = config.resolve(name) or name
    return bool(config.isColorSpaceLinear(resolved) or config.isData(resolved))


def load_texture(path: str | os.PathLike[str], *, colour: bool = True) -> Texture:
    """Read an image file into a texture.

    Parameters
    ----------
    path : str or PathLike
        A PNG, JPEG, TIFF, OpenEXR or Radiance HDR file (what
        :func:`envmap.io.read_image` reads); the first subimage.
    colour : bool, optional
        True (base colour): 8- and 16-bit files are sRGB-decoded, unless
        their colour-space attribute says linear (or raw data). Float files
        (OpenEXR, HDR, float TIFF) are linear as stored. False (roughness,
        normal maps): nothing is decoded, codes are only scaled to [0, 1].

    Returns
    -------
    Texture
        ``source`` is `path`; ``colour`` says whether it was decoded. With
        an alpha channel, colour is associated with alpha, as envmap.io
        reads it.

    Raises
    ------
    ImageIOError
        The file is missing, unreadable or of an unknown format; one line
        naming the file.
    ResourceError
        The image or its pyramid would not fit in memory.
    """
    path = Path(path)
    if colour:
        image = read_image(path)  # decodes 8- and 16-bit files
        decoded = image.source_dtype in INTEGER_SOURCES
        if decoded and _declares_linear(path):
            image = read_image(path, linear=True)
            decoded = False
    else:
        image = read_image(path, linear=True)
        decoded = False
    return _build(image.pixels, source=os.fspath(path), colour=decoded)


# --- texture matrices ------------------------------------------------------------------


def _scale(sx: float, sy: float) -> Float64s:
    return np.diag([sx, sy, 1.0, 1.0])


def _offset(ox: float, oy: float) -> Float64s:
    matrix = np.eye(4)
    matrix[0, 3], matrix[1, 3] = ox, oy
    return matrix


def _rotate(degrees: float) -> Float64s:
    """Counter-clockwise by `degrees` about (0, 0), with v up."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    matrix = np.eye(4)
    matrix[:2, :2] = [[c, -s], [s, c]]
    return matrix


MATRIX_OPERATIONS: dict[str, tuple[str, Callable[..., Float64s]]] = {
    "scale": ("SX,SY", _scale),
    "offset": ("OX,OY", _offset),
    "rotate": ("DEG", _rotate),
}
"""The short forms of a texture matrix: name -> (its arguments, as help shows them; the matrix)."""

MATRIX_FORMS = ("16 numbers (row-major) or "
                + ", ".join(f"{name}={arguments}"
                            for name, (arguments, _) in MATRIX_OPERATIONS.items())
                + " joined by ';'")
"""What a texture matrix may be written as, for messages and help."""

_SEPARATORS = re.compile(r"[,\s]+")


def _numbers(text: str, what: str, source: str) -> list[float]:
    """The finite numbers in `text` (comma- or space-separated)."""
    parts = [part for part in _SEPARATORS.split(text.strip()) if part]
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(value) for value in values):
        raise ArgumentError(f"texture matrix: expected finite numbers in {what}, "
                            f"found {text.strip()!r} in {source!r}")
    return values


def _parse_text(text: str) -> Float64s:
    """One texture matrix from its text (16 numbers or short forms)."""
    if "=" not in text:
        values = _numbers(text, "the matrix", text) if text.strip() else []
        if len(values) != 16:
            raise ArgumentError(f"texture matrix: expected {MATRIX_FORMS}; "
                                f"found {len(values)} numbers in {text!r}")
        return np.array(values, dtype=np.float64).reshape(4, 4)
    matrix = np.eye(4)
    for step in text.split(";"):
        if not step.strip():
            continue
        name, equals, arguments = step.partition("=")
        name = name.strip().lower()
        if not equals or name not in MATRIX_OPERATIONS:
            raise ArgumentError(f"texture matrix: expected {MATRIX_FORMS}; "
                                f"found {step.strip()!r} in {text!r}")
        form, operation = MATRIX_OPERATIONS[name]
        values = _numbers(arguments, f"{name}={form}", text)
        if len(values) != form.count(",") + 1:
            raise ArgumentError(f"texture matrix: expected {name}={form}, "
                                f"found {step.strip()!r} in {text!r}")
        matrix = operation(*values) @ matrix  # applied after the steps before it
    return matrix


def parse_texture_matrix(text_or_sequence: str | Sequence[str] | ArrayLike) -> Float64s:
    """Read a texture matrix: 16 numbers, or scale, offset and rotate steps.

    Parameters
    ----------
    text_or_sequence : str, sequence of str, or array_like of 16 numbers
        Text: 16 numbers, row-major, separated by commas or spaces; or the
        short forms ``scale=SX,SY``, ``offset=OX,OY`` and ``rotate=DEG``
        (counter-clockwise, degrees, about (0, 0)) joined by ``;`` and
        applied in the order written (``scale=2,2;offset=0.5,0`` scales,
        then offsets). Several texts (a repeated option) are applied in
        order. Numbers: 16 of them (row-major) or a 4 x 4 array.

    Returns
    -------
    (4, 4) float64 ndarray
        The matrix acting on column vectors ``(u, v, 0, 1)``.

    Raises
    ------
    ArgumentError
        (a ValueError) the text or numbers are not one of these forms; the
        message is one line a command line can print.

    Examples
    --------
    >>> parse_texture_matrix("scale=2,2;offset=0.5,0")
    array([[2. , 0. , 0. , 0.5],
           [0. , 2. , 0. , 0. ],
           [0. , 0. , 1. , 0. ],
           [0. , 0. , 0. , 1. ]])
    """
    if isinstance(text_or_sequence, str):
        return _parse_text(text_or_sequence)
    items: list[object] = list(text_or_sequence) if isinstance(text_or_sequence, Sequence) else []
    texts = [item for item in items if isinstance(item, str)]
    if texts and len(texts) == len(items):
        matrix = np.eye(4)
        for text in texts:
            matrix = _parse_text(text) @ matrix
        return matrix
    try:
        values = np.asarray(text_or_sequence, dtype=np.float64)
    except (TypeError, ValueError):
        values = np.zeros(0)
    if values.shape not in ((16,), (4, 4)) or not np.isfinite(values).all():
        raise ArgumentError(f"texture matrix: expected {MATRIX_FORMS}, or a 4 x 4 array of "
                            f"finite numbers; found {text_or_sequence!r}")
    return values.reshape(4, 4).copy()


def _check_points(name: str, array: ArrayLike) -> Float64s:
    """`array` as an (N, 2) float64 array, or ArgumentError."""
    points = np.asarray(array, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ArgumentError(f"{name}: expected an (N, 2) array, found shape {points.shape}")
    return points


def transform_uv(matrix: ArrayLike, uv: ArrayLike) -> Float64s:
    """Apply a texture matrix to texture coordinates.

    Parameters
    ----------
    matrix : (4, 4) array_like
        Acting on column vectors ``(u, v, 0, 1)``.
    uv : (N, 2) array_like
        Texture coordinates.

    Returns
    -------
    (N, 2) float64 ndarray
        The first two coordinates of ``matrix @ (u, v, 0, 1)``, divided by
        the fourth when the matrix's last row is not ``(0, 0, 0, 1)``
        (a ``w`` of 0 gives infinities).
    """
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4):
        raise ArgumentError(f"texture matrix: expected a 4 x 4 matrix, found shape {m.shape}")
    points = _check_points("uv", uv)
    out = points @ m[:2, :2].T
    out += m[:2, 3]
    if not np.array_equal(m[3], (0.0, 0.0, 0.0, 1.0)):
        w = points @ m[3, :2] + m[3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            out /= w[:, np.newaxis]
    return out


# --- sampling --------------------------------------------------------------------------


CHUNK = 16384
"""Samples filtered at a time: small enough that the temporaries stay in cache."""

@dataclass(frozen=True)
class _Levels:
    """Per-level sizes, row strides and block offsets, for per-sample lookups."""

    sizes: Float64s  # (2, levels): widths, then heights
    strides: NDArray[np.intp]
    offsets: Float64s

    @classmethod
    def of(cls, texture: Texture) -> _Levels:
        shapes = [level.shape[:2] for level in texture.levels]
        return cls(sizes=np.array([[w for _, w in shapes], [h for h, _ in shapes]],
                                  dtype=np.float64),
                   strides=np.array([w + 1 for _, w in shapes], dtype=np.intp),
                   offsets=np.array(_packed_layout(shapes)[:-1], dtype=np.float64))

    def one(self, level: int) -> _Level:
        """Level `level`, for all samples."""
        return (self.sizes[:, level:level + 1], int(self.strides[level]),
                float(self.offsets[level]))

    def each(self, levels: NDArray[np.intp]) -> _Level:
        """Level ``levels[i]`` for sample i."""
        return (np.take(self.sizes, levels, axis=1), np.take(self.strides, levels),
                np.take(self.offsets, levels))  # take: fancy indexing is several times slower


_Level = tuple[Float64s, int | NDArray[np.intp], float | Float64s]
"""A level as :func:`_bilinear` reads it: (2, 1) or (2, n) (width, height), its row
stride and the offset of its block, for all samples or one per sample."""


def _spread(weight: Float32s, channels: int) -> Float32s:
    """(n,) weights as (n, channels), repeated: NumPy broadcasts a short last axis slowly."""
    if channels == 1:
        return weight[:, np.newaxis]
    return np.stack((weight,) * channels, axis=1)


def _bilinear(out: Float32s, texels: Float32s, rule: TapRule, st: Float64s,
              level: _Level) -> None:
    """Write the bilinear samples of one level at ``st = (u, 1 - v)``, (2, n), into `out`.

    `out` is (n, stored channels).
    """
    size, stride, offset = level
    first, weight = rule(st, size)  # both axes at once
    row = first[1]
    row *= stride
    if not (np.isscalar(offset) and offset == 0.0):
        row += offset
    row += first[0]
    top_left = row.astype(np.intp)
    bottom_left = top_left + stride
    # the taps' order in memory, rows then columns, keeps the gathers local
    a = np.take(texels, top_left, axis=0, mode="clip")  # mode: never outside, even for NaN
    top_left += 1
    b = np.take(texels, top_left, axis=0, mode="clip")
    c = np.take(texels, bottom_left, axis=0, mode="clip")
    bottom_left += 1
    d = np.take(texels, bottom_left, axis=0, mode="clip")
    channels = texels.shape[1]
    across = _spread(weight[0], channels)
    b -= a
    b *= across
    b += a  # the top row
    d -= c
    d *= across
    d += c  # the bottom row
    d -= b
    d *= _spread(weight[1], channels)
    np.add(b, d, out=out)


def _filter_chunk(out: Float32s, texels: Float32s, levels: _Levels, rule: TapRule,
                  uv: Float64s, duv_dx: Float64s, duv_dy: Float64s) -> None:
    """Write the trilinear samples of one chunk into `out` (n, stored channels)."""
    st = np.empty((2, len(uv)))
    st[0] = uv[:, 0]
    np.subtract(1.0, uv[:, 1], out=st[1])
    last = levels.sizes.shape[1] - 1
    if last == 0:
        _bilinear(out, texels, rule, st, levels.one(0))
        return
    texel_area = np.square(levels.sizes[:, 0])
    footprint = np.maximum(np.square(duv_dx) @ texel_area, np.square(duv_dy) @ texel_area)
    if not np.fmax.reduce(footprint) > 1.0:  # magnified everywhere (NaN: no footprint)
        _bilinear(out, texels, rule, st, levels.one(0))
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        lod = np.log2(footprint.astype(np.float32))
    lod *= np.float32(0.5)
    lod = np.fmin(np.fmax(lod, np.float32(0.0)), np.float32(last))  # NaN (no footprint) -> 0
    lower = np.floor(lod)
    blend = np.subtract(lod, lower, out=lod)
    low, high = int(lower.min()), int(lower.max())
    if low == high:  # one pair of levels for the whole chunk: one size for all
        _bilinear(out, texels, rule, st, levels.one(low))
        if not blend.any():
            return
        upper = levels.one(min(low + 1, last))
    else:
        near = lower.astype(np.intp)
        _bilinear(out, texels, rule, st, levels.each(near))
        upper = levels.each(np.minimum(near + 1, last))
    further = np.empty_like(out)
    _bilinear(further, texels, rule, st, upper)
    further -= out
    further *= _spread(blend, out.shape[1])
    out += further


def sample(texture: Texture, uv: ArrayLike, duv_dx: ArrayLike, duv_dy: ArrayLike,
           wrap: str = "repeat") -> NDArray[np.float32]:
    """Filter a texture at texture coordinates: trilinear mip-mapping with a wrap mode.

    Parameters
    ----------
    texture : Texture
        What to sample.
    uv : (N, 2) array_like of float
        Texture coordinates after the texture matrix (v up; see the
        module's conventions). Non-finite coordinates read some texel of
        the image (never outside it).
    duv_dx, duv_dy : (N, 2) array_like of float
        Change of ``uv`` to the neighbouring sample in x and in y. Their
        longer Euclidean length in level-0 texels, ``rho``, chooses the mip
        level ``log2(rho)`` (clamped to the pyramid); zero derivatives give
        plain bilinear samples of level 0.
    wrap : str, optional
        A key of :data:`WRAP_MODES`, applied to every bilinear tap.

    Returns
    -------
    (N, C) float32 ndarray
        The bilinear samples of the two nearest levels, blended linearly
        (of an RGB texture, a view of the first three of four channels).

    Raises
    ------
    ArgumentError
        Shapes that do not fit, or an unknown wrap mode.
    """
    rule = _wrap_mode(wrap).taps
    points = _check_points("uv", uv)
    dx = _check_points("duv_dx", duv_dx)
    dy = _check_points("duv_dy", duv_dy)
    if dx.shape != points.shape or dy.shape != points.shape:
        raise ArgumentError(f"sample: expected uv, duv_dx and duv_dy of one shape, found "
                            f"{points.shape}, {dx.shape} and {dy.shape}")
    texels = texture._texels
    levels = _Levels.of(texture)
    count = len(points)
    result = np.empty((count, texels.shape[1]), dtype=np.float32)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite uv: some texel, quietly
        for start in range(0, count, CHUNK):
            stop = min(start + CHUNK, count)
            _filter_chunk(result[start:stop], texels, levels, rule, points[start:stop],
                          dx[start:stop], dy[start:stop])
    return result[:, :texture.channels]

"""Writing linear float32 pixels to image files: :func:`write_image`, :func:`write_images`.

A write has three stages. Every image is first validated and encoded in
memory, so bad arguments are reported before any file is touched. Then the
targets are checked (directory present, no existing file unless
overwriting). Last, the files are written to hidden temporary names and
renamed onto their targets together (:mod:`envmap.io._atomic`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
from numpy.typing import ArrayLike, NDArray

from envmap.errors import EnvmapWarning, ImageIOError
from envmap.io._atomic import check_targets, staged_files
from envmap.io._colour import MAX_CODE, dissociate_alpha, encode_codes
from envmap.io._exr_attributes import (
    ENVMAP_KINDS,
    EnvmapKind,
    exr_level_shapes,
    mark_envmap,
    mark_mipmapped,
)
from envmap.io._formats import FileFormat, format_for_path
from envmap.io._metadata import MetadataValue, add_metadata
from envmap.io._oiio import UNASSOCIATED_ALPHA, write_raw
from envmap.io._read import channel_named_alpha

__all__ = ["write_image", "write_images"]

HALF_MAX = 65504.0
"""Largest finite float16 value; larger finite values are clamped to it."""

DEFAULT_CHANNEL_NAMES = {1: ("Y",), 2: ("Y", "A"), 3: ("R", "G", "B"), 4: ("R", "G", "B", "A")}
"""Channel names used when the caller gives none, by channel count."""

ImageItems = (
    Mapping[str | os.PathLike[str], ArrayLike] | Iterable[tuple[str | os.PathLike[str], ArrayLike]]
)
"""Files to write: a mapping of target -> pixels, or (target, pixels) pairs."""


@dataclass(frozen=True)
class _WriteOptions:
    """The keyword arguments of :func:`write_image`, shared by every file of a write."""

    channel_names: Sequence[str] | None
    alpha_channel: int | None
    metadata: Mapping[str, MetadataValue] | None
    dtype: str | None
    compression: str | None
    envmap_attribute: EnvmapKind | None
    linear: bool | None


@dataclass(frozen=True)
class _Clipped:
    """How many values an 8- or 16-bit file could not hold: below 0, above 1, NaN."""

    below: int = 0
    above: int = 0
    nan: int = 0

    def __bool__(self) -> bool:
        return bool(self.below or self.above or self.nan)


@dataclass(frozen=True)
class _EncodedImage:
    """One file ready to be written: its target, format, spec and pixels."""

    target: Path
    file_format: FileFormat
    spec: oiio.ImageSpec
    pixels: NDArray[np.generic]
    clamped_count: int
    clipped: _Clipped
    levels: tuple[NDArray[np.generic], ...] = ()


def _choice(target: Path, what: str, given: str | None, allowed: Sequence[str], label: str) -> str:
    """Return `given` (or the first of `allowed` when None) if `label` allows it."""
    if given is None:
        return allowed[0]
    if given not in allowed:
        expected = ", ".join(repr(choice) for choice in allowed)
        raise ImageIOError(
            f"{target}: cannot write {label} with {what} {given!r}; expected one of {expected}"
        )
    return given


def _compression(target: Path, file_format: FileFormat, given: str | None) -> str | None:
    """Return the compression to use, checking that the format offers `given`."""
    if not file_format.compressions:
        if given is not None:
            raise ImageIOError(
                f"{target}: cannot write {file_format.label} with compression {given!r}; "
                f"{file_format.label} offers no compression choice"
            )
        return None
    return _choice(target, "compression", given, file_format.compressions, file_format.label)


def _pixel_array(target: Path, pixels: ArrayLike, file_format: FileFormat) -> NDArray[np.float32]:
    """Return `pixels` as an (H, W, C) float32 array, checking its type and shape."""
    given = np.asarray(pixels)
    if given.dtype.kind != "f":
        raise ImageIOError(
            f"{target}: cannot write image: `pixels` must hold linear float values "
            f"(1.0 is white); got a {given.dtype} array"
        )
    array = np.ascontiguousarray(given, dtype=np.float32)
    if array.ndim == 2:
        array = array[..., np.newaxis]
    if array.ndim != 3 or 0 in array.shape:
        raise ImageIOError(
            f"{target}: cannot write image: `pixels` must have shape (H, W) or (H, W, C) "
            f"with no empty axis; got {np.shape(pixels)}"
        )
    counts = file_format.channel_counts
    if counts is not None and array.shape[2] not in counts:
        expected = " or ".join(str(count) for count in counts)
        raise ImageIOError(
            f"{target}: cannot write {file_format.label} with {array.shape[2]} channels; "
            f"{file_format.label} stores {expected}"
        )
    return array


def _channel_names(target: Path, given: Sequence[str] | None, count: int) -> tuple[str, ...]:
    """Return the channel names: `given`, checked against `count`, or the defaults."""
    if given is None:
        extra = tuple(f"channel{index}" for index in range(4, count))
        return DEFAULT_CHANNEL_NAMES.get(count, DEFAULT_CHANNEL_NAMES[4] + extra)
    names = tuple(given)
    if len(names) != count:
        raise ImageIOError(
            f"{target}: cannot write image: `channel_names` must name {count} channels; "
            f"got {len(names)} names {names}"
        )
    return names


def _alpha_index(target: Path, given: int | None, names: tuple[str, ...]) -> int | None:
    """Return the alpha channel's index: `given`, checked, or the channel named A or alpha."""
    if given is None:
        return channel_named_alpha(names)
    if not 0 <= given < len(names):
        raise ImageIOError(
            f"{target}: cannot write image: `alpha_channel` must be a channel index in "
            f"[0, {len(names) - 1}]; got {given}"
        )
    return given


def _envmap_kind(target: Path, given: str | None) -> EnvmapKind | None:
    """Return `given` after checking that it names an OpenEXR ``envmap`` value."""
    if given is not None and given not in ENVMAP_KINDS:
        expected = ", ".join(repr(kind) for kind in ENVMAP_KINDS)
        raise ImageIOError(
            f"{target}: cannot write image: `envmap_attribute` must be one of {expected} "
            f"or None; got {given!r}"
        )
    return given  # type: ignore[return-value]


def _clamp_to_half(values: NDArray[np.float32]) -> tuple[NDArray[np.float32], int]:
    """Clamp finite values beyond the float16 range to +-65504; return them and how many."""
    beyond = np.isfinite(values) & (np.abs(values) > HALF_MAX)
    count = int(np.count_nonzero(beyond))
    if count:
        values = np.where(beyond, np.copysign(HALF_MAX, values), values).astype(np.float32)
    return values, count


def _count_clipped(values: NDArray[np.float32]) -> _Clipped:
    """Count the values outside [0, 1] (and the NaNs) that integer codes cannot hold."""
    return _Clipped(below=int(np.count_nonzero(values < 0.0)),
                    above=int(np.count_nonzero(values > 1.0)),
                    nan=int(np.count_nonzero(np.isnan(values))))


def _stored_values(
    values: NDArray[np.float32], dtype: str, alpha_channel: int | None, srgb: bool
) -> tuple[NDArray[np.generic], int, _Clipped]:
    """Convert linear associated pixels to what the file stores; count clamps and clips.

    Integer codes hold [0, 1] only: values outside are clipped, and NaNs,
    which no code stands for, are stored as 0.
    """
    if dtype in MAX_CODE:
        straight = values if alpha_channel is None else dissociate_alpha(values, alpha_channel)
        clipped = _count_clipped(straight)
        if clipped.nan:
            straight = np.where(np.isnan(straight), np.float32(0.0), straight)
        codes = encode_codes(straight, dtype, srgb=srgb, alpha_channel=alpha_channel)
        return codes, 0, clipped
    if dtype == "half":
        clamped, count = _clamp_to_half(values)
        return clamped, count, _Clipped()
    return values, 0, _Clipped()


def _image_spec(
    values: NDArray[np.generic],
    dtype: str,
    names: tuple[str, ...],
    alpha_channel: int | None,
    compression: str | None,
) -> oiio.ImageSpec:
    """Build the spec of a file: size, pixel type, channels, alpha and compression."""
    height, width, count = values.shape
    spec = oiio.ImageSpec(width, height, count, dtype)
    spec.channelnames = names
    spec.alpha_channel = -1 if alpha_channel is None else alpha_channel
    if alpha_channel is not None and dtype in MAX_CODE:
        spec.attribute(UNASSOCIATED_ALPHA, 1)
    if compression is not None:
        spec.attribute("compression", compression)
    return spec


def _encode(target: Path, pixels: ArrayLike, options: _WriteOptions,
            mip_levels: Sequence[ArrayLike] | None = None) -> _EncodedImage:
    """Validate one image (and its mip levels) against its target's format; encode it."""
    if target.is_dir():
        raise ImageIOError(f"{target}: cannot write image: expected a file path, found a directory")
    file_format = format_for_path(target, "write")
    dtype = _choice(target, "dtype", options.dtype, file_format.dtypes, file_format.label)
    compression = _compression(target, file_format, options.compression)
    envmap_kind = _envmap_kind(target, options.envmap_attribute)
    values = _pixel_array(target, pixels, file_format)
    names = _channel_names(target, options.channel_names, values.shape[2])
    alpha_channel = _alpha_index(target, options.alpha_channel, names)
    stored, clamped_count, clipped = _stored_values(values, dtype, alpha_channel,
                                                    srgb=not options.linear)
    spec = _image_spec(stored, dtype, names, alpha_channel, compression)
    add_metadata(spec, options.metadata or {}, target)
    levels: list[NDArray[np.generic]] = []
    if mip_levels:
        if file_format.name != "openexr":
            raise ImageIOError(f"{target}: cannot write mip levels into {file_format.label}; "
                               "tiled mip-mapped files are OpenEXR (.exr)")
        shapes = exr_level_shapes(*values.shape[:2])
        if len(mip_levels) != len(shapes) - 1:
            raise ImageIOError(f"{target}: a {values.shape[1]}x{values.shape[0]} OpenEXR has "
                               f"{len(shapes) - 1} mip levels below level 0; got "
                               f"{len(mip_levels)}")
        for level, shape in zip(mip_levels, shapes[1:]):
            array = _pixel_array(target, level, file_format)
            if array.shape != (*shape, values.shape[2]):
                raise ImageIOError(f"{target}: expected a mip level of {shape[1]}x{shape[0]} "
                                   f"with {values.shape[2]} channels; got shape {array.shape}")
            level_stored, level_clamped, _ = _stored_values(  # float: nothing clips
                array, dtype, alpha_channel, srgb=not options.linear)
            clamped_count += level_clamped
            levels.append(level_stored)
        mark_mipmapped(spec, envmap_kind)
    elif envmap_kind is not None and file_format.name == "openexr":
        mark_envmap(spec, envmap_kind)
    return _EncodedImage(target, file_format, spec, stored, clamped_count, clipped, tuple(levels))


def _clip_message(image: _EncodedImage) -> str:
    """The warning for an 8- or 16-bit file that could not hold every value."""
    clipped = image.clipped
    parts = []
    if clipped.below:
        parts.append(f"{clipped.below} values below 0 were clipped to 0")
    if clipped.above:
        parts.append(f"{clipped.above} values above 1 were clipped to 1")
    if clipped.nan:
        parts.append(f"{clipped.nan} NaN values were stored as 0")
    dtype = str(image.spec.format)
    return (f"{image.target}: {' and '.join(parts)}: {image.file_format.label} {dtype} stores "
            "display values in [0, 1]; write a float format (.exr, .hdr, float .tif) to keep "
            "them")


def _warn_about_lost_values(images: Sequence[_EncodedImage]) -> None:
    """Emit one EnvmapWarning per file whose values were clamped or clipped.

    Half floats clamp beyond +-65504; 8- and 16-bit codes clip outside
    [0, 1]. Called directly by the public functions, so that the warning
    points at their caller.
    """
    for image in images:
        if image.clamped_count:
            warnings.warn(
                f"{image.target}: {image.clamped_count} values beyond the float16 range were "
                f"clamped to +-{HALF_MAX:g}; write float samples (dtype='float', or --dtype "
                "float on the command line) to keep them",
                EnvmapWarning,
                stacklevel=3,
            )
        if image.clipped:
            warnings.warn(_clip_message(image), EnvmapWarning, stacklevel=3)


def _prepare(items: ImageItems, options: _WriteOptions, overwrite: bool,
             mip_levels: Sequence[ArrayLike] | None = None) -> list[_EncodedImage]:
    """Encode every item and check every target, before anything is written."""
    pairs = items.items() if isinstance(items, Mapping) else items
    images = [_encode(Path(path), pixels, options, mip_levels) for path, pixels in pairs]
    check_targets([image.target for image in images], overwrite=overwrite)
    return images


def _write_staged(temporaries: Sequence[Path], images: Sequence[_EncodedImage]) -> None:
    """Write every encoded image to its temporary file."""
    for temporary, image in zip(temporaries, images):
        write_raw(temporary, image.file_format.name, image.spec, image.pixels, image.target,
                  image.levels)


def write_image(
    path: str | os.PathLike[str],
    pixels: ArrayLike,
    *,
    channel_names: Sequence[str] | None = None,
    alpha_channel: int | None = None,
    metadata: Mapping[str, MetadataValue] | None = None,
    dtype: str | None = None,
    compression: str | None = None,
    envmap_attribute: EnvmapKind | None = None,
    linear: bool | None = None,
    overwrite: bool = False,
    mip_levels: Sequence[ArrayLike] | None = None,
) -> None:
    """Write linear pixels to an image file, atomically.

    The format follows the extension. The file is written to a hidden
    temporary file next to `path` (``.<stem>.tmp-<random><suffix>``) and
    renamed onto `path` only once complete; on any failure the temporary
    file is removed and `path` is untouched.

    Parameters
    ----------
    path : str or PathLike
        Target file: .exr, .hdr, .png, .jpg/.jpeg or .tif/.tiff.
    pixels : (H, W, C) or (H, W) array_like of float
        Linear values; with an alpha channel, colour associated
        (premultiplied) with alpha, as :func:`read_image` returns it.
        NaN and infinity are passed to the file's encoder as they are.
    channel_names : sequence of str, optional
        One name per channel. Default: Y; Y, A; R, G, B; R, G, B, A; then
        channel4, channel5, ...
    alpha_channel : int, optional
        Index of the alpha channel. Default: the channel named A or alpha,
        if any.
    metadata : mapping of str to str, int, float or tuple, optional
        Attributes to store, e.g. ``ImageData.metadata``. Technical
        attributes (compression, resolution, ``oiio:*``, ``openexr:*``, ...)
        are left out; the writer sets those. Each format keeps what it can:
        OpenEXR all of it, PNG strings, TIFF and JPEG their standard tags,
        Radiance HDR nothing.
    dtype : str, optional
        Pixel type of the file. OpenEXR: "half" (default) or "float". PNG:
        "uint8" (default) or "uint16". TIFF: "uint16" (default), "uint8" or
        "float". JPEG: "uint8". Radiance HDR: "float".
    compression : str, optional
        OpenEXR: "zip" (default), "none", "rle", "zips", "piz", "pxr24",
        "b44", "b44a", "dwaa", "dwab". TIFF: "zip" (default), "none",
        "lzw", "packbits". Other formats offer no choice.
    envmap_attribute : {"latlong", "cube"}, optional
        Store OpenEXR's standard ``envmap`` header attribute. Only OpenEXR
        has it: other formats ignore it, so one call can serve any format.
    linear : bool, optional
        For integer files only: True stores the values without the sRGB
        curve. None (default) and False encode colour channels with the
        exact sRGB curve. Either way values are clipped to [0, 1] (with a
        warning) and rounded half to even; alpha is never encoded. Float files (OpenEXR,
        Radiance HDR, float TIFF) always store linear values.
    overwrite : bool, default False
        Replace `path` if it exists.
    mip_levels : sequence of (h, w, C) array_like, optional
        OpenEXR only: the levels below level 0 of OpenEXR's mip chain
        (``MIPMAP_LEVELS``, rounded down: level k is max(1, floor(edge / 2^k))
        on each axis, down to 1 x 1). The file is then tiled (64 x 64) and
        mip-mapped, and keeps `envmap_attribute`.

    Warns
    -----
    EnvmapWarning
        Half-float output (OpenEXR "half") cannot hold finite values beyond
        +-65504: they are clamped to +-65504, and one warning says how many
        were. 8- and 16-bit output (PNG, JPEG, integer TIFF) stores display
        values in [0, 1]: values below 0 or above 1 are clipped and NaNs
        stored as 0, and one warning says how many of each. Warnings come
        once the temporary file exists, before any pixel is written.

    Raises
    ------
    ImageIOError
        `path` is a directory; the extension is not supported; `dtype`, `compression`,
        `envmap_attribute`, `channel_names`, `alpha_channel`, the metadata or
        the pixels' shape do not fit the format; the output directory does
        not exist; or OpenImageIO fails to write. The message names the file.
    OutputExistsError
        `path` exists and `overwrite` is False.

    Examples
    --------
    >>> import numpy as np
    >>> sky = np.ones((512, 1024, 3), np.float32)
    >>> write_image("sky.exr", sky, envmap_attribute="latlong")  # doctest: +SKIP
    """
    options = _WriteOptions(
        channel_names, alpha_channel, metadata, dtype, compression, envmap_attribute, linear
    )
    images = _prepare({path: pixels}, options, overwrite, mip_levels)
    # Warnings once the temporary file exists (a name too long, a folder that
    # is read-only: one error, no warning about a file never written), and
    # before any pixel is (a warning turned into an error writes nothing).
    with staged_files([image.target for image in images]) as temporaries:
        _warn_about_lost_values(images)
        _write_staged(temporaries, images)


def write_images(
    items: ImageItems,
    *,
    channel_names: Sequence[str] | None = None,
    alpha_channel: int | None = None,
    metadata: Mapping[str, MetadataValue] | None = None,
    dtype: str | None = None,
    compression: str | None = None,
    envmap_attribute: EnvmapKind | None = None,
    linear: bool | None = None,
    overwrite: bool = False,
) -> None:
    """Write several image files all-or-nothing, e.g. the six faces of a cube.

    Every image is validated and encoded first, and every target checked;
    then all are written to hidden temporary files; then all are renamed
    into place. If anything fails, no temporary file is left and no target
    is created. If any target exists and `overwrite` is False, nothing is
    written.

    Parameters
    ----------
    items : mapping of str or PathLike to array_like, or iterable of pairs
        Target file -> its (H, W, C) or (H, W) linear pixels, as a mapping
        or as (target, pixels) pairs. Targets may differ in format.
    channel_names, alpha_channel, metadata, dtype, compression, envmap_attribute, linear
        As for :func:`write_image`; they apply to every file.
    overwrite : bool, default False
        Replace targets that exist.

    Warns
    -----
    EnvmapWarning
        One per file whose half-float values were clamped to +-65504, or
        whose 8- or 16-bit codes clipped values outside [0, 1].

    Raises
    ------
    ImageIOError
        As :func:`write_image`; also when two items name the same file.
    OutputExistsError
        A target exists and `overwrite` is False.

    Examples
    --------
    >>> faces = np.zeros((6, 256, 256, 3), np.float32)
    >>> names = ("px", "nx", "py", "ny", "pz", "nz")
    >>> write_images({f"sky_{n}.exr": face for n, face in zip(names, faces)})  # doctest: +SKIP
    """
    options = _WriteOptions(
        channel_names, alpha_channel, metadata, dtype, compression, envmap_attribute, linear
    )
    images = _prepare(items, options, overwrite)
    with staged_files([image.target for image in images]) as temporaries:
        _warn_about_lost_values(images)
        _write_staged(temporaries, images)

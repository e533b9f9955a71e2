"""Writing whole environment maps: layout and preset recorded, faces all or nothing."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from ..conventions import FACE_TOKEN, LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE
from ..errors import ImageIOError
from ..projections import CUBE_LAYOUTS, get_layout, get_projection
from ..projections.presets import get_preset
from ._atomic import OVERWRITE_HINT, check_targets
from ._formats import CUBE_EXTENSIONS, format_for_path
from ._write import write_image, write_images

if TYPE_CHECKING:
    from ..environment import EnvironmentMap

__all__ = ["write", "check_output", "output_paths"]


def write(
    env: EnvironmentMap,
    path: str | Path,
    *,
    overwrite: bool = False,
    dtype: str | None = None,
    compression: str | None = None,
    linear: bool | None = None,
    drop_alpha: bool = False,
    mip_levels: Sequence[np.ndarray] | None = None,
) -> list[Path]:
    """Write an environment map; the format follows the extension.

    ``faces`` needs a path with a ``{face}`` token; the six files are
    written all or nothing.  A cube container (``.dds``, ``.ktx2``) holds
    any cube layout as one file, its faces rearranged into the GL table's
    order and orientation (texels are moved, never resampled).  EXR lat-longs and ``openexr`` vstrips carry
    the standard OpenEXR ``envmap`` attribute.  Every file records the
    layout and preset as ``envmap:layout`` / ``envmap:preset``.

    Parameters
    ----------
    env : EnvironmentMap
        The map.
    path : str or Path
        Output file, or a pattern with ``{face}`` for ``faces``.
    overwrite : bool
        Replace existing files.
    dtype : str, optional
        Sample type (``half``/``float`` for EXR, ``uint8``/``uint16``...).
    compression : str, optional
        EXR compression (``zip``, ``piz``, ``dwaa``, ``none``...).
    linear : bool, optional
        Write integer formats without sRGB encoding.
    drop_alpha : bool
        Leave the alpha channel out (colour stays associated: composited
        over black), for formats that store no alpha (.hdr, .jpg).
    mip_levels : sequence of arrays, optional
        The mip levels below level 0.  For a cube container: (6, n, n, C) GL
        faces, each half the one before (``envmap.sampling.mipmap.cube_mip_chain``
        makes them).  For OpenEXR: (h, w, C) images of the map's layout, the
        whole rounded-down chain down to 1 x 1; the file is then tiled and
        mip-mapped.  :func:`envmap.io.mipmaps.write` with ``mips=True`` makes
        either.

    Returns
    -------
    list of Path
        The files written.
    """
    path_text = str(path)
    pixels, names, alpha_channel = env.pixels, env.channel_names, env.alpha_channel
    if drop_alpha and alpha_channel is not None:
        keep = [k for k in range(len(names)) if k != alpha_channel]
        pixels, names, alpha_channel = pixels[..., keep], tuple(names[k] for k in keep), None
        if mip_levels:
            mip_levels = [np.asarray(level)[..., keep] for level in mip_levels]
    metadata = {**env.metadata, LAYOUT_ATTRIBUTE: env.layout, PRESET_ATTRIBUTE: env.preset}
    output_paths(path_text, env.layout, env.preset)      # refuses a misplaced {face} token
    file_format = format_for_path(Path(path_text), "write")
    if file_format.cube:
        return [_write_cube(Path(path_text), env, pixels, alpha_channel, file_format, dtype,
                            mip_levels, overwrite)]
    if mip_levels and (file_format.name != "openexr" or env.layout == "faces"):
        raise ImageIOError(f"{path_text}: mip levels are written into cube containers "
                           f"({', '.join(CUBE_EXTENSIONS)}) and single OpenEXR images; "
                           f"{'six face files' if env.layout == 'faces' else file_format.label} "
                           "cannot hold them")
    if env.layout == "faces":
        face_names = get_preset(env.preset).face_names
        chosen = range(6) if env.face_subset is None else env.face_subset
        paths = [Path(path_text.replace(FACE_TOKEN, face_names[k])) for k in chosen]
        write_images([(path, pixels[k]) for path, k in zip(paths, chosen)],
                     channel_names=names, alpha_channel=alpha_channel, metadata=metadata,
                     dtype=dtype, compression=compression, linear=linear, overwrite=overwrite)
        return paths
    attribute: Literal["latlong", "cube"] | None = None
    if env.layout == "latlong":
        attribute = "latlong"
    elif env.layout == "vstrip" and env.preset == "openexr":
        attribute = "cube"
    write_image(Path(path_text), pixels, channel_names=names, alpha_channel=alpha_channel,
                metadata=metadata, dtype=dtype, compression=compression, linear=linear,
                envmap_attribute=attribute, overwrite=overwrite, mip_levels=mip_levels or None)
    return [Path(path_text)]


def container_preset(preset: str) -> str:
    """The preset a cube container stores a map of ``preset`` in: its own if its faces
    follow the GL table (every engine's), else ``gl``."""
    return preset if get_preset(preset).gl_table else "gl"


def gl_faces(pixels: np.ndarray, layout: str, preset: str) -> np.ndarray:
    """(6, N, N, C) faces in the GL table's order and orientation, from any cube layout.

    The faces are those of :func:`container_preset` (the map's own preset
    where it follows the GL table), rearranged, never resampled.
    """
    from ..projections.cube import rearrangement

    image = pixels.reshape(-1, pixels.shape[-2], pixels.shape[-1]) if layout == "faces" else pixels
    size = get_projection(layout, preset).size_of(image.shape)
    index, _ = rearrangement(layout, preset, "faces", container_preset(preset), size)
    flat = image.reshape(-1, image.shape[-1])
    return flat[index.ravel()].reshape(6, size, size, image.shape[-1])


def _rgba(faces: np.ndarray, alpha_channel: int | None, path: Path) -> np.ndarray:
    """Straight RGBA from associated Y, YA, RGB or RGBA (alpha 1 where there is none)."""
    channels = faces.shape[-1]
    if alpha_channel is not None:
        alpha = faces[..., alpha_channel:alpha_channel + 1]
        colour = np.delete(faces, alpha_channel, axis=-1)
        colour = np.divide(colour, alpha, out=np.zeros_like(colour), where=alpha > 0)
    else:
        alpha = np.ones(faces.shape[:-1] + (1,), np.float32)
        colour = faces
    if colour.shape[-1] == 1:
        colour = np.repeat(colour, 3, axis=-1)
    if colour.shape[-1] != 3:
        raise ImageIOError(f"{path}: cannot write a cube with {channels} channels; expected "
                           "Y, YA, RGB or RGBA")
    return np.concatenate([colour, alpha], axis=-1).astype(np.float32)


def _write_cube(path: Path, env: EnvironmentMap, pixels: np.ndarray, alpha_channel: int | None,
                file_format, dtype: str | None, mip_levels, overwrite: bool) -> Path:
    """A cube map into a DDS or KTX2 file: level 0 from the map, then ``mip_levels``."""
    import warnings

    from ..errors import EnvmapWarning
    from .dds import write_dds
    from .ktx2 import KTX2_FORMATS, write_ktx2

    if not get_layout(env.layout).is_cube:
        raise ImageIOError(f"{path}: a {file_format.label} file holds a cube map; this map is "
                           f"{env.layout!r} (convert it to a cube layout first, e.g. --to faces)")
    dtype = dtype or file_format.default_dtype
    levels = [_rgba(gl_faces(pixels, env.layout, env.preset), alpha_channel, path)]
    levels += [_rgba(np.asarray(level, np.float32), alpha_channel, path)
               for level in mip_levels or ()]
    if file_format.name == "dds":
        write_dds(path, levels, dtype, overwrite=overwrite)
        return path
    _, clamped = write_ktx2(path, levels, dtype, overwrite=overwrite,
                            metadata={PRESET_ATTRIBUTE: container_preset(env.preset)})
    if clamped:
        warnings.warn(f"{path}: {clamped} values outside what {KTX2_FORMATS[dtype].name} holds "
                      "(negative, NaN or beyond its largest value) were clamped",
                      EnvmapWarning, stacklevel=3)
    return path


def output_paths(path: str | Path, layout: str, preset: str,
                 faces: Sequence[str] | None = None) -> list[Path]:
    """The files writing a map of ``layout`` to ``path`` makes: one, or one per face.

    Raises
    ------
    ImageIOError
        For a ``faces`` output without a ``{face}`` token, or a token in the
        name of any other layout.
    """
    path_text = str(path)
    if Path(path_text).suffix.lower() in CUBE_EXTENSIONS:
        if not get_layout(layout).is_cube:
            raise ImageIOError(
                f"{path_text}: a {Path(path_text).suffix} file holds a cube map; expected a cube "
                f"layout ({', '.join(CUBE_LAYOUTS)}), got {layout!r}")
        return [Path(path_text)]
    if layout == "faces":
        if FACE_TOKEN not in path_text:
            raise ImageIOError(
                f"{path_text}: a 'faces' output needs a file-name pattern with a {FACE_TOKEN} "
                "token, e.g. sky_{face}.exr")
        names = [name for name in get_preset(preset).face_names
                 if faces is None or name in faces]
        return [Path(path_text.replace(FACE_TOKEN, name)) for name in names]
    if FACE_TOKEN in path_text:
        raise ImageIOError(
            f"{path_text}: a {FACE_TOKEN} pattern is for the 'faces' layout; this map is "
            f"{layout!r} (convert it with to='faces')")
    return [Path(path_text)]


def check_output(
    path: str | Path,
    layout: str,
    preset: str,
    channels: int | None,
    *,
    alpha: bool = False,
    dtype: str | None = None,
    compression: str | None = None,
    overwrite: bool = False,
    faces: Sequence[str] | None = None,
    also: Sequence[str | Path] = (),
    overwrite_hint: str = OVERWRITE_HINT,
) -> list[Path]:
    """Check, before any work, that a map can be written where and how it is asked.

    Everything a write would refuse is refused here, from the sizes and
    names alone: the format (from the extension), the channel count it
    stores, the sample type and compression, the output directory, existing
    files, and the same file named twice (an output and its preview).

    Parameters
    ----------
    path : str or Path
        The output, or a ``{face}`` pattern for ``faces``.
    layout, preset : str
        The layout and face convention that will be written.
    channels : int or None
        Channels the map will have (None: not known yet, not checked).
    alpha : bool
        Whether one of them is alpha (named in the message when a format
        cannot store it).
    dtype, compression : str, optional
        Asked-for sample type and compression (None: the format's default).
    overwrite : bool
        Whether existing files may be replaced.
    faces : sequence of str, optional
        The faces of a ``faces`` output that will be written.
    also : sequence of path
        Further files the same command writes (a preview), checked with these.
    overwrite_hint : str
        How to replace an existing file, in the caller's words.

    Returns
    -------
    list of Path
        The map's files.

    Raises
    ------
    ImageIOError
        Naming the file, what was expected and what was found.
    OutputExistsError
        A target exists and ``overwrite`` is False.
    """
    targets = output_paths(path, layout, preset, faces)
    extras = [Path(p) for p in also]
    for target in targets + extras:
        _check_is_file_path(target)
    file_format = format_for_path(targets[0], "write")
    counts = file_format.channel_counts
    if counts is not None and channels is not None and channels not in counts:
        stores = ", ".join(map(str, counts))
        hint = " (drop alpha with --drop-alpha, drop_alpha=True)" if alpha and (
            channels - 1) in counts else ""
        raise ImageIOError(
            f"{targets[0]}: cannot write {file_format.label} with {channels} channels"
            f"{' including alpha' if alpha else ''}; {file_format.label} stores {stores}{hint}")
    if dtype is not None and dtype not in file_format.dtypes:
        raise ImageIOError(
            f"{targets[0]}: cannot write {file_format.label} with sample type {dtype}; "
            f"expected one of {', '.join(file_format.dtypes)}")
    if compression is not None:
        if not file_format.compressions:
            raise ImageIOError(f"{targets[0]}: cannot write {file_format.label} with compression "
                               f"{compression}; {file_format.label} offers no choice")
        if compression not in file_format.compressions:
            raise ImageIOError(
                f"{targets[0]}: cannot write {file_format.label} with compression {compression}; "
                f"expected one of {', '.join(file_format.compressions)}")
    for extra in extras:
        format_for_path(extra, "write")
    check_targets(targets + extras, overwrite=overwrite, overwrite_hint=overwrite_hint)
    return targets


def _check_is_file_path(target: Path) -> None:
    """Refuse a directory given as an output, before the extension is looked at."""
    if target.is_dir():
        raise ImageIOError(f"{target}: cannot write image: expected a file path, found a directory")

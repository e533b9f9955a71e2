"""Writing whole environment maps: layout and preset recorded, faces all or nothing."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from ..conventions import FACE_TOKEN, LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE
from ..errors import ImageIOError
from ..projections.presets import get_preset
from ._atomic import check_targets
from ._formats import format_for_path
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
) -> list[Path]:
    """Write an environment map; the format follows the extension.

    ``faces`` needs a path with a ``{face}`` token; the six files are
    written all or nothing.  EXR lat-longs and ``openexr`` vstrips carry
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
    metadata = {**env.metadata, LAYOUT_ATTRIBUTE: env.layout, PRESET_ATTRIBUTE: env.preset}
    output_paths(path_text, env.layout, env.preset)      # refuses a misplaced {face} token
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
                envmap_attribute=attribute, overwrite=overwrite)
    return [Path(path_text)]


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
    check_targets(targets + extras, overwrite=overwrite)
    return targets


def _check_is_file_path(target: Path) -> None:
    """Refuse a directory given as an output, before the extension is looked at."""
    if target.is_dir():
        raise ImageIOError(f"{target}: cannot write image: expected a file path, found a directory")

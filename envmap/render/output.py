"""From files to files: :func:`render_file` and :func:`render_turntable`.

These are the library "tools" behind ``envmap render``: they read the mesh
and the environment, render, and write the result, checking every output
path before any work starts.

Output formats
--------------
* Float formats (``.exr``, ``.hdr``) receive the linear values.
* Integer formats (``.png``, ``.jpg``, ``.tif``) receive the display image
  :func:`envmap.render.tonemap.display` at ``exposure``, sRGB-encoded by
  the writer.
* A transparent background needs a format with alpha (EXR, PNG, TIFF).

Turntables
----------
The camera turns about the vertical axis (+Y) through the orbit centre (the
target, or the centre of the mesh's bounds), ``360 / frames`` degrees per
frame, starting from the view the options describe; the environment stays
fixed. Seen from the camera, the object and its surroundings turn together,
so every side of the environment passes through the reflection. The output
path holds a frame token, :data:`FRAME_TOKEN` or a run of ``#``, replaced by
the zero-padded frame number. An animated GIF preview is written too, named
after the pattern without its token.
"""

from __future__ import annotations

import logging
import os
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ImageIOError
from .mesh import as_mesh
from .options import DEFAULT_RESOLUTION, check_resolution, resolve_aliases
from .renderer import (
    RenderError,
    RenderResult,
    ShadingOptions,
    as_environment,
    check_options,
    check_render_memory,
    checked_environment,
    draw,
    resolve_camera,
)
from .tonemap import display

__all__ = ["render_file", "render_turntable", "write_result", "frame_paths", "animation_path",
           "stores_alpha", "check_output", "FRAME_TOKEN", "DISPLAY_EXTENSIONS", "GIF_FPS",
           "TRANSPARENT_MATTE", "CAMERA_OPTIONS", "OUTPUT_COPIES", "gif_frame", "write_gif"]

Progress = Callable[[int, int], None]
"""The project's progress protocol: ``progress(done, total)``, units done so far and in all."""

CAMERA_OPTIONS = ("resolution", "camera", "eye", "target", "up", "orbit", "fov", "ortho")
"""Options of :func:`envmap.render.render` that place the camera (the rest shade)."""

OUTPUT_COPIES = 2
"""Image-sized float32 copies made when writing a file (display transform, encoding)."""

log = logging.getLogger("envmap")

FRAME_TOKEN = "{frame}"
"""The token a turntable's output path holds (a run of ``#`` works too)."""

DISPLAY_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff")
"""Outputs that receive the tone-mapped display image rather than linear values."""

GIF_FPS = 24
"""Frame rate of a turntable's animated GIF."""

TRANSPARENT_MATTE = 0.18
"""Linear grey that transparent pixels are shown over in the GIF (which has no alpha)."""

_HASHES = re.compile(r"#+")


def stores_alpha(path: str | os.PathLike[str]) -> bool:
    """Whether the format of ``path`` (by its extension) can hold RGBA.

    A format's ``channel_counts`` of None means any number of channels
    (OpenEXR, TIFF).

    Parameters
    ----------
    path : path

    Returns
    -------
    bool

    Raises
    ------
    ImageIOError
        When no format writes files of that extension.
    """
    from ..io import format_for_path

    return format_for_path(Path(path), "write").stores_alpha


def check_output(path: str | os.PathLike[str], *, transparent: bool) -> None:
    """Refuse an output that cannot hold the render: a transparent image needs alpha.

    Parameters
    ----------
    path : path
    transparent : bool
        Whether the image has an alpha channel.

    Raises
    ------
    ImageIOError
        When the format has no alpha channel (JPEG, HDR) or is unknown.
    """
    from ..io import format_for_path

    file_format = format_for_path(Path(path), "write")
    if file_format.cube:
        raise ImageIOError(f"{path}: a render is one image; {file_format.label} files hold cube "
                           "maps: write PNG, JPEG, EXR, HDR or TIFF")
    if transparent and not stores_alpha(path):
        label = format_for_path(Path(path), "write").label
        raise ImageIOError(f"{path}: {label} has no alpha channel for a transparent "
                           "background; write PNG, EXR or TIFF, or pick another background")


def _check_target(path: Path, overwrite: bool, transparent: bool) -> None:
    from ..io import check_targets

    check_output(path, transparent=transparent)
    check_targets([path], overwrite=overwrite)


def write_result(result: RenderResult, path: str | os.PathLike[str], *, exposure: float = 0.0,
                 overwrite: bool = False, shown: NDArray[np.float32] | None = None) -> Path:
    """Write a rendered image: linear for EXR/HDR, tone-mapped sRGB for PNG/JPEG/TIFF.

    Parameters
    ----------
    result : RenderResult
    path : path
        Its extension picks the format.
    exposure : float
        Stops, for PNG/JPEG/TIFF.
    overwrite : bool
    shown : (H, W, C) float32, optional
        ``display(result.image, exposure)`` when the caller has it already
        (a turntable computes it once for the frame and the GIF).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ImageIOError
        (or :class:`envmap.OutputExistsError`) when the file cannot be written.
    """
    from ..io import write_image

    path = Path(path)
    _check_target(path, overwrite, result.has_alpha)
    pixels = result.image
    if path.suffix.lower() in DISPLAY_EXTENSIONS:
        pixels = display(pixels, exposure, alpha=result.has_alpha) if shown is None else shown
    names = ("R", "G", "B", "A") if result.has_alpha else ("R", "G", "B")
    write_image(path, pixels, channel_names=names, overwrite=overwrite,
                metadata={"ImageDescription": _description(result)})
    return path


def _description(result: RenderResult) -> str:
    camera = result.camera
    view = f"fov {camera.fov:g}" if camera.perspective else f"ortho {camera.ortho:g}"
    eye = ",".join(f"{v:.6g}" for v in camera.eye)
    fwd = ",".join(f"{v:.6g}" for v in camera.forward)
    return (f"envmap render: {result.mode} mode, supersample {result.supersample}, {view}, "
            f"eye {eye}, forward {fwd}")


def render_file(mesh_path: Any, env_path: Any, out_path: str | os.PathLike[str], *,
                layout: str | None = None, exposure: float = 0.0, overwrite: bool = False,
                **options: Any) -> RenderResult:
    """Render ``mesh_path`` under ``env_path`` and write ``out_path``.

    Parameters
    ----------
    mesh_path, env_path
        Files (or anything :func:`envmap.render.render` accepts).
    out_path : path
        Output image; its extension picks the format (see the module notes).
    layout : str, optional
        Layout of the environment file (``--from``).
    exposure : float
        Exposure in stops for PNG/JPEG/TIFF output.
    overwrite : bool
        Replace an existing output.
    **options
        Everything else :func:`envmap.render.render` takes (``spp`` and
        ``size`` as deprecated names of ``supersample`` and ``resolution``).

    Returns
    -------
    RenderResult

    Raises
    ------
    ResourceError
        When the render and its output would not fit in memory (before any
        work).
    EnvmapError
        (subclasses) as for :func:`envmap.render.render`, and for an output
        that cannot be written.
    """
    from .renderer import render

    options = resolve_aliases(options)
    out = Path(out_path)
    shading = _shading(options)
    _check_target(out, overwrite, shading.transparent)
    _check_memory(options, shading)
    result = render(mesh_path, env_path, layout=layout, **options)
    write_result(result, out, exposure=exposure, overwrite=overwrite)
    return result


# --- turntables ----------------------------------------------------------------------


def frame_paths(pattern: str | os.PathLike[str], frames: int) -> list[Path]:
    """The file of every frame: the pattern's token replaced by the zero-padded number.

    ``{frame}`` pads to at least 3 digits (more if ``frames`` needs them); a
    run of ``#`` pads to its length.

    Parameters
    ----------
    pattern : path
    frames : int

    Returns
    -------
    list of Path
        ``frames`` paths.

    Raises
    ------
    RenderError
        When the pattern holds no token, or more than one.
    """
    text = str(pattern)
    tokens = text.count(FRAME_TOKEN) + len(_HASHES.findall(text))
    if tokens != 1:
        raise RenderError(
            f"{text}: a turntable output needs exactly one frame-number token ({FRAME_TOKEN} or "
            f"a run of #), e.g. turntable_{FRAME_TOKEN}.png; found {tokens}")
    if FRAME_TOKEN in text:
        width = max(3, len(str(frames - 1)))
        return [Path(text.replace(FRAME_TOKEN, f"{i:0{width}d}")) for i in range(frames)]
    match = _HASHES.search(text)
    if match is None:                       # pragma: no cover - counted above
        raise RenderError(f"{text}: no frame-number token")
    width = max(len(match.group(0)), len(str(frames - 1)))
    return [Path(text[:match.start()] + f"{i:0{width}d}" + text[match.end():])
            for i in range(frames)]


def animation_path(pattern: str | os.PathLike[str]) -> Path:
    """The animated preview of a turntable: the pattern without its token, as ``.gif``.

    ``out/knot_{frame}.exr`` gives ``out/knot.gif``; ``{frame}.png`` gives
    ``turntable.gif``.

    Parameters
    ----------
    pattern : path

    Returns
    -------
    Path
    """
    path = Path(str(pattern))
    stem = path.name[: -len(path.suffix)] if path.suffix else path.name
    stem = _HASHES.sub("", stem.replace(FRAME_TOKEN, ""))
    stem = stem.strip("._- ") or "turntable"
    return path.with_name(stem + ".gif")


def _shading(options: dict[str, Any]) -> ShadingOptions:
    """The checked shading options among ``options`` (camera options and ``ball_size`` aside)."""
    return check_options(**{key: value for key, value in options.items()
                            if key not in CAMERA_OPTIONS and key != "ball_size"})


def _check_memory(options: dict[str, Any], shading: ShadingOptions) -> None:
    """Refuse, before any work, a render whose image and output copies would not fit."""
    if options.get("camera") is None:
        resolution = options.get("resolution")
        resolution = check_resolution(DEFAULT_RESOLUTION if resolution is None else resolution)
    else:
        resolution = options["camera"].resolution
    check_render_memory(resolution, shading, output_copies=OUTPUT_COPIES)


def render_turntable(mesh_path: Any, env_path: Any, pattern: str | os.PathLike[str],
                     frames: int, *, layout: str | None = None, exposure: float = 0.0,
                     overwrite: bool = False, gif: bool = True,
                     progress: Progress | None = None,
                     ball_size: int | None = None, **options: Any) -> dict[str, Any]:
    """Render a turntable: ``frames`` views turning about +Y, one file each, plus a GIF.

    Parameters
    ----------
    mesh_path, env_path, layout, exposure, overwrite
        As for :func:`render_file`.
    pattern : path
        Output files, with a frame token (see :func:`frame_paths`).
    frames : int
        Number of frames (at least 1), evenly spaced over a full turn.
    gif : bool
        Also write the animated preview (:func:`animation_path`).
    progress : callable, optional
        ``progress(done, total)`` after each frame: frames written so far,
        and ``frames``.
    ball_size : int, optional
        Mirror-ball size for ``spheremap`` mode.
    **options
        Camera and shading options of :func:`envmap.render.render` (``spp``
        and ``size`` as deprecated names of ``supersample`` and
        ``resolution``).

    Returns
    -------
    dict
        ``frames`` (list of Path), ``gif`` (Path or None), ``seconds_per_frame``,
        ``first`` (the first frame's :class:`RenderResult`).

    Raises
    ------
    ResourceError
        When a frame and its output would not fit in memory (before any work).
    """
    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise RenderError(f"`frames` must be a positive integer; got {frames!r}")
    frames = int(frames)
    options = resolve_aliases(options)
    shading = _shading(options)
    camera_options = {key: options[key] for key in CAMERA_OPTIONS if key in options}
    _check_memory(options, shading)
    paths = frame_paths(pattern, frames)
    gif_path = animation_path(pattern) if gif else None
    from ..io import check_targets

    for path in paths:
        _check_target(path, overwrite, shading.transparent)
    if gif_path is not None:
        check_targets(paths + [gif_path], overwrite=overwrite)

    mesh = as_mesh(mesh_path)
    env = checked_environment(as_environment(env_path, layout))
    unit, world, centre = resolve_camera(mesh, **camera_options)
    world_centre = mesh.from_unit(centre)
    shown: list[NDArray[np.uint8]] = []
    first = None
    start = time.perf_counter()
    for i, path in enumerate(paths):
        angle = 360.0 * i / frames
        frame_unit = unit.rotated(angle, centre)
        frame_world = world.rotated(angle, world_centre) if np.all(np.isfinite(world.eye)) else world
        result = draw(mesh, env, frame_unit, frame_world, shading, ball_size=ball_size)
        # the display image, once for the frame and the GIF
        displayed = None
        if gif_path is not None or path.suffix.lower() in DISPLAY_EXTENSIONS:
            displayed = display(result.image, exposure, alpha=result.has_alpha)
        write_result(result, path, exposure=exposure, overwrite=overwrite, shown=displayed)
        if gif_path is not None:
            shown.append(gif_frame(result, exposure, displayed))
        if first is None:
            first = result
        if progress is not None:
            progress(i + 1, frames)
    seconds = (time.perf_counter() - start) / frames
    if gif_path is not None:
        write_gif(gif_path, shown, overwrite=overwrite)
    return {"frames": paths, "gif": gif_path, "seconds_per_frame": seconds, "first": first}


def gif_frame(result: RenderResult, exposure: float,
               shown: NDArray[np.float32] | None = None) -> NDArray[np.uint8]:
    """8-bit sRGB frame for the GIF; transparent pixels over :data:`TRANSPARENT_MATTE`.

    ``shown`` is ``display(result.image, exposure)`` if already computed.
    """
    from ..io import linear_to_srgb

    if shown is None:
        shown = display(result.image, exposure, alpha=result.has_alpha)
    if result.has_alpha:
        colour, alpha = shown[..., :3], shown[..., 3:]
        shown = colour + (1.0 - alpha) * np.float32(TRANSPARENT_MATTE)
    encoded = linear_to_srgb(np.clip(shown, 0.0, 1.0))
    return np.rint(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


GIF_COLOURS = 256
"""Palette entries of each GIF frame."""


def write_gif(path: Path, frames: list[NDArray[np.uint8]], *, overwrite: bool = False,
              fps: int = GIF_FPS) -> Path:
    """Write 8-bit RGB frames as a looping animated GIF, atomically (Pillow)."""
    from PIL import Image

    from ..io import check_targets, staged_files

    check_targets([path], overwrite=overwrite)
    # each frame's own 256-colour palette by fast octree quantisation: Pillow's default for
    # RGB frames (median cut) took 5 s for 36 frames of 512 x 512, this 0.2 s
    images = [Image.fromarray(frame, "RGB").quantize(GIF_COLOURS, method=Image.Quantize.FASTOCTREE)
              for frame in frames]
    with staged_files([path]) as (temporary,):
        images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(1, round(1000 / fps)), loop=0)
    return path

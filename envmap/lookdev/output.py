"""Look-development renders to files: one view, or a turntable with its animated preview."""

from __future__ import annotations

import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import RenderError
from ..render.output import (
    DISPLAY_EXTENSIONS,
    Progress,
    animation_path,
    check_output,
    frame_paths,
    gif_frame,
    write_gif,
    write_result,
)
from ..render.renderer import RenderResult
from ..render.tonemap import display
from .frame import (
    VIEW_OPTIONS,
    check_frame_memory,
    draw,
    prepared_scene,
    scene_camera,
    view_resolution,
)
from .scene import Scene

__all__ = ["render_scene_file", "render_scene_turntable"]


def _transparent(scene: Scene, options: dict[str, Any]) -> bool:
    background = options.get("background")
    background = scene.camera.get("background", "env") if background is None else background
    return isinstance(background, str) and background == "transparent"


def render_scene_file(scene: Scene | Any, out_path: str | os.PathLike[str], *,
                      exposure: float | None = None, overwrite: bool = False,
                      **options: Any) -> RenderResult:
    """Render a scene and write the image (linear EXR, or a tone-mapped PNG/JPEG/TIFF).

    Parameters
    ----------
    scene : Scene or path
    out_path : path
    exposure : float, optional
        Stops, for PNG/JPEG/TIFF (default: the scene's ``[camera]`` exposure, else 0).
    overwrite : bool
    **options
        The view options of :func:`envmap.lookdev.render_scene`.

    Returns
    -------
    RenderResult
    """
    from .frame import render_scene
    from .scene import load_scene

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    check_output(out_path, transparent=_transparent(scene, options))
    result = render_scene(scene, **options)
    write_result(result, out_path, exposure=_exposure(scene, exposure), overwrite=overwrite)
    return result


def _exposure(scene: Scene, exposure: float | None) -> float:
    """The exposure asked for, else the scene's, else 0 stops."""
    return float(scene.camera.get("exposure", 0.0) if exposure is None else exposure)


def render_scene_turntable(scene: Scene | Any, pattern: str | os.PathLike[str], frames: int, *,
                           exposure: float | None = None, overwrite: bool = False, gif: bool = True,
                           progress: Progress | None = None, **options: Any) -> dict[str, Any]:
    """Render ``frames`` views of a scene turning about +Y, one file each, and a GIF.

    The scene is prepared once (meshes, textures, lighting, the shadow
    texture and the mirrored geometry); each frame is one :func:`draw`.

    Parameters
    ----------
    scene : Scene or path
    pattern : path
        Output files with a frame token (see :func:`envmap.render.output.frame_paths`).
    frames : int
    exposure, overwrite
        As for :func:`render_scene_file`.
    gif : bool
        Also write the animated preview.
    progress : callable, optional
        ``progress(done, total)`` after each frame.
    **options
        View options of :func:`envmap.lookdev.render_scene`.

    Returns
    -------
    dict
        ``frames`` (list of Path), ``gif`` (Path or None), ``seconds_per_frame``,
        ``first`` (the first frame's RenderResult).
    """
    from .scene import load_scene

    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise RenderError(f"`frames` must be a positive integer; got {frames!r}")
    frames = int(frames)
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    unknown = sorted(set(options) - set(VIEW_OPTIONS) - {"supersample", "background"})
    if unknown:
        raise RenderError(f"unknown option(s) {', '.join(unknown)}")
    paths = frame_paths(pattern, frames)
    gif_path = animation_path(pattern) if gif else None
    transparent = _transparent(scene, options)
    for path in paths:
        check_output(path, transparent=transparent)
    from ..io import check_targets

    check_targets(paths + ([gif_path] if gif_path is not None else []), overwrite=overwrite)
    k = options.get("supersample") or scene.camera.get("supersample", 1)
    check_frame_memory(view_resolution(scene, options.get("resolution")), k)  # before preparing
    prepared = prepared_scene(scene)
    camera, centre = scene_camera(prepared, **{k: v for k, v in options.items() if k in VIEW_OPTIONS})
    background = options.get("background") or scene.camera.get("background", "env")
    exposure = _exposure(scene, exposure)
    shown: list[NDArray[np.uint8]] = []
    first = None
    start = time.perf_counter()
    # each frame's file is encoded on a second thread while the next frame is drawn (the
    # draw's NumPy stages leave a core free); one write is in flight at a time, and its
    # errors surface at the next frame
    with ThreadPoolExecutor(max_workers=1) as writer:
        pending: Future[Path] | None = None
        for i, path in enumerate(paths):
            result = draw(prepared, camera.rotated(360.0 * i / frames, centre), k, background)
            displayed = None
            if gif_path is not None or path.suffix.lower() in DISPLAY_EXTENSIONS:
                displayed = display(result.image, exposure, alpha=result.has_alpha)
            if gif_path is not None:
                shown.append(gif_frame(result, exposure, displayed))
            if pending is not None:
                pending.result()
            pending = writer.submit(write_result, result, path, exposure=exposure,
                                    overwrite=overwrite, shown=displayed)
            first = first or result
            if progress is not None:
                progress(i + 1, frames)
        if pending is not None:
            pending.result()
    seconds = (time.perf_counter() - start) / frames
    if gif_path is not None:
        write_gif(gif_path, shown, overwrite=overwrite)
    return {"frames": paths, "gif": gif_path, "seconds_per_frame": seconds, "first": first,
            "path": Path(paths[0])}

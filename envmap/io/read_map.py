"""Reading whole environment maps: one file or six face files, with their layout found."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..conventions import FACE_TOKEN, LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE
from ..environment import EnvironmentMap
from ..errors import ImageIOError, LayoutError
from ..projections import LAYOUT_NAMES, get_projection
from ..projections.presets import get_preset
from ..projections.registry import aspect_summary, layout_for_aspect
from ._formats import CUBE_EXTENSIONS
from ._read import ImageData, read_image

__all__ = ["read", "detect_layout"]


def detect_layout(shape: tuple[int, ...], source: str = "image") -> str:
    """Layout implied by an image's aspect ratio (2:1, 4:3, 3:4, 6:1 or 1:6).

    Raises
    ------
    LayoutError
        For a square image (mirror ball or angular map: ambiguous) or any
        other aspect ratio.
    """
    height, width = int(shape[0]), int(shape[1])
    if height == width:
        raise LayoutError(
            f"{source}: a square {width}x{height} image may be a mirror ball or an angular map; "
            "name it with --from mirrorball|angular (layout=...)"
        )
    name = layout_for_aspect(width, height)
    if name is not None:
        return name
    raise LayoutError(
        f"{source}: cannot tell the layout of a {width}x{height} image; expected an aspect "
        f"ratio of {aspect_summary()} or 1:1 with --from"
    )


def read(
    path: str | Path,
    layout: str | None = None,
    *,
    preset: str | None = None,
    linear: bool | None = None,
) -> EnvironmentMap:
    """Read an environment map.

    Parameters
    ----------
    path : str or Path
        An image file, or for six face files a pattern with ``{face}``
        (``sky_{face}.exr`` reads ``sky_px.exr`` ... ``sky_nz.exr``).
    layout : str, optional
        The file's layout.  By default: the layout envmap recorded when it
        wrote the file, else the OpenEXR ``envmap`` attribute (latlong, or
        cube = ``vstrip``), else the aspect ratio.  Square images need it.
    preset : str, optional
        Face convention of strips and faces; default: recorded, else ``openexr``.
    linear : bool, optional
        Treat 8/16-bit files as linear instead of sRGB.

    Returns
    -------
    EnvironmentMap
        float32 linear pixels with associated alpha.

    Raises
    ------
    ImageIOError
        The file is missing, unreadable or not an image.
    LayoutError
        The image does not fit the layout, or its layout cannot be told.
    """
    path_text = str(path)
    if Path(path_text).is_dir():
        raise ImageIOError(f"{path_text}: cannot read image: expected a file, found a directory")
    if layout is not None and layout not in LAYOUT_NAMES:
        get_projection(layout)
    if FACE_TOKEN in path_text and layout not in (None, "faces"):
        raise LayoutError(
            f"{path_text}: a {FACE_TOKEN} pattern names six face files (layout 'faces'); "
            f"got layout {layout!r}"
        )
    if Path(path_text).suffix.lower() in CUBE_EXTENSIONS:
        return _read_cube(Path(path_text), layout, preset)
    if FACE_TOKEN in path_text or layout == "faces":
        return _read_faces(path_text, preset, linear)
    data = read_image(Path(path_text), linear=linear)
    recorded = data.metadata.get(LAYOUT_ATTRIBUTE)
    if layout is None:
        if recorded in LAYOUT_NAMES and recorded != "faces":
            layout = recorded
        elif data.envmap_attribute == "latlong":
            layout = "latlong"
        elif data.envmap_attribute == "cube":
            layout, preset = "vstrip", preset or "openexr"
        else:
            layout = detect_layout(data.pixels.shape, path_text)
    if preset is None:
        recorded_preset = data.metadata.get(PRESET_ATTRIBUTE)
        preset = recorded_preset if recorded_preset in _known_presets() else "openexr"
    get_projection(layout, preset).check_shape(data.pixels.shape, path_text)
    metadata = {k: v for k, v in data.metadata.items()
                if k not in (LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE)}
    return EnvironmentMap(data.pixels, layout, preset, tuple(data.channel_names),
                          data.alpha_channel, metadata, path_text, data.source_dtype)


def _read_cube(path: Path, layout: str | None, preset: str | None) -> EnvironmentMap:
    """A DDS or KTX2 cube's level 0 as a ``faces`` map with the GL preset (its layout)."""
    from .dds import read_dds
    from .ktx2 import Ktx2Cube, read_ktx2

    if layout not in (None, "faces") or (preset is not None and not get_preset(preset).gl_table):
        raise LayoutError(f"{path}: a {path.suffix} cube holds faces in the GL table's order "
                          f"(layout 'faces', a GL-table preset such as gl); got layout "
                          f"{layout!r}, preset {preset!r}")
    is_dds = path.suffix.lower() == ".dds"
    cube = read_dds(path) if is_dds else read_ktx2(path)
    recorded = cube.metadata if isinstance(cube, Ktx2Cube) else {}   # DDS carries none
    if preset is None:
        preset = recorded.get(PRESET_ATTRIBUTE, "gl")
        if preset not in _known_presets() or not get_preset(preset).gl_table:
            preset = "gl"
    rgba = cube.levels[0]
    alpha = rgba[..., 3:]
    names: tuple[str, ...]
    if np.all(alpha == 1.0):
        pixels, names, alpha_channel = rgba[..., :3], ("R", "G", "B"), None
    else:  # associated in memory, as every map envmap holds
        with np.errstate(invalid="ignore", over="ignore"):    # inf x 0 is NaN, as stored
            pixels = np.concatenate([rgba[..., :3] * alpha, alpha], axis=-1)
        names, alpha_channel = ("R", "G", "B", "A"), 3
    metadata = {"envmap:mip_levels": len(cube.levels)}
    return EnvironmentMap(np.ascontiguousarray(pixels), "faces", preset, names, alpha_channel,
                          metadata, str(path), cube.dtype)


def _known_presets() -> tuple[str, ...]:
    from ..projections.presets import PRESETS

    return tuple(PRESETS)


def _read_faces(pattern: str, preset: str | None, linear: bool | None) -> EnvironmentMap:
    if FACE_TOKEN not in pattern:
        raise LayoutError(
            f"{pattern}: layout 'faces' needs a file-name pattern with a {FACE_TOKEN} token, "
            "e.g. sky_{face}.exr"
        )
    names = get_preset(preset or "openexr").face_names
    faces = []
    first: ImageData | None = None
    dtypes: dict[str, None] = {}
    for name in names:
        face_path = pattern.replace(FACE_TOKEN, name)
        data = read_image(Path(face_path), linear=linear)
        height, width = data.pixels.shape[:2]
        if height != width:
            raise LayoutError(f"{face_path}: expected a square cube face; found {width}x{height}")
        if first is None:
            first = data
        elif data.pixels.shape != first.pixels.shape:
            raise LayoutError(
                f"{face_path}: expected {first.pixels.shape[1]}x{first.pixels.shape[0]} with "
                f"{first.pixels.shape[2]} channels like the other faces; found "
                f"{width}x{height} with {data.pixels.shape[2]}"
            )
        faces.append(data.pixels)
        dtypes[data.source_dtype] = None
    assert first is not None  # a preset names six faces
    if preset is None:
        recorded = first.metadata.get(PRESET_ATTRIBUTE)
        preset = recorded if recorded in _known_presets() else "openexr"
    metadata = {k: v for k, v in first.metadata.items()
                if k not in (LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE)}
    return EnvironmentMap(np.stack(faces), "faces", preset, tuple(first.channel_names),
                          first.alpha_channel, metadata, pattern, "/".join(dtypes))

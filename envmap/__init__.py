"""envmap: convert, inspect and preview environment maps.

Layouts: ``latlong``, ``mirrorball``, ``angular``, ``faces``, ``hcross``,
``vcross``, ``hstrip``, ``vstrip``.  The frame is right-handed with +Y up;
see docs/conventions.md.

Importing envmap does not import numba: kernels are compiled (and cached)
the first time a conversion needs them.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

from .convert import QUALITY_LEVELS, check_convert, convert, natural_size, sample
from .environment import EnvironmentMap
from .errors import EnvmapError, EnvmapWarning, ImageIOError, LayoutError, OutputExistsError
from .io.read_map import detect_layout, read
from .io.write_map import write
from .projections import LAYOUT_NAMES, LAYOUTS, LayoutName, get_projection
from .projections.presets import PRESETS, PresetName
from .projections.spheremap import sphere_map_uv, sphere_map_uv_reflect
from .rotation import rotation_matrix
from .sampling.quality import FILTERS, NAN_POLICIES, FilterName, NanPolicyName, QualityName

try:
    __version__ = version("envmap")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "EnvironmentMap",
    "read",
    "write",
    "convert",
    "check_convert",
    "sample",
    "natural_size",
    "QUALITY_LEVELS",
    "detect_layout",
    "texel_directions",
    "solid_angles",
    "get_projection",
    "rotation_matrix",
    "sphere_map_uv",
    "sphere_map_uv_reflect",
    "render_mesh",
    "LAYOUT_NAMES",
    "LAYOUTS",
    "FILTERS",
    "NAN_POLICIES",
    "LayoutName",
    "PresetName",
    "QualityName",
    "FilterName",
    "NanPolicyName",
    "PRESETS",
    "EnvmapError",
    "EnvmapWarning",
    "ImageIOError",
    "LayoutError",
    "OutputExistsError",
]


def __getattr__(name: str):
    """``envmap.render`` (the renderer package) and ``envmap.pipeline``, imported on use."""
    if name in ("render", "pipeline"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'envmap' has no attribute {name!r}")


def render_mesh(mesh: Any, env: Any, **options: Any) -> Any:
    """Render a mesh as a mirror under an environment map (see :func:`envmap.render.render`).

    Parameters
    ----------
    mesh : str, Path or Mesh
        A mesh file (OBJ, PLY, STL, OFF, glTF/GLB) or a loaded mesh.
    env : str, Path, EnvironmentMap or (H, W, C) array
        The environment.
    **options
        As :func:`envmap.render.render` takes them (camera, resolution,
        supersample, mode, background...).

    Returns
    -------
    RenderResult
        The image and the per-pixel buffers.
    """
    from .render.renderer import render

    return render(mesh, env, **options)


def texel_directions(layout: str, size: int, preset: str = "openexr"):
    """Direction of every texel centre of a layout at a size.

    Returns
    -------
    dirs : (H, W, 3) float32
        Unit directions; (6, N, N, 3) for ``faces``.
    valid : (H, W) bool
        False off the disk and in the empty cells of crosses.
    """
    projection = get_projection(layout, preset)
    dirs, valid = projection.texel_directions(projection.image_shape(size))
    if layout == "faces":
        return dirs.reshape(6, size, size, 3), valid.reshape(6, size, size)
    return dirs, valid


def solid_angles(layout: str, size: int, preset: str = "openexr"):
    """(H, W) float64 solid angle of every texel of a layout (sums to 4 pi)."""
    projection = get_projection(layout, preset)
    omega = projection.solid_angles(projection.image_shape(size))
    return omega.reshape(6, size, size) if layout == "faces" else omega

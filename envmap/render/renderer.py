"""The preview renderer's entry point: :func:`render` a mirror mesh under an environment.

Stages (each a named function; shapes in comments):

1. inputs: :func:`as_mesh` and :func:`as_environment` accept arrays or paths;
2. camera: :func:`resolve_camera` turns the camera options into a
   :class:`Camera` in the mesh's unit frame;
3. raster setup: :func:`envmap.render.raster.prepare` projects, clips and
   bins the triangles;
4. shading: ``spheremap`` mode first makes a mirror-ball version of the
   environment at the size the view needs (:func:`sphere_map_inputs`); then
   :func:`envmap.render._shade_kernels.render_bands` rasterizes, shades the
   covered samples and box-filters the image.

Environment mapping assumes everything the mirror reflects is infinitely
far away. A reflected ray that would hit the mesh itself (in a concave part)
still takes the environment's value along its direction: the mesh never
reflects itself. :func:`envmap.render.analysis.self_reflection_mask`
measures how many pixels that affects.
"""

from __future__ import annotations

import math
import os
import threading
import time
import warnings
import weakref
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..environment import EnvironmentMap
from ..errors import RenderError
from ..io.read_map import detect_layout
from .camera import DEFAULT_ORBIT, Camera, CameraError
from .mesh import Mesh, as_mesh
from .options import (
    BACKFACE_MODES,
    BACKGROUND_COLOUR,
    BACKGROUND_ENV,
    BACKGROUND_TRANSPARENT,
    BACKGROUNDS,
    DEFAULT_RESOLUTION,
    MAX_BALL_SIZE,
    MODES,
    check_memory,
    check_resolution,
    check_supersample,
    resolve_aliases,
    spp_grid,
)
from .raster import Scratch, prepare, unit_camera

__all__ = ["render", "draw", "check_options", "checked_environment", "ShadingOptions",
           "RenderResult", "RenderError", "resolve_camera", "as_environment", "parse_background",
           "spp_grid", "MODES", "BACKGROUNDS", "sphere_map_inputs", "ball_size_for_view",
           "check_render_memory", "render_kernel"]

ACC_PAD = 16
"""Rows of float32 per worker in the shading kernel's accumulator (>= 64 bytes apart)."""

MIN_BALL_SIZE = 16
"""Smallest mirror ball made for ``spheremap`` mode (the largest is ``MAX_BALL_SIZE``)."""

Mode = Literal["reflect", "spheremap"]


@dataclass(frozen=True, eq=False)
class RenderResult:
    """A rendered image.

    Attributes
    ----------
    image : (H, W, 3) or (H, W, 4) float32
        Linear colour. With ``background="transparent"`` a fourth channel
        holds alpha and the colour is premultiplied by it.
    coverage : (H, W) float32
        Fraction of each pixel's samples that see the mesh.
    camera : Camera
        The camera used, in world coordinates.
    mode : str
        ``reflect`` or ``spheremap``.
    supersample : int
        k: the image was sampled on a k x k grid per pixel.
    ball_size : int or None
        Edge of the mirror ball made for ``spheremap`` mode.
    timings : dict
        Seconds spent in each stage (``setup``, ``spheremap``, ``shade``).
    clipped : int
        Triangles that needed clipping against the near plane or guard band.
    """

    image: NDArray[np.float32]
    coverage: NDArray[np.float32]
    camera: Camera
    mode: str
    supersample: int
    ball_size: int | None = None
    timings: dict[str, float] = field(default_factory=dict)
    clipped: int = 0

    @property
    def has_alpha(self) -> bool:
        """Whether :attr:`image` carries an alpha channel."""
        return self.image.shape[2] == 4

    @property
    def spp(self) -> int:
        """Deprecated: samples per pixel, ``supersample ** 2``."""
        warnings.warn("`RenderResult.spp` is deprecated; use `supersample` (k, with k x k "
                      "samples per pixel)", DeprecationWarning, stacklevel=2)
        return self.supersample * self.supersample


# --- inputs ---------------------------------------------------------------------


def as_environment(env: Any, layout: str | None = None) -> EnvironmentMap:
    """An :class:`EnvironmentMap` from a map, a path or an (H, W, C) array.

    Parameters
    ----------
    env : EnvironmentMap, path or (H, W, C) / (6, N, N, C) array_like
        The environment.
    layout : str, optional
        The layout of a path or an array; an array's layout is otherwise
        told by its aspect ratio.

    Returns
    -------
    EnvironmentMap

    Raises
    ------
    RenderError
        For a map whose layout contradicts ``layout``, or an array that is no image.
    """
    if isinstance(env, EnvironmentMap):
        if layout is not None and layout != env.layout:
            raise RenderError(f"`layout` {layout!r} contradicts the map's layout {env.layout!r}")
        return env
    if isinstance(env, (str, os.PathLike)):
        from ..io.read_map import read

        return read(Path(os.fspath(env)), layout=layout)
    array = np.asarray(env)
    if array.ndim not in (2, 3, 4):
        raise RenderError(f"`env` must be an EnvironmentMap, a path or an image array; "
                          f"got an array of shape {array.shape}")
    if layout is None:
        layout = "faces" if array.ndim == 4 else detect_layout(array.shape, "env")
    return EnvironmentMap.from_array(array, layout)


def parse_background(background: Any) -> tuple[int, NDArray[np.float64]]:
    """(kernel code, (3,) colour) of ``"env"``, ``"transparent"`` or an R,G,B colour.

    Parameters
    ----------
    background : str or (3,) array_like
        ``"env"``, ``"transparent"``, ``"R,G,B"`` or three numbers.

    Returns
    -------
    code : int
        :data:`BACKGROUND_ENV`, :data:`BACKGROUND_TRANSPARENT` or :data:`BACKGROUND_COLOUR`.
    colour : (3,) float64
        The linear colour (zeros unless ``code`` is :data:`BACKGROUND_COLOUR`).

    Raises
    ------
    RenderError
        For anything else.
    """
    if isinstance(background, str):
        if background == "env":
            return BACKGROUND_ENV, np.zeros(3)
        if background == "transparent":
            return BACKGROUND_TRANSPARENT, np.zeros(3)
        parts = background.split(",")
    else:
        parts = list(np.asarray(background, dtype=object).reshape(-1))
    try:
        colour = np.array([float(p) for p in parts], dtype=np.float64)
    except (TypeError, ValueError):
        colour = np.zeros(0)
    if colour.shape != (3,) or not np.all(np.isfinite(colour)):
        raise RenderError(f"`background` must be 'env', 'transparent' or a linear colour R,G,B; "
                          f"got {background!r}")
    return BACKGROUND_COLOUR, colour


def _colour(value: Any, name: str) -> NDArray[np.float64]:
    colour = np.asarray(value, dtype=np.float64).reshape(-1)
    if colour.shape == (1,):
        colour = np.repeat(colour, 3)
    if colour.shape != (3,) or not np.all(np.isfinite(colour)):
        raise RenderError(f"`{name}` must be a linear colour R,G,B; got {value!r}")
    return colour


def _channels(env: EnvironmentMap) -> tuple[NDArray[np.int64], int]:
    """(3,) channels giving R, G, B, and the alpha channel (-1 if none)."""
    alpha = -1 if env.alpha_channel is None else int(env.alpha_channel)
    colour = [c for c in range(env.channels) if c != alpha]
    if not colour:
        raise RenderError("the environment has only an alpha channel; nothing to reflect")
    names = [env.channel_names[c] if c < len(env.channel_names) else "" for c in colour]
    if all(n in names for n in ("R", "G", "B")):
        picked = [colour[names.index(n)] for n in ("R", "G", "B")]
    elif len(colour) >= 3:
        picked = colour[:3]
    else:
        picked = [colour[0]] * 3
    return np.array(picked, np.int64), alpha


# --- camera ------------------------------------------------------------------------


def resolve_camera(
    mesh: Mesh,
    *,
    resolution: Sequence[int] | None = None,
    camera: Camera | None = None,
    eye: ArrayLike | None = None,
    target: ArrayLike | None = None,
    up: ArrayLike | None = None,
    orbit: Sequence[float] | None = None,
    fov: float | None = None,
    ortho: float | None = None,
    size: Sequence[int] | None = None,
) -> tuple[Camera, Camera, NDArray[np.float64]]:
    """The camera in the mesh's unit frame, the same camera in world coordinates,
    and the point it turns about in a turntable (unit frame).

    One of: ``camera`` (a world :class:`Camera`); ``eye`` and ``target``
    (and ``up``, default +Y); ``orbit`` = (azimuth, elevation[, distance])
    about ``target`` (default: the centre of the mesh's bounds); or nothing,
    which frames the mesh's bounding sphere from :data:`DEFAULT_ORBIT`.

    The turntable centre is ``target`` when given, else the centre of the
    mesh's bounds (also for a ready ``camera``).

    Parameters
    ----------
    mesh : Mesh
    resolution : (width, height), optional
        Image size in pixels (default 512 x 512; ignored with ``camera``).
    camera, eye, target, up, orbit, fov, ortho
        As for :func:`render`.
    size : (width, height), optional
        Deprecated name of ``resolution``.

    Returns
    -------
    unit : Camera
        In the mesh's unit frame.
    world : Camera
        In world coordinates.
    centre : (3,) float64
        The turntable centre, in the unit frame.
    """
    if size is not None:
        resolution = resolve_aliases({"size": size, "resolution": resolution})["resolution"]
    resolution = check_resolution(DEFAULT_RESOLUTION if resolution is None else resolution)
    if camera is not None:
        if any(v is not None for v in (eye, target, up, orbit, fov, ortho)):
            raise RenderError("`camera` already fixes the view; do not also give eye, target, "
                              "up, orbit, fov or ortho")
        world = camera
        return unit_camera(mesh, world), world, np.zeros(3)
    if eye is not None and orbit is not None:
        raise RenderError("give either an eye position (eye, target, up) or an orbit, not both")
    if eye is not None:
        if target is None:
            raise RenderError("an eye position needs a target to look at (target=X,Y,Z)")
        world = Camera.look_at(eye, target, (0.0, 1.0, 0.0) if up is None else up,
                               resolution=resolution, fov=fov, ortho=ortho)
        return unit_camera(mesh, world), world, mesh.to_unit(target)
    if up is not None:
        raise RenderError("`up` is only used with an eye position (eye, target, up)")
    if target is not None and orbit is None:
        raise RenderError("a target alone does not place the camera; add an eye position or "
                          "an orbit")
    centre = np.zeros(3) if target is None else mesh.to_unit(target)
    if not np.all(np.isfinite(centre)):
        raise CameraError(f"the target {np.asarray(target).tolist()} is too far from the mesh")
    azimuth, elevation = DEFAULT_ORBIT
    distance = None
    if orbit is not None:
        values = [float(v) for v in orbit]
        if len(values) not in (2, 3):
            raise RenderError(f"`orbit` must be (azimuth, elevation[, distance]); got {orbit!r}")
        azimuth, elevation = values[0], values[1]
        if len(values) == 3:
            distance = values[2] / mesh.world_scale
    # the bounding sphere about the orbit centre, in the unit frame (radius 1 about the
    # bounds' centre, by construction of the frame)
    if target is None:
        radius = 1.0
    else:
        radius = float(np.max(np.linalg.norm(mesh.unit_vertices[mesh.used] - centre, axis=1)))
    unit_ortho = None
    if ortho is not None:
        unit_ortho = float(ortho) / mesh.world_scale
        if not (math.isfinite(unit_ortho) and unit_ortho > 0):
            raise CameraError(f"`ortho` must be a positive number; got {ortho!r}")
    unit = Camera.frame(centre, max(radius, 1e-12), azimuth=azimuth, elevation=elevation,
                        distance=distance, resolution=resolution, fov=fov, ortho=unit_ortho)
    world = Camera(mesh.from_unit(unit.eye), unit.forward, unit.right, unit.up, unit.width,
                   unit.height, unit.fov, None if unit.ortho is None else unit.ortho * mesh.world_scale)
    return unit, world, centre


# --- spheremap --------------------------------------------------------------------


def ball_size_for_view(camera: Camera, supersample: int) -> int:
    """Mirror-ball edge that matches the mesh's size in the image, in samples.

    In ``spheremap`` mode the ball's texels map to the screen about one to
    one over a sphere filling the mesh's bounding sphere, so the ball is
    made as large as that sphere's image (on the k x k sample grid, k =
    ``supersample``), within [:data:`MIN_BALL_SIZE`, :data:`MAX_BALL_SIZE`].
    ``camera`` is in the unit frame, where the bounding sphere has radius 1
    about the origin.

    Parameters
    ----------
    camera : Camera
        In the mesh's unit frame.
    supersample : int
        k.

    Returns
    -------
    int
    """
    focal = camera.focal(supersample)
    largest = max(camera.width, camera.height) * supersample
    if camera.perspective:
        distance = float(np.linalg.norm(camera.eye))
        if distance <= 1.0:
            diameter = float(largest)
        else:
            diameter = 2.0 * focal * math.tan(math.asin(1.0 / distance))
    else:
        diameter = 2.0 * focal
    diameter = min(diameter, float(largest))
    return int(min(max(math.ceil(diameter), MIN_BALL_SIZE), MAX_BALL_SIZE))


def sphere_map_inputs(env: EnvironmentMap, mesh: Mesh, camera: Camera, supersample: int,
                      ball_size: int | None = None
                      ) -> tuple[NDArray[np.float64], NDArray[np.float32]]:
    """Per-vertex sphere-map coordinates and the view's mirror ball.

    The coordinates are the ``(1 + n) / 2`` rule (:func:`envmap.sphere_map_uv`)
    of the eye-space vertex normals. The ball is the environment converted to
    a mirror ball seen by this camera (``rotate`` by the world-to-eye
    rotation), at :func:`ball_size_for_view`; it is prefiltered (convert's
    ``balanced`` quality) only when smaller than the map's natural mirror-ball
    size, where single bilinear taps would alias.

    Parameters
    ----------
    env : EnvironmentMap
    mesh : Mesh
    camera : Camera
        In the mesh's unit frame.
    supersample : int
        k (the ball's size is measured on the k x k sample grid).
    ball_size : int, optional
        The ball's edge instead of :func:`ball_size_for_view`.

    Returns
    -------
    texcoords : (V, 2) float64
    ball : (S, S, C) float32
    """
    from ..convert import convert, natural_size
    from ..projections.spheremap import sphere_map_uv

    eye_normals = mesh.normals @ camera.world_to_eye.T                     # (V, 3)
    st, valid = sphere_map_uv(eye_normals)                                 # (V, 2)
    st = np.where(valid[:, None], st, 0.5)
    size = ball_size or ball_size_for_view(camera, supersample)
    # prefilter (mip levels) only when the ball has fewer texels than the map can fill;
    # otherwise one bilinear tap per texel loses nothing and is some 20 times faster
    minifies = size < natural_size(env, "mirrorball")
    ball = convert(env, "mirrorball", size=size, rotate=camera.world_to_eye,
                   quality="balanced" if minifies else "fast")
    return np.ascontiguousarray(st), np.ascontiguousarray(ball.pixels, dtype=np.float32)


# --- render ----------------------------------------------------------------------


def _slots() -> int:
    from numba import get_num_threads

    return max(1, int(get_num_threads()))


def render_kernel() -> Any:
    """The compiled kernel doing most of a render's work (it imports numba).

    For telling a user, before a first render compiles it, why they wait
    (``envmap.kernels.jit.cache_is_warm``), and for finding where the
    renderer's kernels are cached.
    """
    from ._shade_kernels import render_bands

    return render_bands


def render(
    mesh: Any,
    env: Any,
    *,
    layout: str | None = None,
    resolution: Sequence[int] | None = None,
    camera: Camera | None = None,
    eye: ArrayLike | None = None,
    target: ArrayLike | None = None,
    up: ArrayLike | None = None,
    orbit: Sequence[float] | None = None,
    fov: float | None = None,
    ortho: float | None = None,
    supersample: int | None = None,
    mode: Mode = "reflect",
    background: Any = "env",
    tint: ArrayLike = (1.0, 1.0, 1.0),
    fresnel: float | None = None,
    backfaces: str = "shade",
    filter: str = "bilinear",
    ball_size: int | None = None,
    spp: int | None = None,
    size: Sequence[int] | None = None,
) -> RenderResult:
    """Render a mesh as a perfect mirror under an environment map.

    Parameters
    ----------
    mesh : Mesh, path, trimesh.Trimesh or (vertices, faces[, normals])
        The object. Files are read with :func:`envmap.render.load_mesh`.
    env : EnvironmentMap, path or array
        The environment, in any layout; arrays need ``layout`` unless their
        aspect ratio tells it.
    layout : str, optional
        Layout of ``env`` when it is a path or an array (``--from``).
    resolution : (width, height), optional
        Image size in pixels (default 512 x 512).
    camera : Camera, optional
        A ready camera (world coordinates). Otherwise:
    eye, target, up : (3,) array_like, optional
        Look from ``eye`` at ``target``; image right is
        ``normalize(forward x up)`` (``up`` defaults to +Y).
    orbit : (azimuth, elevation[, distance]), optional
        Orbit ``target`` (default: the centre of the mesh's bounds); angles in
        degrees (azimuth 0 on +Z, positive towards +X; elevation up), the
        distance in world units (default: frame the bounding sphere).
    fov : float, optional
        Vertical field of view in degrees (default 40).
    ortho : float, optional
        Orthographic camera showing ``ortho`` world units above the centre.
    supersample : int, optional
        k, from 1 (the default) to 16: each pixel is sampled on a regular
        k x k grid at the centres of its sub-squares, and the samples are
        averaged (box filter). 1 samples the pixel centre.
    mode : {"reflect", "spheremap"}
        ``reflect``: per-sample reflection ``r = d - 2 (d . n) n`` looked up in
        the environment's own layout. ``spheremap``: per-vertex ``(1 + n) / 2``
        coordinates interpolated and looked up in a mirror ball (exact only
        for orthographic views).
    background : "env", "transparent" or (R, G, B)
        What uncovered samples show: the environment along the view ray,
        nothing (the image gets an alpha channel), or a linear colour.
    tint : (R, G, B) or float
        Linear multiplier of the reflection.
    fresnel : float, optional
        Schlick's F0; without it the mirror reflects fully at every angle.
    backfaces : {"shade", "cull"}
        Triangles seen from behind show the inside of the mirror, or are skipped.
    filter : {"nearest", "bilinear", "bicubic"}
        Environment filter.
    ball_size : int, optional
        Override the mirror-ball size of ``spheremap`` mode.
    spp : int, optional
        Deprecated: samples per pixel, a perfect square k^2; use
        ``supersample=k``.
    size : (width, height), optional
        Deprecated name of ``resolution``.

    Returns
    -------
    RenderResult
        ``image`` (H, W, 3) or (H, W, 4) float32 and ``coverage`` (H, W)
        float32, for ``resolution`` = (W, H).

    Raises
    ------
    EnvmapError
        (subclasses) for unreadable files, bad options or an environment
        holding NaN or infinite values.
    ResourceError
        When the render would need more memory than is available (checked
        before anything is allocated).
    """
    if spp is not None or size is not None:
        given = {"spp": spp, "size": size, "supersample": supersample, "resolution": resolution}
        aliases = resolve_aliases({k: v for k, v in given.items() if v is not None})
        supersample, resolution = aliases.get("supersample"), aliases.get("resolution")
    options = check_options(mode=mode, filter=filter, backfaces=backfaces,
                            supersample=supersample, background=background, tint=tint,
                            fresnel=fresnel)
    if camera is None:
        resolution = check_resolution(DEFAULT_RESOLUTION if resolution is None else resolution)
        check_render_memory(resolution, options)
    mesh = as_mesh(mesh)
    env = checked_environment(as_environment(env, layout))
    unit, world, _ = resolve_camera(mesh, resolution=resolution, camera=camera, eye=eye,
                                    target=target, up=up, orbit=orbit, fov=fov, ortho=ortho)
    check_render_memory(unit.resolution, options, mesh=mesh, env=env)
    return draw(mesh, env, unit, world, options, ball_size=ball_size)


def check_render_memory(resolution: Sequence[int], options: ShadingOptions, *,
                        mesh: Mesh | None = None, env: EnvironmentMap | None = None,
                        output_copies: int = 0) -> int:
    """Refuse a render that would not fit in memory, before anything is allocated.

    Parameters
    ----------
    resolution : (width, height)
        Image size in pixels.
    options : ShadingOptions
        The render's checked options (supersampling, background, mode).
    mesh : Mesh, optional
        Counts the per-vertex and per-triangle buffers when given.
    env : EnvironmentMap, optional
        Its channel count sizes the mirror ball of ``spheremap`` mode.
    output_copies : int
        Image-sized copies made after the render (writing a file).

    Returns
    -------
    int
        Bytes needed (see :func:`envmap.render.options.render_memory`).

    Raises
    ------
    ResourceError
        Naming the resolution, the memory needed and the memory available.
    """
    channels = 4 if options.transparent else 3
    if env is not None:
        channels = max(channels, env.channels)
    return check_memory(resolution, options.supersample, channels=channels,
                        triangles=0 if mesh is None else len(mesh.faces),
                        vertices=0 if mesh is None else len(mesh.vertices),
                        spheremap=options.mode == "spheremap", output_copies=output_copies)


@dataclass(frozen=True)
class ShadingOptions:
    """Validated shading options of :func:`render` (see its parameters)."""

    mode: str
    filter: str
    backfaces: str
    supersample: int
    background_code: int
    background_colour: tuple[float, float, float]
    tint: tuple[float, float, float]
    fresnel: float | None

    @property
    def transparent(self) -> bool:
        """Whether the image gets an alpha channel."""
        return self.background_code == BACKGROUND_TRANSPARENT


def check_options(*, mode: str = "reflect", filter: str = "bilinear", backfaces: str = "shade",
                  supersample: int | None = None, background: Any = "env",
                  tint: ArrayLike = (1.0, 1.0, 1.0), fresnel: float | None = None,
                  spp: int | None = None) -> ShadingOptions:
    """Validate the shading options of :func:`render` (see its parameters).

    ``spp`` is the deprecated form of ``supersample`` (k^2 rather than k).

    Parameters
    ----------
    mode, filter, backfaces, supersample, background, tint, fresnel, spp
        As for :func:`render`.

    Returns
    -------
    ShadingOptions

    Raises
    ------
    RenderError
        Naming the option and what it accepts.
    ArgumentError
        For ``supersample`` outside 1..16.
    """
    from ..conventions import FILTER_CODES

    if spp is not None:
        supersample = resolve_aliases({"spp": spp, "supersample": supersample})["supersample"]

    if mode not in MODES:
        raise RenderError(f"`mode` must be one of {', '.join(MODES)}; got {mode!r}")
    if filter not in FILTER_CODES:
        raise RenderError(f"`filter` must be one of {', '.join(FILTER_CODES)}; got {filter!r}")
    if backfaces not in BACKFACE_MODES:
        raise RenderError(f"`backfaces` must be one of {', '.join(BACKFACE_MODES)}; "
                          f"got {backfaces!r}")
    k = check_supersample(1 if supersample is None else supersample)
    code, colour = parse_background(background)
    tint = _colour(tint, "tint")
    if fresnel is not None:
        try:
            fresnel = float(fresnel)
        except (TypeError, ValueError):
            fresnel = math.nan
        if not 0.0 <= fresnel <= 1.0:
            raise RenderError(f"`fresnel` F0 must be a number between 0 and 1; got {fresnel!r}")
    return ShadingOptions(mode, filter, backfaces, k, code, tuple(colour.tolist()),
                          tuple(tint.tolist()), fresnel)


_CHECKED: weakref.WeakKeyDictionary[EnvironmentMap, bool] = weakref.WeakKeyDictionary()
"""Maps already found finite (maps are immutable), so turntables check once."""


def checked_environment(env: EnvironmentMap) -> EnvironmentMap:
    """``env``, after refusing NaN or infinite values (which would spread into the image).

    Parameters
    ----------
    env : EnvironmentMap

    Returns
    -------
    EnvironmentMap
        ``env`` itself (checked once per map: maps are immutable).

    Raises
    ------
    RenderError
        Counting the values that are NaN or infinite.
    """
    if _CHECKED.get(env):
        return env
    finite = np.isfinite(env.image)
    if finite.all():
        _CHECKED[env] = True
    else:
        bad = int((~finite).sum())
        raise RenderError(f"{env.source or 'the environment'}: {bad} value(s) are NaN or "
                          "infinite; replace them (envmap convert --nan zero) before rendering")
    return env


def draw(mesh: Mesh, env: EnvironmentMap, unit: Camera, world: Camera, options: ShadingOptions,
         *, ball_size: int | None = None) -> RenderResult:
    """Render with a unit-frame camera and validated options (:func:`render` without the checks).

    ``world`` is only reported in the result. Work buffers are kept with the
    mesh between calls (:func:`_scratch_for`); the result shares none of them.

    Parameters
    ----------
    mesh : Mesh
    env : EnvironmentMap
        Checked (:func:`checked_environment`).
    unit, world : Camera
        The camera in the mesh's unit frame, and in world coordinates.
    options : ShadingOptions
        From :func:`check_options`.
    ball_size : int, optional
        The mirror ball's edge in ``spheremap`` mode.

    Returns
    -------
    RenderResult
        ``image`` (H, W, 3 or 4) and ``coverage`` (H, W) float32 for the
        camera's (W, H).
    """
    start = time.perf_counter()
    with _scratch_for(mesh) as scratch:
        return _draw_with(scratch, mesh, env, unit, world, options, ball_size, start)


_POOLS: weakref.WeakKeyDictionary[Mesh, list[Scratch]] = weakref.WeakKeyDictionary()
"""Work buffers of recent renders, per mesh (see :class:`envmap.render.raster.Scratch`)."""
_POOLS_LOCK = threading.Lock()
POOL_SIZE = 2
"""Scratches kept per mesh (more only while renders of it run at the same time)."""


@contextmanager
def _scratch_for(mesh: Mesh) -> Iterator[Scratch]:
    """A scratch for one render of ``mesh``: the pool's, or a new one; returned afterwards.

    Renders of the same mesh one after another (a turntable, any loop over
    views) reuse one set of buffers, released with the mesh; renders running
    at the same time each get their own.
    """
    with _POOLS_LOCK:
        pool = _POOLS.setdefault(mesh, [])
        scratch = pool.pop() if pool else Scratch()
    try:
        yield scratch
    finally:
        with _POOLS_LOCK:
            if len(pool) < POOL_SIZE:
                pool.append(scratch)


def _draw_with(scratch: Scratch, mesh: Mesh, env: EnvironmentMap, unit: Camera, world: Camera,
               options: ShadingOptions, ball_size: int | None, start: float) -> RenderResult:
    from ..conventions import FILTER_CODES
    from ..projections.layouts import EMPTY_TABLES
    from ._shade_kernels import REFLECT, SPHEREMAP, render_bands

    k = options.supersample
    channel_map, alpha_index = _channels(env)
    image = env.image
    setup = prepare(mesh, unit, k, backfaces=options.backfaces, scratch=scratch)
    timings = {"setup": time.perf_counter() - start}

    ball_edge = None
    if options.mode == "spheremap":
        tick = time.perf_counter()
        texcoords, ball = sphere_map_inputs(env, mesh, unit, k, ball_size)
        ball_edge = ball.shape[0]
        timings["spheremap"] = time.perf_counter() - tick
    else:
        texcoords = np.zeros((1, 2))
        ball = np.zeros((1, 1, env.channels), np.float32)

    tick = time.perf_counter()
    tables = env.projection.tables(image.shape[:2])
    slots = _slots()
    band_px = setup.band_rows // k
    # per-worker buffers, all written before they are read
    depth_scratch = scratch.take("depth", (slots, setup.band_rows, setup.width))   # z-buffer
    id_scratch = scratch.take("ids", (slots, setup.band_rows, setup.width), np.int32)
    rays = scratch.take("rays", (slots, 9, setup.width))                 # one sample row
    pixel_sums = scratch.take("pixel_sums", (slots, 4, unit.width))      # one pixel row
    # filter accumulators: row 0 of each worker's block is used; the padding keeps the
    # workers' rows on different cache lines (sharing one costs 2x per sample)
    acc = scratch.take("acc", (slots, ACC_PAD, env.channels), np.float32)
    params = np.zeros(8)
    params[0:3] = options.tint
    params[3] = 0.0 if options.fresnel is None else options.fresnel
    params[4] = 0.0 if options.fresnel is None else 1.0
    params[5:8] = options.background_colour
    # the results: every pixel is written
    pixels = np.empty((unit.height, unit.width, 4 if options.transparent else 3), np.float32)
    coverage = np.empty((unit.height, unit.width), np.float32)
    render_bands(slots, band_px, k, setup.bins, setup.offsets, setup.tri_fixed, setup.tri_q,
                 setup.tri_src, setup.tri_box, depth_scratch, id_scratch, rays, pixel_sums, acc,
                 setup.view,
                 mesh.unit_vertices, mesh.normals, mesh.faces, texcoords,
                 REFLECT if options.mode == "reflect" else SPHEREMAP, image,
                 env.projection.kind, tables.basis, tables.origin, tables.axis_cell,
                 tables.face_size, FILTER_CODES[options.filter], ball, EMPTY_TABLES.basis,
                 EMPTY_TABLES.origin, EMPTY_TABLES.axis_cell, channel_map, alpha_index,
                 options.background_code, params, pixels, coverage)
    timings["shade"] = time.perf_counter() - tick
    timings["total"] = time.perf_counter() - start
    return RenderResult(pixels, coverage, world, options.mode, k, ball_edge, timings,
                        setup.clipped)

"""The renderer's option vocabulary and its checks, in one leaf module.

Every module of :mod:`envmap.render` (and ``envmap render`` on the command
line) takes its option names, codes and checks from here; this module
imports nothing from :mod:`envmap.render` (only :mod:`envmap.errors` and the
leaf :mod:`envmap.limits`), so there is no import circle.

* shading modes (:data:`MODES`), backgrounds (:data:`BACKGROUNDS` and the
  kernels' codes), back-face modes (:data:`BACKFACE_MODES`);
* ``supersample`` = k: k x k samples per pixel (:func:`check_supersample`),
  and the deprecated ``spp`` = k^2 (:func:`spp_grid`);
* the image ``resolution`` (width, height) (:func:`check_resolution`,
  :func:`parse_resolution`);
* the memory a render needs (:func:`render_memory`), checked by
  :func:`check_memory` against the memory available
  (:func:`envmap.limits.available_memory`) before anything is allocated;
* the deprecated aliases ``spp=`` and ``size=`` (:func:`resolve_aliases`).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from .. import limits
from ..errors import ArgumentError, RenderError

__all__ = ["MODES", "BACKGROUNDS", "BACKFACE_MODES", "BACKGROUND_ENV", "BACKGROUND_TRANSPARENT",
           "BACKGROUND_COLOUR", "DEFAULT_RESOLUTION", "MAX_SUPERSAMPLE", "MAX_BALL_SIZE",
           "check_supersample", "spp_grid", "check_resolution", "parse_resolution",
           "resolve_aliases", "render_memory", "check_memory"]

MODES = ("reflect", "spheremap")
"""Shading modes."""

BACKGROUNDS = ("env", "transparent")
"""Named backgrounds; any R,G,B colour is accepted too."""

BACKFACE_MODES = ("shade", "cull")
"""How triangles seen from behind are drawn: the inside of the mirror, or skipped."""

BACKGROUND_ENV = 0
"""Background code of the kernels: the environment along the view ray."""
BACKGROUND_TRANSPARENT = 1
"""Background code of the kernels: nothing (alpha 0)."""
BACKGROUND_COLOUR = 2
"""Background code of the kernels: a constant colour."""

DEFAULT_RESOLUTION = (512, 512)
"""Image (width, height) in pixels when none is given."""

MAX_SUPERSAMPLE = 16
"""Largest ``supersample`` k (256 samples per pixel); more only costs time."""

MAX_BALL_SIZE = 4096
"""Largest mirror ball made for ``spheremap`` mode."""

BAND_PIXEL_ROWS = 8
"""Pixel rows per band of the shading kernel (a band is ``8 k`` sample rows)."""


# --- samples per pixel ------------------------------------------------------------


def _whole(value: Any) -> int | None:
    """``value`` as an int if it is a whole number (not a bool), else None."""
    if isinstance(value, bool):
        return None
    try:
        whole = int(value)
    except (TypeError, ValueError, OverflowError):
        return None
    try:
        return whole if whole == value else None
    except (TypeError, ValueError):
        return None


def check_supersample(supersample: Any) -> int:
    """k, checked: ``supersample`` = k samples per pixel along each axis (k x k per pixel).

    Parameters
    ----------
    supersample : int
        1 to :data:`MAX_SUPERSAMPLE`.

    Returns
    -------
    int

    Raises
    ------
    ArgumentError
        Unless ``supersample`` is a whole number in 1..MAX_SUPERSAMPLE.
    """
    k = _whole(supersample)
    if k is None or k < 1:
        raise ArgumentError(f"`supersample` must be a positive whole number k (k x k samples "
                            f"per pixel); got {supersample!r}")
    if k > MAX_SUPERSAMPLE:
        raise ArgumentError(f"`supersample` must be at most {MAX_SUPERSAMPLE} "
                            f"({MAX_SUPERSAMPLE ** 2} samples per pixel); got {k}")
    return k


def spp_grid(spp: Any) -> int:
    """k for ``spp`` = k^2 samples per pixel (the deprecated way of giving ``supersample``).

    Parameters
    ----------
    spp : int
        A perfect square 1, 4, 9, ... up to ``MAX_SUPERSAMPLE ** 2``.

    Returns
    -------
    int
        k, exactly: ``k * k == spp``.

    Raises
    ------
    RenderError
        Unless ``spp`` is a positive perfect square (naming the squares on
        either side).
    ArgumentError
        When k exceeds :data:`MAX_SUPERSAMPLE`.
    """
    n = _whole(spp)
    if n is None or n < 1:
        raise RenderError(f"`spp` must be a positive perfect square (1, 4, 9, 16...); got {spp!r}")
    k = math.isqrt(n)
    if k * k != n:
        raise RenderError(f"`spp` must be a perfect square k^2 (sampled on a k x k grid), such "
                          f"as {k * k} or {(k + 1) ** 2}; got {n}")
    if k > MAX_SUPERSAMPLE:
        raise ArgumentError(f"`spp` must be at most {MAX_SUPERSAMPLE ** 2} (supersample "
                            f"{MAX_SUPERSAMPLE}); got {n}")
    return k


# --- resolution -------------------------------------------------------------------


def check_resolution(resolution: Any, name: str = "resolution") -> tuple[int, int]:
    """(width, height) in pixels, checked.

    Parameters
    ----------
    resolution : (2,) sequence of int
        Width and height, positive whole numbers.
    name : str
        The option's name in the message.

    Returns
    -------
    (width, height) : tuple of int

    Raises
    ------
    ArgumentError
        Unless ``resolution`` is two positive whole numbers.
    """
    parts: Sequence[Any] | None
    try:
        parts = None if isinstance(resolution, (str, bytes)) else tuple(resolution)
    except TypeError:
        parts = None
    values = None if parts is None or len(parts) != 2 else [_whole(p) for p in parts]
    if values is None or any(v is None or v < 1 for v in values):
        raise ArgumentError(f"`{name}` must be (width, height), two positive whole numbers of "
                            f"pixels; got {resolution!r}")
    return int(values[0]), int(values[1])  # type: ignore[arg-type]


def parse_resolution(text: str) -> tuple[int, int]:
    """(width, height) from ``"WxH"`` (or one number for a square; ``×`` works as ``x``).

    Parameters
    ----------
    text : str
        For example ``"512x512"``, ``"1920x1080"`` or ``"256"``.

    Returns
    -------
    (width, height) : tuple of int

    Raises
    ------
    ArgumentError
        When ``text`` is not of that form or a number is not positive.
    """
    lowered = str(text).strip().lower().replace("×", "x")
    parts = lowered.split("x") if "x" in lowered else [lowered, lowered]
    try:
        width, height = (int(part) for part in parts)
    except ValueError:
        width = height = 0
    if width < 1 or height < 1:
        raise ArgumentError(f"expected WIDTHxHEIGHT in pixels (e.g. 512x512); got {text!r}")
    return width, height


# --- deprecated names --------------------------------------------------------------


def resolve_aliases(options: Mapping[str, Any], *, stacklevel: int = 3) -> dict[str, Any]:
    """``options`` with the deprecated ``spp`` and ``size`` turned into ``supersample``
    and ``resolution``, with a :class:`DeprecationWarning` each.

    Parameters
    ----------
    options : mapping
        Keyword options of a render call; ``spp`` = k^2 becomes
        ``supersample`` = k exactly (a non-square is refused), ``size``
        becomes ``resolution``.
    stacklevel : int
        Passed to :func:`warnings.warn` (the caller's caller by default).

    Returns
    -------
    dict
        A new dictionary without the old names.

    Raises
    ------
    RenderError
        When an old name and its new name are both given, or ``spp`` is not
        a perfect square.
    """
    resolved = dict(options)
    if "spp" in resolved:
        spp = resolved.pop("spp")
        if resolved.get("supersample") is not None:
            raise RenderError("give `supersample` (k) or the deprecated `spp` (k^2), not both")
        warnings.warn("`spp` is deprecated and will be removed in the next release; use "
                      "`supersample=k` (k x k samples per pixel, spp = k^2)",
                      DeprecationWarning, stacklevel=stacklevel)
        resolved["supersample"] = spp_grid(spp)
    if "size" in resolved:
        size = resolved.pop("size")
        if resolved.get("resolution") is not None:
            raise RenderError("give `resolution` or the deprecated `size`, not both")
        warnings.warn("`size` is deprecated and will be removed in the next release; use "
                      "`resolution=(width, height)`", DeprecationWarning, stacklevel=stacklevel)
        resolved["resolution"] = size
    return resolved


# --- memory ----------------------------------------------------------------------


def render_memory(resolution: Sequence[int], supersample: int, *, channels: int = 4,
                  workers: int | None = None, triangles: int = 0, vertices: int = 0,
                  spheremap: bool = False, output_copies: int = 0) -> int:
    """Bytes a render of this size allocates at its peak (an estimate from above).

    Parameters
    ----------
    resolution : (width, height)
        Image size in pixels.
    supersample : int
        k (k x k samples per pixel).
    channels : int
        Channels of the image (3, or 4 with alpha) and of the environment.
    workers : int, optional
        Shading threads, each with its band buffers; default the CPU count.
    triangles, vertices : int
        Mesh size, for the per-triangle and per-vertex buffers (0 when not
        known yet).
    spheremap : bool
        Add the largest mirror ball ``spheremap`` mode makes.
    output_copies : int
        Image-sized float32 copies made after the render (the display
        transform and the writer's conversion when writing a file).

    Returns
    -------
    int
    """
    width, height = (int(v) for v in resolution)
    k = int(supersample)
    slots = int(workers or os.cpu_count() or 1)
    pixels = width * height
    image = pixels * (channels + 1) * 4                        # image and coverage, float32
    band = BAND_PIXEL_ROWS * k * width * k * (8 + 4)           # z-buffer and ids of a band
    rows = width * k * 9 * 8 + width * 4 * 8                   # a sample row, a pixel row
    scratch = slots * (band + rows)
    mesh = vertices * 8 * 8 + triangles * (1 + 48 + 24 + 8 + 32 + 8)
    edge = min(MAX_BALL_SIZE, max(width, height) * k)
    ball = edge * edge * channels * 4 * 3 if spheremap else 0     # the ball and convert's work
    copies = output_copies * pixels * channels * 4
    return image + scratch + mesh + ball + copies


def check_memory(resolution: Sequence[int], supersample: int, **sizes: Any) -> int:
    """Refuse a render that would not fit in memory, before anything is allocated.

    The policy (the share of ``MemAvailable`` one operation may plan to use)
    is the project's, :func:`envmap.limits.check_memory`.

    Parameters
    ----------
    resolution : (width, height)
    supersample : int
    **sizes
        The other arguments of :func:`render_memory`.

    Returns
    -------
    int
        The bytes needed.

    Raises
    ------
    ResourceError
        Naming the resolution, the memory needed and the memory available.
    """
    needed = render_memory(resolution, supersample, **sizes)
    width, height = (int(v) for v in resolution)
    limits.check_memory(needed, f"a {width}x{height} render at supersample {int(supersample)}")
    return needed

"""Conversion between any two layouts, in one generic sampling pass (SPEC §3)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from .conventions import CUBE, FILTER_CODES, LATLONG
from .environment import EnvironmentMap
from .errors import EnvmapError, LayoutError
from .projections import LAYOUT_NAMES, get_projection
from .projections.presets import get_preset
from .rotation import RotationLike, as_rotation
from .sampling.buffers import output_buffer
from .sampling.mipmap import build_pyramid, single_level
from .sampling.plan import BAND_TEXELS, compute_plan_rows, plan_for, plan_is_cacheable
from .sampling.supersample import resample_supersampled

__all__ = ["convert", "sample", "natural_size", "QUALITY_LEVELS", "FilterName", "QualityName"]

FilterName = Literal["nearest", "bilinear", "bicubic"]
QualityName = Literal["fast", "balanced", "best"]
NanPolicy = Literal["error", "zero", "keep"]
BILINEAR = FILTER_CODES["bilinear"]

QUALITY_LEVELS: dict[str, dict[str, object]] = {
    "fast": {"filter": "bilinear", "supersample": 1, "prefilter": False, "lod_bias": 0.0},
    "balanced": {"filter": "bilinear", "supersample": "adaptive", "adaptive": (1.5, 2, 4),
                 "prefilter": True, "lod_bias": 0.0, "weights": "solid_angle"},
    "best": {"filter": "bilinear", "supersample": "adaptive", "adaptive": (2.0, 4, 8),
             "prefilter": True, "lod_bias": 0.0, "weights": "solid_angle"},
}
"""What each ``quality`` means.

* ``fast``: one bilinear tap per texel; aliases when the output is smaller.
* ``balanced``: about 1.5 bilinear samples per source texel and axis under each
  output texel (2 x 2 to 4 x 4 stratified), with mip levels beyond that; the
  default.
* ``best``: about two samples per source texel and axis (4 x 4 to 8 x 8), with
  mips beyond: texel means, hence the flux, are integrated.

Both weigh by solid angle (``"weights": "solid_angle"``): each sample by the
output's solid angle at it, each bilinear tap by tent x the square root of its
own solid angle over the sample's.  A plain tent passes a source texel's flux
on centred (1/6) grad ln(solid angle) texel away from the texel, towards its
larger neighbours, and round trips walk (a sun 10 degrees from the zenith moved
0.125 texel in ten lat-long <-> cube trips); the square root takes half that
shift away, which keeps the walk under 0.05 texel and, at ``best``, the flux
of 16-texel faces (their edges, where the solid angle has a kink, count most)
within 0.1 % (docs/accuracy.md, "Drift over round trips").  The price is a bias of interpolated values towards the larger
texels, a twelfth of the gradient of ln(solid angle) per texel: median 0.02
texel on 8-texel faces (0.006 with equal weights), 0.001 on 128-texel ones,
up to 0.07 texel on the rows next to a lat-long pole.

``adaptive`` is (samples per source texel and axis, fewest, most per axis).
``filter=`` and ``supersample=`` override a level's choice.  The measurements
behind these choices are in docs/accuracy.md.  Bicubic (``filter="bicubic"``)
is sharper when magnifying but its clamp trades energy near highlights, so no
level uses it by default.  Between cube layouts of one face size, without a
rotation, every level and filter copies texels (SPEC: layouts are
rearrangements), unless ``supersample=`` asks for samples.
"""

ADAPTIVE_DEFAULT = (2.0, 2, 8)
"""(density, fewest, most) of ``supersample="adaptive"`` when the quality
level names none."""

PROGRESS_BANDS = 20
"""Bands of rows a conversion is split into when progress is reported."""

MIP_THRESHOLD = 1.5
"""Build a pyramid only when output texels are this many times larger (in
solid angle, on average) than source texels: below it no sample needs one."""

_WIDTH_PER_SIZE = {"latlong": 1.0, "mirrorball": 2.0, "angular": 1.0, "faces": 4.0,
                   "hcross": 4.0, "vcross": 4.0, "hstrip": 4.0, "vstrip": 4.0}
"""Lat-long width equivalent to one unit of each layout's ``size``."""


def natural_size(source: EnvironmentMap, to: str) -> int:
    """The output ``size`` that keeps the source's resolution.

    Sizes are matched through the equivalent lat-long width W: a cube face
    of W/4, a mirror ball of W/2 and an angular map of W.
    """
    width = source.size * _WIDTH_PER_SIZE[source.layout]
    size = max(1, int(round(width / _WIDTH_PER_SIZE[to])))
    return size + (size % 2) if to == "latlong" else size


def convert(
    env: EnvironmentMap,
    to: str,
    size: int | None = None,
    filter: FilterName | None = None,
    rotate: RotationLike = None,
    preset: str = "openexr",
    *,
    quality: QualityName = "balanced",
    supersample: int | Literal["adaptive"] | None = None,
    prefilter: bool | None = None,
    lod_bias: float | None = None,
    nan: NanPolicy = "error",
    fill: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
    faces: Sequence[str] | None = None,
) -> EnvironmentMap:
    """Resample an environment map into another layout.

    Parameters
    ----------
    env : EnvironmentMap
        The source.
    to : str
        Output layout: ``latlong``, ``mirrorball``, ``angular``, ``faces``,
        ``hcross``, ``vcross``, ``hstrip`` or ``vstrip``.
    size : int, optional
        Output size: the width for ``latlong`` (height = size / 2), the face
        edge for cube layouts, the image edge for ``mirrorball`` and
        ``angular``.  By default the source's resolution is kept
        (:func:`natural_size`).
    filter : {"nearest", "bilinear", "bicubic"}, optional
        Source filter (default: the quality level's).  All are seamless across
        the lat-long seam and poles and across cube edges and corners;
        bicubic is clamped to the nearest taps' range (no ringing, no
        negative values).
    rotate : (yaw, pitch, roll) degrees or (3, 3) matrix, optional
        Rotation of the environment applied in the same pass:
        ``out(d) = in(R^T d)``.
    preset : str
        Face convention of the output's faces and strips (``openexr``, ``gl``).
    quality : {"fast", "balanced", "best"}
        Speed-accuracy trade (see :data:`QUALITY_LEVELS`).
    supersample : int or "adaptive", optional
        Average a k x k grid of samples per output texel; ``"adaptive"``
        picks k per texel from its footprint on the source.
    prefilter : bool, optional
        Sample a mip pyramid at each texel's footprint (default: the quality
        level's).  The pyramid is built only when the output minifies.
    lod_bias : float, optional
        Added to the mip level of detail of minified samples (positive blurs,
        negative sharpens).
    nan : {"error", "zero", "keep"}
        What to do when the conversion reads NaN or infinite input values:
        refuse (the message gives the source's count of them and the first
        one's place), replace them with 0, or let them spread into
        neighbouring output texels.  Values never read (outside a ball's
        disk, on faces not asked for) do not matter.
    fill : float
        Value of output texels wholly outside the disk of a mirror ball or
        angular map and of empty cells of a cross; alpha there is 0.
    progress : callable, optional
        Called as ``progress(rows_done, rows_total)`` while the output is
        filled in bands (for progress bars on large conversions).
    faces : sequence of str, optional
        For ``to="faces"``: compute only these faces (names of the preset,
        ``px nx py ny pz nz`` by default).  The others stay 0, and
        :meth:`EnvironmentMap.write` writes only the faces computed.

    Returns
    -------
    EnvironmentMap
        float32 pixels, same channels and metadata as ``env``.
    """
    if to not in LAYOUT_NAMES:
        raise LayoutError(f"unknown layout {to!r}; expected one of {', '.join(LAYOUT_NAMES)}")
    if quality not in QUALITY_LEVELS:
        raise EnvmapError(
            f"unknown quality {quality!r}; expected one of {', '.join(QUALITY_LEVELS)}")
    level = QUALITY_LEVELS[quality]
    chosen_sampling = supersample is not None and supersample != 1
    filter, supersample, prefilter = _level_choices(level, filter, supersample, prefilter)
    lod_bias = level["lod_bias"] if lod_bias is None else lod_bias
    adaptive = np.asarray(level.get("adaptive", ADAPTIVE_DEFAULT), dtype=np.float64)
    if filter not in FILTER_CODES:
        raise EnvmapError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTER_CODES)}")
    get_preset(preset)
    if size is None:
        size = natural_size(env, to)
    if int(size) != size or size < 1:
        raise EnvmapError(f"`size` must be a positive integer; got {size!r}")
    if to == "latlong" and size % 2:
        raise EnvmapError(f"`size` of a lat-long is its width and must be even; got {size}")
    if supersample == "adaptive":
        supersample = 0
    elif (isinstance(supersample, str) or int(supersample) != supersample
          or supersample < 1):
        raise EnvmapError(
            f"`supersample` must be a positive integer or 'adaptive'; got {supersample!r}")
    supersample = int(supersample)
    rotation = as_rotation(rotate)

    if nan not in ("error", "zero", "keep"):
        raise EnvmapError(f"unknown nan policy {nan!r}; expected one of error, zero, keep")
    target = get_projection(to, preset)
    metric = level.get("weights") == "solid_angle"
    if not chosen_sampling and _copies_texels(env, target, int(size), rotation):
        # the same cube texels in another layout or preset: each output texel
        # is the source texel with its centre's direction, copied, at every
        # quality (a filter would only blur it)
        filter, supersample, prefilter, metric = "nearest", 1, False, False
    settings = dict(target=target, size=int(size), rotation=rotation,
                    filter_code=FILTER_CODES[filter], supersample=supersample,
                    prefilter=bool(prefilter), lod_bias=float(lod_bias), adaptive=adaptive,
                    metric=metric, fill=float(fill),
                    subset=_face_subset(faces, to, preset), progress=progress)
    out, finite = _resample_image(env, env.image, **settings)
    if not finite and nan != "keep":
        # a NaN or Inf was read (or a sum overflowed): find out which, on the whole source
        count, place = _non_finite_values(env)
        if count and nan == "error":
            raise EnvmapError(
                f"{env.source or 'environment'}: expected finite values; found {count} NaN/Inf "
                f"(first at {place}); use --nan zero|keep (nan=...) to convert anyway"
            )
        if count:
            # again from the cleaned source (its progress is not reported twice)
            clean = np.where(np.isfinite(env.image), env.image, np.float32(0))
            out, _ = _resample_image(env, clean, **{**settings, "progress": None})
    return _result(env, out, to, preset, int(size), settings["subset"])


def _resample_image(env, image, *, target, size, rotation, filter_code, supersample, prefilter,
                    lod_bias, adaptive, metric, fill, subset, progress):
    """Resample ``image`` (``env``'s pixels, or a cleaned copy) into ``target``.

    Returns the (H, W, C) float32 output and whether it is all finite (False
    as soon as a NaN or Inf was read; see :func:`_convert_by_plan`).
    """
    from .kernels.jit import NS_PER_GATHER, NS_PER_SAMPLE, threads_for
    from .kernels.resample import resample

    source = env.projection
    height, width = target.image_shape(size)
    path = _path(source, image.shape, target, (height, width), supersample, prefilter, metric,
                 filter_code)
    use_mip = path == "one-pass, mip levels"
    alpha = -1 if env.alpha_channel is None else env.alpha_channel
    ranges = [(0, height)] if subset is None else [(k * size, (k + 1) * size) for k in subset]
    planned = path == "plan"
    # bands serve progress reports, and bound the memory of plans that are not kept
    uncached_plan = planned and (subset is not None or not plan_is_cacheable((height, width)))
    bands = _row_bands(ranges, height * width, progress is not None, uncached_plan)
    report = _progress_reporter(progress, sum(stop - start for start, stop in ranges))
    texels = sum(stop - start for start, stop in ranges) * width
    if planned:
        with threads_for(texels * NS_PER_GATHER):
            return _convert_by_plan(image, source, target, (height, width), rotation,
                                    filter_code, alpha, fill, bands, report,
                                    cache=subset is None)
    # at least fewest^2 samples per texel (adaptive), else supersample^2
    samples = texels * (int(adaptive[1]) if supersample == 0 else supersample) ** 2
    if path == "staged":
        # the common supersampled case, in stages through plan entries
        import numba

        with threads_for(samples * NS_PER_SAMPLE):
            out = resample_supersampled(image, source, target, (height, width),
                                        np.ascontiguousarray(rotation.T), supersample,
                                        adaptive, alpha, fill, bands, report,
                                        numba.get_num_threads(), metric)
        return out, _all_finite(out)
    if use_mip and image is env.image:
        pyramid = env.pyramid
    elif use_mip:
        pyramid = build_pyramid(source, image)
    else:
        pyramid = single_level(source, image)
    source_tables = source.tables(image.shape[:2])
    target_tables = target.tables((height, width))
    out = np.zeros((height, width, env.channels), dtype=np.float32)
    arguments = (
        pyramid.levels, pyramid.offsets, pyramid.dims, pyramid.origins,
        source.kind, source_tables.basis, source_tables.axis_cell,
        out, target.kind, target_tables.basis, target_tables.grid, target_tables.origin,
        target_tables.face_size,
        np.ascontiguousarray(rotation.T), filter_code, supersample, adaptive, use_mip,
        lod_bias, alpha, fill,
    )
    with threads_for(samples * NS_PER_SAMPLE):
        for start, stop in bands:
            resample(*arguments, start, stop, metric)
            report(stop - start)
    return out, _all_finite(out)


def _copies_texels(env: EnvironmentMap, target, size: int, rotation: np.ndarray) -> bool:
    """Whether a conversion only rearranges cube texels (SPEC: layouts are never resampled).

    Cube to cube with the same face size and no rotation: every output texel
    centre's direction is a source texel centre's, where every filter reads
    the texel itself.  ``convert`` then copies texels at any quality and with
    any filter, unless the caller asked for supersampling.
    """
    return (env.projection.kind == CUBE and target.kind == CUBE and size == env.size
            and np.array_equal(rotation, np.eye(3)))


def _level_choices(level, filter, supersample, prefilter):
    """A quality level's filter, supersample and prefilter, where the caller named none."""
    return (level["filter"] if filter is None else filter,
            level["supersample"] if supersample is None else supersample,
            level["prefilter"] if prefilter is None else prefilter)


def _path(source, source_shape, target, target_shape, supersample, prefilter, metric,
          filter_code) -> str:
    """Which of convert's paths a conversion takes (see DESIGN.md, "One conversion step").

    ``"plan"`` (one tap per texel, without solid-angle weights),
    ``"staged"`` (bilinear samples without mip levels, from a lat-long or
    cube source),
    ``"one-pass"`` or ``"one-pass, mip levels"`` (the pyramid is built only
    when the output minifies).  Disk sources stay with the one-pass kernel:
    every tap of theirs goes through the seamless sampler, and staged they
    measured up to 1.8 times slower (lat-long and cube sources 1.5-2.1 times
    faster).
    """
    use_mip = prefilter and _minifies(source, source_shape, target, target_shape)
    if use_mip:
        return "one-pass, mip levels"
    if supersample == 1 and not (metric and filter_code == BILINEAR):
        # one tap per texel (the solid-angle weights, which only bilinear
        # taps take, need the samplers even then)
        return "plan"
    if filter_code == BILINEAR and source.kind in (LATLONG, CUBE):
        return "staged"
    return "one-pass"


def conversion_kernel(env: EnvironmentMap, to: str, size: int | None = None,
                      filter: FilterName | None = None, *, quality: QualityName = "balanced",
                      supersample: int | Literal["adaptive"] | None = None,
                      prefilter: bool | None = None, rotate: RotationLike = None):
    """The compiled kernel doing most of the work of :func:`convert` with these settings.

    For telling a user, before a first call compiles it, why they wait
    (``envmap.kernels.jit.cache_is_warm``).  Settings as for :func:`convert`;
    invalid ones give the one-pass kernel (``convert`` reports them).
    """
    from .kernels.plan import gather_direct, gather_general
    from .kernels.resample import resample
    from .kernels.supersample import average_subsamples

    level = QUALITY_LEVELS.get(quality, QUALITY_LEVELS["balanced"])
    chosen_sampling = supersample is not None and supersample != 1
    filter, supersample, prefilter = _level_choices(level, filter, supersample, prefilter)
    if to not in LAYOUT_NAMES or filter not in FILTER_CODES:
        return resample
    target = get_projection(to)
    try:
        size = natural_size(env, to) if size is None else int(size)
        count = 0 if supersample == "adaptive" else int(supersample)
        rotation = as_rotation(rotate)
    except (TypeError, ValueError, EnvmapError):
        return resample
    if not chosen_sampling and _copies_texels(env, target, size, rotation):
        return gather_general
    path = _path(env.projection, env.image.shape, target, target.image_shape(size), count,
                 bool(prefilter), level.get("weights") == "solid_angle", FILTER_CODES[filter])
    if path == "plan":
        return gather_direct if filter == "bilinear" else gather_general
    return average_subsamples if path == "staged" else resample


def _result(env, out, to, preset, size, subset):
    if to == "faces":
        out = out.reshape(6, size, size, env.channels)
    result = env.with_pixels(out, to, preset)
    if subset is not None:
        result = replace(result, face_subset=tuple(subset))
    return result


def _face_subset(faces, to, preset) -> list[int] | None:
    """Indices of the requested faces, or None for all of them."""
    if faces is None:
        return None
    if to != "faces":
        raise EnvmapError(f"`faces` selects faces of the 'faces' layout; got to={to!r}")
    names = get_preset(preset).face_names
    chosen = []
    for name in faces:
        if name not in names:
            raise EnvmapError(
                f"unknown face {name!r}; expected some of {', '.join(names)}")
        chosen.append(names.index(name))
    if not chosen:
        raise EnvmapError("`faces` names no face; expected some of " + ", ".join(names))
    return sorted(set(chosen))


def _row_bands(ranges, texels, reporting, bound_memory) -> list[tuple[int, int]]:
    """Split row ranges into bands: for progress reports, or to bound plan memory.

    A kernel call waits for its slowest thread, so a band is a cost too: the
    ranges stay whole unless progress is reported or each band's plan must be
    computed and dropped (``bound_memory``).
    """
    pieces = PROGRESS_BANDS if reporting else 1
    if bound_memory:
        pieces = max(pieces, -(-texels // (4 * BAND_TEXELS)))
    rows = max(1, sum(stop - start for start, stop in ranges))
    bands = []
    for start, stop in ranges:
        count = max(1, round(pieces * (stop - start) / rows))
        edges = np.linspace(start, stop, count + 1).astype(int)
        bands += [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
    return bands


def _progress_reporter(progress, total_rows):
    """A function taking rows just done, calling ``progress(done, total)``."""
    done = [0]

    def report(rows: int) -> None:
        done[0] += rows
        if progress is not None:
            progress(done[0], total_rows)

    return report


def _convert_by_plan(image, source, target, shape, rotation, filter_code, alpha, fill,
                     bands, report, cache=True):
    """One tap per texel: gather through the geometry's sampling plan.

    The plan of the whole output is cached for the next conversion of the
    same geometry; plans too large for the cache, or of a subset of faces,
    are computed band by band and dropped.  Returns the (H, W, C) output and
    whether every value written is finite (the direct gather sums each tile
    as it goes: no second pass over the output or the source).
    """
    from .kernels.plan import gather_direct, gather_general, gather_leftovers, gather_tile_count

    height, width = shape
    channels = image.shape[2]
    src_from_dst = np.ascontiguousarray(rotation.T)
    tables = source.tables(image.shape[:2])
    # the bands' texels are all written below (direct gather, leftovers or
    # fill); rows outside them (faces not asked for) stay 0
    whole = sum(stop - start for start, stop in bands) == height
    if whole:
        out = output_buffer((height, width, channels))
    else:
        out = np.zeros((height, width, channels), dtype=np.float32)
    plan = plan_for(source, image.shape, target, shape, src_from_dst) if cache else None
    flat = image.reshape(-1)
    layout_tables = (source.kind, tables.basis, tables.origin, tables.axis_cell, tables.grid,
                     tables.face_size)
    finite = True
    for start, stop in bands:
        if plan is None:
            band = compute_plan_rows(source, image.shape, target, shape, src_from_dst,
                                     start, stop)
        else:
            band = plan.rows(start, stop)
        if filter_code == FILTER_CODES["bilinear"]:
            tile_sums = np.empty(gather_tile_count(stop - start, width), dtype=np.float32)
            gather_direct(flat, image.shape[1], band.taps, band.fractions, start, out,
                          tile_sums)
            finite = finite and bool(np.isfinite(tile_sums.sum(dtype=np.float64)))
            if band.leftovers.size:
                gather_leftovers(image, *layout_tables, band.taps, band.fractions,
                                 band.leftovers, alpha, fill, start, out)
                written = out.reshape(-1, channels)[start * width + band.leftovers]
                finite = finite and bool(np.isfinite(written).all())
        else:
            gather_general(image, *layout_tables, band.taps, band.fractions, filter_code,
                           alpha, fill, start, out)
            finite = finite and _all_finite(out[start:stop])
        report(stop - start)
    return out, finite


def _all_finite(values: np.ndarray) -> bool:
    """True when no value of ``values`` (float32, C-contiguous) is NaN or Inf."""
    return not _non_finite_per_row(values).any()


def _non_finite_per_row(values: np.ndarray) -> np.ndarray:
    """(H,) int64 count of NaN/Inf values in each row of ``values`` (H, ...) float32."""
    from .kernels.jit import NS_PER_SCANNED_VALUE, threads_for
    from .kernels.resample import count_non_finite

    rows = values.reshape(values.shape[0], -1)
    per_row = np.zeros(rows.shape[0], dtype=np.int64)
    with threads_for(values.size * NS_PER_SCANNED_VALUE):
        count_non_finite(rows.view(np.uint32), per_row)
    return per_row


def _non_finite_values(env: EnvironmentMap) -> tuple[int, str]:
    """How many values of ``env`` are NaN or Inf, and where the first one is."""
    image = env.image
    per_row = _non_finite_per_row(image)
    count = int(per_row.sum())
    if not count:
        return 0, ""
    row = int(np.flatnonzero(per_row)[0])
    col, channel = (int(i) for i in np.argwhere(~np.isfinite(image[row]))[0])
    name = env.channel_names[channel]
    if env.layout == "faces":
        n = env.pixels.shape[1]
        return count, f"face {row // n}, row {row % n}, column {col}, channel {name}"
    return count, f"row {row}, column {col}, channel {name}"


def _sphere_texels(projection, shape: tuple[int, int]) -> float:
    """How many texels of an image of ``shape`` hold the sphere (about)."""
    height, width = shape[0], shape[1]
    if projection.kind == 3:
        return 6.0 * projection.size_of(shape) ** 2
    if projection.kind in (1, 2):
        return 0.25 * np.pi * height * width
    return float(height * width)


def _minifies(source, source_shape, target, target_shape) -> bool:
    """True when the output's texels are on average much larger than the source's."""
    return (_sphere_texels(source, source_shape)
            > MIP_THRESHOLD * _sphere_texels(target, target_shape))


def sample(env: EnvironmentMap, dirs: np.ndarray, filter: FilterName = "bilinear") -> np.ndarray:
    """The environment's value along directions, in its own layout, seamlessly.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    dirs : (..., 3) array_like
        Directions (normalised here; zero or non-finite ones give 0).
    filter : {"nearest", "bilinear"}

    Returns
    -------
    (..., C) float32
    """
    from .kernels.resample import sample_directions

    if filter not in FILTER_CODES:
        raise EnvmapError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTER_CODES)}")
    dirs = np.asarray(dirs, dtype=np.float64)
    if dirs.shape[-1:] != (3,):
        raise EnvmapError(f"`dirs` must have shape (..., 3); got {dirs.shape}")
    flat = np.ascontiguousarray(dirs.reshape(-1, 3))
    image = env.image
    tables = env.projection.tables(image.shape[:2])
    out = np.zeros((flat.shape[0], 1, env.channels), dtype=np.float32)
    sample_directions(image, env.projection.kind, tables.basis, tables.origin, tables.axis_cell,
                      tables.face_size, flat, FILTER_CODES[filter], out)
    return out.reshape(dirs.shape[:-1] + (env.channels,))

"""Conversion between any two layouts, in one generic sampling pass (DESIGN.md, "One conversion step")."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np

from .conventions import ANGULAR, CUBE, FILTER_CODES, LATLONG, MIRRORBALL
from .errors import ArgumentError, EnvmapError, LayoutError
from .limits import check_memory, check_supersample
from .projections import LAYOUT_NAMES, get_layout, get_projection
from .projections.presets import PIXEL_RULES, PixelRuleName, PresetName, get_preset
from .projections.registry import LayoutName
from .rotation import RotationLike, as_rotation
from .sampling.buffers import output_buffer
from .sampling.flux import FLUX_MINIFICATION, MAX_SOURCE_TEXELS, resample_by_flux
from .sampling.mipmap import build_pyramid, single_level
from .sampling.plan import (
    BAND_TEXELS,
    PLAN_BYTES_PER_TEXEL,
    compute_plan_rows,
    plan_for,
    plan_is_cacheable,
)
from .sampling.quality import (
    FILTERS,
    NAN_POLICIES,
    QUALITY_LEVELS,
    FilterName,
    NanPolicyName,
    QualityLevel,
    QualityName,
    get_quality,
)
from .sampling.supersample import STENCIL_BYTES_PER_TEXEL, resample_supersampled

if TYPE_CHECKING:
    from .environment import EnvironmentMap

__all__ = ["convert", "check_convert", "sample", "natural_size", "QUALITY_LEVELS", "FilterName",
           "QualityName"]

BILINEAR = FILTER_CODES["bilinear"]

CENTRE_RULE = (0.5, 0.0, 0.5, 0.0)
"""(offset_x, shrink_x, offset_y, shrink_y) of texel centres (``envmap.kernels.layout``)."""

PROGRESS_BANDS = 20
"""Bands of rows a conversion is split into when progress is reported."""

MIP_THRESHOLD = 1.5
"""Build a pyramid only when output texels are this many times larger (in
solid angle, on average) than source texels: below it no sample needs one."""


def natural_size(source: EnvironmentMap, to: str) -> int:
    """The output ``size`` that keeps the source's resolution.

    Sizes are matched through the equivalent lat-long width W: a cube face
    of W/4, a mirror ball of W/2 and an angular map of W.
    """
    width = get_layout(source.layout).equivalent_width(source.size)
    size = max(1, int(round(width / get_layout(to).width_per_size)))
    return size + (size % 2) if to == "latlong" else size


_POSITIONAL_SINCE_0_1 = ("size", "filter", "rotate", "preset")
"""Options of :func:`convert` that 0.1 also took by position (deprecated)."""


def _keyword_options(function):
    """Let 0.1's positional options of ``convert`` through, with a DeprecationWarning."""

    @functools.wraps(function)
    def wrapper(env, to, *args, **options):
        if args:
            if len(args) > len(_POSITIONAL_SINCE_0_1):
                raise ArgumentError(f"convert takes 2 positional arguments (env, to); got "
                                    f"{2 + len(args)}")
            names = _POSITIONAL_SINCE_0_1[:len(args)]
            warnings.warn(f"pass {', '.join(names)} to envmap.convert by keyword "
                          f"({names[0]}=...); positional options go in 0.3",
                          DeprecationWarning, stacklevel=2)
            for name, value in zip(names, args):
                if name in options:
                    raise ArgumentError(f"convert got {name!r} twice")
                options[name] = value
        return function(env, to, **options)

    return wrapper


@_keyword_options
def convert(
    env: EnvironmentMap,
    to: LayoutName | str,
    *,
    size: int | None = None,
    filter: FilterName | None = None,
    rotate: RotationLike = None,
    preset: PresetName | str | None = None,
    quality: QualityName = "balanced",
    supersample: int | Literal["adaptive"] | None = None,
    prefilter: bool | None = None,
    lod_bias: float | None = None,
    nan: NanPolicyName = "error",
    fill: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
    faces: Sequence[str] | None = None,
    pixel_centres: PixelRuleName | None = None,
    source_pixel_centres: PixelRuleName | None = None,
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
    preset : str, optional
        Face convention of the output's faces and strips (``openexr``, ``gl``);
        by default the source's when it is a cube layout, else ``openexr``.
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
    pixel_centres : str, optional
        Where the output's texel i of N sits (``envmap.projections.PIXEL_RULES``):
        ``"centre"`` (the default, (i + 0.5) / N), ``"edge"`` (i / (N - 1),
        OpenEXR's), ``"corner"`` (i / N), ``"centre-edge"``, or ``"preset"``: the
        rule the output preset's program uses for this layout (its lat-longs'
        or its faces').  For lat-longs and cube layouts.
    source_pixel_centres : str, optional
        The same for ``env`` (``"preset"``: its preset's program's rule).

    Returns
    -------
    EnvironmentMap
        float32 pixels, same channels and metadata as ``env``.
    """
    chosen = _resolve(env, to, size=size, filter=filter, rotate=rotate, preset=preset,
                      quality=quality, supersample=supersample, prefilter=prefilter,
                      lod_bias=lod_bias, nan=nan, pixel_centres=pixel_centres,
                      source_pixel_centres=source_pixel_centres)
    filter_name, samples, use_prefilter = chosen.filter, chosen.supersample, chosen.prefilter
    target, preset, rotation = chosen.target, chosen.preset, chosen.rotation
    metric = chosen.level.solid_angle_weights
    same_image = False
    rules = chosen.rules
    if (not chosen.chosen_sampling and rules[0] == rules[1]
            and _copies_texels(env, target, chosen.size, rotation)):
        # the same texels, or the same cube texels in another layout or preset:
        # each output texel is the source texel with its centre's direction,
        # copied, at every quality (a filter would only blur it)
        filter_name, samples, use_prefilter, metric = "nearest", 1, False, False
        # (under one rule both sides' texels are the same permutation as under texel
        # centres, which keep every texel inside its cell: edge-inclusive faces share
        # their edges' directions with their neighbours)
        rules = (CENTRE_RULE, CENTRE_RULE)
        # a disk's rim texels hold coverage a nearest tap would not: copy the image
        same_image = target.kind != CUBE
    settings = dict(same_image=same_image, target=target, size=chosen.size, rotation=rotation,
                    filter_code=FILTER_CODES[filter_name], supersample=samples,
                    prefilter=use_prefilter, lod_bias=chosen.lod_bias, adaptive=chosen.adaptive,
                    metric=metric, fill=float(fill),
                    subset=_face_subset(faces, to, preset), progress=progress, rules=rules)
    out, finite = _resample_image(env, env.image, **settings)
    if not finite and nan != "keep":
        # a NaN or Inf was read (or a sum overflowed): find out which, on the whole source
        count, place = _non_finite_values(env)
        if count and nan == "error":
            raise ArgumentError(
                f"{env.source or 'environment'}: expected finite values; found {count} NaN/Inf "
                f"(first at {place}); use --nan zero|keep (nan=...) to convert anyway"
            )
        if count:
            # again from the cleaned source (its progress is not reported twice)
            clean = np.where(np.isfinite(env.image), env.image, np.float32(0))
            out, _ = _resample_image(env, clean, **{**settings, "progress": None})
    return _result(env, out, to, preset, chosen.size, settings["subset"])


class _Choices(NamedTuple):
    """A conversion's settings once a quality level's defaults are filled in and checked."""

    level: QualityLevel
    chosen_sampling: bool
    filter: str
    supersample: int
    prefilter: bool
    lod_bias: float
    adaptive: np.ndarray
    preset: str
    size: int
    rotation: np.ndarray
    target: Any
    rules: tuple[tuple[float, ...], tuple[float, ...]]


_SOURCE_RULE = "source_pixel_centres (--from-pixel-centres)"
_OUTPUT_RULE = "pixel_centres (--pixel-centres)"
"""The two rules' names in messages, as Python and the command line spell them."""


def _pixel_rule(name, layout: str, preset: str, what: str) -> tuple[float, ...]:
    """(offset_x, shrink_x, offset_y, shrink_y) of a ``pixel_centres`` value for a layout."""
    if name is None:
        return CENTRE_RULE
    if name == "preset":
        program = get_preset(preset)
        name = (program.face_pixel_centres if get_layout(layout).is_cube
                else program.pixel_centres)
    if name not in PIXEL_RULES:
        raise ArgumentError(f"unknown {what} {name!r}; expected one of "
                            f"{', '.join(PIXEL_RULES)}, preset")
    numbers = PIXEL_RULES[name].numbers
    kind = get_layout(layout).projection
    if numbers != CENTRE_RULE and kind in ("mirrorball", "angular"):
        raise ArgumentError(f"{what} {name!r} applies to lat-longs and cube layouts; the "
                            f"{layout} is read and written with texel centres (centre)")
    return numbers


def _resolve(env: EnvironmentMap, to: str, *, size, filter, rotate, preset, quality, supersample,
             prefilter, lod_bias, nan, pixel_centres=None, source_pixel_centres=None
             ) -> _Choices:
    """Check a conversion's options and fill in the quality level's, before any work."""
    if to not in LAYOUT_NAMES:
        raise LayoutError(f"unknown layout {to!r}; expected one of {', '.join(LAYOUT_NAMES)}")
    level = get_quality(quality)
    chosen_sampling = supersample is not None and supersample != 1
    filter, supersample, prefilter = _level_choices(level, filter, supersample, prefilter)
    lod_bias = level.lod_bias if lod_bias is None else lod_bias
    adaptive = np.asarray(level.adaptive, dtype=np.float64)
    if filter not in FILTERS:
        raise ArgumentError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTERS)}")
    if preset is None:
        # keep the source's face convention (an in-place resize must not change it)
        preset = env.preset if get_layout(env.layout).is_cube else "openexr"
    get_preset(preset)
    if size is None:
        size = natural_size(env, to)
    if int(size) != size or size < 1:
        raise ArgumentError(f"`size` must be a positive integer; got {size!r}")
    if to == "latlong" and size % 2:
        raise ArgumentError(f"`size` of a lat-long is its width and must be even; got {size}")
    if supersample == "adaptive":
        supersample = 0
    elif (isinstance(supersample, str) or int(supersample) != supersample
          or supersample < 1):
        raise ArgumentError(
            f"`supersample` must be a positive integer or 'adaptive'; got {supersample!r}")
    supersample = int(supersample)
    rotation = as_rotation(rotate)

    if nan not in NAN_POLICIES:
        raise ArgumentError(
            f"unknown nan policy {nan!r}; expected one of {', '.join(NAN_POLICIES)}")
    target = get_projection(to, preset)
    rules = (_pixel_rule(source_pixel_centres, env.layout, env.preset, _SOURCE_RULE),
             _pixel_rule(pixel_centres, to, preset, _OUTPUT_RULE))
    _check_rules(env, target, int(size), rules, filter, bool(prefilter))
    _check_resources(env, target, to, int(size), supersample)
    return _Choices(level, chosen_sampling, filter, supersample, bool(prefilter), float(lod_bias),
                    adaptive, preset, int(size), rotation, target, rules)


def _check_rules(env: EnvironmentMap, target, size: int, rules, filter: str,
                 prefilter: bool) -> None:
    """Refuse what a pixel-centre rule other than texel centres cannot be applied to.

    A source with another rule is read by bilinear (or nearest) taps that stay
    inside its image (an edge-inclusive lat-long's first and last columns are one
    meridian, its rows end on the poles): bicubic taps would cross them, and it
    has no mip levels (a lat-long read without its repeated column does not halve).
    """
    source_rule = rules[0]
    if source_rule == CENTRE_RULE:
        return
    source = env.projection
    if source.kind == CUBE and source_rule not in (CENTRE_RULE, PIXEL_RULES["edge"].numbers):
        raise ArgumentError(f"{_SOURCE_RULE}: a cube layout is read with the centre or "
                            "edge rule (its faces' taps stay inside their cells); got "
                            f"{_rule_name(source_rule)!r}")
    if filter == "bicubic":
        raise ArgumentError(f"{_SOURCE_RULE} other than centre are read with the "
                            "bilinear or nearest filter; got filter 'bicubic'")
    target_shape = target.image_shape(size)
    if prefilter and _minifies(source, env.image.shape, target, target_shape):
        raise ArgumentError(
            f"a source with {_SOURCE_RULE} {_rule_name(source_rule)!r} is read without "
            f"mip levels, and this {target.name} of size {size} minifies it: pass "
            "prefilter=False (--quality fast), or a larger size")


def _rule_name(numbers) -> str:
    return next(name for name, rule in PIXEL_RULES.items() if rule.numbers == tuple(numbers))


def check_convert(
    env: EnvironmentMap,
    to: LayoutName | str,
    *,
    size: int | None = None,
    filter: FilterName | None = None,
    rotate: RotationLike = None,
    preset: PresetName | str | None = None,
    quality: QualityName = "balanced",
    supersample: int | Literal["adaptive"] | None = None,
    nan: NanPolicyName = "error",
    prefilter: bool | None = None,
    pixel_centres: PixelRuleName | None = None,
    source_pixel_centres: PixelRuleName | None = None,
) -> None:
    """Check what :func:`convert` would check, without converting.

    Options, sizes, and the memory and samples the conversion would need are
    checked from the sizes alone, so a command or a pipeline can refuse bad
    work before it starts (or shows progress).

    Raises
    ------
    ArgumentError, LayoutError, RotationError
        For options out of their domain.
    ResourceError
        When the output would not fit in the memory available.
    """
    _resolve(env, to, size=size, filter=filter, rotate=rotate, preset=preset, quality=quality,
             supersample=supersample, prefilter=prefilter, lod_bias=None, nan=nan,
             pixel_centres=pixel_centres, source_pixel_centres=source_pixel_centres)


def _check_resources(env: EnvironmentMap, target, to: str, size: int, supersample: int) -> None:
    """Refuse, before anything is allocated, a conversion beyond memory or sample bounds.

    The output (float32) and a sampling plan (8 bytes a texel for one tap,
    about 20 for supersampled stencils), or a pyramid a third the size of
    the source, are what a conversion allocates.
    """
    height, width = target.image_shape(size)
    texels = height * width
    plan = texels * (PLAN_BYTES_PER_TEXEL if supersample == 1 else STENCIL_BYTES_PER_TEXEL)
    needed = texels * env.channels * 4 + max(plan, env.pixels.nbytes // 3)
    check_memory(needed, f"a {to} of size {size} ({width}x{height}, {env.channels} channels)")
    check_supersample(supersample, texels)


def _resample_image(env, image, *, same_image, target, size, rotation, filter_code, supersample,
                    prefilter, lod_bias, adaptive, metric, fill, subset, progress,
                    rules=(None, None)):
    """Resample ``image`` (``env``'s pixels, or a cleaned copy) into ``target``.

    Returns the (H, W, C) float32 output and whether it is all finite (False
    as soon as a NaN or Inf was read; see :func:`_convert_by_plan`).  With
    ``same_image`` (the same spherical layout and size, no rotation) the
    output is a copy of ``image``.
    """
    if same_image:
        out = image.copy()
        # texels that see no direction get the fill, as every conversion gives them
        outside = ~target.support_mask(image.shape[:2])
        out[outside] = fill
        if env.alpha_channel is not None:
            out[outside, env.alpha_channel] = 0.0
        if progress is not None:
            progress(image.shape[0], image.shape[0])
        return out, _all_finite(out)
    from .kernels.jit import NS_PER_GATHER, NS_PER_SAMPLE, threads_for
    from .kernels.layout import layout_of
    from .kernels.resample import resample

    source = env.projection
    height, width = target.image_shape(size)
    source_rule, target_rule = (CENTRE_RULE if rule is None else rule for rule in rules)
    ruled = source_rule != CENTRE_RULE or target_rule != CENTRE_RULE
    if source_rule != CENTRE_RULE and source.kind == LATLONG:
        image, source_rule = _latlong_as_read(image, source_rule)
    if (not ruled and metric and prefilter and filter_code == BILINEAR and subset is None
            and _flux_minifies(env, target, size)
            and image.shape[0] * image.shape[1] <= MAX_SOURCE_TEXELS):
        # strong minification: every source texel split among the texels it overlaps
        alpha = -1 if env.alpha_channel is None else env.alpha_channel
        out = resample_by_flux(image, source, target, (height, width),
                               np.ascontiguousarray(rotation.T), alpha, fill,
                               _progress_reporter(progress, height))
        return out, _all_finite(out)
    path = _path(source, image.shape, target, (height, width), supersample, prefilter, metric,
                 filter_code)
    if ruled:
        # another pixel-centre rule: the one-pass kernel, which takes it in its one
        # texel-to-point step (the planned and staged paths spell that step out)
        path = "one-pass, mip levels" if path == "one-pass, mip levels" else "one-pass"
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
                                        numba.get_num_threads(), metric,
                                        cache=subset is None)
        return out, _all_finite(out)
    # a lat-long read into square texels: rows filtered along their length (the
    # kernel then picks levels by the rows' height)
    isotropic = source.kind == LATLONG and target.kind != LATLONG
    if use_mip and image is env.image and not ruled:
        pyramid = env.isotropic_pyramid if isotropic else env.pyramid
    elif use_mip:
        pyramid = build_pyramid(source, image, isotropic=isotropic)
    else:
        pyramid = single_level(source, image)
    source_tables = source.tables(image.shape[:2])
    target_tables = target.tables((height, width))
    out = np.zeros((height, width, env.channels), dtype=np.float32)
    arguments = (
        pyramid.levels, pyramid.offsets, pyramid.dims, pyramid.origins,
        layout_of(source.kind, image.shape, source_tables, source_rule), out,
        layout_of(target.kind, (height, width), target_tables, target_rule),
        np.ascontiguousarray(rotation.T), filter_code, supersample, adaptive, use_mip,
        lod_bias, alpha, fill,
    )
    with threads_for(samples * NS_PER_SAMPLE):
        for start, stop in bands:
            resample(*arguments, start, stop, metric)
            report(stop - start)
    return out, _all_finite(out)


def _latlong_as_read(image: np.ndarray, rule) -> tuple[np.ndarray, tuple[float, ...]]:
    """A lat-long with another pixel-centre rule, as the kernels read it, and its rule then.

    Edge-inclusive across (i / (W - 1)): the last column is the first one's meridian, so
    it is dropped, leaving W - 1 columns at i / (W - 1): the corner rule, whose columns
    wrap as texel centres' do.  Corner rule down (j / H): the rows start on the north pole
    and end a row short of the south one, so a row on that pole is added (the mean of the
    last row, the value every direction there converges to), leaving H + 1 rows at
    j / H: edge-inclusive.  Then every bilinear tap lies inside the image or wraps across
    the seam, and none crosses a pole.
    """
    offset_x, shrink_x, offset_y, shrink_y = rule
    if shrink_x == 1.0:
        image = image[:, :-1]
        offset_x, shrink_x = 0.0, 0.0
    if offset_y == 0.0 and shrink_y == 0.0:
        pole = image[-1:].mean(axis=1, keepdims=True, dtype=np.float64).astype(np.float32)
        image = np.concatenate([image, np.repeat(pole, image.shape[1], axis=1)], axis=0)
        shrink_y = 1.0
    return np.ascontiguousarray(image), (offset_x, shrink_x, offset_y, shrink_y)


def _copies_texels(env: EnvironmentMap, target, size: int, rotation: np.ndarray) -> bool:
    """Whether a conversion only copies or rearranges texels (layouts are never resampled).

    Cube to cube with the same face size, or a spherical layout to itself at
    the same size, without a rotation: every output texel centre's direction
    is a source texel centre's, where every filter reads the texel itself.
    ``convert`` then copies texels at any quality and with any filter, unless
    the caller asked for supersampling.
    """
    if not np.array_equal(rotation, np.eye(3)) or size != env.size:
        return False
    source = env.projection
    if source.kind == CUBE:
        return bool(target.kind == CUBE)
    return bool(target.kind == source.kind)


def _level_choices(level: QualityLevel, filter, supersample, prefilter):
    """A quality level's filter, supersample and prefilter, where the caller named none."""
    return (level.filter if filter is None else filter,
            level.supersample if supersample is None else supersample,
            level.prefilter if prefilter is None else prefilter)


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
                 bool(prefilter), level.solid_angle_weights, FILTER_CODES[filter])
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
        raise ArgumentError(f"`faces` selects faces of the 'faces' layout; got to={to!r}")
    names = get_preset(preset).face_names
    chosen = []
    for name in faces:
        if name not in names:
            raise ArgumentError(
                f"unknown face {name!r}; expected some of {', '.join(names)}")
        chosen.append(names.index(name))
    if not chosen:
        raise ArgumentError("`faces` names no face; expected some of " + ", ".join(names))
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
    from .kernels.layout import layout_of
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
    layout = layout_of(source.kind, image.shape, tables)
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
                gather_leftovers(image, layout, band.taps, band.fractions,
                                 band.leftovers, alpha, fill, start, out)
                written = out.reshape(-1, channels)[start * width + band.leftovers]
                finite = finite and bool(np.isfinite(written).all())
        else:
            gather_general(image, layout, band.taps, band.fractions, filter_code,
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
    from .kernels.scan import count_non_finite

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
    if projection.kind == CUBE:
        return 6.0 * projection.size_of(shape) ** 2
    if projection.kind in (MIRRORBALL, ANGULAR):
        return 0.25 * np.pi * height * width
    return float(height * width)


def _flux_minifies(env: EnvironmentMap, target, size: int) -> bool:
    """True when output texels are :data:`~envmap.sampling.flux.FLUX_MINIFICATION` times
    wider than the source's (sizes compared as equivalent lat-long widths)."""
    source_width = get_layout(env.layout).equivalent_width(env.size)
    return source_width >= FLUX_MINIFICATION * get_layout(target.name).equivalent_width(size)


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
    from .kernels.layout import layout_of
    from .kernels.resample import sample_directions

    if filter not in FILTERS:
        raise ArgumentError(
            f"unknown filter {filter!r}; expected one of {', '.join(FILTERS)}")
    dirs = np.asarray(dirs, dtype=np.float64)
    if dirs.shape[-1:] != (3,):
        raise ArgumentError(f"`dirs` must have shape (..., 3); got {dirs.shape}")
    flat = np.ascontiguousarray(dirs.reshape(-1, 3))
    image = env.image
    tables = env.projection.tables(image.shape[:2])
    out = np.zeros((flat.shape[0], 1, env.channels), dtype=np.float32)
    sample_directions(image, layout_of(env.projection.kind, image.shape, tables), flat,
                      FILTER_CODES[filter], out)
    return out.reshape(dirs.shape[:-1] + (env.channels,))

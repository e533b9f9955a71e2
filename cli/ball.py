"""``envmap ball``: photographs of a mirror ball -> an environment map.

One photograph, a bracket of exposures (several files), or several views (``--view``
groups, each a bracket or one file) shot from different sides of the ball.  The steps
are :mod:`envmap.photo`'s: merge the exposures, find the ball (or take ``--circle``),
unwrap it through the camera (``--fov``, ``--focal-mm`` with ``--sensor-mm``, or EXIF),
merge the views, write.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from pathlib import Path

import click

from envmap.projections import LAYOUT_NAMES

from . import options

__all__ = ["ball"]

log = logging.getLogger("envmap_cli")

DEFAULT_LAYOUT = "latlong"
"""The layout ``envmap ball`` writes unless --to says otherwise."""


def _parse_circle(ctx, param, value):
    """Callback: ``CX,CY,R`` in pixels, for each --circle given."""
    circles = []
    for text in value or ():
        parts = [part.strip() for part in text.split(",")]
        try:
            numbers = [float(part) for part in parts]
        except ValueError:
            numbers = []
        if len(numbers) != 3 or not all(math.isfinite(n) for n in numbers) or numbers[2] <= 0:
            raise click.BadParameter(
                f"expected the ball's centre and radius in pixels as CX,CY,R (e.g. 512,384,210); "
                f"got {text!r}")
        circles.append(tuple(numbers))
    return tuple(circles)


def _parse_times(ctx, param, value):
    """Callback: ``1/30,1/125,...`` seconds -> floats."""
    if value is None:
        return None
    times = []
    for part in (p.strip() for p in value.split(",")):
        try:
            top, _, bottom = part.partition("/")
            seconds = float(top) / float(bottom) if bottom else float(top)
        except (ValueError, ZeroDivisionError):
            seconds = math.nan
        if not (math.isfinite(seconds) and seconds > 0):
            raise click.BadParameter(f"expected exposure times in seconds > 0 such as 1/30,1/125; "
                                     f"got {value!r}")
        times.append(seconds)
    return tuple(times)


def _parse_view(ctx, param, value):
    """Callback: each --view is a comma-separated list of files."""
    views = []
    for text in value or ():
        files = tuple(part.strip() for part in text.split(",") if part.strip())
        if not files:
            raise click.BadParameter(f"expected one or more files separated by commas; got {text!r}")
        views.append(files)
    return tuple(views)


def _check_positive(ctx, param, value):
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"expected a number > 0; got {value}")
    return value


def _read_bracket(paths, times):
    """The exposures of one view (8-bit files as codes, others linear) and their times."""
    import numpy as np

    from envmap.errors import PhotoError
    from envmap.io import read_image

    images, found, metadata = [], [], {}
    for path in paths:
        data = read_image(path, linear=True)
        pixels = data.pixels[..., : min(3, data.pixels.shape[-1])]
        if data.source_dtype == "uint8":
            pixels = np.round(pixels * 255.0).astype(np.uint8)
        images.append(pixels)
        found.append(data.metadata.get("ExposureTime"))
        metadata = metadata or data.metadata
    shapes = {image.shape for image in images}
    if len(shapes) > 1:
        raise PhotoError(f"{paths[0]}: the exposures of one view differ in size; expected one size, "
                         f"found {', '.join(f'{s[1]}x{s[0]}' for s in sorted(shapes))}")
    if times is None and len(paths) > 1:
        if any(t is None for t in found):
            missing = paths[[t is None for t in found].index(True)]
            raise PhotoError(f"{missing}: no exposure time in its EXIF; expected one per file, "
                             "or give them all with --times")
        times = tuple(float(t) for t in found)
    return images, times, metadata


def _camera(fov, focal_mm, sensor_mm, orthographic, metadata, shape, source):
    from envmap.errors import PhotoError
    from envmap.photo import Camera, camera_from_focal, camera_from_fov, camera_from_metadata

    if orthographic:
        return Camera(shape[1], shape[0], None), "orthographic"
    if fov is not None:
        camera = camera_from_fov(fov, shape)
        return camera, f"--fov {fov:g}"
    if focal_mm is not None:
        camera = camera_from_focal(focal_mm, sensor_mm, shape)
        return camera, f"{focal_mm:g} mm on {sensor_mm:g} mm, {camera.fov:.1f} deg"
    camera = camera_from_metadata(metadata, shape)
    if camera is None:
        raise PhotoError(f"{source}: no focal length in its EXIF; expected --fov DEGREES (along the "
                         "longer side), --focal-mm with --sensor-mm, or --orthographic")
    return camera, f"EXIF, {camera.fov:.1f} deg"


PROGRESS_STEPS = 100
"""Steps of the unwrap's progress bar (a percentage)."""


@contextlib.contextmanager
def _progress_bar(ctx, texels: int, label: str):
    """A click progress bar on stderr while a large map is unwrapped (None otherwise)."""
    from .convert import PROGRESS_MIN_TEXELS

    verbosity = (ctx.obj or {}).get("verbosity", 0)
    if verbosity < 0 or texels < PROGRESS_MIN_TEXELS:
        yield None
        return
    with click.progressbar(length=PROGRESS_STEPS, label=label, file=sys.stderr) as bar:
        done = [0]

        def report(rows_done: int, rows_total: int) -> None:
            step = rows_done * PROGRESS_STEPS // max(rows_total, 1)
            bar.update(step - done[0])
            done[0] = step

        yield report


def _output_texels(layout: str, size: int | None, radius: float, preset: str) -> int:
    """Texels of the unwrapped map (the default size follows the ball's radius)."""
    from envmap import get_projection
    from envmap.photo.unwrap import default_size

    height, width = get_projection(layout, preset).image_shape(size or default_size(layout, radius))
    return height * width


def _describe_unseen(unwrapped) -> str:
    share = 1.0 - unwrapped.seen
    return (f"not seen: the {unwrapped.unseen_angle:.1f} deg cone behind the ball "
            f"({share:.1%} of the sphere), alpha 0 there")


@click.command(short_help="Turn photographs of a mirror ball into an environment map.")
@options.verbosity_options
@click.argument("photos", metavar="[PHOTO...]", nargs=-1)
@click.option("-o", "--output", "out_path", required=True, metavar="OUT",
              help="The environment map to write; its extension picks the format.")
@click.option("--view", "views", multiple=True, callback=_parse_view, metavar="FILES",
              help="One more view from another side: its files (a bracket) separated by commas. "
                   "Repeatable; PHOTO... is then the first view, if given.")
@click.option("--yaw", "yaws", multiple=True, type=float, metavar="DEG",
              help="Degrees about +Y each view after the first was shot from (the camera moved "
                   "from +Z towards +X is positive). Default: 90, 180, ...")
@click.option("--no-align", is_flag=True, default=False,
              help="Use the --yaw angles as they are (no refinement on the overlap).")
@click.option("--fov", type=float, default=None, callback=_check_positive, metavar="DEG",
              help="The camera's field of view in degrees along the photograph's longer side.")
@click.option("--focal-mm", type=float, default=None, callback=_check_positive, metavar="MM",
              help="The lens's focal length (with --sensor-mm).")
@click.option("--sensor-mm", type=float, default=None, callback=_check_positive, metavar="MM",
              help="The sensor's longer side (with --focal-mm).")
@click.option("--orthographic", is_flag=True, default=False,
              help="Parallel rays, the mirrorball layout's idealised camera.")
@click.option("--circle", "circles", multiple=True, callback=_parse_circle, metavar="CX,CY,R",
              help="The ball's centre and radius in pixels instead of finding it (once per view).")
@click.option("--times", callback=_parse_times, default=None, metavar="T1,T2,...",
              help="Exposure times in seconds of the files of a single view, e.g. 1/30,1/125 "
                   "(default: their EXIF).")
@click.option("--response", type=click.Choice(("recover", "srgb")), default="recover",
              show_default=True,
              help="How 8-bit brackets are linearised: a camera response recovered from the "
                   "bracket, or the sRGB curve.")
@click.option("--reflectance", type=float, default=1.0, show_default=True,
              callback=_check_positive, help="The ball's reflectance (colour is divided by it).")
@click.option("--to", "to_layout", type=click.Choice(LAYOUT_NAMES), default=DEFAULT_LAYOUT,
              show_default=True, help="Output layout.")
@options.size_opt
@options.rotate_opt
@options.preset_opt
@options.dtype_opt
@click.option("--preview", "preview_path", default=None, metavar="PREVIEW.png",
              help="Also write a tone-mapped 8-bit sRGB preview of the result.")
@click.option("--drop-alpha", is_flag=True, default=False,
              help="Leave the alpha channel (what the ball could not see) out, for .hdr and .jpg.")
@options.overwrite_opt
@click.pass_context
def ball(ctx, photos, out_path, views, yaws, no_align, fov, focal_mm, sensor_mm, orthographic,
         circles, times, response, reflectance, to_layout, size, rotate, preset, dtype,
         preview_path, drop_alpha, overwrite):
    """Unwrap photographs of a mirror ball into the environment map OUT.

    PHOTO... is one photograph or a bracket of exposures of one view (times from
    EXIF or --times).  The ball is found in the photograph (or given with
    --circle) and traced through the camera (--fov, --focal-mm with
    --sensor-mm, or the EXIF focal length): the result's frame is the
    mirrorball layout's, the camera on +Z, and what the ball cannot show is
    left at alpha 0.  --view adds views shot from other sides, which are
    aligned and blended without the photographer and the rim.

    \b
    Examples:
      envmap ball ball.exr -o probe.exr --fov 40
      envmap ball samples/bracket/*.jpg -o probe.exr --fov 40 --preview probe.png
      envmap ball --view a1.jpg,a2.jpg --view b1.jpg,b2.jpg --yaw 90 -o sky.exr --fov 40
    """
    groups = ((tuple(photos),) if photos else ()) + tuple(views)
    if not groups:
        raise click.UsageError("expected PHOTO... or --view FILES")
    if (focal_mm is None) != (sensor_mm is None):
        raise click.BadParameter("--focal-mm and --sensor-mm go together", ctx=ctx,
                                 param_hint="'--focal-mm'")
    chosen = sum(x is not None and x is not False for x in (fov, focal_mm, orthographic or None))
    if chosen > 1:
        raise click.BadParameter("give one camera: --fov, --focal-mm with --sensor-mm, or "
                                 "--orthographic", ctx=ctx, param_hint="'--fov'")
    if circles and len(circles) != len(groups):
        raise click.BadParameter(f"expected one --circle per view ({len(groups)}); got {len(circles)}",
                                 ctx=ctx, param_hint="'--circle'")
    if times is not None and len(groups) > 1:
        raise click.BadParameter("--times is for a single view; with --view, use the files' EXIF",
                                 ctx=ctx, param_hint="'--times'")
    if yaws and len(yaws) != len(groups) - 1:
        raise click.BadParameter(f"expected one --yaw per view after the first ({len(groups) - 1}); "
                                 f"got {len(yaws)}", ctx=ctx, param_hint="'--yaw'")
    if to_layout == "latlong" and size is not None and size % 2:
        raise click.BadParameter(f"the size of a lat-long is its width and must be even; got {size}",
                                 ctx=ctx, param_hint="'--size'")
    if to_layout == "faces" and not options.faces_pattern(out_path) \
            and not options.cube_container(out_path):
        raise click.BadParameter("--to faces writes six files and needs a name with a {face} token",
                                 ctx=ctx, param_hint="'OUT'")
    import envmap
    from envmap.io.write_map import check_output
    from envmap.photo import Circle, find_ball, merge_exposures, merge_views, unwrap
    from envmap.photo.ball import check_in_frame

    preset = preset or "openexr"
    also = () if preview_path is None else (preview_path,)
    check_output(out_path, to_layout, preset, 3 if drop_alpha else 4, alpha=not drop_alpha,
                 dtype=dtype, overwrite=overwrite, also=also, overwrite_hint=options.OVERWRITE_HINT)
    start = time.perf_counter()
    unwrapped = []
    for index, paths in enumerate(groups):
        name = paths[0] if len(paths) == 1 else f"{paths[0]} (+{len(paths) - 1})"
        images, view_times, metadata = _read_bracket(paths, times)
        merged = merge_exposures(images, view_times, response=response)
        if len(paths) > 1:
            log.info("%s: %s", name, merged.summary())
        photo = merged.radiance
        camera, how = _camera(fov, focal_mm, sensor_mm, orthographic, metadata, photo.shape, name)
        if circles:
            circle = Circle(*circles[index])
            check_in_frame(circle, photo.shape[:2], name)
            log.info("%s: ball given at %s", name, circle)
        else:
            circle = find_ball(photo, camera=camera, source=name)
            log.info("%s: ball at %s (%.0f%% of the rim on the fit)", name, circle, 100 * circle.score)
        single = len(groups) == 1
        layout = to_layout if single else DEFAULT_LAYOUT
        texels = _output_texels(layout, size if single else None, circle.r, preset)
        with _progress_bar(ctx, texels, "unwrapping") as report:
            result = unwrap(photo, circle, camera, layout=layout, size=size if single else None,
                            preset=preset, rotate=rotate if single else None,
                            reflectance=reflectance, progress=report)
        distance = "infinite (orthographic)" if math.isinf(result.distance) else \
            f"{result.distance:.2f} ball radii"
        log.info("%s: camera %s; distance %s", name, how, distance)
        log.info("%s: %s", name, _describe_unseen(result))
        unwrapped.append(result)
    if len(groups) == 1:
        env = unwrapped[0].env
    else:
        given = (0.0,) + (tuple(yaws) if yaws else tuple(90.0 * k for k in range(1, len(groups))))
        width = max(u.env.size for u in unwrapped)
        views_merged = merge_views([u.env for u in unwrapped], given, refine=not no_align, size=width)
        log.info("views at yaws %s deg; %.1f%% of the sphere covered",
                 ", ".join(f"{y:.2f}" for y in views_merged.yaws), 100 * views_merged.covered)
        env = views_merged.env
        if to_layout != env.layout or size is not None or rotate is not None:
            env = envmap.convert(env, to_layout, size=size, rotate=rotate, preset=preset)
    env.write(out_path, overwrite=overwrite, dtype=dtype, drop_alpha=drop_alpha)
    if preview_path is not None:
        from .convert import _write_preview

        _write_preview(env, preview_path, 0.0, overwrite)
    log.info("%s -> %s (%s %s) in %.2f s", ", ".join(p for g in groups for p in g[:1]), out_path,
             to_layout, Path(out_path).suffix, time.perf_counter() - start)

"""``envmap convert``: resample an environment map into another layout."""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from pathlib import Path

import click

from envmap.projections.presets import PIXEL_RULES

from . import options

__all__ = ["convert", "describe"]

log = logging.getLogger("envmap_cli")


def describe(env) -> str:
    """Short description of a map for messages: ``latlong 1024x512``, ``hcross, face 256``."""
    from envmap.projections import CUBE_LAYOUTS

    if env.layout not in CUBE_LAYOUTS:
        height, width = env.pixels.shape[:2]
        text = f"{env.layout} {width}x{height}"
    else:
        text = f"{env.layout}, face {env.size}"
        if env.preset != "openexr":
            text += f", {env.preset}"
    return text


_PIXEL_CHOICES = (*PIXEL_RULES, "preset")
"""``--pixel-centres`` values: the rules of ``envmap.projections.presets.PIXEL_RULES`` and
``preset``."""


def _check_exposure(ctx, param, value: float) -> float:
    """Callback: a finite exposure in stops."""
    if not math.isfinite(value):
        raise click.BadParameter(f"expected a finite number of stops; got {value}")
    return value


def _parse_faces(ctx, param, value):
    """``--faces px,nz`` -> ["px", "nz"] (checked against the preset later)."""
    if value is None:
        return None
    names = [part.strip() for part in value.split(",") if part.strip()]
    if not names:
        raise click.BadParameter("expected face names such as px,nz", ctx=ctx, param=param)
    return names


def _check_arguments(ctx, in_path, out_path, to_layout, from_layout, size) -> str | None:
    """Refuse contradictory arguments before any file is read; return the input layout."""
    if options.faces_pattern(in_path):
        if from_layout not in (None, "faces"):
            raise click.BadParameter(
                f"{in_path!r} is a {{face}} pattern, which names six face files (--from faces); "
                f"got --from {from_layout}", ctx=ctx, param_hint="'IN'")
        from_layout = "faces"
    out_faces = options.faces_pattern(out_path)
    if to_layout == "faces" and not out_faces and not options.cube_container(out_path):
        raise click.BadParameter(
            f"--to faces writes six files and needs a name with a {{face}} token, "
            f"e.g. sky_{{face}}.exr; got {out_path!r}", ctx=ctx, param_hint="'OUT'")
    if out_faces and to_layout != "faces":
        raise click.BadParameter(
            f"{out_path!r} is a {{face}} pattern, which is only for --to faces; "
            f"got --to {to_layout}", ctx=ctx, param_hint="'OUT'")
    if to_layout == "latlong" and size is not None and size % 2:
        raise click.BadParameter(
            f"the size of a lat-long is its width and must be even; got {size}",
            ctx=ctx, param_hint="'--size'")
    return from_layout


def _write_preview(env, preview_path: str, exposure: float, overwrite: bool) -> None:
    """Tone-map the result (exposure, highlight roll-off) into an 8-bit sRGB image."""
    from envmap import io
    from envmap.render.tonemap import display

    image = env.image
    if env.alpha_channel is not None and env.alpha_channel != image.shape[-1] - 1:
        image = image[..., [k for k in range(image.shape[-1]) if k != env.alpha_channel]
                      + [env.alpha_channel]]
    shown = display(image[..., :4], exposure, alpha=env.alpha_channel is not None)
    io.write_image(Path(preview_path), shown, overwrite=overwrite)
    log.info("preview -> %s", preview_path)


PROGRESS_MIN_TEXELS = 4_000_000
"""Conversions with at least this many output texels show a progress bar."""


def _announce_first_compile(env, to_layout, size, quality, filter_name, supersample,
                            rotate) -> None:
    """Say why the very first conversion of its kind after installing takes longer."""
    from envmap.convert import conversion_kernel
    from envmap.kernels.jit import cache_is_warm

    kernel = conversion_kernel(env, to_layout, size, filter_name, quality=quality,
                               supersample=supersample, rotate=rotate)
    if not cache_is_warm(kernel):
        log.info(options.FIRST_COMPILE_MESSAGE)


@contextlib.contextmanager
def _progress_bar(ctx, env, to_layout, size, preset):
    """A click progress bar on stderr for large conversions (None otherwise)."""
    import envmap

    verbosity = (ctx.obj or {}).get("verbosity", 0)
    size = size or envmap.natural_size(env, to_layout)
    height, width = envmap.get_projection(to_layout, preset).image_shape(size)
    if verbosity < 0 or height * width < PROGRESS_MIN_TEXELS:
        yield None
        return
    with click.progressbar(length=height, label="converting", file=sys.stderr) as bar:
        done = [0]

        def report(rows_done: int, rows_total: int) -> None:
            bar.update(rows_done - done[0])
            done[0] = rows_done

        yield report


def _check_mips(ctx, out_path: str, to_layout: str) -> None:
    """Refuse ``--mips`` where the output file cannot hold mip levels, before any work."""
    if options.cube_container(out_path):
        return
    if not out_path.lower().endswith(".exr"):
        raise click.BadParameter("--mips writes mip levels into a .dds or .ktx2 cube or a "
                                 f"tiled .exr; got {out_path!r}", ctx=ctx,
                                 param_hint="'--mips'")
    if to_layout in ("faces", "mirrorball", "angular"):
        raise click.BadParameter(f"--mips in a tiled .exr holds a lat-long or one cube image "
                                 f"(a strip or cross); got --to {to_layout}", ctx=ctx,
                                 param_hint="'--mips'")


@click.command(short_help="Convert an environment map to another layout.")
@options.verbosity_options
@options.input_arg
@options.output_arg
@options.to_opt
@options.resampling_options
@options.dtype_opt
@options.compression_opt
@options.linear_opt
@options.linear_input_opt
@click.option("--faces", "faces", callback=_parse_faces, default=None, metavar="NAMES",
              help="With --to faces: compute and write only these faces, e.g. px,nz.")
@click.option("--preview", "preview_path", default=None, metavar="PREVIEW.png",
              help="Also write a tone-mapped 8-bit sRGB preview of the result.")
@click.option("--exposure", type=float, default=0.0, show_default=True, metavar="EV",
              callback=_check_exposure, help="Exposure of --preview, in stops.")
@click.option("--drop-alpha", is_flag=True, default=False,
              help="Leave the alpha channel out (for .hdr and .jpg, which store none).")
@click.option("--mips", is_flag=True, default=False,
              help="Also write the mip chain (box-filtered, weighted by solid angle): into a "
                   ".dds or .ktx2 cube (power-of-two faces), or a tiled .exr of a lat-long or "
                   "one cube image.")
@click.option("--pixel-centres", "pixel_centres", type=click.Choice(_PIXEL_CHOICES),
              default=None, help="Where OUT's texel i of N sits: centre ((i + 0.5) / N, the "
                                 "default), edge (i / (N - 1), OpenEXR's), corner (i / N), "
                                 "centre-edge, or preset: what --preset's program uses.")
@click.option("--from-pixel-centres", "from_pixel_centres", type=click.Choice(_PIXEL_CHOICES),
              default=None, help="The same for IN (preset: what --from-preset's program "
                                 "uses).")
@options.overwrite_opt
@click.pass_context
def convert(ctx, in_path, out_path, to_layout, from_layout, from_preset, size, quality,
            filter_name, supersample, nan_policy, rotate, preset, dtype, compression, linear,
            linear_input, faces, preview_path, exposure, drop_alpha, mips, pixel_centres,
            from_pixel_centres, overwrite):
    """Convert the environment map IN to the layout --to and write it to OUT.

    The format of OUT follows its extension (.exr, .hdr, .png, .jpg, .tif, and
    the cube containers .dds and .ktx2, which hold any cube layout as GL faces).
    For the faces layout, IN or OUT is a pattern with a {face} token that
    names six files (sky_{face}.exr: sky_px.exr ... sky_nz.exr).  The input
    layout is read from the file or its aspect ratio; square images need
    --from mirrorball or --from angular.

    \b
    Examples:
      envmap convert sky.exr cross.png --to hcross
      envmap convert sky.exr sky_{face}.exr --to faces --preset gl --size 512
      envmap convert ball.hdr sky.exr --from mirrorball --to latlong --rotate 90,0,0
      envmap convert big.exr thumb.png --to mirrorball --size 256 --quality best
      envmap convert sky.exr sky_{face}.exr --to faces --faces px,nz
      envmap convert sky.exr cross.exr --to hcross --preview cross.png --exposure -1
      envmap convert sky.exr sky.ktx2 --to faces --size 512 --mips --dtype rgb9e5
      envmap convert sky.exr sky_mips.exr --to latlong --mips
      envmap convert sky.exr sky_ue.exr --to latlong --preset unreal --pixel-centres preset
    """
    from_layout = _check_arguments(ctx, in_path, out_path, to_layout, from_layout, size)
    if mips:
        _check_mips(ctx, out_path, to_layout)
    if faces is not None:
        from envmap.projections.presets import get_preset

        if to_layout != "faces":
            raise click.BadParameter(
                f"--faces selects faces of --to faces; got --to {to_layout}",
                ctx=ctx, param_hint="'--faces'")
        known = get_preset(preset or "openexr").face_names
        unknown = [name for name in faces if name not in known]
        if unknown:
            raise click.BadParameter(
                f"unknown face {unknown[0]!r}; expected some of {','.join(known)}",
                ctx=ctx, param_hint="'--faces'")
    import envmap
    from envmap.io.write_map import check_output

    also = () if preview_path is None else (preview_path,)
    check = dict(dtype=dtype, compression=compression, overwrite=overwrite, faces=faces,
                 also=also, overwrite_hint=options.OVERWRITE_HINT)
    check_output(out_path, to_layout, preset or "openexr", None, **check)  # before reading
    start = time.perf_counter()
    env = envmap.read(in_path, layout=from_layout, preset=from_preset,
                      linear=True if linear_input else None)
    log.debug("read %s: %r", in_path, env)
    if preset is None:
        preset = env.preset if env.layout in envmap.projections.CUBE_LAYOUTS else "openexr"
    dropped = env.alpha_channel is not None and drop_alpha
    check_output(out_path, to_layout, preset, env.channels - dropped,
                 alpha=env.alpha_channel is not None and not dropped, **check)
    rules = dict(pixel_centres=pixel_centres, source_pixel_centres=from_pixel_centres)
    envmap.check_convert(env, to_layout, size=size, filter=filter_name, rotate=rotate,
                         preset=preset, quality=quality, supersample=supersample, nan=nan_policy,
                         **rules)
    _announce_first_compile(env, to_layout, size, quality, filter_name, supersample, rotate)
    with _progress_bar(ctx, env, to_layout, size, preset) as report:
        out = envmap.convert(env, to_layout, size=size, filter=filter_name, rotate=rotate,
                             preset=preset, quality=quality, supersample=supersample,
                             nan=nan_policy, progress=report, faces=faces, **rules)
    log.debug("converted in %.2f s: %r", time.perf_counter() - start, out)
    out.write(out_path, overwrite=overwrite, dtype=dtype, compression=compression,
              linear=True if linear else None, drop_alpha=drop_alpha, mips=mips)
    if preview_path is not None:
        _write_preview(out, preview_path, exposure, overwrite)
    elapsed = time.perf_counter() - start
    log.info("%s (%s) -> %s (%s) in %.2f s", in_path, describe(env), out_path, describe(out),
             elapsed)

"""``envmap ibl``: image-based lighting outputs of an environment map, for an engine.

Writes into OUTDIR only what ``--only`` asks for (nothing else is computed):
the specular mip chain (``specular.ktx2``/``.dds`` with the levels as mips,
or ``specular_<level>.exr``/``.hdr`` as vertical strips, one per level), the
irradiance cube (``irradiance.<ext>``), the DFG table (``dfg.exr``, float32)
and ``ibl.json``: the roughness of each level, the mapping, sample counts,
the SH coefficients in the named convention, the preset and envmap's version.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import click

from envmap.ibl.mapping import MAPPINGS
from envmap.ibl.output import (
    CONTAINERS,
    FORMATS,
    LIMITS,
    OUTPUTS,
    PRESET_SH_CONVENTIONS,
    IblOptions,
)
from envmap.ibl.quality import IBL_QUALITY

from . import options

__all__ = ["ibl", "OUTPUTS", "FORMATS", "PRESET_SH_CONVENTIONS"]

log = logging.getLogger("envmap_cli")


def _parse_list(value: str | None, kind, what: str) -> list | None:
    if value is None:
        return None
    parts = [part.strip() for part in value.split(",") if part.strip()]
    if not parts:
        raise click.BadParameter(f"expected {what}; got {value!r}")
    try:
        return [kind(part) for part in parts]
    except ValueError:
        raise click.BadParameter(f"expected {what}; got {value!r}") from None


def _roughness(ctx, param, value):
    values = _parse_list(value, float, "roughness values in [0, 1] such as 0,0.25,0.5,1")
    if values is not None and any(not 0.0 <= v <= 1.0 for v in values):
        raise click.BadParameter(f"expected roughness values in [0, 1]; got {value!r}")
    return values


def _only(ctx, param, value):
    names = _parse_list(value, str, "some of " + ",".join(OUTPUTS))
    if names is None:
        return list(OUTPUTS)
    unknown = [name for name in names if name not in OUTPUTS]
    if unknown:
        raise click.BadParameter(f"unknown output {unknown[0]!r}; expected some of "
                                 f"{','.join(OUTPUTS)}")
    return [name for name in OUTPUTS if name in names]


def _range(key: str) -> click.IntRange:
    low, high = LIMITS[key]
    return click.IntRange(min=low, max=high)


def _flag(key: str) -> str:
    return "--" + key.replace("_", "-")


@click.command(short_help="Make image-based lighting outputs (specular, irradiance, SH, DFG).")
@options.verbosity_options
@options.input_arg
@click.option("-o", "--output", "outdir", required=True, metavar="OUTDIR",
              help="Directory to write into (made if missing).")
@click.option("--preset", type=options._presets, default=None,
              help="The engine: face convention of the cubes, roughness mapping and SH "
                   "convention. Default: the input's for cube inputs, else openexr.")
@options.from_opt
@options.from_preset_opt
@click.option("--size", type=_range("size"), default=256, show_default=True,
              help="Face edge of the specular chain's level 0 (level k: size / 2^k).")
@click.option("--levels", type=_range("levels"), default=None,
              help="Levels of the specular chain. Default: down to 8x8 faces.")
@click.option("--roughness", callback=_roughness, default=None, metavar="R0,R1,...",
              help="The roughness of each level, given directly (sets --levels).")
@click.option("--mapping", type=click.Choice(tuple(MAPPINGS)), default=None,
              help="Roughness of each level: " + "; ".join(
                  f"{m.name}: {m.description}" for m in MAPPINGS.values())
              + ". Default: the preset's engine's.")
@click.option("--irradiance-size", type=_range("irradiance_size"), default=32,
              show_default=True, help="Face edge of the irradiance cube.")
@click.option("--sh-order", type=_range("sh_order"), default=2, show_default=True,
              help="Highest band of the SH coefficients in ibl.json.")
@click.option("--dfg-size", type=_range("dfg_size"), default=128,
              show_default=True, help="Entries per axis of the DFG table.")
@click.option("--multiscatter", is_flag=True, default=False,
              help="DFG table for multiple-scattering compensation: (bias, scale + bias).")
@click.option("--quality", type=click.Choice(tuple(IBL_QUALITY)), default=options.DEFAULT_QUALITY,
              show_default=True, help="Speed-accuracy trade. " + "; ".join(
                  f"{q.name}: {q.description}" for q in IBL_QUALITY.values()) + ".")
@click.option("--only", callback=_only, default=None, metavar="LIST",
              help="Compute only these, comma-separated: " + ",".join(OUTPUTS) + ".")
@click.option("--format", "file_format", type=click.Choice(FORMATS), default="exr",
              show_default=True,
              help="Cube files: dds/ktx2 hold the chain as mips; exr/hdr one vstrip a level.")
@options.overwrite_opt
@click.pass_context
def ibl(ctx, in_path, outdir, preset, from_layout, from_preset, size, levels, roughness,
        mapping, irradiance_size, sh_order, dfg_size, multiscatter, quality, only,
        file_format, overwrite):
    """Make the image-based lighting outputs of the environment map IN in OUTDIR.

    The specular chain holds the map blurred by GGX lobes of growing
    roughness (split sum, n = v = r), level 0 being the map itself; the
    irradiance cube holds E/pi (a white map gives 1); ibl.json records the
    roughness of each level, the SH coefficients and what was made.

    \b
    Examples:
      envmap ibl sky.exr -o ibl/ --preset gltf --format ktx2
      envmap ibl sky.exr -o ibl/ --preset unity --format dds
      envmap ibl sky.exr -o ibl/ --only sh,dfg
      envmap ibl sky.exr -o ibl/ --roughness 0,0.25,0.5,0.75,1 --size 128
    """
    import envmap
    from envmap.ibl.output import write_ibl
    from envmap.io.write_map import check_output

    start = time.perf_counter()
    settings = IblOptions(only=tuple(only), preset=preset, size=size, levels=levels,
                          roughness=tuple(roughness) if roughness is not None else None,
                          mapping=mapping, irradiance_size=irradiance_size, sh_order=sh_order,
                          dfg_size=dfg_size, multiscatter=multiscatter, quality=quality,
                          format=file_format)
    problem = settings.problem(_flag)
    if problem is not None:
        raise click.BadParameter(problem[1], param_hint=f"'{_flag(problem[0])}'")
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{outdir!r} exists and is not a directory",
                                 param_hint="'--output'")
    targets: dict[str, list[Path]] = {}
    for file in settings.files():
        targets.setdefault(file.kind, []).append(out / file.name)
    out.mkdir(parents=True, exist_ok=True)
    cube_preset = preset or "openexr"
    for name in ("specular", "irradiance"):
        for path in targets.get(name, []):
            check_output(path, "vstrip" if file_format not in CONTAINERS else "faces",
                         cube_preset, None, overwrite=overwrite,
                         overwrite_hint=options.OVERWRITE_HINT)
    options.check_output_targets(targets.get("dfg", []) + targets["json"], overwrite)

    env = envmap.read(in_path, layout=from_layout, preset=from_preset)
    log.debug("read %s: %r", in_path, env)
    verbosity = (ctx.obj or {}).get("verbosity", 0)
    with click.progressbar(length=settings.steps(), label="ibl", file=sys.stderr,
                           hidden=verbosity < 0) as bar:
        shown = [0]

        def report(done: int, total: int) -> None:
            bar.update(done - shown[0])
            shown[0] = done

        write_ibl(env, settings, targets, input_name=str(in_path), overwrite=overwrite,
                  progress=report)
    log.info("%s -> %s (%s) in %.2f s", in_path, outdir, ", ".join(only),
             time.perf_counter() - start)

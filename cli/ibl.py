"""``envmap ibl``: image-based lighting outputs of an environment map, for an engine.

Writes into OUTDIR only what ``--only`` asks for (nothing else is computed):
the specular mip chain (``specular.ktx2``/``.dds`` with the levels as mips,
or ``specular_<level>.exr``/``.hdr`` as vertical strips, one per level), the
irradiance cube (``irradiance.<ext>``), the DFG table (``dfg.exr``, float32)
and ``ibl.json``: the roughness of each level, the mapping, sample counts,
the SH coefficients in the named convention, the preset and envmap's version.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

import click

from envmap.ibl.mapping import MAPPINGS
from envmap.ibl.quality import IBL_QUALITY

from . import options

__all__ = ["ibl", "OUTPUTS", "FORMATS", "PRESET_SH_CONVENTIONS"]

log = logging.getLogger("envmap_cli")

OUTPUTS = ("specular", "irradiance", "sh", "dfg")
"""What ``--only`` may name, in the order they are computed."""

FORMATS = ("exr", "dds", "ktx2", "hdr")
"""``--format`` of the cubes: containers with mips, or one vertical strip per level."""

CONTAINERS = ("dds", "ktx2")
"""Formats that hold a whole chain in one file."""

PRESET_SH_CONVENTIONS = {"threejs": "threejs", "threejs-cubetexture": "threejs",
                         "gltf": "gltf", "filament": "filament-shader"}
"""The SH convention written for a preset (``condon-shortley`` for the others)."""

DFG_GL_ORDER = ("filament",)
"""Presets whose engines read the DFG table bottom row first (cmgen's "GL order")."""

JSON_NAME = "ibl.json"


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


def _targets(outdir: Path, only: list[str], file_format: str, levels: int) -> dict[str, list[Path]]:
    paths: dict[str, list[Path]] = {}
    if "specular" in only:
        if file_format in CONTAINERS:
            paths["specular"] = [outdir / f"specular.{file_format}"]
        else:
            paths["specular"] = [outdir / f"specular_{k}.{file_format}" for k in range(levels)]
    if "irradiance" in only:
        paths["irradiance"] = [outdir / f"irradiance.{file_format}"]
    if "dfg" in only:
        paths["dfg"] = [outdir / "dfg.exr"]
    paths["json"] = [outdir / JSON_NAME]
    return paths


def _write_cubes(chain, path_list: list[Path], file_format: str, overwrite: bool) -> None:
    """A chain of ``faces`` maps: one container with mips, or one vstrip per level."""
    from envmap.io.write_map import gl_faces

    first = chain[0]
    if file_format in CONTAINERS:
        mips = [gl_faces(level.pixels, "faces", level.preset) for level in chain[1:]]
        import envmap

        envmap.write(first, path_list[0], overwrite=overwrite, mip_levels=mips or None)
        return
    for level, path in zip(chain, path_list):
        strip = level.convert("vstrip", preset=level.preset)
        strip.write(path, overwrite=overwrite, dtype="float" if file_format == "exr" else None)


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
@click.option("--size", type=click.IntRange(min=1, max=8192), default=256, show_default=True,
              help="Face edge of the specular chain's level 0 (level k: size / 2^k).")
@click.option("--levels", type=click.IntRange(min=1, max=14), default=None,
              help="Levels of the specular chain. Default: down to 8x8 faces.")
@click.option("--roughness", callback=_roughness, default=None, metavar="R0,R1,...",
              help="The roughness of each level, given directly (sets --levels).")
@click.option("--mapping", type=click.Choice(tuple(MAPPINGS)), default=None,
              help="Roughness of each level: " + "; ".join(
                  f"{m.name}: {m.description}" for m in MAPPINGS.values())
              + ". Default: the preset's engine's.")
@click.option("--irradiance-size", type=click.IntRange(min=1, max=1024), default=32,
              show_default=True, help="Face edge of the irradiance cube.")
@click.option("--sh-order", type=click.IntRange(min=0, max=8), default=2, show_default=True,
              help="Highest band of the SH coefficients in ibl.json.")
@click.option("--dfg-size", type=click.IntRange(min=1, max=1024), default=128,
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
    from envmap.ibl import mapping as mapping_module
    from envmap.io.write_map import check_output
    from envmap.projections import CUBE_LAYOUTS

    start = time.perf_counter()
    if roughness is not None:
        if levels is not None and levels != len(roughness):
            raise click.BadParameter(f"--levels {levels} but --roughness gives "
                                     f"{len(roughness)} values", param_hint="'--levels'")
        levels = len(roughness)
    if file_format in CONTAINERS and "specular" in only and size & (size - 1):
        raise click.BadParameter(f"a .{file_format} chain halves each level: --size must be "
                                 f"a power of two; got {size}", param_hint="'--size'")
    from envmap.ibl.specular import default_levels

    count = levels if levels is not None else default_levels(size)
    if count > size.bit_length():
        raise click.BadParameter(f"a chain with {size}-texel faces has at most "
                                 f"{size.bit_length()} levels; got {count}",
                                 param_hint="'--levels'")
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{outdir!r} exists and is not a directory",
                                 param_hint="'--output'")
    targets = _targets(out, only, file_format, count)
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
    if preset is None:
        preset = env.preset if env.layout in CUBE_LAYOUTS else "openexr"
    mapping = mapping or mapping_module.mapping_for_preset(preset)
    record: dict = {"envmap_version": envmap.__version__, "input": str(in_path),
                    "preset": preset, "quality": quality, "format": file_format}
    steps = {"specular": count, "irradiance": 1, "sh": 1, "dfg": 1}
    total = sum(steps[name] for name in only)
    verbosity = (ctx.obj or {}).get("verbosity", 0)
    with click.progressbar(length=total, label="ibl", file=sys.stderr,
                           hidden=verbosity < 0) as bar:
        if "specular" in only:
            record["specular"] = _specular(env, size, count, roughness, mapping, quality,
                                           preset, targets["specular"], file_format,
                                           overwrite, bar)
        if "irradiance" in only:
            from envmap.ibl import irradiance

            cube = irradiance(env, irradiance_size, quality=quality, preset=preset)
            _write_cubes([cube], targets["irradiance"], file_format, overwrite)
            record["irradiance"] = {"file": targets["irradiance"][0].name,
                                    "size": irradiance_size, "stores": "E/pi",
                                    "method": "exact sums over every input texel"
                                    if quality == "exact" else
                                    f"exact sums over a {IBL_QUALITY[quality].irradiance_face}^2-"
                                    "face mip of the clamped cube, bright texels at full "
                                    "resolution"}
            bar.update(1)
        if "sh" in only:
            record["sh"] = _sh(env, sh_order, preset)
            bar.update(1)
        if "dfg" in only:
            record["dfg"] = _dfg(dfg_size, multiscatter, preset, targets["dfg"][0], overwrite)
            bar.update(1)
    from envmap.io import staged_files

    with staged_files(targets["json"]) as (temporary,):
        temporary.write_text(json.dumps(record, indent=2) + "\n")
    log.info("%s -> %s (%s) in %.2f s", in_path, outdir, ", ".join(only),
             time.perf_counter() - start)


def _specular(env, size, count, roughness, mapping, quality, preset, paths, file_format,
              overwrite, bar) -> dict:
    from envmap.ibl import get_mapping, specular

    done = [0]

    def report(levels_done: int, levels: int) -> None:
        bar.update(levels_done - done[0])
        done[0] = levels_done

    chain = specular(env, size, levels=count, roughness=roughness, mapping=mapping,
                     quality=quality, preset=preset, progress=report)
    _write_cubes(chain, paths, file_format, overwrite)
    return {
        "files": [path.name for path in paths],
        "mapping": "given" if roughness is not None else mapping,
        "mapping_rule": None if roughness is not None else get_mapping(mapping).description,
        "definition": "LD(r) = int L D(h) max(0, r.l) dl / int D(h) max(0, r.l) dl, GGX, "
                      "alpha = roughness^2, n = v = r",
        "levels": [{"level": k, "size": int(level.pixels.shape[1]),
                    "roughness": level.metadata["envmap:roughness"],
                    "samples": level.metadata["envmap:ibl_samples"],
                    "method": level.metadata["envmap:ibl_method"]}
                   for k, level in enumerate(chain)],
    }


def _sh(env, order: int, preset: str) -> dict:
    from envmap.ibl import SH_CONVENTIONS, export_sh, sh_coefficients
    from envmap.projections.presets import get_preset

    convention = PRESET_SH_CONVENTIONS.get(preset, "condon-shortley")
    if order != 2 and convention in ("gltf", "filament-shader"):
        convention = "condon-shortley"
    coeffs = sh_coefficients(env, order, frame=get_preset(preset).matrix.T)
    return {"order": order, "convention": convention,
            "description": SH_CONVENTIONS[convention].description,
            "frame": f"directions in the {preset} preset's program frame, z the polar axis",
            "channels": list(env.channel_names),
            "coefficients": export_sh(coeffs, convention).tolist()}


def _dfg(size: int, multiscatter: bool, preset: str, path: Path, overwrite: bool) -> dict:
    from envmap import io
    from envmap.ibl import dfg_table

    table = dfg_table(size, multiscatter)
    gl_order = preset in DFG_GL_ORDER
    image = table[::-1] if gl_order else table
    io.write_image(path, image, channel_names=("R", "G"), dtype="float", overwrite=overwrite)
    return {"file": path.name, "size": size, "multiscatter": multiscatter,
            "channels": ["bias", "scale + bias"] if multiscatter else ["scale", "bias"],
            "columns": "n.v = (i + 0.5) / size, left to right",
            "rows": ("roughness = (j + 0.5) / size, "
                     + ("bottom to top (GL order)" if gl_order else "top to bottom")),
            "visibility": "Smith GGX height-correlated", "fresnel": "Schlick",
            "sample_type": "float32"}

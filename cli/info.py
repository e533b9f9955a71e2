"""``envmap info``: layout, size, sample type, radiometry and lights of environment maps."""

from __future__ import annotations

import json
import math
from typing import Any

import click

from . import options

__all__ = ["info", "describe_file"]

def _finite_or_none(values) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


LIGHT_COUNT = 4
"""How many lights ``envmap info --lights`` lists at most."""


def describe_lights(env) -> list[dict[str, Any]]:
    """The map's lights, brightest first, as JSON-ready dicts, each saying if it dominates."""
    from envmap.ibl.lights import find_lights, is_dominant

    lights = find_lights(env, LIGHT_COUNT)
    return [{**light.to_dict(), "dominant": index == 0 and is_dominant(light)}
            for index, light in enumerate(lights)]


def describe_file(path: str, layout: str | None, preset: str | None,
                  lights: bool = False) -> dict[str, Any]:
    """Read one map and describe it as a JSON-ready dict (see ``envmap info --help``).

    With ``lights``, the dict also holds ``lights``: :func:`describe_lights`.
    """
    import numpy as np

    import envmap

    env = envmap.read(path, layout=layout, preset=preset)
    valid = env.valid_mask()
    values = env.pixels[valid]  # (texels, channels)
    finite = np.isfinite(values)
    has_finite = finite.any(axis=0)
    low = np.where(finite, values, np.inf).min(axis=0, initial=np.inf)
    high = np.where(finite, values, -np.inf).max(axis=0, initial=-np.inf)
    flux = env.flux()
    if env.layout == "faces":
        height, width = env.pixels.shape[1:3]
    else:
        height, width = env.pixels.shape[:2]
    report: dict[str, Any] = {
        "file": path,
        "layout": env.layout,
        "preset": env.preset if env.layout in envmap.projections.CUBE_LAYOUTS else None,
        "size": int(env.size),
        "width": int(width),
        "height": int(height),
        "files": 6 if env.layout == "faces" and options.faces_pattern(path) else 1,
        "dtype": env.file_dtype,
        "channels": list(env.channel_names),
        "alpha_channel": env.alpha_channel,
        "valid_texels": int(valid.sum()),
        "min": [v if ok else None for v, ok in zip(_finite_or_none(low), has_finite)],
        "max": [v if ok else None for v, ok in zip(_finite_or_none(high), has_finite)],
        "nan": int(np.isnan(values).sum()),
        "inf": int(np.isinf(values).sum()),
        "flux": _finite_or_none(flux),
        "mean": _finite_or_none(flux / (4.0 * math.pi)),
    }
    if lights:
        report["lights"] = describe_lights(env)
    return report


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.6g}"


def format_light(index: int, light: dict[str, Any]) -> list[str]:
    """One light on two lines: direction, azimuth and elevation; size, radiance, share."""
    x, y, z = light["direction"]
    radiance = ", ".join(f"{v:.4g}" for v in light["radiance"])
    first = (f"{index}: direction {x:+.4f}, {y:+.4f}, {z:+.4f} (azimuth "
             f"{light['azimuth_deg']:+.1f}, elevation {light['elevation_deg']:+.1f} deg)")
    second = (f"{'':{len(str(index))}}  solid angle {light['solid_angle']:.4g} sr (diameter "
              f"{light['angular_diameter_deg']:.2f} deg), radiance {radiance}, share "
              f"{100 * light['share']:.1f} %")
    return [first + ("  dominant" if light["dominant"] else ""), second]


def format_report(report: dict[str, Any]) -> str:
    """The aligned text block ``envmap info`` prints for one file."""
    layout = report["layout"]
    if report["preset"] is not None:
        layout += f" (preset {report['preset']})"
    shape = f"{report['width']}x{report['height']}"
    if report["files"] > 1:
        shape = f"{report['files']} files of {shape}"
    channels = ", ".join(report["channels"])
    if report["alpha_channel"] is not None:
        channels += f" (alpha: {report['channels'][report['alpha_channel']]})"
    fields = [
        ("layout", layout),
        ("size", f"{report['size']} ({shape})"),
        ("dtype", report["dtype"]),
        ("channels", channels),
        ("non-finite", f"{report['nan']} NaN, {report['inf']} Inf"),
    ]
    rows = [
        ("min", report["min"]),
        ("max", report["max"]),
        ("flux", report["flux"]),
        ("mean", report["mean"]),
    ]
    key_width = max(len(key) for key, _ in fields)
    lines = [report["file"]]
    lines += [f"  {key:<{key_width}}  {value}" for key, value in fields]
    cells = [[_number(v) for v in values] for _, values in rows]
    column = max(len(text) for text in [*report["channels"], *sum(cells, [])])
    header = " ".join(f"{name:>{column}}" for name in report["channels"])
    lines.append(f"  {'':<{key_width}}  {header}")
    for (key, _), texts in zip(rows, cells):
        lines.append(f"  {key:<{key_width}}  " + " ".join(f"{t:>{column}}" for t in texts))
    if "lights" in report:
        if not report["lights"]:
            lines.append(f"  {'lights':<{key_width}}  none (no region ten times brighter than "
                         f"the median)")
        for index, light in enumerate(report["lights"], start=1):
            for number, text in enumerate(format_light(index, light)):
                key = "lights" if index == 1 and number == 0 else ""
                lines.append(f"  {key:<{key_width}}  {text}")
    return "\n".join(lines)


@click.command(short_help="Describe environment maps: layout, size, range, flux.")
@options.verbosity_options
@options.inputs_arg
@options.from_opt
@options.from_preset_opt
@options.json_opt
@click.option("--lights", "lights", is_flag=True, default=False,
              help=f"Also find the map's lights, brightest first (at most {LIGHT_COUNT}): "
                   "direction, azimuth and elevation as --orbit takes them, solid angle and "
                   "angular diameter, radiance, share of the map's light; the dominant one "
                   "is marked.")
def info(in_paths, from_layout, from_preset, as_json, lights):
    """Describe each environment map IN.

    For every file: its layout, size (the --size value and WxH), the
    sample type stored in the file, its channels, the value range per
    channel over the texels that see a direction, the count of NaN and Inf
    values, the total flux per channel (the sum of value x solid angle, in
    the file's units x sr) and the mean radiance (flux / 4 pi).  A {face}
    pattern names six face files.

    --lights adds the map's bright compact regions (envmap.ibl.find_lights,
    docs/ibl.md): each one's direction (X, Y, Z, and azimuth from +Z towards
    +X and elevation in degrees, as `envmap render --orbit` takes them),
    solid angle in sr and angular diameter, mean RGB radiance and share of
    the map's luminous flux.  The dominant light, which a preview's shadow
    follows, is marked; a constant or smooth map has none.

    IN may also be a folder (its image files) or a quoted glob
    ('maps/**/*.exr').  A file that cannot be described gets a one-line
    error on stderr and an "error" entry in the report, the others are
    still described, and the exit status is then 2.

    \b
    Examples:
      envmap info sky.exr
      envmap info ball.hdr --from mirrorball --json
      envmap info sky.exr --lights
      envmap info 'maps/**/*.exr' --json > report.json
    """
    from envmap.errors import EnvmapError
    from envmap.pipeline import expand_inputs

    items = expand_inputs(in_paths)
    reports = []
    for item in items:
        if item.skip_reason is not None:
            continue
        try:
            reports.append(describe_file(item.path, from_layout, from_preset, lights))
        except EnvmapError as error:
            click.echo(f"{options.PROG}: error: {error}", err=True)
            reports.append({"file": item.path, "error": str(error)})
    if as_json:
        click.echo(json.dumps(reports, indent=2, allow_nan=False))
    else:
        click.echo("\n\n".join(
            f"{report['file']}\n  error       {report['error']}" if "error" in report
            else format_report(report) for report in reports))
    if any("error" in report for report in reports):
        raise SystemExit(2)

"""``envmap presets``: the engines' cube-face conventions, their frames and how each is verified."""

from __future__ import annotations

import click

from . import options

__all__ = ["presets"]

_AXIS_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def _matrix_text(matrix) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{int(v):d}" for v in row) + "]"
                           for row in matrix) + "]"


def _pixel_text(preset) -> str:
    """The preset's pixel-centre rule: its name and where texel i of N sits."""
    rule = preset.pixel_rule
    if rule.across == rule.down.replace("j", "i"):
        return f"{rule.name}, texel i of N at {rule.across}"
    return f"{rule.name}, texel i at {rule.across} across, row j at {rule.down} down"


def _cross(preset) -> str:
    """The preset's hcross as a grid of cells, each the envmap axis its face shows."""
    cells = {(row, col): _AXIS_NAMES[axis] for row, col, axis, _, _ in preset.cell_axes("hcross")}
    lines = []
    for row in range(3):
        lines.append("  " + "".join(f"[{cells[row, col]:^4}]" if (row, col) in cells else " " * 6
                                    for col in range(4)).rstrip())
    return "\n".join(lines)


def _strip(preset) -> str:
    """The six stored faces as a strip of boxes: the file token, then the envmap axes."""
    axes = preset.face_axes()
    rows = [("file token", list(preset.face_names)),
            ("shows (centre)", [_AXIS_NAMES[axes[k, 0]] for k in range(6)]),
            ("image right", [_AXIS_NAMES[axes[k, 1]] for k in range(6)]),
            ("image up", [_AXIS_NAMES[axes[k, 2]] for k in range(6)])]
    border = "+" + "+".join(["--------"] * 6) + "+"
    lines = [border]
    for label, values in rows:
        lines.append("|" + "|".join(f"{value:^8}" for value in values) + f"|  {label}")
    lines.append(border)
    return "\n".join(lines)


@click.command(short_help="List the cube-face presets: engines' frames and how they are verified.")
@options.verbosity_options
@click.argument("name", required=False, type=click.Choice(tuple(options.PRESET_NAMES)))
@click.option("--picture", "picture_path", default=None, metavar="OUT.png",
              help="With NAME: write the orientation pattern as an hstrip of that preset.")
@options.overwrite_opt
def presets(name, picture_path, overwrite):
    """List the presets, or show one (NAME) with its faces.

    A preset is how an engine names and orients the six faces of a cube, and
    M, the matrix from the engine's frame to envmap's (d_envmap = M d_engine;
    det M = -1: the engine's frame is a mirror image). A cube written with
    --preset NAME shows in that engine what it shows for the source lat-long.

    \b
    Examples:
      envmap presets
      envmap presets unity
      envmap presets threejs --picture threejs_faces.png
    """
    from envmap.projections.presets import PRESETS

    if name is None:
        if picture_path is not None:
            raise click.BadParameter("--picture needs a preset NAME", param_hint="'--picture'")
        width = max(len(n) for n in PRESETS)
        for preset in PRESETS.values():
            det = "-1 (mirrored)" if preset.mirrored else "+1"
            click.echo(f"{preset.name:<{width}}  M = {_matrix_text(preset.matrix)}  det {det}")
            click.echo(f"{'':<{width}}  {preset.description}")
            click.echo(f"{'':<{width}}  source: {preset.source}")
            click.echo(f"{'':<{width}}  verified: {preset.verified}")
            click.echo(f"{'':<{width}}  pixel centres: {_pixel_text(preset)}")
        return
    preset = PRESETS[name]
    click.echo(f"{preset.name}: {preset.description}")
    det = "-1 (a mirror image of envmap's frame)" if preset.mirrored else "+1"
    click.echo(f"M = {_matrix_text(preset.matrix)}  (d_envmap = M d_engine), det {det}")
    click.echo(f"source: {preset.source}")
    click.echo(f"verified: {preset.verified}")
    click.echo(f"pixel centres: {_pixel_text(preset)} ({preset.pixel_source})")
    click.echo(f"face pixel centres: {preset.face_pixel_centres} ({preset.face_pixel_source})")
    if preset.pixel_centres != "centre" or preset.face_pixel_centres != "centre":
        click.echo("  applied with --pixel-centres preset (OUT) or --from-pixel-centres preset "
                   "(IN); envmap's own is centre")
    click.echo("stored faces (hstrip, faces files and DDS/KTX2 order):")
    click.echo(_strip(preset))
    click.echo(f"hcross ({preset.crosses} cross: {preset.cross_source}), the envmap axis each "
               "cell shows (vcross: the first three columns, the fourth cell under the "
               "bottom one, turned 180 degrees):")
    click.echo(_cross(preset))
    if picture_path is not None:
        _write_picture(picture_path, name, overwrite)


def _write_picture(path: str, name: str, overwrite: bool) -> None:
    """The orientation pattern as an hstrip with the preset, 8-bit sRGB."""
    from pathlib import Path

    import numpy as np

    import envmap
    from envmap.data.scenes import orientation_pattern
    from envmap.io.write_map import check_output

    size = 128
    check_output(path, "hstrip", name, 3, overwrite=overwrite)
    dirs, _ = envmap.texel_directions("hstrip", size, preset=name)
    strip = envmap.EnvironmentMap.from_array(
        np.clip(orientation_pattern(dirs.reshape(-1, 3)), 0, 1).reshape(dirs.shape),
        "hstrip", preset=name)
    strip.write(Path(path), overwrite=overwrite)
    click.echo(f"orientation pattern -> {path}")

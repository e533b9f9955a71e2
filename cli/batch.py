"""``envmap batch``: convert many environment maps by a recipe, resumably, locally or on Dask."""

from __future__ import annotations

import logging
import sys
from typing import Any

import click

from envmap.io import FILE_FORMATS

from . import options

__all__ = ["batch"]

log = logging.getLogger("envmap_cli")

_FORMATS = tuple(extension.lstrip(".") for extension in FILE_FORMATS)
"""Output formats ({ext}): every extension of the format registry, without the dot."""

_CONVERSION_OPTIONS = ("to_layout", "size", "quality", "filter_name", "supersample", "nan_policy",
                       "rotate", "preset", "dtype", "compression", "linear", "out_format", "mips")
"""Parameters that describe the one output of a batch without a recipe."""

_KEY_FLAGS = {"size": "--size", "format": "--format", "dtype": "--dtype", "name": "--name",
              "compression": "--compression", "quality": "--quality", "filter": "--filter",
              "supersample": "--supersample", "rotate": "--rotate", "preset": "--preset",
              "nan": "--nan", "linear": "--linear", "mips": "--mips"}
"""Recipe keys and the ``envmap batch`` options that set them, for messages."""

EXIT_FAILED = 1
"""Exit status when some inputs failed (the others were done)."""

INTERRUPT_REPORTED = "envmap.interrupt_reported"
"""``ctx.meta`` key: the command has said what an interruption kept (the group adds nothing)."""

EXIT_INTERRUPTED = 130
"""Exit status when the batch was interrupted by SIGINT (SIGTERM: 143, 128 + the signal)."""


def _flag(ctx: click.Context, name: str) -> str:
    for param in ctx.command.params:
        if param.name == name:
            return param.opts[0]
    return name  # pragma: no cover


def _given(ctx: click.Context, name: str) -> bool:
    source = ctx.get_parameter_source(name)
    return source not in (None, click.core.ParameterSource.DEFAULT)


def _build_recipe(ctx: click.Context, params: dict):
    """The recipe: the --recipe file, or one output made of the conversion options."""
    from envmap.pipeline import Recipe, RecipeError, load_recipe

    given = [name for name in _CONVERSION_OPTIONS if _given(ctx, name)]
    if params["recipe_path"] is not None:
        if given:
            flags = ", ".join(_flag(ctx, name) for name in given)
            raise click.UsageError(
                f"--recipe and {flags} conflict: a recipe gives each output its own settings; "
                "drop the option(s) or put them in the recipe", ctx=ctx)
        recipe = load_recipe(params["recipe_path"])
        recipe = recipe.with_input_options(params["from_layout"], params["from_preset"])
        if _given(ctx, "name"):
            recipe = recipe.with_default_name(params["name"])
    else:
        if params["to_layout"] is None:
            raise click.UsageError("give the outputs: --recipe RECIPE.toml, or --to LAYOUT "
                                   "(with the options of 'envmap convert')", ctx=ctx)
        if params["to_layout"] == "latlong" and params["size"] is not None and params["size"] % 2:
            raise click.BadParameter(f"the size of a lat-long is its width and must be even; "
                                     f"got {params['size']}", ctx=ctx, param_hint="'--size'")
        output = {
            "name": params["name"],
            "size": params["size"],
            "format": params["out_format"],
            "dtype": params["dtype"],
            "compression": params["compression"],
            "linear": True if params["linear"] else None,
            "preset": params["preset"],
            "rotate": list(params["rotate"]) if params["rotate"] else None,
            "mips": True if params["mips"] else None,
        }
        for key, name in (("quality", "quality"), ("filter", "filter_name"),
                          ("supersample", "supersample"), ("nan", "nan_policy")):
            if _given(ctx, name):
                output[key] = params[name]
        try:
            recipe = Recipe.single(params["to_layout"], from_layout=params["from_layout"],
                                   from_preset=params["from_preset"], **output)
        except RecipeError as error:
            # A one-output recipe's message names recipe keys; name the flags instead.
            message = str(error).replace("[[outputs]] #1: ", "")
            for key, flag in _KEY_FLAGS.items():
                message = message.replace(f"`{key}`", flag)
            raise click.UsageError(message, ctx=ctx) from None
    if params["linear_input"]:
        from dataclasses import replace

        from envmap.pipeline import InputRule

        recipe = replace(recipe, inputs=recipe.inputs + (InputRule("*", linear=True),))
    return recipe


class _ProgressDisplay:
    """The progress bar on stderr (count, ETA, current file) and per-input messages."""

    def __init__(self, enabled: bool, verbosity: int) -> None:
        self.enabled = enabled
        self.verbosity = verbosity
        self.bar: Any = None  # a click progress bar once the total is known
        self.in_flight: dict[str, None] = {}
        self.tty = sys.stderr.isatty()

    def __call__(self, progress) -> None:
        if self.enabled and self.bar is None and progress.total:
            self.bar = click.progressbar(
                length=progress.total, label="converting", show_eta=True, show_pos=True,
                item_show_func=lambda item: item, file=sys.stderr,
                width=24)
            self.bar.__enter__()
        if progress.event == "start":
            self.in_flight[progress.current] = None
            if self.bar is not None:
                self.bar.update(0, self._current())
            return
        self.in_flight.pop(progress.current, None)
        if progress.record is not None:
            self._report(progress.record)
        elif progress.shared is not None:
            self._report_shared(progress.shared)
        if self.bar is not None:
            self.bar.update(1, self._current())

    def _current(self) -> str:
        """The oldest input in progress: the one a worker has most likely started on."""
        current = next(iter(self.in_flight), "")
        return self._short(current)

    @staticmethod
    def _short(path: str) -> str:
        return path if len(path) <= 40 else "..." + path[-37:]

    def _echo_above(self) -> None:
        if self.bar is not None and self.tty:
            click.echo("\r\033[K", nl=False, err=True)

    def _report(self, record) -> None:
        if record.status == "failed":
            self._echo_above()
            log.error("%s: %s", record.path, record.reason)
        elif record.status == "skipped" and self.verbosity > 0:
            self._echo_above()
            log.info("%s: skipped: %s", record.path, record.reason)
        for output in record.outputs:
            for warning in output.warnings:
                self._echo_above()
                log.warning("%s: %s", output.name, warning)
        if self.verbosity > 0 and record.status in ("converted", "up-to-date"):
            self._echo_above()
            made = ", ".join(f"{o.name} ({o.status})" for o in record.outputs + record.ibl)
            log.info("%s: %s in %.2f s: %s", record.path, record.status,
                      record.timings.get("total", 0.0), made)

    def _report_shared(self, output) -> None:
        """A file made once for the batch (a DFG table)."""
        if output.status == "failed":
            self._echo_above()
            log.error("%s: %s", output.name, output.error)
        elif self.verbosity > 0:
            self._echo_above()
            log.info("%s: %s", output.name, output.status)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


def _print_plan(result) -> None:
    """What a dry run found, on stdout."""
    for output in result.shared:
        action = "write" if output.status == "planned" else output.status
        click.echo(f"batch: {action:<10} {output.name}  ({output.layout}, size {output.size})")
    for record in result.records:
        head = f"{record.path}: {record.status}"
        if record.layout:
            head += f" ({record.layout} {record.width}x{record.height})"
        if record.reason:
            head += f": {record.reason}"
        click.echo(head)
        for output in record.outputs + record.ibl:
            action = "write" if output.status == "planned" else output.status
            click.echo(f"  {action:<10} {output.name}  ({output.layout}, size {output.size})")


@click.command(short_help="Convert many maps by a recipe, resumably, locally or on Dask.")
@options.verbosity_options
@click.argument("inputs", metavar="INPUTS...", nargs=-1, required=True)
@click.option("-o", "--outdir", required=True, metavar="OUTDIR",
              help="Folder for the outputs (created).")
@click.option("--recipe", "recipe_path", metavar="RECIPE.toml",
              type=click.Path(dir_okay=False),
              help="TOML recipe: several outputs per input, image-based lighting "
                   "([[ibl]]) too (see docs/batch.md).")
@click.option("--to", "to_layout", type=click.Choice(options.LAYOUT_NAMES), default=None,
              help="Output layout, for one output per input without a recipe.")
@options.resampling_options
@click.option("--format", "out_format", type=click.Choice(_FORMATS), default=None,
              help="Output format ({ext}). Default: the name's extension, else exr.")
@options.dtype_opt
@options.compression_opt
@options.linear_opt
@options.linear_input_opt
@click.option("--mips", is_flag=True, default=False,
              help="Write the mip chain: into a .dds or .ktx2 cube, or a tiled OpenEXR "
                   "(lat-longs, strips and crosses).")
@click.option("--name", default="{stem}_{layout}.{ext}", show_default=True, metavar="TEMPLATE",
              help="Output name inside OUTDIR, with {stem} {layout} {size} {face} {ext} {dir}. "
                   "With --recipe: for the outputs that do not name themselves.")
@click.option("-j", "--jobs", type=click.IntRange(min=0), default=None, metavar="N",
              help="Local worker processes (0: one per CPU).  [default: 1]")
@click.option("--threads", type=click.IntRange(min=1), default=None, metavar="N",
              help="Compute threads per conversion. Default: CPUs / workers.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on a Dask cluster: the scheduler's address, e.g. tcp://host:8786.")
@click.option("--force", is_flag=True, default=False,
              help="Redo every output, even those up to date.")
@click.option("--dry-run", is_flag=True, default=False,
              help="Say what would be done (hashing and reading inputs); write nothing.")
@click.option("--manifest", "manifest_path", type=click.Path(dir_okay=False), default=None,
              metavar="PATH", help="The manifest JSON.  [default: OUTDIR/manifest.json]")
@click.pass_context
def batch(ctx, inputs, outdir, recipe_path, to_layout, from_layout, from_preset, size, quality,
          filter_name, supersample, nan_policy, rotate, preset, out_format, dtype, compression,
          linear, linear_input, mips, name, jobs, threads, scheduler, force, dry_run,
          manifest_path):
    """Convert every environment map in INPUTS into OUTDIR.

    INPUTS are files, folders (the files in them) and globs ('maps/**/*.exr'
    recurses).  Files that are not images are skipped; six face files
    NAMEpx.EXT ... NAMEnz.EXT found together are one input.  A recipe gives
    several outputs per input, each with its own layout, size, quality and
    format, and [[ibl]] tables the outputs of 'envmap ibl' (the DFG table
    once per batch); without one, --to and the options of 'envmap convert'
    describe the one output.

    Outputs appear complete or not at all, and a rerun skips the outputs
    whose input content and settings have not changed (--force redoes them),
    so an interrupted batch is resumed by running it again.  OUTDIR/manifest.json
    records every input's hash, settings, outputs, timings and errors.
    A failing input is reported and the batch goes on.  Exit status: 0, 1 if
    an input failed, 2 for a usage error, 130 when interrupted (143 by
    SIGTERM).

    \b
    Examples:
      envmap batch samples/ -o out/ --recipe samples/recipe.toml --jobs 2
      envmap batch samples/ -o out/ --recipe samples/recipes/godot.toml
      envmap batch 'maps/**/*.exr' -o cubes/ --to faces --size 512 \\
          --name '{dir}/{stem}_{face}.{ext}'
      envmap batch maps/ -o out/ --recipe recipe.toml --scheduler tcp://head:8786
    """
    params = dict(ctx.params)
    if scheduler is not None and jobs is not None:
        raise click.UsageError("--jobs and --scheduler conflict: --jobs starts local workers, "
                               "--scheduler uses the Dask cluster's", ctx=ctx)
    recipe = _build_recipe(ctx, params)

    from envmap import pipeline

    verbosity = (ctx.obj or {}).get("verbosity", 0)
    display = _ProgressDisplay(enabled=verbosity >= 0 and not dry_run and sys.stderr.isatty(),
                               verbosity=verbosity)
    try:
        result = pipeline.run(recipe, list(inputs), outdir, jobs=1 if jobs is None else jobs,
                              scheduler=scheduler, force=force, dry_run=dry_run,
                              manifest=manifest_path, progress=display, threads=threads)
    except pipeline.BatchInterrupted as interrupted:
        # The command group's signal handling sets the exit status (130 for
        # SIGINT, 143 for SIGTERM); say here what was kept, once.
        display.close()
        log.warning("interrupted; finished work is kept and recorded, rerun to go on")
        log.info("%s", interrupted.result.summary())
        ctx.meta[INTERRUPT_REPORTED] = True
        raise
    finally:
        display.close()
    if dry_run:
        _print_plan(result)
    log.info("%s", result.summary())
    if result.failed or result.shared_failed:
        ctx.exit(EXIT_FAILED)

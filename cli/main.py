"""The ``envmap`` command group: verbosity, version and the error boundary.

Subcommands live one per module (:mod:`envmap_cli.convert`,
:mod:`envmap_cli.info`).  This module imports neither numba nor envmap's
kernels, so ``envmap --help`` and ``envmap --version`` answer at once.
"""

from __future__ import annotations

import logging

import click

from . import options
from .batch import batch
from .convert import convert
from .info import info
from .render import render

__all__ = ["cli", "configure_logging"]

_LOGGERS = ("envmap", "envmap_cli")
"""Loggers whose messages the command line shows on stderr."""


class _EchoHandler(logging.Handler):
    """Write records with ``click.echo`` to the stderr current at emit time."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            click.echo(self.format(record), err=True)
        except Exception:  # pragma: no cover - logging's own policy
            self.handleError(record)


class _Formatter(logging.Formatter):
    """Info lines as they are; others prefixed ``envmap: <level>: ``."""

    def format(self, record: logging.LogRecord) -> str:
        message = record.getMessage()
        if record.levelno == logging.INFO:
            return message
        return f"{options.PROG}: {record.levelname.lower()}: {message}"


def configure_logging(verbosity: int):
    """Show envmap's log messages on stderr at a level set by ``-v``/``-q``.

    ``verbosity`` 0 shows info (the success line) and warnings, -1 (``-q``)
    warnings only, -2 (``-qq``) errors only, 1 (``-v``) debug messages too.

    Returns a function that puts the loggers back as they were, so that
    running the command inside another program (or a test) leaves no trace.
    """
    level = min(max(logging.INFO - 10 * verbosity, logging.DEBUG), logging.CRITICAL)
    handler = _EchoHandler()
    handler.setFormatter(_Formatter())
    saved = []
    for name in _LOGGERS:
        logger = logging.getLogger(name)
        saved.append((logger, logger.level, logger.propagate))
        logger.addHandler(handler)
        logger.setLevel(level)
        logger.propagate = False

    def restore() -> None:
        for logger, old_level, old_propagate in saved:
            logger.removeHandler(handler)
            logger.setLevel(old_level)
            logger.propagate = old_propagate

    return restore


class EnvmapGroup(click.Group):
    """A click group whose user errors are one line ``envmap: error: ...``, exit 2."""

    def make_context(self, info_name, args, parent=None, **extra):
        with options.error_boundary():
            return super().make_context(info_name, args, parent=parent, **extra)

    def invoke(self, ctx: click.Context):
        with options.error_boundary():
            return super().invoke(ctx)


@click.group(cls=EnvmapGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="envmap", prog_name=options.PROG,
                      message="%(prog)s %(version)s")
@options.verbose_opt
@options.quiet_opt
@click.pass_context
def cli(ctx: click.Context, verbose: int, quiet: int) -> None:
    """Convert and inspect environment maps.

    Layouts: latlong, mirrorball, angular, faces (six files named by a
    {face} pattern), hcross, vcross, hstrip, vstrip.  The frame is
    right-handed with +Y up.

    \b
    Examples:
      envmap convert sky.exr cross.png --to hcross
      envmap convert probe.hdr sky_{face}.exr --from angular --to faces
      envmap info sky.exr --json
    """
    verbosity = verbose - quiet
    ctx.call_on_close(configure_logging(verbosity))
    ctx.ensure_object(dict)
    ctx.obj["verbosity"] = verbosity


cli.add_command(convert)
cli.add_command(info)
cli.add_command(batch)
cli.add_command(render)

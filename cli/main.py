"""The ``envmap`` command group: verbosity, version, the error boundary and signals.

Subcommands live one per module (:mod:`envmap_cli.convert`,
:mod:`envmap_cli.info`).  This module imports neither numba nor envmap's
kernels, so ``envmap --help`` and ``envmap --version`` answer at once.

Signals are handled here, for every command.  While a command runs, SIGINT
(Ctrl-C) and SIGTERM raise :class:`Interrupted`, a ``KeyboardInterrupt``:
the command unwinds through its ``finally`` blocks and context managers
(the atomic writer removes its temporary files), and the process exits with
status 128 + the signal's number, 130 for SIGINT and 143 for SIGTERM, after
one line on stderr.  While the program is still starting (importing
modules, before any file is touched) the same signals end it at once with
the same status.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from types import FrameType
from typing import Any, NoReturn

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that end a command (and their exit status, 128 + their number)."""


def _exit_at_once(signum: int, frame: FrameType | None) -> NoReturn:
    """Start-up handler: nothing has been written yet, so leave without unwinding."""
    with suppress(OSError):
        os.write(2, f"envmap: interrupted ({signal.Signals(signum).name})\n".encode())
    os._exit(128 + signum)


def _running_as_the_program() -> bool:
    """Whether this process is the ``envmap`` program itself, not a library user or a worker.

    The ``envmap`` console script and ``python -m envmap_cli.main``; not a
    test or another program importing the command group, and not a batch's
    worker process (which imports the main script again).
    """
    if multiprocessing.parent_process() is not None:
        return False
    if threading.current_thread() is not threading.main_thread():
        return False
    program = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return __name__ == "__main__" or program in ("envmap", "envmap.exe")


if _running_as_the_program():
    for _signum in _SIGNALS:
        signal.signal(_signum, _exit_at_once)

import logging  # noqa: E402 - after the start-up handlers, so a signal during imports is clean

import click  # noqa: E402

from . import options  # noqa: E402
from .ball import ball  # noqa: E402
from .batch import INTERRUPT_REPORTED, batch  # noqa: E402
from .convert import convert  # noqa: E402
from .ibl import ibl  # noqa: E402
from .info import info  # noqa: E402
from .presets import presets  # noqa: E402
from .render import render  # noqa: E402
from .warmup import warm_up_command  # noqa: E402

__all__ = ["cli", "configure_logging", "Interrupted", "main"]

_LOGGERS = options.LOGGERS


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
    level = options.log_level(verbosity)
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


class Interrupted(KeyboardInterrupt):
    """A command stopped by a signal: SIGINT or SIGTERM, raised where the program was.

    A ``KeyboardInterrupt``, so everything that cleans up after Ctrl-C (the
    atomic writer, a batch saving its manifest) cleans up after SIGTERM too.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Signals:
    """The signal handlers of a running command, and the first signal received."""

    def __init__(self) -> None:
        self.received: int | None = None

    def _raise(self, signum: int, frame: FrameType | None) -> NoReturn:
        if self.received is None:
            self.received = signum
        raise Interrupted(signum)

    @contextmanager
    def installed(self) -> Iterator[None]:
        """Raise :class:`Interrupted` on SIGINT and SIGTERM inside the block.

        Only the main thread can set handlers; elsewhere (a command run from a
        thread) the caller's handlers stay.  The previous handlers come back
        afterwards, so running the command inside another program leaves no
        trace.
        """
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous: dict[signal.Signals, Any] = {}
        try:
            for number in _SIGNALS:
                previous[number] = signal.signal(number, self._raise)
            yield
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)

    def status(self, error: BaseException | None = None) -> int:
        """Exit status for an interrupted command: 128 + the signal (130 for plain Ctrl-C)."""
        signum: int = self.received or getattr(error, "signum", None) or int(signal.SIGINT)
        return 128 + signum


def _exit_interrupted(signals: _Signals, error: KeyboardInterrupt,
                      reported: bool = False) -> NoReturn:
    """One line on stderr (unless the command said it already), then the signal's status."""
    status = signals.status(error)
    if not reported:
        name = signal.Signals(status - 128).name
        click.echo(f"{options.PROG}: interrupted ({name})", err=True)
    sys.exit(status)


class EnvmapGroup(click.Group):
    """A click group whose user errors are one line ``envmap: error: ...``, exit 2.

    It also owns the signals: while a command runs, SIGINT and SIGTERM
    raise :class:`Interrupted`, and an interrupted command ends with one
    line and exit status 130 (SIGINT) or 143 (SIGTERM).
    """

    _signals: _Signals | None = None

    def main(self, *args: Any, **kwargs: Any) -> Any:
        signals = _Signals()
        self._signals = signals
        try:
            with signals.installed():
                return super().main(*args, **kwargs)
        except KeyboardInterrupt as error:  # one that escaped make_context and invoke
            _exit_interrupted(signals, error)
        finally:
            self._signals = None

    def _interrupted(self, error: KeyboardInterrupt, ctx: click.Context | None = None) -> NoReturn:
        reported = ctx is not None and bool(ctx.meta.get(INTERRUPT_REPORTED))
        _exit_interrupted(self._signals or _Signals(), error, reported)

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            with options.error_boundary():
                return super().make_context(info_name, args, parent=parent, **extra)
        except KeyboardInterrupt as error:
            self._interrupted(error)

    def invoke(self, ctx: click.Context):
        try:
            with options.error_boundary():
                return super().invoke(ctx)
        except KeyboardInterrupt as error:
            self._interrupted(error, ctx)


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
cli.add_command(presets)
cli.add_command(ibl)
cli.add_command(ball)
cli.add_command(warm_up_command)


def main() -> None:
    """Run the command line (``python -m envmap_cli.main``)."""
    cli(prog_name=options.PROG)


if __name__ == "__main__":
    main()

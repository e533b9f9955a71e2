"""Arguments and options shared by the envmap commands, and the error boundary.

Each option is a module-level decorator, so every command spells, checks and
documents it the same way.  Callbacks validate *and* convert, raising
:class:`click.BadParameter`.

Only cheap modules are imported here (layout and preset names, no numba):
``envmap --help`` must stay fast.  Commands import the rest of envmap inside
their bodies.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections.abc import Iterator
from pathlib import Path

import click

from envmap.conventions import FACE_TOKEN
from envmap.errors import EnvmapError
from envmap.io import CUBE_EXTENSIONS, FILE_FORMATS
from envmap.limits import MAX_SIZE, MAX_SUPERSAMPLE
from envmap.projections import LAYOUT_NAMES
from envmap.projections.presets import PRESETS, USER_PRESET_SUFFIX, get_preset
from envmap.sampling.quality import FILTERS, NAN_POLICIES, QUALITY_LEVELS, choice_help

__all__ = [
    "PROG",
    "CliError",
    "error_boundary",
    "input_arg",
    "inputs_arg",
    "output_arg",
    "to_opt",
    "from_opt",
    "from_preset_opt",
    "size_opt",
    "quality_opt",
    "resampling_options",
    "filter_opt",
    "nan_opt",
    "linear_input_opt",
    "supersample_opt",
    "rotate_opt",
    "preset_opt",
    "dtype_opt",
    "compression_opt",
    "linear_opt",
    "overwrite_opt",
    "json_opt",
    "verbose_opt",
    "quiet_opt",
    "parse_rotation",
    "check_output_targets",
    "faces_pattern",
    "cube_container",
]

PROG = "envmap"
"""Program name used in messages."""

log = logging.getLogger("envmap_cli")

_HELP_REQUESTS: tuple[type[Exception], ...] = tuple(
    filter(None, [getattr(click.exceptions, "NoArgsIsHelpError", None)])
)
"""click (>= 8.2) raises this usage error to print help for a bare ``envmap``."""

WRITE_DTYPES: tuple[str, ...] = tuple(dict.fromkeys(
    dtype for file_format in FILE_FORMATS.values() for dtype in file_format.dtypes))
"""Sample types ``--dtype`` accepts (the output format decides which apply)."""

OVERWRITE_HINT = "use --overwrite to replace it"
"""How to replace an existing output, on the command line."""

DEFAULT_QUALITY = "balanced"
"""The quality level every user gets unless they ask for another."""


def _format_defaults() -> str:
    """'half for .exr, uint8 for .png, ...', from the format registry."""
    return ", ".join(f"{file_format.default_dtype} for {extension}"
                     for extension, file_format in FILE_FORMATS.items())


def _compressions() -> str:
    """'.exr: zip, none, ...; .tif: ...', from the format registry."""
    seen: dict[str, str] = {}
    for extension, file_format in FILE_FORMATS.items():
        if file_format.compressions and file_format.name not in seen:
            seen[file_format.name] = f"{extension}: {', '.join(file_format.compressions)}"
    return "; ".join(seen.values())


# --- errors ------------------------------------------------------------------


class CliError(click.ClickException):
    """An error the user caused, shown as one line ``envmap: error: ...`` (exit 2)."""

    exit_code = 2

    def show(self, file=None) -> None:
        click.echo(f"{PROG}: error: {self.format_message()}", err=True)


_PASS_THROUGH: tuple[type[Exception], ...] = (CliError, *_HELP_REQUESTS)
"""Exceptions the error boundary lets through unchanged."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _usage_message(error: click.UsageError) -> str:
    message = _one_line(error.format_message())
    ctx = error.ctx
    if ctx is not None:
        message += f" (see '{ctx.command_path} --help')"
    return message


@contextlib.contextmanager
def error_boundary() -> Iterator[None]:
    """Turn every error a user can cause into :class:`CliError`.

    envmap's own errors (:class:`envmap.errors.EnvmapError`) and click's
    usage and file errors become one line on stderr and exit status 2; their
    messages already name the file, what was expected and what was found.
    Anything else is a bug and propagates with its traceback.

    Warnings raised meanwhile (lossy writes...) are reported as
    ``envmap: warning: ...`` lines through logging, so ``-qq`` hides them;
    when the command fails, only its error is shown.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        failed = True
        try:
            yield
            failed = False
        except _PASS_THROUGH:
            raise
        except EnvmapError as error:
            raise CliError(_one_line(str(error))) from error
        except click.UsageError as error:
            raise CliError(_usage_message(error)) from error
        except click.ClickException as error:
            raise CliError(_one_line(error.format_message())) from error
        finally:
            # a failed command says one thing, its error; warnings are for results
            for warning in () if failed else caught:
                log.warning("%s", _one_line(str(warning.message)))


# --- validating callbacks -----------------------------------------------------


def parse_rotation(ctx, param, value: str | None) -> tuple[float, float, float] | None:
    """Callback: ``"YAW,PITCH,ROLL"`` in degrees -> a tuple of three floats."""
    if value is None:
        return None
    parts = [part.strip() for part in value.split(",")]
    try:
        angles = tuple(float(part) for part in parts)
    except ValueError:
        angles = ()
    if len(angles) != 3 or not all(abs(a) < float("inf") for a in angles):
        raise click.BadParameter(
            f"expected three finite angles in degrees as YAW,PITCH,ROLL (e.g. 90,0,0); "
            f"got {value!r}"
        )
    return angles[0], angles[1], angles[2]


def check_output_targets(paths: list[Path], overwrite: bool) -> None:
    """Refuse, before any work is done, outputs that could not be written.

    Raises :class:`CliError` when a file's directory is missing, a target is
    a directory, or a target exists and ``--overwrite`` was not given.
    """
    for path in paths:
        directory = path.parent
        if not directory.is_dir():
            raise CliError(f"{path}: cannot write image: output directory '{directory}' "
                           "does not exist")
        if path.is_dir():
            raise CliError(f"{path}: cannot write image: expected a file path, found a directory")
        if path.exists() and not overwrite:
            raise CliError(f"{path}: output exists; pass --overwrite to replace it")


def _check_pattern(ctx, param, value: str) -> str:
    if not value:
        raise click.BadParameter("expected a file name; got an empty string")
    return value


# --- arguments ---------------------------------------------------------------

input_arg = click.argument("in_path", metavar="IN", callback=_check_pattern)
"""One input file, or a ``{face}`` pattern for six face files."""

inputs_arg = click.argument("in_paths", metavar="IN...", nargs=-1, required=True)
"""One or more input files or ``{face}`` patterns."""

output_arg = click.argument("out_path", metavar="OUT", callback=_check_pattern)
"""The output file, or a ``{face}`` pattern; its extension picks the format."""


# --- options -----------------------------------------------------------------

_layouts = click.Choice(LAYOUT_NAMES)
PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)
"""Every preset's name, from the preset registry."""


class PresetChoice(click.Choice):
    """A preset's name, or a ``.toml`` file holding a studio's own preset."""

    def convert(self, value, param, ctx):
        if isinstance(value, str) and value.endswith(USER_PRESET_SUFFIX):
            try:
                get_preset(value)
            except EnvmapError as error:
                self.fail(str(error), param, ctx)
            return value
        return super().convert(value, param, ctx)

    def get_metavar(self, param, ctx=None):
        return "[" + "|".join(self.choices) + "|FILE.toml]"


_presets = PresetChoice(PRESET_NAMES)

to_opt = click.option(
    "--to", "to_layout", type=_layouts, required=True,
    help="Output layout (" + ", ".join(LAYOUT_NAMES) + ").",
)
from_opt = click.option(
    "--from", "from_layout", type=_layouts, default=None,
    help="Input layout. Default: the layout recorded in the file, else its aspect ratio "
         "(square images need it: mirrorball or angular). A {face} pattern means faces.",
)
from_preset_opt = click.option(
    "--from-preset", type=_presets, default=None,
    help="Face convention of input faces, strips and crosses. Default: recorded in the file, else openexr.",
)
preset_opt = click.option(
    "--preset", type=_presets, default=None,
    help="Face convention of output faces, strips and crosses. Default: the input's, for cube "
         "inputs, else openexr.",
)
size_opt = click.option(
    "--size", type=click.IntRange(min=1, max=MAX_SIZE), default=None,
    help="Output size: lat-long width (even), cube face edge, or mirror ball / angular "
         "edge. Default: keep the input's resolution.",
)
quality_opt = click.option(
    "--quality", type=click.Choice(tuple(QUALITY_LEVELS)), default=DEFAULT_QUALITY,
    show_default=True,
    help="Speed-accuracy trade. " + choice_help(QUALITY_LEVELS) + ".",
)
filter_opt = click.option(
    "--filter", "filter_name", type=click.Choice(tuple(FILTERS)), default=None,
    help="Sampling filter, overriding --quality's. " + choice_help(FILTERS) + ".",
)
supersample_opt = click.option(
    "--supersample", type=click.IntRange(min=1, max=MAX_SUPERSAMPLE), default=None, metavar="K",
    help=f"Average KxK samples per output texel, K <= {MAX_SUPERSAMPLE} (overrides --quality).",
)
nan_opt = click.option(
    "--nan", "nan_policy", type=click.Choice(tuple(NAN_POLICIES)), default=next(iter(NAN_POLICIES)),
    show_default=True,
    help="NaN/Inf input the conversion reads. " + choice_help(NAN_POLICIES) + ".",
)
linear_input_opt = click.option(
    "--linear-input", is_flag=True, default=False,
    help="Read 8/16-bit input as linear instead of sRGB.",
)
rotate_opt = click.option(
    "--rotate", callback=parse_rotation, default=None, metavar="YAW,PITCH,ROLL",
    help="Rotate the environment (degrees, R = Ry(yaw) Rx(pitch) Rz(roll)); "
         "positive yaw moves what was at +Z toward +X.",
)
dtype_opt = click.option(
    "--dtype", type=click.Choice(WRITE_DTYPES), default=None,
    help="Output sample type. Default: " + _format_defaults() + ".",
)
compression_opt = click.option(
    "--compression", default=None, metavar="NAME",
    help="Output compression, the format's first by default (" + _compressions() + ").",
)
linear_opt = click.option(
    "--linear", is_flag=True, default=False,
    help="Write 8/16-bit output linear, without the sRGB curve.",
)
overwrite_opt = click.option(
    "--overwrite", is_flag=True, default=False,
    help="Replace existing output files.",
)
json_opt = click.option(
    "--json", "as_json", is_flag=True, default=False,
    help="Print a JSON list, one object per file.",
)
verbose_opt = click.option(
    "-v", "--verbose", count=True, help="More messages on stderr (repeatable).",
)
quiet_opt = click.option(
    "-q", "--quiet", count=True,
    help="Fewer messages on stderr: -q hides progress, -qq warnings too.",
)

LOGGERS = ("envmap", "envmap_cli")
"""Loggers whose messages the command line shows on stderr."""


def log_level(verbosity: int) -> int:
    """The logging level of a verbosity: 0 info, -1 warnings, -2 errors, 1 debug."""
    return min(max(logging.INFO - 10 * verbosity, logging.DEBUG), logging.CRITICAL)


def _more_or_less(ctx: click.Context, param: click.Parameter, value: int) -> int:
    """Callback of a command's own -v / -q: the same as before the command's name."""
    if value:
        root = ctx.find_root()
        root.ensure_object(dict)
        step = value if param.name == "verbose" else -value
        root.obj["verbosity"] = root.obj.get("verbosity", 0) + step
        ctx.ensure_object(dict)
        for name in LOGGERS:
            logging.getLogger(name).setLevel(log_level(root.obj["verbosity"]))
    return value


def verbosity_options(command):
    """-v and -q after the command's name too (``envmap convert ... -q``)."""
    command = click.option("-q", "--quiet", count=True, expose_value=False, is_eager=True,
                           callback=_more_or_less, help="As envmap -q.")(command)
    return click.option("-v", "--verbose", count=True, expose_value=False, is_eager=True,
                        callback=_more_or_less, help="As envmap -v.")(command)


def cube_container(path: str) -> bool:
    """Whether ``path`` names a cube-map container (.dds, .ktx2): one file, six faces."""
    return Path(path).suffix.lower() in CUBE_EXTENSIONS


def faces_pattern(path: str) -> bool:
    """Whether ``path`` is a ``{face}`` pattern naming six face files."""
    return FACE_TOKEN in path


FIRST_COMPILE_MESSAGE = ("compiling envmap's kernels (first run only; cached for later runs; "
                         "`envmap warm-up` compiles them ahead, e.g. in a container image)...")
"""What a command says before its first run compiles (docs/startup.md)."""


def resampling_options(command):
    """The options shared by every command that resamples maps (convert, batch).

    Input layout and preset, output size, quality, filter, supersampling,
    the NaN policy, rotation and the output preset, in that order on --help.
    """
    for option in reversed((from_opt, from_preset_opt, size_opt, quality_opt, filter_opt,
                            supersample_opt, nan_opt, rotate_opt, preset_opt)):
        command = option(command)
    return command

"""Batch recipes: what to make of every input, read from TOML.

A recipe lists outputs, and optionally per-input rules and defaults::

    [defaults]                      # any output key but layout
    quality = "balanced"

    [[inputs]]                      # rules for the inputs whose name matches
    glob = "*mirrorball*"
    from = "mirrorball"             # their layout (square images need it)

    [[outputs]]
    layout = "vstrip"
    format = "exr"
    dtype = "float"
    name = "engine/{stem}.{ext}"

    [[outputs]]
    layout = "hcross"
    size = 512
    format = "png"

Output keys: ``layout`` (required), ``name``, ``format``, ``size``, ``dtype``,
``compression``, ``linear``, ``drop_alpha``, ``mips``, ``quality``, ``filter``,
``supersample``,
``prefilter``, ``lod_bias``, ``rotate``, ``preset``, ``fill``, ``nan``.
The choices of ``layout``, ``format``, ``dtype``, ``compression``, ``quality``,
``filter``, ``nan`` and ``preset`` come from envmap's registries.  A cube
container (``format = "dds"`` or ``"ktx2"``) holds any cube layout in one file,
so its name has no ``{face}``; ``mips = true`` adds the mip chain to a cube
container or writes a tiled OpenEXR with mip levels (lat-longs and cube
layouts).
Image-based lighting (``[[ibl]]`` tables, see :class:`IblSpec`): the options
of ``envmap ibl`` as keys (``only``, ``preset``, ``size``, ``levels``,
``roughness``, ``mapping``, ``irradiance_size``, ``sh_order``, ``dfg_size``,
``multiscatter``, ``quality``, ``format``), with ``name`` (one map's files,
``{output}`` telling them apart) and ``dfg_name`` (the DFG table, made once
per batch); ``preset`` and ``quality`` of ``[defaults]`` apply to them too.

Input-rule keys: ``glob`` (required), ``from``, ``from_preset``, ``linear``,
``skip``.  Every input rule whose glob matches applies, in order, a later
one's keys overriding an earlier one's.  A glob without ``/`` matches the
file name; with ``/`` it matches the path.

Every mistake is a :class:`~envmap.pipeline.errors.RecipeError` whose message
starts with ``FILE:LINE:`` and names the key.

- :class:`Recipe` -- the parsed recipe; :meth:`Recipe.single` builds a one-output one.
- :class:`OutputSpec` -- one output.
- :class:`IblSpec` -- one ``[[ibl]]`` table: image-based lighting outputs of every input.
- :class:`InputRule`, :class:`InputOptions` -- per-input reading options.
- :func:`load_recipe` -- read a TOML file.
"""

from __future__ import annotations

import difflib
import fnmatch
import inspect
import math
import os
import re
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from envmap.environment import FACE_TOKEN
from envmap.ibl.mapping import MAPPINGS
from envmap.ibl.output import FORMATS as IBL_FORMATS
from envmap.ibl.output import LIMITS as IBL_LIMITS
from envmap.ibl.output import OUTPUTS as IBL_OUTPUTS
from envmap.ibl.output import IblFile, IblOptions
from envmap.ibl.quality import IBL_QUALITY
from envmap.io import FILE_FORMATS
from envmap.projections import LAYOUT_NAMES, get_layout
from envmap.projections.presets import PRESETS
from envmap.sampling.quality import NAN_POLICIES as _NAN_REGISTRY
from envmap.sampling.quality import QUALITY_LEVELS

from .errors import RecipeError
from .naming import (
    DEFAULT_DFG_NAME,
    DEFAULT_IBL_NAME,
    DEFAULT_NAME,
    TemplateError,
    check_ibl_template,
    check_template,
    render_name,
)

if TYPE_CHECKING:
    from envmap.io import FileFormat

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["Recipe", "OutputSpec", "IblSpec", "InputRule", "InputOptions", "load_recipe", "FORMATS",
           "QUALITIES", "NAN_POLICIES", "MIP_FORMATS"]


def _format_names() -> dict[str, str]:
    """Every extension of the format registry -> the first extension of its format."""
    first: dict[str, str] = {}
    names: dict[str, str] = {}
    for extension, file_format in FILE_FORMATS.items():
        first.setdefault(file_format.name, extension.lstrip("."))
        names[extension.lstrip(".")] = first[file_format.name]
    return names


FORMATS: dict[str, str] = _format_names()
"""Output ``format`` names -> the extension written (``{ext}``), from the format registry
(``jpeg`` writes ``.jpg``, ``tiff`` writes ``.tif``)."""

QUALITIES: tuple[str, ...] = tuple(QUALITY_LEVELS)
"""Values of ``quality`` (the keys of :data:`envmap.sampling.quality.QUALITY_LEVELS`)."""

NAN_POLICIES: tuple[str, ...] = tuple(_NAN_REGISTRY)
"""Values of ``nan`` (the keys of :data:`envmap.sampling.quality.NAN_POLICIES`)."""

MIP_FORMATS: tuple[str, ...] = tuple(
    name for name, ext in FORMATS.items()
    if name == ext and (FILE_FORMATS["." + ext].cube or FILE_FORMATS["." + ext].name == "openexr"))
"""Formats an output with ``mips = true`` can be written in: the cube containers and OpenEXR
(tiled, with mip levels)."""

_OUTPUT_KEYS = ("layout", "name", "format", "size", "dtype", "compression", "linear",
                "drop_alpha", "mips", "quality", "filter", "supersample", "prefilter", "lod_bias",
                "rotate", "preset", "fill", "nan")
_INPUT_KEYS = ("glob", "from", "from_preset", "linear", "skip")
_TOP_KEYS = ("version", "defaults", "inputs", "outputs", "ibl")
_IBL_KEYS = ("name", "dfg_name", "only", "preset", "size", "levels", "roughness", "mapping",
             "irradiance_size", "sh_order", "dfg_size", "multiscatter", "quality", "format")
_IBL_OUTPUT_KEYS = {"specular": ("levels", "roughness", "mapping"),
                    "irradiance": ("irradiance_size",), "sh": ("sh_order",),
                    "dfg": ("dfg_size", "multiscatter")}
"""The [[ibl]] keys that matter only to one output."""
_IBL_DEFAULTS = ("preset", "quality")
"""Keys of ``[defaults]`` that also apply to ``[[ibl]]`` tables."""
_CONVERT_KEYS = ("quality", "filter", "supersample", "prefilter", "lod_bias", "rotate", "fill",
                 "nan")
"""Output keys passed on to :func:`envmap.convert` when set."""


@dataclass(frozen=True)
class OutputSpec:
    """One output of every input.

    Attributes
    ----------
    layout : str
        Output layout.
    name : str
        Name template, relative to OUTDIR (see :mod:`envmap.pipeline.naming`).
    format : str
        Extension written: ``exr``, ``hdr``, ``png``, ``jpg`` or ``tif``.
    size : int or None
        Output size; None keeps the input's resolution.
    dtype, compression, linear
        As for :meth:`envmap.EnvironmentMap.write` (None: the format's default).
    preset : str
        Face convention of faces and strips.
    convert : dict
        The options passed to :func:`envmap.convert` (only those set).
    mips : bool
        Write the mip chain (cube containers) or a tiled OpenEXR with mip levels.
    drop_alpha : bool
        Leave alpha out (colour composited over black), for formats without it.
    """

    layout: str
    name: str = DEFAULT_NAME
    format: str = "exr"
    size: int | None = None
    dtype: str | None = None
    compression: str | None = None
    linear: bool | None = None
    preset: str = "openexr"
    convert: Mapping[str, Any] = field(default_factory=dict)
    mips: bool = False
    drop_alpha: bool = False

    @property
    def container(self) -> bool:
        """Whether the output is a cube container (one file holding six faces)."""
        return FILE_FORMATS["." + self.format].cube

    def settings(self) -> dict[str, Any]:
        """Everything that decides the output's content and name, JSON-ready.

        ``mips`` and ``drop_alpha`` are recorded only when set, so outputs of
        recipes written before they existed keep their settings hash.
        """
        data = asdict(self)
        for key in ("mips", "drop_alpha"):
            if not data[key]:
                del data[key]
        data["convert"] = {key: (list(value) if isinstance(value, tuple) else value)
                           for key, value in sorted(self.convert.items())}
        return data

    def convert_options(self) -> dict[str, Any]:
        """Keyword arguments for :func:`envmap.convert` (beyond ``to``)."""
        options = dict(self.convert)
        options["preset"] = self.preset
        if self.size is not None:
            options["size"] = self.size
        return options


@dataclass(frozen=True)
class IblSpec:
    """One ``[[ibl]]`` table: the image-based lighting outputs of every input.

    Attributes
    ----------
    options : IblOptions
        What to make, as ``envmap ibl``'s options (:class:`envmap.ibl.output.IblOptions`).
    name : str
        Name template of one map's files (``{output}`` tells them apart).
    dfg_name : str
        Name template of the DFG table, written once per batch.
    """

    options: IblOptions
    name: str = DEFAULT_IBL_NAME
    dfg_name: str = DEFAULT_DFG_NAME

    @property
    def per_map(self) -> bool:
        """Whether it makes anything of each input (all but the DFG table)."""
        return self.options.per_map

    @property
    def dfg(self) -> bool:
        """Whether it asks for the DFG table."""
        return "dfg" in self.options.only

    def files(self) -> list[IblFile]:
        """One map's files (the DFG table apart), as :meth:`IblOptions.files` lists them."""
        return self.options.files(dfg=False) if self.per_map else []

    def file_name(self, file: IblFile, *, stem: str, dir: str = ".") -> str:
        """The rendered name of one map's file, relative to OUTDIR."""
        return render_name(self.name, stem=stem, layout="ibl", size=self.options.size,
                           ext=file.ext, dir=dir, output=file.output)

    def dfg_file_name(self) -> str:
        """The rendered name of the DFG table, relative to OUTDIR."""
        file = self.options.dfg_file
        return render_name(self.dfg_name, stem="", layout="ibl", size=self.options.dfg_size,
                           ext=file.ext, output=file.output)

    def dfg_settings(self) -> dict[str, Any]:
        """What decides the DFG table's content and name, JSON-ready."""
        size, multiscatter, gl_order = self.options.dfg_key()
        return {"dfg": {"size": size, "multiscatter": multiscatter, "gl_order": gl_order},
                "name": self.dfg_file_name()}

    def settings(self) -> dict[str, Any]:
        """Everything that decides one map's files and their names, JSON-ready.

        Options of outputs not asked for are left out (a new ``sh_order`` does
        not redo a table that makes no SH coefficients).
        """
        data = asdict(self.options)
        asked = set(self.options.only)
        unused = {key for output, keys in _IBL_OUTPUT_KEYS.items() if output not in asked
                  for key in keys}
        options = {key: (list(value) if isinstance(value, tuple) else value)
                   for key, value in data.items() if key not in unused}
        settings: dict[str, Any] = {"name": self.name, "options": options}
        if "dfg" in asked:
            settings["dfg_name"] = self.dfg_name
        return settings


@dataclass(frozen=True)
class InputRule:
    """Reading options for the inputs whose name matches ``glob``."""

    glob: str
    from_layout: str | None = None
    from_preset: str | None = None
    linear: bool | None = None
    skip: bool | None = None

    def matches(self, path: str) -> bool:
        """Whether the rule applies to an input path (a ``/`` in the glob matches the path)."""
        posix = path.replace(os.sep, "/")
        if "/" in self.glob:
            absolute = os.path.abspath(path).replace(os.sep, "/")
            return fnmatch.fnmatchcase(posix, self.glob) or fnmatch.fnmatchcase(absolute,
                                                                                 self.glob)
        return fnmatch.fnmatchcase(posix.rsplit("/", 1)[-1], self.glob)


@dataclass(frozen=True)
class InputOptions:
    """How one input is read: its layout (None: recorded or by aspect), preset, linearity."""

    from_layout: str | None = None
    from_preset: str | None = None
    linear: bool | None = None
    skip: bool = False

    def settings(self) -> dict[str, Any]:
        """The options as they enter the settings hash, JSON-ready."""
        return {"from": self.from_layout, "from_preset": self.from_preset, "linear": self.linear}


@dataclass(frozen=True)
class Recipe:
    """A parsed, validated recipe.

    Attributes
    ----------
    outputs : tuple of OutputSpec
        What every input becomes (at least one output or ``[[ibl]]`` table).
    inputs : tuple of InputRule
        Per-input reading options.
    source : str or None
        The file it was read from.
    ibl : tuple of IblSpec
        Image-based lighting outputs of every input (``[[ibl]]`` tables).
    """

    outputs: tuple[OutputSpec, ...]
    inputs: tuple[InputRule, ...] = ()
    source: str | None = None
    ibl: tuple[IblSpec, ...] = ()

    # --- construction ---------------------------------------------------------

    @classmethod
    def from_toml(cls, text: str, source: str | None = None) -> Recipe:
        """Parse TOML text (``source`` names it in messages)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            message = str(error)
            match = re.search(r"\(at line (\d+), column \d+\)", message)
            line = int(match.group(1)) if match else None
            message = re.sub(r"\s*\(at line \d+, column \d+\)", "", message)
            raise RecipeError(f"not valid TOML: {message}", source=source or "recipe",
                              line=line) from None
        return cls.from_dict(data, source=source, _lines=_KeyLines(text))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Recipe:
        """Read a TOML recipe file."""
        return load_recipe(path)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | None = None, *,
                  _lines: _KeyLines | None = None) -> Recipe:
        """Build a recipe from the structure the TOML holds (a dict of tables)."""
        checker = _Checker(source, _lines or _KeyLines(""))
        return checker.recipe(data)

    @classmethod
    def single(cls, layout: str, **options: Any) -> Recipe:
        """A one-output recipe: ``Recipe.single("hcross", size=512, format="png")``.

        ``from``/``from_preset`` (as ``from_layout``, ``from_preset``) and
        ``linear_input`` give the reading options of every input.
        """
        inputs = {}
        for key, toml_key in (("from_layout", "from"), ("from_preset", "from_preset"),
                              ("linear_input", "linear")):
            value = options.pop(key, None)
            if value is not None:
                inputs[toml_key] = value
        output = {"layout": layout, **{k: v for k, v in options.items() if v is not None}}
        data: dict[str, Any] = {"outputs": [output]}
        if inputs:
            data["inputs"] = [{"glob": "*", **inputs}]
        return cls.from_dict(data)

    # --- use --------------------------------------------------------------------

    def options_for(self, path: str) -> InputOptions:
        """Reading options of one input: every matching rule, later ones winning."""
        merged: dict[str, Any] = {}
        for rule in self.inputs:
            if rule.matches(path):
                merged.update({key: value for key, value in asdict(rule).items()
                               if key != "glob" and value is not None})
        merged["skip"] = bool(merged.get("skip", False))
        return InputOptions(**merged)

    def with_input_options(self, from_layout: str | None = None,
                           from_preset: str | None = None) -> Recipe:
        """A copy whose last rule sets ``from``/``from_preset`` for every input."""
        if from_layout is None and from_preset is None:
            return self
        rule = InputRule("*", from_layout=from_layout, from_preset=from_preset)
        return replace(self, inputs=self.inputs + (rule,))

    def with_default_name(self, name: str) -> Recipe:
        """A copy in which outputs that use the default name use ``name`` instead."""
        outputs = []
        for output in self.outputs:
            if output.name == DEFAULT_NAME:
                try:
                    check_template(name, layout=output.layout, ext=output.format,
                                   single_file=output.container)
                except TemplateError as error:
                    raise RecipeError(f"--name: {error}") from None
                output = replace(output, name=name)
            outputs.append(output)
        recipe = replace(self, outputs=tuple(outputs))
        _Checker(None, _KeyLines("")).check_distinct_names(recipe.outputs, recipe.ibl)
        return recipe

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (as recorded in the manifest)."""
        data = {
            "source": self.source,
            "outputs": [output.settings() for output in self.outputs],
            "inputs": [{("from" if k == "from_layout" else k): v
                        for k, v in asdict(rule).items() if v is not None}
                       for rule in self.inputs],
        }
        if self.ibl:
            data["ibl"] = [spec.settings() for spec in self.ibl]
        return data


def load_recipe(path: str | os.PathLike[str]) -> Recipe:
    """Read and check a TOML recipe file.

    Raises
    ------
    RecipeError
        The file cannot be read, is not TOML, or a key is wrong; the message
        gives the file, the line and the key.
    """
    source = os.fspath(path)
    try:
        text = Path(source).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        raise RecipeError(f"cannot read the recipe ({reason})", source=source) from None
    return Recipe.from_toml(text, source=source)


# --- checking -------------------------------------------------------------------


class _KeyLines:
    """The line of each table and key of a TOML text, found by a light scan.

    ``[[outputs]]`` headers are counted, so ``("outputs", 1, "size")`` is the
    ``size`` key of the second output.  Keys inside multi-line values or
    inline tables are not found; their table's line is used instead.
    """

    _ARRAY = re.compile(r"\[\[\s*([^\[\]]+?)\s*\]\]")
    _TABLE = re.compile(r"\[\s*([^\[\]]+?)\s*\]")
    _KEY = re.compile(r"""([A-Za-z0-9_\-]+|"[^"]*"|'[^']*')\s*=""")

    def __init__(self, text: str) -> None:
        self.lines: dict[tuple[Any, ...], int] = {}
        counters: dict[str, int] = {}
        table: tuple[Any, ...] = ()
        for number, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if match := self._ARRAY.match(line):
                name = match.group(1).strip()
                index = counters.get(name, 0)
                counters[name] = index + 1
                table = (name, index)
            elif match := self._TABLE.match(line):
                table = (match.group(1).strip(),)
            elif match := self._KEY.match(line):
                self.lines.setdefault(table + (match.group(1).strip("\"'"),), number)
                continue
            else:
                continue
            self.lines.setdefault(table, number)

    def line(self, *path: Any) -> int | None:
        """Line of the key at ``path``, else of the nearest enclosing table or key."""
        for end in range(len(path), 0, -1):
            if path[:end] in self.lines:
                return self.lines[path[:end]]
        return None


def _expected(choices) -> str:
    return ", ".join(repr(choice) for choice in choices)


def _suggestion(word: str, choices) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _kind(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)


class _Checker:
    """Validates the TOML structure, raising :class:`RecipeError` with file, line and key."""

    def __init__(self, source: str | None, lines: _KeyLines) -> None:
        self.source = source
        self.lines = lines
        self.convert_parameters = _convert_parameters()

    # -- errors

    def fail(self, message: str, *path: Any) -> RecipeError:
        where = self._where(path)
        key = ".".join(str(p + 1) if isinstance(p, int) else str(p) for p in path) or None
        return RecipeError(where + message, source=self.source, line=self.lines.line(*path),
                           key=key)

    @staticmethod
    def _where(path: tuple[Any, ...]) -> str:
        if len(path) >= 2 and isinstance(path[1], int):
            return f"[[{path[0]}]] #{path[1] + 1}: "
        if path and path[0] == "defaults":
            return "[defaults]: "
        return ""

    # -- the whole recipe

    def recipe(self, data: Mapping[str, Any]) -> Recipe:
        if not isinstance(data, Mapping):
            raise self.fail(f"a recipe is a table of tables; got {_kind(data)}")
        for key in data:
            if key not in _TOP_KEYS:
                raise self.fail(f"unknown key `{key}`{_suggestion(key, _TOP_KEYS)}; "
                                f"expected {_expected(_TOP_KEYS)}", key)
        version = data.get("version", 1)
        if version != 1 or isinstance(version, bool):
            raise self.fail(f"`version` must be 1; got {version!r}", "version")
        defaults = data.get("defaults", {})
        if not isinstance(defaults, Mapping):
            raise self.fail(f"`defaults` must be a table ([defaults]); got {_kind(defaults)}",
                            "defaults")
        for key in defaults:
            if key == "layout":
                raise self.fail("`layout` is given per output, not in [defaults]",
                                "defaults", key)
            self._known_key(key, _OUTPUT_KEYS, "defaults", key)
        outputs = data.get("outputs")
        ibl = data.get("ibl")
        if outputs is None and ibl is None:
            raise self.fail("a recipe needs at least one [[outputs]] table with a `layout` "
                            "(or an [[ibl]] table)")
        if outputs is not None and (not isinstance(outputs, list) or not outputs):
            raise self.fail("`outputs` must be one or more [[outputs]] tables", "outputs")
        if ibl is not None and (not isinstance(ibl, list) or not ibl):
            raise self.fail("`ibl` must be one or more [[ibl]] tables", "ibl")
        specs = tuple(self.output(table, number, defaults) for number, table in
                      enumerate(outputs or ()))
        ibl_specs = tuple(self.ibl(table, number, defaults) for number, table in
                          enumerate(ibl or ()))
        self.check_distinct_names(specs, ibl_specs)
        rules = data.get("inputs", [])
        if not isinstance(rules, list):
            raise self.fail("`inputs` must be [[inputs]] tables", "inputs")
        return Recipe(specs, tuple(self.rule(table, number) for number, table in
                                   enumerate(rules)), self.source, ibl_specs)

    def _known_key(self, key: str, known: tuple[str, ...], *path: Any) -> None:
        if key not in known:
            raise self.fail(f"unknown key `{key}`{_suggestion(key, known)}; expected one of "
                            f"{', '.join(known)}", *path)

    # -- one output

    def output(self, table: Any, number: int, defaults: Mapping[str, Any]) -> OutputSpec:
        path = ("outputs", number)
        if not isinstance(table, Mapping):
            raise self.fail(f"expected a table of output keys; got {_kind(table)}", *path)
        for key in table:
            self._known_key(key, _OUTPUT_KEYS, *path, key)
        merged = {**defaults, **table}

        def where(key: str) -> tuple[Any, ...]:
            return (*path, key) if key in table else ("defaults", key)

        if "layout" not in table:
            raise self.fail(f"`layout` is required; expected one of {', '.join(LAYOUT_NAMES)}",
                            *path)
        layout = self.choice(merged["layout"], LAYOUT_NAMES, "layout", where("layout"))
        name = self.string(merged.get("name", DEFAULT_NAME), "name", where("name"))
        if "name" in table and "format" not in table:
            # The output's own name with an extension wins over a default format.
            suffix = os.path.splitext(name)[1].lower().lstrip(".")
            if not name.endswith("{ext}") and suffix in FORMATS:
                merged.pop("format", None)
        file_format = self.output_format(merged, name, where)
        size = merged.get("size")
        if size is not None:
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise self.fail(f"`size` must be a positive integer; got {size!r}",
                                *where("size"))
            if layout == "latlong" and size % 2:
                raise self.fail(f"`size` of a lat-long is its width and must be even; got {size}",
                                *where("size"))
        spec = _file_format(file_format)
        if spec.cube and not get_layout(layout).is_cube:
            raise self.fail(f"`format` {file_format!r} holds a cube map; this output's `layout` "
                            f"is {layout!r} (use a cube layout: "
                            f"{', '.join(n for n in LAYOUT_NAMES if get_layout(n).is_cube)})",
                            *where("format"))
        try:
            check_template(name, layout=layout, ext=file_format, single_file=spec.cube)
        except TemplateError as error:
            raise self.fail(f"`name`: {error}", *where("name")) from None
        mips = bool(self.boolean(merged.get("mips"), "mips", where("mips")))
        drop_alpha = bool(self.boolean(merged.get("drop_alpha"), "drop_alpha",
                                       where("drop_alpha")))
        if mips:
            self.check_mips(layout, file_format, size, where)
        dtype = merged.get("dtype")
        if dtype is not None:
            dtype = self.choice(dtype, spec.dtypes, "dtype", where("dtype"),
                                f" for {file_format} files")
        compression = merged.get("compression")
        if compression is not None:
            if not spec.compressions:
                raise self.fail(f"`compression`: {file_format} files offer no compression choice; "
                                f"got {compression!r}", *where("compression"))
            compression = self.choice(compression, spec.compressions, "compression",
                                      where("compression"), f" for {file_format} files")
        linear = self.boolean(merged.get("linear"), "linear", where("linear"))
        preset = self.choice(merged.get("preset", "openexr"), tuple(PRESETS), "preset",
                             where("preset"))
        convert = self.convert_options(merged, where)
        return OutputSpec(layout, name, file_format, size, dtype, compression, linear, preset,
                          convert, mips, drop_alpha)

    def check_mips(self, layout: str, file_format: str, size: int | None, where) -> None:
        """Refuse ``mips = true`` where no mip levels can be written."""
        if file_format not in MIP_FORMATS:
            raise self.fail(f"`mips` needs a format that holds mip levels "
                            f"({', '.join(MIP_FORMATS)}); this output is {file_format!r}",
                            *where("mips"))
        cube = get_layout(layout).is_cube
        if not cube and layout != "latlong":
            raise self.fail(f"`mips` is for lat-longs and cube layouts; this output is {layout!r}",
                            *where("mips"))
        if layout == "faces" and not FILE_FORMATS["." + file_format].cube:
            raise self.fail("`mips` with six face files: write a cube container "
                            "(format = \"dds\" or \"ktx2\") or a strip instead",
                            *where("mips"))
        if cube and size is not None and size & (size - 1):
            raise self.fail(f"`mips` halves the faces down to 1 texel: `size` must be a power "
                            f"of two; got {size}", *where("size"))

    def output_format(self, merged, name: str, where) -> str:
        """The output's extension, from ``format`` or from the name's own extension."""
        given = merged.get("format")
        if given is not None:
            text = self.string(given, "format", where("format")).lower().lstrip(".")
            if text not in FORMATS:
                raise self.fail(f"`format` must be one of {', '.join(FORMATS)}; got {given!r}"
                                f"{_suggestion(text, FORMATS)}", *where("format"))
            given = FORMATS[text]
        if name.endswith("{ext}"):
            return given or "exr"
        suffix = os.path.splitext(name)[1].lower().lstrip(".")
        if suffix not in FORMATS:
            raise self.fail(
                f"`name` must end with .{{ext}} or an image extension "
                f"({', '.join('.' + f for f in FORMATS)}); got {name!r}", *where("name"))
        if given is not None and FORMATS[suffix] != given:
            raise self.fail(f"`name` {name!r} ends with .{suffix} but `format` is {given!r}; "
                            "use .{ext} in the name or drop one of them", *where("format"))
        return FORMATS[suffix]

    def convert_options(self, merged, where) -> dict[str, Any]:
        options: dict[str, Any] = {}
        for key in _CONVERT_KEYS:
            if key not in merged:
                continue
            value = merged[key]
            if key not in self.convert_parameters:
                raise self.fail(f"`{key}` is not an option of this version of envmap.convert",
                                *where(key))
            if key == "quality":
                value = self.choice(value, QUALITIES, key, where(key))
            elif key == "filter":
                value = self.choice(value, _filters(), key, where(key))
            elif key == "nan":
                value = self.choice(value, NAN_POLICIES, key, where(key))
            elif key == "supersample":
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise self.fail(f"`supersample` must be a positive integer; got {value!r}",
                                    *where(key))
            elif key == "prefilter":
                value = self.boolean(value, key, where(key))
            elif key in ("fill", "lod_bias"):
                value = self.number(value, key, where(key))
            elif key == "rotate":
                value = self.rotation(value, where(key))
            options[key] = value
        return options

    # -- one [[ibl]] table

    def ibl(self, table: Any, number: int, defaults: Mapping[str, Any]) -> IblSpec:
        path = ("ibl", number)
        if not isinstance(table, Mapping):
            raise self.fail(f"expected a table of [[ibl]] keys; got {_kind(table)}", *path)
        for key in table:
            self._known_key(key, _IBL_KEYS, *path, key)
        merged = {**{key: defaults[key] for key in _IBL_DEFAULTS if key in defaults}, **table}

        def where(key: str) -> tuple[Any, ...]:
            return (*path, key) if key in table else ("defaults", key)

        values: dict[str, Any] = {}
        only = merged.get("only")
        if only is not None:
            values["only"] = self.ibl_only(only, where("only"))
        if "preset" in merged:
            values["preset"] = self.choice(merged["preset"], tuple(PRESETS), "preset",
                                           where("preset"))
        for key, (low, high) in IBL_LIMITS.items():
            if key in merged:
                value = merged[key]
                if (isinstance(value, bool) or not isinstance(value, int)
                        or not low <= value <= high):
                    raise self.fail(f"`{key}` must be an integer from {low} to {high}; "
                                    f"got {value!r}", *where(key))
                values[key] = value
        if "roughness" in merged:
            values["roughness"] = self.roughness(merged["roughness"], where("roughness"))
        if "mapping" in merged:
            values["mapping"] = self.choice(merged["mapping"], tuple(MAPPINGS), "mapping",
                                            where("mapping"))
        if "multiscatter" in merged:
            values["multiscatter"] = bool(self.boolean(merged["multiscatter"], "multiscatter",
                                                       where("multiscatter")))
        if "quality" in merged:
            values["quality"] = self.choice(merged["quality"], tuple(IBL_QUALITY), "quality",
                                            where("quality"))
        if "format" in merged:
            text = self.string(merged["format"], "format", where("format")).lower().lstrip(".")
            values["format"] = self.choice(text, IBL_FORMATS, "format", where("format"),
                                           " for [[ibl]] cubes")
        options = IblOptions(**values)
        problem = options.problem()
        if problem is not None:
            raise self.fail(problem[1], *where(problem[0]))
        name = self.string(merged.get("name", DEFAULT_IBL_NAME), "name", where("name"))
        dfg_name = self.string(merged.get("dfg_name", DEFAULT_DFG_NAME), "dfg_name",
                               where("dfg_name"))
        for key, template, batch_wide in (("name", name, False), ("dfg_name", dfg_name, True)):
            try:
                check_ibl_template(template, batch_wide=batch_wide)
            except TemplateError as error:
                raise self.fail(f"`{key}`: {error}", *where(key)) from None
        return IblSpec(options, name, dfg_name)

    def ibl_only(self, value: Any, path) -> tuple[str, ...]:
        """``only``: an array of output names (or one comma-separated string)."""
        names = value.split(",") if isinstance(value, str) else value
        if not isinstance(names, list) or not names or not all(isinstance(n, str)
                                                                 for n in names):
            raise self.fail(f"`only` must be an array of some of {_expected(IBL_OUTPUTS)}, "
                            f"e.g. [\"specular\", \"irradiance\"]; got {value!r}", *path)
        names = [name.strip() for name in names]
        for name in names:
            if name not in IBL_OUTPUTS:
                raise self.fail(f"`only`: unknown output {name!r}{_suggestion(name, IBL_OUTPUTS)}"
                                f"; expected some of {', '.join(IBL_OUTPUTS)}", *path)
        return tuple(name for name in IBL_OUTPUTS if name in names)

    def roughness(self, value: Any, path) -> tuple[float, ...]:
        if (not isinstance(value, list) or not value
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and 0.0 <= v <= 1.0 for v in value)):
            raise self.fail("`roughness` must be an array of numbers in [0, 1], one a level, "
                            f"e.g. [0, 0.25, 0.5, 1]; got {value!r}", *path)
        return tuple(float(v) for v in value)

    # -- one input rule

    def rule(self, table: Any, number: int) -> InputRule:
        path = ("inputs", number)
        if not isinstance(table, Mapping):
            raise self.fail(f"expected a table of input keys; got {_kind(table)}", *path)
        for key in table:
            self._known_key(key, _INPUT_KEYS, *path, key)
        if "glob" not in table:
            raise self.fail("`glob` is required: the input names the rule applies to, "
                            "e.g. glob = \"*mirrorball*\"", *path)
        glob = self.string(table["glob"], "glob", (*path, "glob"))
        from_layout = table.get("from")
        if from_layout is not None:
            from_layout = self.choice(from_layout, LAYOUT_NAMES, "from", (*path, "from"))
        from_preset = table.get("from_preset")
        if from_preset is not None:
            from_preset = self.choice(from_preset, tuple(PRESETS), "from_preset",
                                      (*path, "from_preset"))
        linear = self.boolean(table.get("linear"), "linear", (*path, "linear"))
        skip = self.boolean(table.get("skip"), "skip", (*path, "skip"))
        return InputRule(glob, from_layout, from_preset, linear, skip)

    # -- names across outputs

    def check_distinct_names(self, outputs: tuple[OutputSpec, ...],
                             ibl: tuple[IblSpec, ...] = ()) -> None:
        """Refuse two outputs that would write the same file for the same input.

        Two ``[[ibl]]`` tables may share a DFG table's name only if they ask
        for the same table (it is then written once).
        """
        seen: dict[str, tuple[Any, ...]] = {}

        def claim(name: str, owner: tuple[Any, ...], fix: str) -> None:
            key = os.path.normcase(name)
            if key in seen and seen[key] != owner:
                other = seen[key]
                shown = (f"[[outputs]] #{other[1] + 1}" if other[0] == "outputs"
                         else f"[[ibl]] #{other[1] + 1}")
                raise self.fail(f"this output has the same name as {shown} (both give "
                                f"{name!r}); {fix}", *owner[:2], owner[2])
            seen.setdefault(key, owner)

        for number, output in enumerate(outputs):
            rendered = render_name(output.name, stem="x", layout=output.layout,
                                   size=output.size, ext=output.format)
            names = [rendered]
            if FACE_TOKEN in rendered and not output.container:
                names = [rendered.replace(FACE_TOKEN, face)
                         for face in PRESETS[output.preset].face_names]
            for name in names:
                claim(name, ("outputs", number, "name"),
                      "put {layout} or {size} in the names, or name them apart")
        for number, spec in enumerate(ibl):
            for file in spec.files():
                claim(spec.file_name(file, stem="x"), ("ibl", number, "name"),
                      "put {size} in the names, or name them apart")
        dfg_tables: dict[str, tuple[int, dict[str, Any]]] = {}
        for number, spec in enumerate(ibl):
            if not spec.dfg:
                continue
            name = spec.dfg_file_name()
            key = os.path.normcase(name)
            settings = spec.dfg_settings()
            if key in dfg_tables:
                first, first_settings = dfg_tables[key]
                if first_settings != settings:
                    raise self.fail(f"this table's DFG table differs from [[ibl]] #{first + 1}'s "
                                    f"but has the same name {name!r}; put {{size}} in "
                                    "`dfg_name`, or name them apart", "ibl", number, "dfg_name")
                continue
            if key in seen:
                raise self.fail(f"the DFG table's name {name!r} is also an output's; name "
                                "them apart", "ibl", number, "dfg_name")
            dfg_tables[key] = (number, settings)

    # -- value checkers

    def choice(self, value: Any, choices, key: str, path, context: str = "") -> Any:
        if value not in choices or isinstance(value, bool):
            raise self.fail(f"`{key}` must be one of {', '.join(map(str, choices))}{context}; "
                            f"got {value!r}{_suggestion(value, choices)}", *path)
        return value

    def string(self, value: Any, key: str, path) -> str:
        if not isinstance(value, str):
            raise self.fail(f"`{key}` must be a string; got {_kind(value)} {value!r}", *path)
        return value

    def boolean(self, value: Any, key: str, path) -> bool | None:
        if value is not None and not isinstance(value, bool):
            raise self.fail(f"`{key}` must be true or false; got {value!r}", *path)
        return value

    def number(self, value: Any, key: str, path) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                value):
            raise self.fail(f"`{key}` must be a finite number; got {value!r}", *path)
        return float(value)

    def rotation(self, value: Any, path) -> tuple[float, float, float]:
        if (not isinstance(value, (list, tuple)) or len(value) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and math.isfinite(v) for v in value)):
            raise self.fail("`rotate` must be three finite angles in degrees, "
                            f"[yaw, pitch, roll]; got {value!r}", *path)
        return tuple(float(v) for v in value)  # type: ignore[return-value]


def _convert_parameters() -> frozenset[str]:
    """Keyword parameters the installed :func:`envmap.convert` accepts."""
    from envmap.convert import convert

    return frozenset(inspect.signature(convert).parameters)


def _filters() -> tuple[str, ...]:
    from envmap.conventions import FILTER_CODES

    return tuple(FILTER_CODES)


def _file_format(extension: str) -> FileFormat:
    from envmap.io import format_for_path

    return format_for_path("x." + extension, "write")


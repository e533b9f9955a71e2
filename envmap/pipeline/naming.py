"""Output file names: templates, their tokens, and the rule that keeps them inside OUTDIR.

A name template is a relative path with tokens in braces:

``{stem}``
    The input's file name without its extension (``sky`` for ``sky.exr``;
    ``sky`` for the face set ``sky_{face}.exr``).
``{layout}``
    The output layout (``vstrip``, ``latlong``...).
``{size}``
    The output size: lat-long width, cube face edge, ball or probe edge.
``{face}``
    The face name (``px`` ... ``nz``); required in, and only allowed in, the
    name of a ``faces`` output, which is six files.
``{ext}``
    The extension of the output format, without the dot (``exr``, ``png``).
``{dir}``
    The input's folder relative to the folder or glob it was found through
    (``.`` for files named directly), to mirror a tree of inputs.
``{output}``
    Only in the names of image-based lighting files (a recipe's ``[[ibl]]``
    tables): the file's name as ``envmap ibl`` writes it, without extension
    (``specular``, ``specular_<k>`` for one file a level, ``irradiance``,
    ``ibl`` for the record, ``dfg``).  ``{layout}`` and ``{face}`` are not
    theirs; ``{size}`` is the table's ``size`` (``dfg_size`` for the DFG table).

Integer tokens take a format spec (``{size:04d}``).  A rendered name must be
a relative path that stays inside OUTDIR: absolute paths, ``..`` and
backslashes are refused, and so is a name that would leave OUTDIR through a
symbolic link.
"""

from __future__ import annotations

import os
import string
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath

from envmap.environment import FACE_TOKEN
from envmap.errors import TemplateError

__all__ = [
    "NAME_TOKENS",
    "DEFAULT_NAME",
    "TemplateError",
    "check_template",
    "check_ibl_template",
    "render_name",
    "check_relative_name",
    "safe_target",
    "input_stem",
]

NAME_TOKENS: tuple[str, ...] = ("stem", "layout", "size", "face", "ext", "dir", "output")
"""Tokens a name template may use (``{output}`` only in image-based lighting names)."""

DEFAULT_NAME = "{stem}_{layout}.{ext}"
"""Name of an output when neither the output nor the recipe's defaults give one."""

DEFAULT_IBL_NAME = "{stem}_ibl/{output}.{ext}"
"""Names of an ``[[ibl]]`` table's files of one map: a folder per map, holding the files
``envmap ibl`` writes in its OUTDIR."""

DEFAULT_DFG_NAME = "{output}.{ext}"
"""Name of an ``[[ibl]]`` table's DFG table, written once per batch (``dfg.exr``)."""

IBL_TOKENS: tuple[str, ...] = ("stem", "dir", "size", "output", "ext")
"""Tokens of the names of one map's image-based lighting files."""

DFG_TOKENS: tuple[str, ...] = ("size", "output", "ext")
"""Tokens of the DFG table's name (it depends on no input)."""

_FORMATTER = string.Formatter()


@dataclass(frozen=True)
class _Field:
    literal: str
    name: str | None
    spec: str


def _fields(template: str) -> list[_Field]:
    """Split a template into literal text and tokens, refusing anything but plain tokens."""
    if "{{" in template or "}}" in template:
        raise TemplateError(f"braces are only for tokens; got {template!r}")
    try:
        parsed = list(_FORMATTER.parse(template))
    except ValueError as error:
        raise TemplateError(f"{error} in {template!r}") from None
    fields = []
    for literal, name, spec, conversion in parsed:
        if name is not None:
            if name not in NAME_TOKENS:
                raise TemplateError(
                    f"unknown token {{{name}}} in {template!r}; expected "
                    + ", ".join(f"{{{token}}}" for token in NAME_TOKENS))
            if conversion:
                raise TemplateError(f"token {{{name}!{conversion}}} in {template!r}: "
                                 "conversions (!r, !s) are not allowed")
            if "{" in (spec or ""):
                raise TemplateError(f"nested braces in {{{name}:{spec}}} in {template!r}")
        fields.append(_Field(literal, name, spec or ""))
    return fields


def render_name(template: str, *, stem: str, layout: str, size: int | None, ext: str,
                dir: str = ".", output: str | None = None) -> str:
    """Fill a template; ``{face}`` (and ``{size}`` when ``size`` is None) are kept as written.

    Returns the name as a normalised relative POSIX path, checked with
    :func:`check_relative_name`.

    Raises
    ------
    TemplateError
        Unknown tokens, bad format specs, or a name that would leave OUTDIR.
    """
    values: dict[str, object] = {"stem": stem, "layout": layout, "size": size, "ext": ext,
                                 "dir": dir or ".", "output": output}
    parts = []
    for field in _fields(template):
        parts.append(field.literal)
        if field.name is None:
            continue
        value = values.get(field.name)
        if field.name == "face" or value is None:
            parts.append("{" + field.name + (":" + field.spec if field.spec else "") + "}")
            continue
        try:
            parts.append(format(value, field.spec))
        except (ValueError, TypeError) as error:
            raise TemplateError(f"{{{field.name}:{field.spec}}} in {template!r}: {error}") from None
    return check_relative_name("".join(parts), template)


def check_relative_name(name: str, template: str | None = None) -> str:
    """Return ``name`` normalised if it is a relative path that cannot leave its folder."""
    shown = f"{name!r}" if template is None or template == name else f"{name!r} (from {template!r})"
    if not name.strip():
        raise TemplateError(f"an output name must not be empty; got {shown}")
    if "\\" in name:
        raise TemplateError(f"use / between folders; backslashes are refused in {shown}")
    if "\0" in name:
        raise TemplateError(f"NUL characters are refused in {shown}")
    posix = PurePosixPath(name)
    if posix.is_absolute() or PureWindowsPath(name).drive:
        raise TemplateError(f"an output name must be relative to OUTDIR; got the absolute {shown}")
    if ".." in posix.parts:
        raise TemplateError(f"an output name must stay inside OUTDIR; '..' is refused in {shown}")
    if name.endswith("/") or not posix.parts:
        raise TemplateError(f"an output name must end with a file name; got {shown}")
    return posix.as_posix()


def safe_target(outdir: Path, name: str) -> Path:
    """``outdir / name``, refused if it resolves outside ``outdir`` (through a symlink)."""
    name = check_relative_name(name)
    target = outdir / name
    root = outdir.resolve()
    resolved = target.resolve()
    if resolved != root and root not in resolved.parents:
        raise TemplateError(f"output {name!r} resolves to {resolved}, outside OUTDIR {root} "
                         "(through a symbolic link)")
    return target


def check_template(template: str, *, layout: str, ext: str, single_file: bool = False) -> None:
    """Check a template once, before any input is seen.

    ``single_file``: the output is one file whatever its layout (a cube
    container holding six faces), so ``{face}`` is refused even for ``faces``.

    Raises
    ------
    TemplateError
        Unknown tokens; a ``faces`` name without ``{face}`` or another name
        with it; a name that leaves OUTDIR whatever the input.
    """
    fields = _fields(template)
    names = {field.name for field in fields}
    if single_file and "face" in names:
        raise TemplateError(f"a .{ext} file holds all six faces; its name has no {FACE_TOKEN} "
                            f"token: {template!r}")
    if layout == "faces" and "face" not in names and not single_file:
        raise TemplateError(f"a 'faces' output is six files; its name needs a {FACE_TOKEN} token, "
                         f"e.g. '{{stem}}_{FACE_TOKEN}.{{ext}}'; got {template!r}")
    if layout != "faces" and "face" in names:
        raise TemplateError(f"the {FACE_TOKEN} token is only for 'faces' outputs; this one is "
                         f"{layout!r}: {template!r}")
    if "output" in names:
        raise TemplateError(f"the {{output}} token is only for the files of [[ibl]] tables: "
                            f"{template!r}")
    rendered = render_name(template, stem="x", layout=layout, size=1, ext=ext)
    if rendered.endswith("/" + FACE_TOKEN) or rendered == FACE_TOKEN:
        raise TemplateError(f"{template!r} gives a folder per face and no file name")


def check_ibl_template(template: str, *, batch_wide: bool = False) -> None:
    """Check the name template of image-based lighting files, before any input is seen.

    One map's files (``batch_wide=False``) are several, each with its own
    extension: the name needs ``{output}`` and ends with ``.{ext}``.  The DFG
    table (``batch_wide=True``) depends on no input: ``{stem}`` and ``{dir}``
    are refused, and the name ends with ``.{ext}`` or ``.exr``.

    Raises
    ------
    TemplateError
        A token that is not one of :data:`IBL_TOKENS` (:data:`DFG_TOKENS`), a
        missing ``{output}`` or extension, a name that leaves OUTDIR.
    """
    allowed = DFG_TOKENS if batch_wide else IBL_TOKENS
    what = "the DFG table's name" if batch_wide else "a name of [[ibl]] files"
    names = {field.name for field in _fields(template) if field.name is not None}
    for name in sorted(names - set(allowed)):
        reason = (" (the table is made once for every input)" if name in ("stem", "dir")
                  else "")
        raise TemplateError(f"{what} takes " + ", ".join(f"{{{t}}}" for t in allowed)
                            + f"; got {{{name}}}{reason} in {template!r}")
    if batch_wide:
        if not (template.endswith(".{ext}") or template.lower().endswith(".exr")):
            raise TemplateError(f"the DFG table is an OpenEXR file: its name ends with .{{ext}} "
                                f"or .exr; got {template!r}")
    else:
        if "output" not in names:
            raise TemplateError(f"{template!r} names several files (specular, irradiance, the "
                                "record): put {output} in it, e.g. '{stem}_ibl/{output}.{ext}'")
        if not template.endswith(".{ext}"):
            raise TemplateError(f"the files of [[ibl]] have several extensions (the cubes', "
                                f".json): the name ends with .{{ext}}; got {template!r}")
    render_name(template, stem="x", layout="ibl", size=1, ext="exr", output="x")


def input_stem(path: str) -> str:
    """The ``{stem}`` of an input: its file name without extension (and without ``{face}``)."""
    name = os.path.basename(path)
    if FACE_TOKEN in name:
        suffix = Path(name).suffix
        stem = name[:len(name) - len(suffix)].replace(FACE_TOKEN, "").strip("_-. ")
        return stem or "cube"
    return Path(name).stem

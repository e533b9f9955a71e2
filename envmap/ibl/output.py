"""The files of image-based lighting: what ``envmap ibl`` and ``envmap batch`` write.

One place decides which files the outputs are, computes only what is asked
and writes them, so the command and a batch recipe make the same files:

* :class:`IblOptions` -- what to make (the options of ``envmap ibl``), with
  :meth:`IblOptions.problem` (their consistency) and :meth:`IblOptions.files`
  (the files, named as ``envmap ibl`` names them in OUTDIR);
* :func:`write_ibl` -- compute and write one map's outputs (specular chain,
  irradiance cube, the DFG table where asked) and its JSON record;
* :func:`write_dfg`, :func:`dfg_record` -- the DFG table's file and its description
  (it depends on no map: a batch writes it once);
* :func:`write_cubes` -- a chain of ``faces`` maps as one cube container with
  mips, or one vertical strip a level.

The cubes are ``.ktx2``/``.dds`` (the chain as mips of one file) or
``.exr``/``.hdr`` (one vstrip a level, ``specular_<k>``); the DFG table is a
two-channel float32 OpenEXR (never 8 bits); the record (``ibl.json``) holds
the roughness of each level, the mapping, sample counts, the SH coefficients
in the preset's convention, the preset and envmap's version.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .quality import IBL_QUALITY

if TYPE_CHECKING:
    import numpy as np

    from ..environment import EnvironmentMap

__all__ = [
    "OUTPUTS",
    "FORMATS",
    "CONTAINERS",
    "PRESET_SH_CONVENTIONS",
    "DFG_GL_ORDER",
    "JSON_NAME",
    "LIMITS",
    "IblFile",
    "IblOptions",
    "write_ibl",
    "write_cubes",
    "write_dfg",
    "dfg_record",
    "sh_record",
]

OUTPUTS = ("specular", "irradiance", "sh", "dfg")
"""What may be asked for (``--only``, a recipe's ``only``), in the order they are computed."""

FORMATS = ("exr", "dds", "ktx2", "hdr")
"""Formats of the cubes: containers with mips, or one vertical strip per level."""

CONTAINERS = ("dds", "ktx2")
"""Formats that hold a whole chain in one file."""

PRESET_SH_CONVENTIONS = {"threejs": "threejs", "threejs-cubetexture": "threejs",
                         "gltf": "gltf", "filament": "filament-shader"}
"""The SH convention written for a preset (``condon-shortley`` for the others)."""

DFG_GL_ORDER = ("filament",)
"""Presets whose engines read the DFG table bottom row first (cmgen's "GL order")."""

JSON_NAME = "ibl.json"
"""The record's file name in ``envmap ibl``'s OUTDIR."""

LIMITS: dict[str, tuple[int, int]] = {"size": (1, 8192), "levels": (1, 14),
                                      "irradiance_size": (1, 1024), "sh_order": (0, 8),
                                      "dfg_size": (1, 1024)}
"""Least and greatest value of each integer option."""

Progress = Callable[[int, int], Any]


@dataclass(frozen=True)
class IblFile:
    """One file of the outputs.

    Attributes
    ----------
    kind : str
        ``specular``, ``irradiance``, ``json`` (the record) or ``dfg``.
    output : str
        Its name without extension as ``envmap ibl`` writes it (``specular``,
        ``specular_<k>`` for one file a level, ``irradiance``, ``ibl``, ``dfg``);
        the ``{output}`` token of a batch recipe's names.
    ext : str
        Its extension, without the dot.
    """

    kind: str
    output: str
    ext: str

    @property
    def name(self) -> str:
        """``output.ext``: the file's name in ``envmap ibl``'s OUTDIR."""
        return f"{self.output}.{self.ext}"


@dataclass(frozen=True)
class IblOptions:
    """What to make of a map: the options of ``envmap ibl``.

    Attributes
    ----------
    only : tuple of str
        Some of :data:`OUTPUTS`; nothing else is computed.
    preset : str or None
        The engine: face convention of the cubes, roughness mapping, SH
        convention, DFG row order.  None: the input's for cube inputs, else
        ``openexr``.
    size : int
        Face edge of the specular chain's level 0.
    levels : int or None
        Levels of the chain (None: down to 8 x 8 faces, or ``len(roughness)``).
    roughness : tuple of float or None
        The roughness of each level, given directly.
    mapping : str or None
        A key of :data:`envmap.ibl.MAPPINGS` (None: the preset's).
    irradiance_size, sh_order, dfg_size : int
    multiscatter : bool
        The DFG table for multiple-scattering compensation.
    quality : str
        A key of :data:`envmap.ibl.IBL_QUALITY`.
    format : str
        The cubes' format, one of :data:`FORMATS`.
    """

    only: tuple[str, ...] = OUTPUTS
    preset: str | None = None
    size: int = 256
    levels: int | None = None
    roughness: tuple[float, ...] | None = None
    mapping: str | None = None
    irradiance_size: int = 32
    sh_order: int = 2
    dfg_size: int = 128
    multiscatter: bool = False
    quality: str = "balanced"
    format: str = "exr"

    def problem(self, spell: Callable[[str], str] = lambda key: f"`{key}`"
                ) -> tuple[str, str] | None:
        """The first inconsistency between the options, or None.

        Ranges and choices are the caller's to check (:data:`LIMITS`,
        :data:`FORMATS`, ...); this checks what depends on several options.

        Parameters
        ----------
        spell : callable
            How an option is named in the message (``--levels``, ```levels```).

        Returns
        -------
        tuple of (str, str) or None
            The option to blame and a one-line message.
        """
        if self.roughness is not None and self.levels is not None \
                and self.levels != len(self.roughness):
            return "levels", (f"{spell('levels')} {self.levels} but {spell('roughness')} gives "
                              f"{len(self.roughness)} values")
        if "specular" not in self.only:
            return None
        if self.format in CONTAINERS and self.size & (self.size - 1):
            return "size", (f"a .{self.format} chain halves each level: {spell('size')} must "
                            f"be a power of two; got {self.size}")
        count = self.level_count
        if count > self.size.bit_length():
            blame = "roughness" if self.roughness is not None and self.levels is None \
                else "levels"
            return blame, (f"a chain with {self.size}-texel faces has at most "
                           f"{self.size.bit_length()} levels; got {count}")
        return None

    @property
    def level_count(self) -> int:
        """Levels of the specular chain."""
        if self.roughness is not None:
            return len(self.roughness)
        if self.levels is not None:
            return self.levels
        from .specular import default_levels

        return default_levels(self.size)

    @property
    def per_map(self) -> bool:
        """Whether anything depends on the map (all but the DFG table does)."""
        return any(name in self.only for name in ("specular", "irradiance", "sh"))

    def files(self, dfg: bool = True) -> list[IblFile]:
        """The files written, in order: specular, irradiance, DFG table, record.

        ``dfg=False`` leaves the DFG table out (a batch writes it once, apart).
        """
        files: list[IblFile] = []
        if "specular" in self.only:
            if self.format in CONTAINERS:
                files.append(IblFile("specular", "specular", self.format))
            else:
                files += [IblFile("specular", f"specular_{k}", self.format)
                          for k in range(self.level_count)]
        if "irradiance" in self.only:
            files.append(IblFile("irradiance", "irradiance", self.format))
        if dfg and "dfg" in self.only:
            files.append(self.dfg_file)
        files.append(IblFile("json", Path(JSON_NAME).stem, "json"))
        return files

    @property
    def dfg_file(self) -> IblFile:
        """The DFG table's file."""
        return IblFile("dfg", "dfg", "exr")

    def steps(self, dfg: bool = True) -> int:
        """Progress steps of :func:`write_ibl`: a level each, one per other output."""
        counts = {"specular": self.level_count, "irradiance": 1, "sh": 1,
                  "dfg": 1 if dfg else 0}
        return sum(counts[name] for name in self.only)

    def dfg_key(self) -> tuple[int, bool, bool]:
        """What the DFG file's content depends on: size, multiscatter, GL row order."""
        return self.dfg_size, self.multiscatter, self.preset in DFG_GL_ORDER


def _version() -> str:
    """envmap's version, as ``envmap.__version__`` gives it (without importing the package)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("envmap")
    except PackageNotFoundError:  # a source tree that is not installed
        return "0+unknown"


def _relative(path: Path, folder: Path) -> str:
    """``path`` relative to ``folder``, with ``/`` (the name for a record)."""
    return Path(os.path.relpath(path, folder)).as_posix()


def write_cubes(chain: Sequence[EnvironmentMap], paths: Sequence[Path], file_format: str,
                overwrite: bool = False) -> None:
    """Write a chain of ``faces`` maps: one container with mips, or one vstrip per level.

    Parameters
    ----------
    chain : sequence of EnvironmentMap
        Layout ``faces``, (6, n_k, n_k, C) each, level 0 first.
    paths : sequence of Path
        One path for a container (``dds``, ``ktx2``), else one per level.
    file_format : str
        One of :data:`FORMATS`; OpenEXR strips are float32.
    overwrite : bool
    """
    from ..io.write_map import gl_faces, write

    first = chain[0]
    if file_format in CONTAINERS:
        mips = [gl_faces(level.pixels, "faces", level.preset) for level in chain[1:]]
        write(first, paths[0], overwrite=overwrite, mip_levels=mips or None)
        return
    for level, path in zip(chain, paths):
        strip = level.convert("vstrip", preset=level.preset)
        strip.write(path, overwrite=overwrite, dtype="float" if file_format == "exr" else None)


def sh_record(env: EnvironmentMap, order: int, preset: str) -> dict[str, Any]:
    """The SH coefficients of a map in the preset's convention, as the record holds them."""
    from ..projections.presets import get_preset
    from .sh import SH_CONVENTIONS, export_sh, sh_coefficients

    convention = PRESET_SH_CONVENTIONS.get(preset, "condon-shortley")
    if order != 2 and convention in ("gltf", "filament-shader"):
        convention = "condon-shortley"
    coeffs = sh_coefficients(env, order, frame=get_preset(preset).matrix.T)
    return {"order": order, "convention": convention,
            "description": SH_CONVENTIONS[convention].description,
            "frame": f"directions in the {preset} preset's program frame, z the polar axis",
            "channels": list(env.channel_names),
            "coefficients": export_sh(coeffs, convention).tolist()}


def dfg_record(size: int, multiscatter: bool, preset: str, file: str) -> dict[str, Any]:
    """What the DFG table's file holds, as the record says it (nothing is computed)."""
    gl_order = preset in DFG_GL_ORDER
    return {"file": file, "size": size, "multiscatter": multiscatter,
            "channels": ["bias", "scale + bias"] if multiscatter else ["scale", "bias"],
            "columns": "n.v = (i + 0.5) / size, left to right",
            "rows": ("roughness = (j + 0.5) / size, "
                     + ("bottom to top (GL order)" if gl_order else "top to bottom")),
            "visibility": "Smith GGX height-correlated", "fresnel": "Schlick",
            "sample_type": "float32"}


def write_dfg(size: int, multiscatter: bool, preset: str, path: Path, overwrite: bool = False,
              *, table: np.ndarray | None = None) -> dict[str, Any]:
    """Compute the DFG table and write it as float32 OpenEXR in the preset's row order.

    Parameters
    ----------
    size, multiscatter
        As for :func:`envmap.ibl.dfg_table`.
    preset : str
        Rows bottom to top for :data:`DFG_GL_ORDER` presets, else top to bottom.
    path : Path
    overwrite : bool
    table : (size, size, 2) float32, optional
        ``dfg_table(size, multiscatter)`` if already computed.

    Returns
    -------
    dict
        :func:`dfg_record` with the file's name.
    """
    from .. import io
    from .dfg import dfg_table

    if table is None:
        table = dfg_table(size, multiscatter)
    image = table[::-1] if preset in DFG_GL_ORDER else table
    io.write_image(path, image, channel_names=("R", "G"), dtype="float", overwrite=overwrite)
    return dfg_record(size, multiscatter, preset, path.name)


def _specular(env, options: IblOptions, preset: str, mapping: str, paths: Sequence[Path],
              folder: Path, overwrite: bool, report: Callable[[int], None]) -> dict[str, Any]:
    from .mapping import get_mapping
    from .specular import specular

    done = [0]

    def levels_done(count: int, levels: int) -> None:
        report(count - done[0])
        done[0] = count

    roughness = list(options.roughness) if options.roughness is not None else None
    chain = specular(env, options.size, levels=options.level_count, roughness=roughness,
                     mapping=mapping, quality=options.quality, preset=preset,
                     progress=levels_done)
    write_cubes(chain, paths, options.format, overwrite)
    return {
        "files": [_relative(path, folder) for path in paths],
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


def write_ibl(env: EnvironmentMap, options: IblOptions, paths: Mapping[str, Sequence[Path]],
              *, input_name: str, overwrite: bool = False, progress: Progress | None = None,
              dfg: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Compute what ``options.only`` asks of one map, write it, and write its record.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    options : IblOptions
        Checked (:meth:`IblOptions.problem` is None).
    paths : mapping of str to sequence of Path
        The files of each kind of :meth:`IblOptions.files`: ``specular``
        (one, or one per level), ``irradiance``, ``json`` and, to compute and
        write the DFG table here, ``dfg``.
    input_name : str
        The input as the record names it.
    overwrite : bool
    progress : callable, optional
        ``progress(done, total)`` in :meth:`IblOptions.steps` steps.
    dfg : mapping, optional
        The record of a DFG table written elsewhere (a batch's, written once),
        its ``file`` relative to the record's folder; used when ``paths`` has
        no ``dfg``.

    Returns
    -------
    dict
        The record written to ``paths["json"][0]`` (JSON-ready).
    """
    from ..io import staged_files
    from ._source import output_preset
    from .mapping import mapping_for_preset

    record_path = Path(paths["json"][0])
    folder = record_path.parent
    preset = output_preset(env, options.preset)
    mapping = options.mapping or mapping_for_preset(preset)
    total = options.steps(dfg="dfg" in paths)
    done = [0]

    def report(count: int) -> None:
        done[0] += count
        if progress is not None and count:
            progress(done[0], total)

    record: dict[str, Any] = {"envmap_version": _version(), "input": input_name,
                              "preset": preset, "quality": options.quality,
                              "format": options.format}
    if "specular" in options.only:
        record["specular"] = _specular(env, options, preset, mapping, paths["specular"],
                                       folder, overwrite, report)
    if "irradiance" in options.only:
        from .irradiance import irradiance

        cube = irradiance(env, options.irradiance_size, quality=options.quality, preset=preset)
        write_cubes([cube], paths["irradiance"], options.format, overwrite)
        face = IBL_QUALITY[options.quality].irradiance_face
        record["irradiance"] = {
            "file": _relative(Path(paths["irradiance"][0]), folder),
            "size": options.irradiance_size, "stores": "E/pi",
            "method": "exact sums over every input texel" if options.quality == "exact" else
            f"exact sums over a {face}^2-face mip of the clamped cube, bright texels at full "
            "resolution"}
        report(1)
    if "sh" in options.only:
        record["sh"] = sh_record(env, options.sh_order, preset)
        report(1)
    if "dfg" in options.only:
        if "dfg" in paths:
            table_path = Path(paths["dfg"][0])
            record["dfg"] = write_dfg(options.dfg_size, options.multiscatter, preset,
                                      table_path, overwrite)
            record["dfg"]["file"] = _relative(table_path, folder)
            report(1)
        elif dfg is not None:
            record["dfg"] = dict(dfg)
    with staged_files([record_path]) as (temporary,):
        temporary.write_text(json.dumps(record, indent=2) + "\n")
    return record

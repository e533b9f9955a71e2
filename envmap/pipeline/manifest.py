"""The batch manifest: one JSON file recording every input and output of a batch.

The manifest (``OUTDIR/manifest.json`` unless told otherwise) lists, for each
input, its content hash, the settings it was converted with, each output's
path, byte size and image size, the timings and any error.  It is what makes
a rerun skip work already done.  It is always replaced whole and atomically
(written to a temporary file in its folder, then renamed), so a reader sees
either the old or the new manifest, never a mixture.

Layout of the file (``format`` and ``version`` identify it)::

    {
      "format": "envmap-batch-manifest", "version": 1,
      "envmap_version": "0.1.0", "outdir": "/abs/out",
      "created": "2025-01-01T12:00:00Z", "updated": "...",
      "last_run": {"started": ..., "seconds": ..., "converted": 3, ...},
      "recipe": {...},
      "inputs": [
        {"path": "samples/sky.exr", "key": "/abs/samples/sky.exr",
         "status": "converted", "hash": "sha256:...", "bytes": 178238,
         "layout": "latlong", "size": 1024, "width": 1024, "height": 512,
         "reason": null, "worker": "host:1234", "finished": "...",
         "timings": {"hash": 0.001, "read": 0.01, "convert": 0.2, "write": 0.05,
                     "total": 0.27},
         "settings": {"from": null, "from_preset": null, "linear": null},
         "outputs": [
           {"name": "sky_vstrip.exr", "files": ["sky_vstrip.exr"], "bytes": 81234,
            "layout": "vstrip", "size": 256, "width": 256, "height": 1536,
            "status": "written", "settings": {...}, "settings_hash": "0123abcd...",
            "timings": {"convert": 0.1, "write": 0.02}, "error": null}
         ],
         "ibl": [
           {"name": "sky_ibl/ibl.json", "layout": "ibl", "size": 64,
            "files": ["sky_ibl/specular.ktx2", "sky_ibl/irradiance.ktx2", "sky_ibl/ibl.json"],
            "status": "written", ...}
         ]}
      ],
      "shared": [
        {"name": "dfg.exr", "layout": "dfg", "files": ["dfg.exr"], "size": 128, ...}
      ]
    }

``ibl`` (the image-based lighting files of each ``[[ibl]]`` table, one record a
table) and ``shared`` (files that depend on no input, such as the DFG table,
written once per batch) appear only when the recipe asks for them.

Output paths are relative to OUTDIR; input keys are absolute.

- :func:`load_manifest` -- read one (:class:`Manifest`).
- :class:`InputRecord`, :class:`OutputRecord` -- its entries, also the results of
  :func:`envmap.pipeline.run`.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .errors import ManifestError

__all__ = [
    "MANIFEST_FORMAT",
    "MANIFEST_VERSION",
    "DEFAULT_MANIFEST_NAME",
    "Manifest",
    "InputRecord",
    "OutputRecord",
    "load_manifest",
    "write_text_atomically",
    "utc_now",
]

MANIFEST_FORMAT = "envmap-batch-manifest"
"""Value of the manifest's ``format`` key."""

MANIFEST_VERSION = 1
"""Value of the manifest's ``version`` key."""

DEFAULT_MANIFEST_NAME = "manifest.json"
"""File name of the manifest in OUTDIR when no path is given."""

INPUT_STATUSES = ("converted", "up-to-date", "skipped", "failed", "planned")
"""What happened to an input: at least one output written; all outputs up to date;
not converted (not an image, or ``skip`` in the recipe); an error; dry run."""

OUTPUT_STATUSES = ("written", "up-to-date", "failed", "planned")
"""What happened to an output."""


def utc_now() -> str:
    """The current time as ISO 8601 UTC with a ``Z`` (seconds)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@dataclass(frozen=True)
class OutputRecord:
    """One output of one input.

    Attributes
    ----------
    name : str
        Its name relative to OUTDIR (a ``{face}`` pattern for faces).
    files : tuple of str
        The files, relative to OUTDIR (six for faces).
    bytes : int
        Their total size in bytes (0 when not written).
    layout : str
    size : int or None
        The envmap ``size`` (lat-long width, face edge...); None if unknown.
    width, height : int or None
        Image size of each file.
    status : str
        ``written``, ``up-to-date``, ``failed`` or ``planned``.
    settings : dict
        Everything that decided its content and name.
    settings_hash : str
        Hash of ``settings`` (with the input's reading options).
    timings : dict of str to float
        Seconds spent converting and writing it.
    error : str or None
    warnings : tuple of str
        Warnings raised while writing it (values clamped to the float16 range...).
    """

    name: str
    layout: str
    status: str
    settings: dict[str, Any]
    settings_hash: str
    files: tuple[str, ...] = ()
    bytes: int = 0
    size: int | None = None
    width: int | None = None
    height: int | None = None
    timings: dict[str, float] = field(default_factory=dict)
    error: str | None = None
    warnings: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """Written now or before, and still up to date."""
        return self.status in ("written", "up-to-date")

    def paths(self, outdir: str | os.PathLike[str]) -> list[Path]:
        """Absolute paths of its files under ``outdir``."""
        return [Path(outdir) / name for name in self.files]


@dataclass(frozen=True)
class InputRecord:
    """One input of a batch and what became of it.

    Attributes
    ----------
    path : str
        The input as found (a ``{face}`` pattern for face sets).
    key : str
        Its absolute path, the manifest's key.
    status : str
        ``converted``, ``up-to-date``, ``skipped``, ``failed`` or ``planned``.
    hash : str or None
        ``sha256:<hex>`` of its content.
    bytes : int or None
        Its size in bytes.
    layout : str or None
        The layout it was read as.
    size, width, height : int or None
    reason : str or None
        The error, or why it was skipped.
    settings : dict
        Its reading options (``from``, ``from_preset``, ``linear``).
    outputs : tuple of OutputRecord
    ibl : tuple of OutputRecord
        One per ``[[ibl]]`` table that makes files of each input (layout
        ``ibl``; ``name`` is its record, ``ibl.json``; ``files`` all of them).
    timings : dict of str to float
        Seconds: ``hash``, ``read``, ``convert``, ``write``, ``total`` (and
        ``ibl``, the image-based lighting's compute and write).
    worker : str or None
        ``host:pid`` of the process that did the work.
    finished : str or None
        ISO 8601 UTC time it was done.
    """

    path: str
    key: str
    status: str
    hash: str | None = None
    bytes: int | None = None
    layout: str | None = None
    size: int | None = None
    width: int | None = None
    height: int | None = None
    reason: str | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    outputs: tuple[OutputRecord, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
    worker: str | None = None
    finished: str | None = None
    ibl: tuple[OutputRecord, ...] = ()

    @property
    def ok(self) -> bool:
        """Not failed."""
        return self.status != "failed"

    @property
    def written(self) -> tuple[OutputRecord, ...]:
        """The outputs (and image-based lighting files) written by this run."""
        return tuple(output for output in self.outputs + self.ibl if output.status == "written")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (timings rounded to 0.1 ms; ``ibl`` only when there is any)."""
        data = asdict(self)
        data["timings"] = _rounded(data["timings"])
        data["outputs"] = [_output_dict(output) for output in data["outputs"]]
        data["ibl"] = [_output_dict(output) for output in data["ibl"]]
        if not data["ibl"]:
            del data["ibl"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> InputRecord:
        """Rebuild a record from :meth:`to_dict` output (unknown keys are ignored)."""
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        values["outputs"] = tuple(_output_record(output) for output in data.get("outputs", ()))
        values["ibl"] = tuple(_output_record(output) for output in data.get("ibl", ()))
        return cls(**values)


def _output_dict(output: dict[str, Any]) -> dict[str, Any]:
    """An output's ``asdict`` made JSON-ready."""
    output["files"] = list(output["files"])
    output["warnings"] = list(output["warnings"])
    output["timings"] = _rounded(output["timings"])
    return output


def _output_record(data: dict[str, Any]) -> OutputRecord:
    known = {f.name for f in fields(OutputRecord)}
    return OutputRecord(**{**{k: v for k, v in data.items() if k in known},
                           "files": tuple(data.get("files", ())),
                           "warnings": tuple(data.get("warnings", ()))})


def _rounded(timings: dict[str, float]) -> dict[str, float]:
    return {key: round(float(value), 4) for key, value in timings.items()}


@dataclass
class Manifest:
    """A batch manifest in memory.

    Attributes
    ----------
    path : Path or None
        The file it was read from or is written to.
    outdir : str or None
        The OUTDIR its output paths are relative to.
    inputs : dict of str to InputRecord
        By input key (absolute path).
    envmap_version, created, updated : str or None
    last_run : dict
        Summary of the last run: start, seconds, counts, jobs, scheduler.
    recipe : dict
        The last run's recipe (:meth:`Recipe.to_dict`).
    shared : dict of str to OutputRecord
        Outputs that depend on no input (the DFG table of ``[[ibl]]`` tables),
        by name.
    """

    path: Path | None = None
    outdir: str | None = None
    inputs: dict[str, InputRecord] = field(default_factory=dict)
    envmap_version: str | None = None
    created: str | None = None
    updated: str | None = None
    last_run: dict[str, Any] = field(default_factory=dict)
    recipe: dict[str, Any] = field(default_factory=dict)
    shared: dict[str, OutputRecord] = field(default_factory=dict)

    def __getitem__(self, path: str | os.PathLike[str]) -> InputRecord:
        """The record of an input, by key or by any path that resolves to it."""
        text = os.fspath(path)
        if text in self.inputs:
            return self.inputs[text]
        return self.inputs[os.path.normpath(os.path.abspath(text))]

    def __contains__(self, path: object) -> bool:
        try:
            self[path]  # type: ignore[index]
        except (KeyError, TypeError):
            return False
        return True

    def __len__(self) -> int:
        return len(self.inputs)

    def __iter__(self):
        return iter(self.inputs.values())

    def output_files(self) -> set[str]:
        """Absolute paths of every output file it records."""
        if self.outdir is None:
            return set()
        outputs = [output for record in self.inputs.values()
                   for output in record.outputs + record.ibl]
        return {os.path.normpath(os.path.join(self.outdir, name))
                for output in outputs + list(self.shared.values()) for name in output.files}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (inputs sorted by key; ``shared`` only when there is any)."""
        data = {
            "format": MANIFEST_FORMAT,
            "version": MANIFEST_VERSION,
            "envmap_version": self.envmap_version,
            "outdir": self.outdir,
            "created": self.created,
            "updated": self.updated,
            "last_run": self.last_run,
            "recipe": self.recipe,
            "inputs": [self.inputs[key].to_dict() for key in sorted(self.inputs)],
        }
        if self.shared:
            data["shared"] = [_output_dict(asdict(self.shared[name]))
                              for name in sorted(self.shared)]
        return data

    @classmethod
    def from_dict(cls, data: Any, path: Path | None = None) -> Manifest:
        """Rebuild a manifest from its JSON structure, checking its format and version."""
        where = str(path) if path is not None else "manifest"
        if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
            raise ManifestError(f"{where}: not an envmap batch manifest (expected "
                                f"\"format\": \"{MANIFEST_FORMAT}\")")
        if data.get("version") != MANIFEST_VERSION:
            raise ManifestError(f"{where}: manifest version {data.get('version')!r} is not "
                                f"supported; expected {MANIFEST_VERSION}")
        try:
            records = [InputRecord.from_dict(entry) for entry in data.get("inputs", [])]
            shared = [_output_record(entry) for entry in data.get("shared", [])]
        except (TypeError, AttributeError) as error:
            raise ManifestError(f"{where}: malformed input entry ({error})") from None
        return cls(path, data.get("outdir"), {record.key: record for record in records},
                   data.get("envmap_version"), data.get("created"), data.get("updated"),
                   dict(data.get("last_run") or {}), dict(data.get("recipe") or {}),
                   {output.name: output for output in shared})

    def save(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Write the manifest atomically (temporary file in the same folder, then rename)."""
        target = Path(path) if path is not None else self.path
        if target is None:
            raise ManifestError("the manifest has no path to be saved to")
        self.updated = utc_now()
        if self.created is None:
            self.created = self.updated
        text = json.dumps(self.to_dict(), indent=1, sort_keys=False, allow_nan=False)
        write_text_atomically(target, text + "\n")
        self.path = target
        return target


def load_manifest(path: str | os.PathLike[str]) -> Manifest:
    """Read a batch manifest.

    Parameters
    ----------
    path : str or PathLike
        A ``manifest.json`` written by ``envmap batch`` or
        :func:`envmap.pipeline.run`.

    Returns
    -------
    Manifest
        ``manifest[path]`` gives an input's :class:`InputRecord`; iterating
        gives every record.

    Raises
    ------
    ManifestError
        The file is missing or unreadable, not JSON, or not a manifest.
    """
    target = Path(path)
    try:
        text = target.read_text(encoding="utf-8")
    except OSError as error:
        raise ManifestError(f"{target}: cannot read the manifest ({error.strerror})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ManifestError(f"{target}:{error.lineno}: the manifest is not valid JSON "
                            f"({error.msg}); delete it to start afresh") from None
    return Manifest.from_dict(data, target)


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to a hidden temporary file next to ``path``, flush it to disk, rename it.

    The temporary name is ``.<stem>.tmp-<16 hex><suffix>``, like envmap's image
    writer, so a batch cleans up after a killed run in one sweep.
    """
    target = Path(path)
    temporary = target.with_name(f".{target.stem}.tmp-{secrets.token_hex(8)}{target.suffix}")
    try:
        with open(temporary, "x", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except OSError as error:
        raise ManifestError(f"{target}: cannot write the manifest ({error.strerror})") from None
    finally:
        with contextlib.suppress(OSError):
            temporary.unlink()

"""The work done for one input, wherever it runs: this process, a local worker, a Dask worker.

:func:`process` hashes the input, decides which outputs are up to date,
reads the input once (if any output needs it), converts it to each stale
output and writes each one atomically, and makes the image-based lighting
files of each stale ``[[ibl]]`` table (:func:`envmap.ibl.output.write_ibl`,
the writer ``envmap ibl`` uses; the DFG table is the batch's, made once by
the runner).  It takes a small :class:`Job`
(paths and settings) and returns a small
:class:`~envmap.pipeline.manifest.InputRecord`: image data never travels
between processes.

Every error an input can cause is caught and recorded, so one bad input
never stops a batch; only ``KeyboardInterrupt`` and ``SystemExit`` get
through.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypedDict

from envmap.environment import FACE_TOKEN
from envmap.errors import EnvmapError, LayoutError

from .hashing import hash_files, settings_hash
from .inputs import InputItem
from .manifest import InputRecord, OutputRecord, utc_now
from .naming import TemplateError, input_stem, render_name, safe_target
from .recipe import IblSpec, InputOptions, OutputSpec

__all__ = ["Job", "process", "output_settings", "ibl_settings", "configure_threads"]

_LAUNCH_LOCK = threading.Lock()
"""Serialises conversions inside one process when numba's threading layer cannot
take concurrent launches (the ``workqueue`` layer; ``omp`` and ``tbb`` can)."""


@dataclass(frozen=True)
class Job:
    """Everything :func:`process` needs for one input: small and picklable.

    Attributes
    ----------
    item : InputItem
        The input.
    outdir : str
        Absolute OUTDIR.
    outputs : tuple of OutputSpec
    options : InputOptions
        How to read the input.
    previous : InputRecord or None
        What the manifest recorded for this input last time.
    force : bool
        Redo outputs even when up to date.
    dry_run : bool
        Hash and read, decide, but convert and write nothing.
    threads : int or None
        Compute threads for each conversion (None: numba's default).
    ibl : tuple of IblSpec
        The recipe's ``[[ibl]]`` tables (those that make nothing of an input
        are passed over).
    """

    item: InputItem
    outdir: str
    outputs: tuple[OutputSpec, ...]
    options: InputOptions
    previous: InputRecord | None = None
    force: bool = False
    dry_run: bool = False
    threads: int | None = None
    ibl: tuple[IblSpec, ...] = ()


class _RecordFields(TypedDict, total=False):
    """The fields an input's record gathers as its work goes on (InputRecord's keywords)."""

    path: str
    key: str
    settings: dict[str, Any]
    worker: str
    hash: str
    bytes: int


class _OutputFields(TypedDict):
    """The fields every record of one output has (OutputRecord's keywords)."""

    layout: str
    settings: dict[str, Any]
    settings_hash: str
    size: int


def output_settings(options: InputOptions, output: OutputSpec) -> dict[str, Any]:
    """The settings recorded (and hashed) for one output of one input."""
    return {"input": options.settings(), "output": output.settings()}


def ibl_settings(options: InputOptions, spec: IblSpec) -> dict[str, Any]:
    """The settings recorded (and hashed) for one ``[[ibl]]`` table of one input."""
    return {"input": options.settings(), "ibl": spec.settings()}


def configure_threads(threads: int | None) -> None:
    """Use at most ``threads`` compute threads in this thread's conversions."""
    if not threads:
        return
    import numba

    most = int(getattr(numba.config, "NUMBA_NUM_THREADS", threads))  # set when numba loads
    numba.set_num_threads(max(1, min(int(threads), most)))


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _launch_guard():
    """The lock to hold around a conversion, or a no-op when concurrent launches are safe."""
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet in this process
        layer = None
    return contextlib.nullcontext() if layer in ("omp", "tbb") else _LAUNCH_LOCK


def _message(error: BaseException, item: InputItem) -> str:
    """One line for an error, without a leading repeat of the input's path."""
    text = " ".join(str(error).split()) or type(error).__name__
    for prefix in (item.key, item.path, *item.files):
        if text.startswith(prefix + ": "):
            return text[len(prefix) + 2:]
    return text


def files_intact(outdir: str, output: OutputRecord) -> bool:
    """Every file of a recorded output is present with its recorded total size."""
    total = 0
    for name in output.files:
        try:
            total += os.stat(os.path.join(outdir, name)).st_size
        except OSError:
            return False
    return bool(output.files) and total == output.bytes


def _previous_output(job: Job, digest: str, key: str, ibl: bool = False
                     ) -> OutputRecord | None:
    """The recorded output with these settings, if the input is unchanged and the files intact."""
    previous = job.previous
    if job.force or previous is None or previous.hash != digest:
        return None
    for output in (previous.ibl if ibl else previous.outputs):
        if output.settings_hash == key and output.ok and files_intact(job.outdir, output):
            return output
    return None


def process(job: Job) -> InputRecord:
    """Do the work of one input and say what happened (never raises for a bad input)."""
    started = time.perf_counter()
    item = job.item
    base = _RecordFields(path=item.path, key=item.key, settings=job.options.settings(),
                         worker=_worker_name())
    if item.skip_reason is not None:
        return InputRecord(status="skipped", reason=item.skip_reason, finished=utc_now(), **base)
    if job.options.skip:
        return InputRecord(status="skipped", reason="skipped by the recipe (skip = true)",
                           finished=utc_now(), **base)
    if item.error is not None:
        return InputRecord(status="failed", reason=item.error, finished=utc_now(), **base)
    if not job.outputs and not any(spec.per_map for spec in job.ibl):
        return InputRecord(status="skipped", reason="the recipe makes nothing of each input "
                           "(only files made once per batch)", finished=utc_now(), **base)
    try:
        return _process(job, started, base)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:  # a bug must not stop the batch; record it
        return InputRecord(status="failed", reason=f"internal error: {type(error).__name__}: "
                           f"{_message(error, item)}", finished=utc_now(), **base)


def _process(job: Job, started: float, base: _RecordFields) -> InputRecord:
    item = job.item
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    try:
        digest, size_in_bytes = hash_files(item.files)
    except OSError as error:
        return InputRecord(status="failed", reason=f"cannot read the input ({error.strerror})",
                           finished=utc_now(), **base)
    timings["hash"] = time.perf_counter() - clock
    base["hash"], base["bytes"] = digest, size_in_bytes

    plans = []
    for output in job.outputs:
        settings = output_settings(job.options, output)
        key = settings_hash(settings)
        plans.append((output, settings, key, _previous_output(job, digest, key)))
    ibl_plans = []
    for spec in job.ibl:
        if spec.per_map:
            settings = ibl_settings(job.options, spec)
            key = settings_hash(settings)
            ibl_plans.append((spec, settings, key, _previous_output(job, digest, key, ibl=True)))
    kept_outputs = [kept for *_, kept in plans if kept is not None]
    kept_ibl = [kept for *_, kept in ibl_plans if kept is not None]
    previous = job.previous
    if previous is not None and len(kept_outputs) == len(plans) \
            and len(kept_ibl) == len(ibl_plans):
        timings["total"] = time.perf_counter() - started
        return InputRecord(
            status="up-to-date", layout=previous.layout, size=previous.size,
            width=previous.width, height=previous.height, timings=timings,
            outputs=tuple(_as_up_to_date(kept) for kept in kept_outputs),
            ibl=tuple(_as_up_to_date(kept) for kept in kept_ibl), finished=utc_now(), **base)

    import envmap

    clock = time.perf_counter()
    try:
        env = envmap.read(item.key, layout=job.options.from_layout,
                          preset=job.options.from_preset, linear=job.options.linear)
    except EnvmapError as error:
        reason = _message(error, item)
        if (isinstance(error, LayoutError) and job.options.from_layout is None
                and "--from" in reason):
            reason += (f"; in a recipe: [[inputs]] glob = \"{os.path.basename(item.path)}\" "
                       "from = \"mirrorball\" (or \"angular\")")
        return InputRecord(status="failed", reason=reason, timings=timings, finished=utc_now(),
                           **base)
    timings["read"] = time.perf_counter() - clock
    height, width = (env.pixels.shape[1:3] if env.layout == "faces" else env.pixels.shape[:2])
    read_layout, read_size = str(env.layout), int(env.size)
    read_width, read_height = int(width), int(height)

    configure_threads(job.threads)
    records = []
    timings["convert"] = timings["write"] = 0.0
    for output, settings, key, kept in plans:
        if kept is not None:
            records.append(_as_up_to_date(kept))
            continue
        record = _make_output(job, env, output, settings, key)
        timings["convert"] += record.timings.get("convert", 0.0)
        timings["write"] += record.timings.get("write", 0.0)
        records.append(record)
    ibl_records = []
    if ibl_plans:
        timings["ibl"] = 0.0
    for spec, settings, key, kept in ibl_plans:
        if kept is not None:
            ibl_records.append(_as_up_to_date(kept))
            continue
        record = _make_ibl(job, env, spec, settings, key)
        timings["ibl"] += record.timings.get("ibl", 0.0)
        ibl_records.append(record)
    timings["total"] = time.perf_counter() - started

    every = records + ibl_records
    failed = [record for record in every if record.status == "failed"]
    why: str | None = None
    if failed:
        status = "failed"
        why = (f"{len(failed)} of {len(every)} outputs failed; {failed[0].name}: "
               f"{failed[0].error}")
    else:
        status = "planned" if job.dry_run else "converted"
    return InputRecord(status=status, reason=why, outputs=tuple(records), timings=timings,
                       finished=utc_now(), layout=read_layout, size=read_size,
                       width=read_width, height=read_height, ibl=tuple(ibl_records), **base)


def _as_up_to_date(record: OutputRecord) -> OutputRecord:
    return replace(record, status="up-to-date", timings={}, error=None, warnings=())


def _make_output(job: Job, env, output: OutputSpec, settings: dict[str, Any],
                 key: str) -> OutputRecord:
    """Convert and write one output; failures become a record with the error."""
    import envmap
    from envmap.io.mipmaps import write as write_with_mips

    item = job.item
    size = output.size if output.size is not None else envmap.natural_size(env, output.layout)
    common = _OutputFields(layout=output.layout, settings=settings, settings_hash=key,
                           size=int(size))
    try:
        name = render_name(output.name, stem=input_stem(item.path), layout=output.layout,
                           size=size, ext=output.format, dir=item.dir)
        target = safe_target(Path(job.outdir), name)
    except TemplateError as error:
        return OutputRecord(name=output.name, status="failed", error=str(error), **common)
    files = _file_names(name, output)
    if job.dry_run:
        return OutputRecord(name=name, status="planned", files=files, **common)
    timings: dict[str, float] = {}
    try:
        clock = time.perf_counter()
        with _launch_guard():
            converted = envmap.convert(env, output.layout, **output.convert_options())
        timings["convert"] = time.perf_counter() - clock
        clock = time.perf_counter()
        target.parent.mkdir(parents=True, exist_ok=True)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            written = write_with_mips(converted, target, mips=output.mips, overwrite=True,
                                      dtype=output.dtype, compression=output.compression,
                                      linear=output.linear, drop_alpha=output.drop_alpha)
        timings["write"] = time.perf_counter() - clock
    except (EnvmapError, OSError) as error:
        return OutputRecord(name=name, status="failed", files=files, timings=timings,
                            error=_message(error, item), **common)
    height, width = (converted.pixels.shape[1:3] if output.layout == "faces"
                     else converted.pixels.shape[:2])
    notes = tuple(_note(str(w.message), job.outdir, name) for w in caught)
    return OutputRecord(name=name, status="written", files=files,
                        bytes=sum(os.stat(path).st_size for path in written),
                        width=int(width), height=int(height), timings=timings, warnings=notes,
                        **common)


def _make_ibl(job: Job, env, spec: IblSpec, settings: dict[str, Any], key: str
              ) -> OutputRecord:
    """Make and write one ``[[ibl]]`` table's files of one input; failures become a record."""
    from envmap.ibl.output import dfg_record, write_ibl

    item = job.item
    options = spec.options
    size = options.size if "specular" in options.only else options.irradiance_size
    common = _OutputFields(layout="ibl", settings=settings, settings_hash=key, size=int(size))
    files = spec.files()
    try:
        names = [spec.file_name(file, stem=input_stem(item.path), dir=item.dir)
                 for file in files]
        targets = [safe_target(Path(job.outdir), name) for name in names]
    except TemplateError as error:
        return OutputRecord(name=spec.name, status="failed", error=str(error), **common)
    record_name = names[-1]  # the record, ibl.json, comes last
    if job.dry_run:
        return OutputRecord(name=record_name, status="planned", files=tuple(names), **common)
    paths: dict[str, list[Path]] = {}
    for file, target in zip(files, targets):
        paths.setdefault(file.kind, []).append(target)
    dfg = None
    if spec.dfg:
        table = Path(job.outdir) / spec.dfg_file_name()
        dfg = dfg_record(options.dfg_size, options.multiscatter, options.preset or "openexr",
                         Path(os.path.relpath(table, targets[-1].parent)).as_posix())
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    try:
        for target in targets:
            target.parent.mkdir(parents=True, exist_ok=True)
        with _launch_guard(), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            write_ibl(env, options, paths, input_name=item.path, overwrite=True, dfg=dfg)
        timings["ibl"] = time.perf_counter() - clock
    except (EnvmapError, OSError) as error:
        timings["ibl"] = time.perf_counter() - clock
        return OutputRecord(name=record_name, status="failed", files=tuple(names),
                            timings=timings, error=_message(error, item), **common)
    notes = tuple(dict.fromkeys(_note(str(w.message), job.outdir, record_name) for w in caught))
    return OutputRecord(name=record_name, status="written", files=tuple(names),
                        bytes=sum(os.stat(target).st_size for target in targets),
                        timings=timings, warnings=notes, **common)


def _note(text: str, outdir: str, name: str) -> str:
    """A warning about an output, on one line, its file named relative to OUTDIR once.

    The writer's warnings start with the absolute path of the file; the batch
    shows them after the output's name, so a single file's path is dropped
    and a face's made relative.
    """
    text = " ".join(text.split())
    prefix = outdir.rstrip(os.sep) + os.sep
    if text.startswith(prefix):
        text = text[len(prefix):]
    if text.startswith(name + ": "):
        text = text[len(name) + 2:]
    return text


def _file_names(name: str, output: OutputSpec) -> tuple[str, ...]:
    if output.layout != "faces" or output.container:
        return (name,)
    from envmap.projections.presets import PRESETS

    return tuple(name.replace(FACE_TOKEN, face) for face in PRESETS[output.preset].face_names)

"""Running a batch: :func:`run`, its result, its progress reports, and local workers.

A batch is one task per input (:func:`envmap.pipeline.worker.process`), so an
input is read once however many outputs it has.  Files that depend on no
input (the DFG table an ``[[ibl]]`` table asks for) are made once, here,
before the inputs, and recorded in the manifest's ``shared`` list.  Tasks run in this process
(``jobs=1``), in local worker processes (``jobs=N``, a
``concurrent.futures.ProcessPoolExecutor`` started with ``forkserver`` or
``spawn``: numba and ``fork`` do not mix), or on a Dask cluster
(``scheduler=``, see :mod:`envmap.pipeline.dask_backend`).  Only small
records travel back; workers read and write the files themselves.

While it runs, a batch holds a lock on OUTDIR (and on the manifest's folder),
so two batches cannot write the same outputs; it first removes the hidden
temporary files a killed run may have left there.  The manifest is saved
atomically every few seconds and at the end, and also when the batch is
interrupted.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from envmap.errors import BatchInterrupted

from .errors import ManifestError, PipelineError
from .hashing import settings_hash
from .inputs import InputItem, expand_inputs
from .manifest import (
    DEFAULT_MANIFEST_NAME,
    InputRecord,
    Manifest,
    OutputRecord,
    load_manifest,
    utc_now,
)
from .naming import TemplateError, input_stem, render_name, safe_target
from .recipe import IblSpec, Recipe, load_recipe
from .worker import Job, configure_threads, files_intact, process

__all__ = ["run", "BatchResult", "Progress", "BatchInterrupted", "TEMPORARY_FILE"]

log = logging.getLogger("envmap")

TEMPORARY_FILE = re.compile(r"^\..+\.tmp-[0-9a-f]{16}(\.[A-Za-z0-9]+)?$")
"""Names of the hidden temporary files envmap writes before renaming them into place."""

_SAVE_INTERVAL = 2.0
"""Least seconds between two manifest saves while a batch runs."""

ProgressCallback = Callable[["Progress"], Any]


@dataclass(frozen=True)
class Progress:
    """A progress report, passed to the ``progress`` callback of :func:`run`.

    Attributes
    ----------
    event : str
        ``"start"`` when an input is handed to a worker (or a batch-wide
        file is begun), ``"done"`` when its record comes back.
    current : str
        The input concerned (as found), or the batch-wide file's name.
    done, total : int
        Inputs (and batch-wide files, such as a DFG table) finished so far,
        and in all.
    converted, skipped, failed : int
        Counts so far (``skipped`` includes inputs already up to date).
    elapsed : float
        Seconds since the batch started.
    eta : float or None
        Estimated seconds left (None until an input has finished).
    record : InputRecord or None
        The finished input's record (``"done"`` events of inputs only).
    shared : OutputRecord or None
        The finished batch-wide file's record (``"done"`` events of those).
    """

    event: str
    current: str
    done: int
    total: int
    converted: int
    skipped: int
    failed: int
    elapsed: float
    eta: float | None
    record: InputRecord | None = None
    shared: OutputRecord | None = None


@dataclass(frozen=True)
class BatchResult:
    """What a batch did.

    Attributes
    ----------
    records : tuple of InputRecord
        One per input, in input order (only those finished, if interrupted).
    outdir : Path
    manifest_path : Path or None
        Where the manifest was saved (None for a dry run).
    seconds : float
        Wall-clock duration.
    dry_run : bool
    interrupted : bool
        The batch was stopped before every input was done.
    total : int
        Number of inputs.
    shared : tuple of OutputRecord
        Files that depend on no input (DFG tables), made once for the batch.
    """

    records: tuple[InputRecord, ...]
    outdir: Path
    manifest_path: Path | None
    seconds: float
    dry_run: bool = False
    interrupted: bool = False
    total: int = 0
    shared: tuple[OutputRecord, ...] = ()

    def _with(self, *statuses: str) -> tuple[InputRecord, ...]:
        return tuple(record for record in self.records if record.status in statuses)

    @property
    def converted(self) -> tuple[InputRecord, ...]:
        """Inputs with at least one output written (or planned, in a dry run)."""
        return self._with("converted", "planned")

    @property
    def up_to_date(self) -> tuple[InputRecord, ...]:
        """Inputs whose outputs were all up to date."""
        return self._with("up-to-date")

    @property
    def skipped(self) -> tuple[InputRecord, ...]:
        """Inputs not converted: up to date, not images, or skipped by the recipe."""
        return self._with("up-to-date", "skipped")

    @property
    def failed(self) -> tuple[InputRecord, ...]:
        """Inputs with an error (possibly after writing some outputs)."""
        return self._with("failed")

    @property
    def shared_failed(self) -> tuple[OutputRecord, ...]:
        """Batch-wide files that could not be made."""
        return tuple(output for output in self.shared if output.status == "failed")

    @property
    def ok(self) -> bool:
        """No input or batch-wide file failed and the batch was not interrupted."""
        return not self.failed and not self.shared_failed and not self.interrupted

    @property
    def outputs_written(self) -> int:
        """Outputs written by this run (batch-wide files included)."""
        return (sum(len(record.written) for record in self.records)
                + sum(output.status == "written" for output in self.shared))

    def summary(self) -> str:
        """One line: ``3 converted, 2 skipped (2 up to date), 1 failed in 4.2 s ...``."""
        up_to_date = len(self.up_to_date)
        skipped = f"{len(self.skipped)} skipped"
        if self.skipped:
            parts = []
            if up_to_date:
                parts.append(f"{up_to_date} up to date")
            others = len(self.skipped) - up_to_date
            if others:
                parts.append(f"{others} not converted")
            skipped += f" ({', '.join(parts)})"
        verb = "to convert" if self.dry_run else "converted"
        text = f"{len(self.converted)} {verb}, {skipped}, {len(self.failed)} failed"
        if self.shared_failed:
            text += f" (and {len(self.shared_failed)} batch-wide file(s))"
        text += f" in {self.seconds:.1f} s"
        if not self.dry_run:
            text += f" ({self.outputs_written} outputs written"
            done = len(self.converted)
            if done and self.seconds > 0:
                text += f", {60.0 * done / self.seconds:.1f} maps/min"
            text += ")"
        if self.interrupted:
            text += f"; interrupted with {self.total - len(self.records)} inputs left"
        return text


# --- the entry point --------------------------------------------------------------


def run(
    recipe: Recipe | str | os.PathLike[str] | Mapping[str, Any],
    inputs: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    outdir: str | os.PathLike[str],
    *,
    jobs: int = 1,
    scheduler: Any = None,
    force: bool = False,
    dry_run: bool = False,
    manifest: str | os.PathLike[str] | None = None,
    progress: ProgressCallback | None = None,
    threads: int | None = None,
) -> BatchResult:
    """Convert every input as the recipe says, skipping outputs that are up to date.

    Parameters
    ----------
    recipe : Recipe, path of a TOML file, or mapping
        What to make of each input (:class:`~envmap.pipeline.recipe.Recipe`).
    inputs : path, glob, or iterable of them
        Files, folders (their files), globs (``**`` recurses) and ``{face}``
        patterns.  Non-image files found through folders and globs are
        skipped; six face files found together are one input.
    outdir : path
        Where outputs go (created if needed).  Names come from the recipe
        and never leave it.
    jobs : int
        Local worker processes; 1 runs in this process, 0 means one per CPU.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead: a scheduler address
        (``tcp://host:8786``) or a client.  Workers must see the inputs and
        OUTDIR at the same paths.
    force : bool
        Redo every output, even those up to date.
    dry_run : bool
        Hash and read the inputs and decide what to do, but write nothing.
    manifest : path, optional
        The manifest file (default ``OUTDIR/manifest.json``).
    progress : callable, optional
        Called with a :class:`Progress` when an input starts and when it is done.
    threads : int, optional
        Compute threads per conversion.  Default: all of them in this
        process; CPUs / jobs in local workers; CPUs / worker threads of the
        host on Dask.

    Returns
    -------
    BatchResult
        One record per input; ``result.ok`` is False if any failed.

    Raises
    ------
    RecipeError
        The recipe is invalid (file, line and key named).
    PipelineError
        An input does not exist, outputs would collide, OUTDIR is locked by
        another batch, or Dask is missing.
    ManifestError
        The manifest exists but is not one (pass ``force=True`` to replace it).
    BatchInterrupted
        On ``KeyboardInterrupt``; the manifest is saved first.
    """
    if _importing_main_in_a_worker():
        raise PipelineError("envmap.pipeline.run was called while a worker process imported "
                            "the main script; call it under if __name__ == \"__main__\":")
    started = time.perf_counter()
    started_at = utc_now()
    recipe = _as_recipe(recipe)
    jobs = _check_jobs(jobs, scheduler)
    if threads is not None and (isinstance(threads, bool) or int(threads) != threads
                                or threads < 1):
        raise PipelineError(f"`threads` must be a positive integer; got {threads!r}")
    out = Path(outdir)
    manifest_path = Path(manifest) if manifest is not None else out / DEFAULT_MANIFEST_NAME
    _check_folder(out, "OUTDIR", writable=not dry_run)
    _check_folder(manifest_path.parent, "the manifest's folder", writable=not dry_run)
    outdir_abs = os.path.normpath(os.path.abspath(out))

    with contextlib.ExitStack() as stack:
        if not dry_run:
            stack.enter_context(_created_folder(out, "OUTDIR"))
            stack.enter_context(_locked(out))
            if manifest_path.parent.resolve() != out.resolve():
                stack.enter_context(_created_folder(manifest_path.parent, "the manifest's folder"))
                stack.enter_context(_locked(manifest_path.parent))
        book = _previous_manifest(manifest_path, outdir_abs, force)
        if not dry_run:
            _remove_leftovers(out)
        exclude = book.output_files() | {os.path.abspath(manifest_path)}
        items = expand_inputs(inputs, exclude=exclude)
        plan = [_job(recipe, item, outdir_abs, book, force, dry_run) for item in items]
        tables = _dfg_tables(recipe)
        _check_collisions(plan, outdir_abs, tables)

        tracker = _Tracker(len(plan) + len(tables), started, progress)
        shared: list[OutputRecord] = []
        records: dict[str, InputRecord] = {}
        saver = _Saver(book, manifest_path, enabled=not dry_run)
        book.outdir = outdir_abs
        book.recipe = recipe.to_dict()
        book.envmap_version = _envmap_version()
        executor = _executor(jobs, scheduler, threads)
        interrupted = False
        try:
            computed: dict[tuple[int, bool], Any] = {}
            for name, spec in tables.items():
                tracker.start(name)
                made = _make_dfg(spec, name, outdir_abs, book, force, dry_run, computed)
                shared.append(made)
                if not dry_run:
                    book.shared[name] = made
                tracker.shared(name, made)
            for event, job, record in executor(plan):
                if event == "start":
                    tracker.start(job.item.path)
                    continue
                records[job.item.key] = record
                if not dry_run:
                    book.inputs[record.key] = record
                tracker.done(job.item.path, record)
                saver.maybe_save()
        except KeyboardInterrupt:
            interrupted = True
        except BaseException:
            saver.save()  # keep the record of what was done (a lost Dask scheduler...)
            raise
        seconds = time.perf_counter() - started
        ordered = tuple(records[job.item.key] for job in plan if job.item.key in records)
        result = BatchResult(ordered, out, None if dry_run else manifest_path, seconds,
                             dry_run, interrupted, len(plan), tuple(shared))
        book.last_run = _run_summary(result, started_at, jobs, scheduler)
        saver.save()
    if interrupted:
        raise BatchInterrupted(result)
    return result


# --- preparing ----------------------------------------------------------------------


def _importing_main_in_a_worker() -> bool:
    """Whether this call comes from a worker process importing the main script.

    multiprocessing runs the main script as ``__mp_main__`` in every worker it
    starts; a script without a ``__main__`` guard would start a batch there.
    """
    frame: FrameType | None = sys._getframe(1)
    while frame is not None:
        if frame.f_globals.get("__name__") == "__mp_main__":
            return True
        frame = frame.f_back
    return False


def _as_recipe(recipe) -> Recipe:
    if isinstance(recipe, Recipe):
        return recipe
    if isinstance(recipe, Mapping):
        return Recipe.from_dict(recipe)
    if isinstance(recipe, (str, os.PathLike)):
        return load_recipe(recipe)
    raise PipelineError(f"`recipe` must be a Recipe, a TOML file or a mapping; "
                        f"got {type(recipe).__name__}")


def _check_jobs(jobs: int, scheduler: Any) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise PipelineError(f"`jobs` must be a non-negative integer; got {jobs!r}")
    if scheduler is not None and jobs not in (0, 1):
        raise PipelineError("`jobs` sets local worker processes; with a Dask `scheduler` the "
                            "cluster's workers do the work (leave jobs at 1)")
    return jobs or (os.cpu_count() or 1)


def _envmap_version() -> str:
    from envmap import __version__

    return __version__


def _previous_manifest(path: Path, outdir: str, force: bool) -> Manifest:
    """The manifest to update: the existing one, or a new one."""
    if not path.exists():
        return Manifest(path=path, outdir=outdir)
    try:
        book = load_manifest(path)
    except ManifestError as error:
        if force:
            log.warning("%s; replacing it (--force)", error)
            return Manifest(path=path, outdir=outdir)
        raise ManifestError(f"{error}; or pass force=True, or --force on the command line, to "
                            "replace it") from None
    if book.outdir is not None and os.path.normcase(book.outdir) != os.path.normcase(outdir):
        raise ManifestError(f"{path}: this manifest records the outputs of {book.outdir}, not "
                            f"{outdir}; give each OUTDIR its own manifest")
    book.path = path
    return book


def _job(recipe: Recipe, item: InputItem, outdir: str, book: Manifest, force: bool,
         dry_run: bool) -> Job:
    previous = book.inputs.get(item.key)
    return Job(item, outdir, recipe.outputs, recipe.options_for(item.path), previous, force,
               dry_run, ibl=recipe.ibl)


def _dfg_tables(recipe: Recipe) -> dict[str, IblSpec]:
    """The DFG tables the recipe asks for, by name: one file each, whatever the inputs.

    The recipe has checked that [[ibl]] tables sharing a name ask for the same table.
    """
    tables: dict[str, IblSpec] = {}
    for spec in recipe.ibl:
        if spec.dfg:
            tables.setdefault(spec.dfg_file_name(), spec)
    return tables


def _make_dfg(spec: IblSpec, name: str, outdir: str, book: Manifest, force: bool,
              dry_run: bool, computed: dict[tuple[int, bool], Any]) -> OutputRecord:
    """Write (or keep, when up to date) one DFG table; failures become a record.

    ``computed`` holds the tables this run has computed, by (size,
    multiscatter): files that differ only in row order share one.
    """
    from envmap.errors import EnvmapError
    from envmap.ibl.output import write_dfg

    options = spec.options
    settings = spec.dfg_settings()
    key = settings_hash(settings)
    common: dict[str, Any] = {"name": name, "layout": "dfg", "settings": settings,
                              "settings_hash": key, "files": (name,), "size": options.dfg_size,
                              "width": options.dfg_size, "height": options.dfg_size}
    previous = book.shared.get(name)
    if (not force and previous is not None and previous.settings_hash == key and previous.ok
            and files_intact(outdir, previous)):
        return OutputRecord(status="up-to-date", bytes=previous.bytes, **common)
    if dry_run:
        return OutputRecord(status="planned", **common)
    timings: dict[str, float] = {}
    try:
        target = safe_target(Path(outdir), name)
        clock = time.perf_counter()
        cache_key = (options.dfg_size, options.multiscatter)
        if cache_key not in computed:
            from envmap.ibl import dfg_table

            computed[cache_key] = dfg_table(options.dfg_size, options.multiscatter)
        timings["compute"] = time.perf_counter() - clock
        clock = time.perf_counter()
        target.parent.mkdir(parents=True, exist_ok=True)
        write_dfg(options.dfg_size, options.multiscatter, options.preset or "openexr", target,
                  overwrite=True, table=computed[cache_key])
        timings["write"] = time.perf_counter() - clock
    except (EnvmapError, OSError) as error:
        text = " ".join(str(error).split()) or type(error).__name__
        return OutputRecord(status="failed", timings=timings, error=text, **common)
    return OutputRecord(status="written", bytes=os.stat(target).st_size, timings=timings,
                        **common)


def _check_collisions(plan: list[Job], outdir: str,
                      tables: Mapping[str, IblSpec] | None = None) -> None:
    """Refuse, before any work, two outputs with one name, or an output that is an input.

    Names are compared with ``{size}`` filled in where the recipe fixes the
    size and kept as a placeholder where it follows the input.  Batch-wide
    files (DFG tables) are owned by the batch.
    """
    from envmap.environment import FACE_TOKEN
    from envmap.projections.presets import PRESETS

    owners: dict[str, str] = {}
    inputs = {os.path.normcase(path): job.item.path for job in plan for path in job.item.files}
    batch = "the batch's DFG table"
    for name in tables or {}:
        target = os.path.normcase(os.path.normpath(os.path.join(outdir, name)))
        if target in inputs:
            raise PipelineError(f"the DFG table {name!r} would overwrite the input "
                                f"{inputs[target]}; choose another OUTDIR or dfg_name")
        owners[target] = batch
    for job in plan:
        item = job.item
        if item.skip_reason or item.error or job.options.skip:
            continue
        for output in job.outputs:
            try:
                name = render_name(output.name, stem=input_stem(item.path), layout=output.layout,
                                   size=output.size, ext=output.format, dir=item.dir)
            except TemplateError as error:
                raise PipelineError(f"{item.path}: {error}") from None
            names = [name]
            if output.layout == "faces" and not output.container:
                names = [name.replace(FACE_TOKEN, f) for f in PRESETS[output.preset].face_names]
            _claim(names, item.path, owners, inputs, outdir)
        for spec in job.ibl:
            try:
                names = [spec.file_name(file, stem=input_stem(item.path), dir=item.dir)
                         for file in spec.files()]
            except TemplateError as error:
                raise PipelineError(f"{item.path}: {error}") from None
            _claim(names, item.path, owners, inputs, outdir)


def _claim(names: list[str], path: str, owners: dict[str, str], inputs: dict[str, str],
           outdir: str) -> None:
    """Record that input ``path`` writes ``names``, refusing a name already taken."""
    for each in names:
        target = os.path.normcase(os.path.normpath(os.path.join(outdir, each)))
        if target in inputs:
            raise PipelineError(f"{path}: its output {each!r} would overwrite the "
                                f"input {inputs[target]}; choose another OUTDIR or name")
        if target in owners and owners[target] != path:
            raise PipelineError(
                f"{owners[target]} and {path} would both write {each!r}; put "
                "{dir} in the name (to mirror the input folders) or rename one input")
        owners[target] = path


def _first_existing(folder: Path) -> Path:
    """`folder` itself if it exists, else its nearest ancestor that does."""
    for candidate in (folder, *folder.parents, *folder.absolute().parents):
        if candidate.exists():
            return candidate
    return Path(folder.absolute().anchor)  # pragma: no cover - the root always exists


def _writable(folder: Path) -> bool:
    """Whether this process may create files in `folder` (as the system answers)."""
    return os.access(folder, os.W_OK | os.X_OK)


def _check_folder(folder: Path, what: str, *, writable: bool) -> None:
    """Refuse, before anything is created, a folder that cannot be made or written in.

    ``what`` names the folder in messages (``OUTDIR``).  Every message names
    the path, what was expected and what was found.
    """
    existing = _first_existing(folder)
    shown = "." if str(existing) == "" else str(existing)
    if not existing.is_dir():
        if existing == folder:
            raise PipelineError(f"{folder}: {what} must be a folder; found a file")
        raise PipelineError(f"{folder}: cannot create {what}: expected a folder at '{shown}', "
                            "found a file")
    if writable and not _writable(existing):
        if existing == folder:
            raise PipelineError(f"{folder}: {what} is not writable: expected a folder this user "
                                "can write in, found a read-only folder")
        raise PipelineError(f"{folder}: cannot create {what}: expected a folder this user can "
                            f"write in at '{shown}', found a read-only folder")


@contextlib.contextmanager
def _created_folder(folder: Path, what: str) -> Iterator[None]:
    """Create `folder` and its missing parents; on failure, remove what was created.

    A failure (a read-only or full file system the checks could not see)
    becomes one :class:`PipelineError` line, and leaves no folder behind.
    """
    missing = []
    for candidate in (folder, *folder.parents):
        if candidate.exists() or candidate == Path(candidate.anchor or "."):
            break
        missing.append(candidate)
    created = []
    try:
        for candidate in reversed(missing):
            candidate.mkdir()
            created.append(candidate)
    except OSError as error:
        for candidate in reversed(created):
            with contextlib.suppress(OSError):
                candidate.rmdir()
        failed = missing[len(missing) - 1 - len(created)]
        parent = "." if str(failed.parent) == "" else str(failed.parent)
        if error.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            found = ("a read-only file system" if error.errno == errno.EROFS
                     else "a read-only folder")
            raise PipelineError(f"{folder}: cannot create {what}: expected a folder this user "
                                f"can write in at '{parent}', found {found}") from None
        if error.errno == errno.ENOSPC:
            raise PipelineError(f"{folder}: cannot create {what}: disk full: expected room for "
                                f"a folder, found no space left on the device holding "
                                f"'{parent}'") from None
        raise PipelineError(f"{folder}: cannot create {what} in '{parent}' "
                            f"({error.strerror or error})") from None
    try:
        yield
    except BaseException:
        # A batch that stops before its work (missing inputs, colliding names)
        # leaves no empty folders behind; folders with files in them stay.
        for candidate in reversed(created):
            with contextlib.suppress(OSError):
                candidate.rmdir()
        raise


def _remove_leftovers(outdir: Path) -> None:
    """Delete the hidden temporary files a killed batch left anywhere under OUTDIR."""
    removed = 0
    for folder, _, names in os.walk(outdir):
        for name in names:
            if TEMPORARY_FILE.match(name):
                with contextlib.suppress(OSError):
                    os.unlink(os.path.join(folder, name))
                    removed += 1
    if removed:
        log.debug("removed %d temporary files left by an interrupted run", removed)


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on a folder while a batch writes into it."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no locking
        yield
        return
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise PipelineError(f"{folder}: another envmap batch is writing here; wait for "
                                    "it to finish") from None
            log.debug("%s: cannot lock (%s); going on without a lock", folder, error.strerror)
        yield
    finally:
        os.close(descriptor)


def _run_summary(result: BatchResult, started: str, jobs: int, scheduler: Any) -> dict[str, Any]:
    where: str | None = None
    if isinstance(scheduler, str):
        where = scheduler
    elif scheduler is not None:  # a distributed.Client
        info: Callable[[], dict[str, Any]] = getattr(scheduler, "scheduler_info", dict)
        where = info().get("address")
    return {
        "started": started,
        "finished": utc_now(),
        "seconds": round(result.seconds, 3),
        "inputs": result.total,
        "converted": len(result.converted),
        "up_to_date": len(result.up_to_date),
        "skipped": len(result.skipped) - len(result.up_to_date),
        "failed": len(result.failed),
        "outputs_written": result.outputs_written,
        "interrupted": result.interrupted,
        "jobs": None if scheduler is not None else jobs,
        "scheduler": where,
        "argv": list(sys.argv),
    }


class _Saver:
    """Saves the manifest now and then while the batch runs, and at the end."""

    def __init__(self, book: Manifest, path: Path, enabled: bool) -> None:
        self.book = book
        self.path = path
        self.enabled = enabled
        self.last = time.perf_counter()
        self.interval = _SAVE_INTERVAL
        self.dirty = False

    def maybe_save(self) -> None:
        self.dirty = True
        if self.enabled and time.perf_counter() - self.last >= self.interval:
            self.save()

    def save(self) -> None:
        if not self.enabled:
            return
        clock = time.perf_counter()
        self.book.save(self.path)
        took = time.perf_counter() - clock
        self.last = time.perf_counter()
        # A big manifest is saved less often: never more than ~10% of the time.
        self.interval = max(_SAVE_INTERVAL, 10.0 * took)
        self.dirty = False


class _Tracker:
    """Counts and ETA for progress reports."""

    def __init__(self, total: int, started: float, callback: ProgressCallback | None) -> None:
        self.total = total
        self.started = started
        self.callback = callback
        self.done_count = 0
        self.counts = {"converted": 0, "skipped": 0, "failed": 0}

    def _report(self, event: str, current: str, record: InputRecord | None,
                shared: OutputRecord | None = None) -> None:
        if self.callback is None:
            return
        elapsed = time.perf_counter() - self.started
        eta = None
        if self.done_count:
            eta = elapsed / self.done_count * (self.total - self.done_count)
        self.callback(Progress(event, current, self.done_count, self.total,
                               self.counts["converted"], self.counts["skipped"],
                               self.counts["failed"], elapsed, eta, record, shared))

    def start(self, current: str) -> None:
        self._report("start", current, None)

    def shared(self, name: str, record: OutputRecord) -> None:
        """A batch-wide file is done (it counts in ``done``, not in the input counts)."""
        self.done_count += 1
        self._report("done", name, None, record)

    def done(self, current: str, record: InputRecord) -> None:
        self.done_count += 1
        if record.status in ("converted", "planned"):
            self.counts["converted"] += 1
        elif record.status == "failed":
            self.counts["failed"] += 1
        else:
            self.counts["skipped"] += 1
        self._report("done", current, record)


# --- executing --------------------------------------------------------------------

Events = Iterator[tuple[str, Job, Any]]


def _executor(jobs: int, scheduler: Any, threads: int | None) -> Callable[[list[Job]], Events]:
    if scheduler is not None:
        from .dask_backend import dask_executor

        return dask_executor(scheduler, threads)
    if jobs == 1:
        return lambda plan: _in_this_process(plan, threads)
    cpus = os.cpu_count() or 1
    per_worker = threads if threads is not None else max(1, cpus // jobs)
    return lambda plan: _in_local_workers(plan, jobs, per_worker)


def _in_this_process(plan: list[Job], threads: int | None) -> Events:
    previous = None
    if threads is not None:
        import numba

        previous = numba.get_num_threads()
        configure_threads(threads)
    try:
        for job in plan:
            yield "start", job, None
            yield "done", job, process(job)
    finally:
        if previous is not None:
            configure_threads(previous)  # leave the caller's thread as it was


def _context():
    """``forkserver`` where there is one (fast, and safe with numba), else ``spawn``.

    The fork server preloads the worker module, so each worker starts with
    envmap imported.  Workers still import the caller's main script, which
    therefore needs an ``if __name__ == "__main__":`` guard around
    :func:`run`, as every multiprocessing program does.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["envmap.pipeline.worker"])
        return context
    return multiprocessing.get_context("spawn")


_STOPPING = False
"""Set in a local worker when it must leave (SIGTERM, or its batch process is gone)."""


def _init_worker(threads: int, parent: int) -> None:
    """Set up a local worker: deaf to Ctrl-C, clean on SIGTERM, gone when its batch is."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the batch process decides what to do
    signal.signal(signal.SIGTERM, _stop_on_signal)
    configure_threads(threads)
    try:
        import OpenImageIO

        OpenImageIO.attribute("threads", threads)
        OpenImageIO.attribute("exr_threads", threads)
    except Exception:  # pragma: no cover - thread settings are an optimisation
        pass
    threading.Thread(target=_watch_parent, args=(parent,), name="envmap-batch-watchdog",
                     daemon=True).start()


def _watch_parent(parent: int) -> None:
    """Leave when the batch process dies, even by SIGKILL (which the pool cannot report).

    The wait is on multiprocessing's parent sentinel, a pipe that reaches end of
    file the moment the batch process dies (before it is reaped).  Then the task
    in hand is unwound by SIGTERM, so its temporary file is removed, and the
    worker exits instead of taking the next queued input.
    """
    sentinel_owner = multiprocessing.parent_process()
    if sentinel_owner is not None and getattr(sentinel_owner, "pid", None) == parent:
        sentinel_owner.join()
    else:  # pragma: no cover - a start method without a parent sentinel
        while _alive(parent):
            time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(10.0)
    os._exit(1)  # the task would not unwind (stuck in native code)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover
        return True
    return True


def _stop_on_signal(signum, frame) -> None:
    # Raising here unwinds the task in hand, so the atomic writer removes its
    # temporary file; _local_task then ends the process.
    global _STOPPING
    _STOPPING = True
    raise SystemExit(128 + signum)


def _local_task(job: Job) -> InputRecord:
    """:func:`process` in a local worker, which leaves after a task cut short by SIGTERM."""
    try:
        return process(job)
    finally:
        if _STOPPING:
            os._exit(128 + signal.SIGTERM)


def _in_local_workers(plan: list[Job], workers: int, threads: int) -> Events:
    """Run jobs on ``workers`` processes, at most two per worker handed out at a time.

    A worker that dies (a crash in a decoder, the out-of-memory killer) fails
    the inputs it and its pool had in hand; a new pool takes over the rest.
    """
    window = 2 * workers
    count = min(workers, max(1, len(plan)))

    def new_pool() -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=count, mp_context=_context(),
                                   initializer=_init_worker, initargs=(threads, os.getpid()))

    executor = new_pool()
    completed_here = 0
    pending: dict[Future, Job] = {}
    queue = iter(plan)
    try:
        while True:
            while len(pending) < window:
                job = next(queue, None)
                if job is None:
                    break
                pending[executor.submit(_local_task, job)] = job
                yield "start", job, None
            if not pending:
                break
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for future in finished:
                job = pending.pop(future)
                broken |= isinstance(future.exception(), BrokenProcessPool)
                completed_here += not broken
                yield "done", job, _result(future, job)
            if broken:
                for future, job in list(pending.items()):
                    yield "done", job, _result(future, job)
                pending.clear()
                executor.shutdown(wait=False, cancel_futures=True)
                if not completed_here:
                    # A pool that dies before finishing anything would die again.
                    for job in queue:
                        yield "start", job, None
                        yield "done", job, _failed(job, _POOL_DIED)
                    break
                executor = new_pool()
                completed_here = 0
    except KeyboardInterrupt:
        # Hand out nothing more; let the inputs in progress finish (their
        # outputs are written atomically either way) and record them.
        for future in pending:
            future.cancel()
        try:
            running = [future for future in pending if not future.cancelled()]
            if running:
                log.warning("interrupted: finishing %d input(s) in progress (Ctrl-C again to "
                            "stop at once)", len(running))
            for future in running:
                job = pending[future]
                yield "done", job, _result(future, job)
        except KeyboardInterrupt:
            _terminate(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


_POOL_DIED = ("a worker process died while this input was in hand (a crash, out of memory, "
              "or a main script without an if __name__ == \"__main__\": guard); rerun to "
              "retry it")


def _failed(job: Job, reason: str) -> InputRecord:
    return InputRecord(path=job.item.path, key=job.item.key, status="failed", reason=reason,
                       finished=utc_now())


def _result(future: Future, job: Job) -> InputRecord:
    """A finished task's record; a worker that died becomes a failure of that input."""
    try:
        return future.result()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BrokenProcessPool:
        return _failed(job, _POOL_DIED)
    except Exception as error:
        return _failed(job, f"worker failed: {type(error).__name__}: {error}")


def _terminate(executor: ProcessPoolExecutor) -> None:
    """Stop every worker now (SIGTERM: each removes its temporary files as it exits)."""
    stop = getattr(executor, "terminate_workers", None)  # Python >= 3.14
    if stop is not None:
        stop()
        return
    for process_ in list(getattr(executor, "_processes", {}).values()):
        with contextlib.suppress(Exception):
            process_.terminate()

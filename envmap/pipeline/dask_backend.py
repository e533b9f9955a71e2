"""Running a batch on a Dask distributed cluster.

Each input is one task, :func:`run_task`, submitted with its small
:class:`~envmap.pipeline.worker.Job`.  The worker that runs it reads the
input and writes the outputs itself, and returns the small
:class:`~envmap.pipeline.manifest.InputRecord`: no image data goes through
the scheduler or the client.  Every worker must therefore see the inputs and
OUTDIR at the same absolute paths (a shared file system), and have envmap
installed.

Tasks are handed out a few per worker thread at a time, so a batch of a
million files does not flood the scheduler, and an interrupted batch leaves
little queued work to cancel.  A worker lost mid-task is replaced by Dask,
which reruns its tasks elsewhere; outputs are written atomically, so a rerun
task simply replaces them.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Callable, Iterator
from typing import Any

from .errors import PipelineError
from .manifest import InputRecord, utc_now
from .worker import Job, configure_threads, process

__all__ = ["dask_executor", "run_task", "worker_facts"]

log = logging.getLogger("envmap")

_TASKS_PER_THREAD = 2
"""Tasks handed out per worker thread at a time."""


def _distributed():
    try:
        import distributed
    except ImportError:
        raise PipelineError("running on a Dask cluster needs dask.distributed: "
                            "pip install 'envmap[dask]'") from None
    return distributed


def worker_facts() -> dict[str, Any]:
    """What a worker reports about itself before a batch: host, CPUs, envmap version."""
    from envmap import __version__

    return {"host": socket.gethostname(), "cpus": os.cpu_count() or 1, "envmap": __version__}


def run_task(job: Job, threads: int | None, per_worker: dict[str, int]) -> InputRecord:
    """The Dask task of one input: :func:`~envmap.pipeline.worker.process` with a thread cap.

    ``threads`` None: the cap computed for this worker (``per_worker``), else
    this host's CPUs over this worker's threads.
    """
    if threads is None:
        try:
            from distributed import get_worker

            worker = get_worker()
            threads = per_worker.get(worker.address) or max(
                1, (os.cpu_count() or 1) // max(1, worker.state.nthreads))
        except (ImportError, ValueError):
            threads = None
    configure_threads(threads)
    return process(job)


def _threads_per_worker(client, facts: dict[str, dict[str, Any]]) -> dict[str, int]:
    """Compute threads for each worker's tasks: the host's CPUs over its task threads."""
    workers = client.scheduler_info().get("workers", {})
    threads_on_host: dict[str, int] = {}
    for address, info in workers.items():
        host = facts.get(address, {}).get("host", info.get("host"))
        threads_on_host[host] = threads_on_host.get(host, 0) + int(info.get("nthreads", 1))
    result = {}
    for address, info in workers.items():
        fact = facts.get(address, {})
        host = fact.get("host", info.get("host"))
        result[address] = max(1, int(fact.get("cpus", 1)) // max(1, threads_on_host[host]))
    return result


def dask_executor(scheduler: Any, threads: int | None) -> Callable[[list[Job]], Iterator]:
    """An executor (see :mod:`envmap.pipeline.runner`) that runs jobs on a Dask cluster.

    Parameters
    ----------
    scheduler : str or distributed.Client
        A scheduler address (``tcp://host:8786``), or a client to use (it is
        left open).
    threads : int or None
        Compute threads per task; None sizes them per host.
    """
    distributed = _distributed()

    def execute(plan: list[Job]) -> Iterator:
        own = not isinstance(scheduler, distributed.Client)
        if own:
            if not isinstance(scheduler, str):
                raise PipelineError(f"`scheduler` must be an address like tcp://host:8786 or a "
                                    f"distributed.Client; got {type(scheduler).__name__}")
            try:
                # The wait is dask's ``distributed.comm.timeouts.connect`` (30 s by default).
                client = distributed.Client(scheduler, set_as_default=False)
            except (OSError, TimeoutError) as error:
                raise PipelineError(f"cannot reach the Dask scheduler at {scheduler} "
                                    f"({error})") from None
        else:
            client = scheduler
        try:
            yield from _execute(client, plan, threads, distributed)
        finally:
            if own:
                client.close()

    return execute


def _execute(client, plan: list[Job], threads: int | None, distributed) -> Iterator:
    facts = client.run(worker_facts) if client.scheduler_info().get("workers") else {}
    if not facts:
        log.warning("the Dask cluster has no workers yet; tasks wait until one joins")
    from envmap import __version__

    others = sorted({fact["envmap"] for fact in facts.values()} - {__version__})
    if others:
        log.warning("Dask workers run envmap %s, this process %s; outputs may differ",
                    ", ".join(others), __version__)
    per_worker = {} if threads is not None else _threads_per_worker(client, facts)
    total_threads = sum(info.get("nthreads", 1)
                        for info in client.scheduler_info().get("workers", {}).values())
    window = max(2, _TASKS_PER_THREAD * max(1, total_threads))
    pending: dict[Any, Job] = {}
    queue = iter(plan)

    def submit(job: Job):
        future = client.submit(run_task, job, threads, per_worker, pure=False,
                               key=f"envmap-batch-{os.urandom(8).hex()}")
        pending[future] = job
        return future

    try:
        first = []
        for job in queue:
            first.append(submit(job))
            yield "start", job, None
            if len(first) >= window:
                break
        if not first:
            return
        completed = distributed.as_completed(first, loop=client.loop)
        for future in completed:
            job = pending.pop(future)
            yield "done", job, _record(future, job)
            following = next(queue, None)
            if following is not None:
                completed.add(submit(following))
                yield "start", following, None
    except KeyboardInterrupt:
        # Tasks already running finish on their workers (atomically); the rest
        # are cancelled.  Their inputs are simply not recorded.
        client.cancel(list(pending))
        raise


def _record(future, job: Job) -> InputRecord:
    try:
        return future.result()
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:
        return InputRecord(path=job.item.path, key=job.item.key, status="failed",
                           reason=f"Dask task failed: {type(error).__name__}: {error}",
                           finished=utc_now())

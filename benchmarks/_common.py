"""Helpers shared by the benchmark scripts.

* :func:`timed` -- warm median of several runs of a callable;
* :func:`run_worker` -- run a Python command in a child process and read back
  its JSON answer and its peak resident set size (``os.wait4``'s rusage of
  that one child: ``RUSAGE_CHILDREN`` would be a maximum over all children);
* :func:`reset_peak_rss` / :func:`rss_mb` -- the current process's peak RSS
  (``VmHWM`` in ``/proc/self/status``), which Linux lets a process reset;
* :func:`latlong_scene`, :func:`scene` -- the smooth analytic test image every
  library is fed (the same float32 values everywhere);
* :func:`machine_info`, :func:`write_json`, :func:`format_table`.

Nothing here imports envmap at module level, so a script can time its import.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
REPO = HERE.parent


# --- timing -----------------------------------------------------------------


def timed(function: Callable[[], Any], repeats: int = 5, warmup: int = 1) -> dict[str, Any]:
    """Median wall time (seconds) of ``repeats`` calls after ``warmup`` untimed ones.

    Also the process CPU time of each call (all threads): on a machine shared
    with other work, wall time grows with the others' load while CPU time
    stays close to the work done (a parallel kernel's CPU time / threads is
    then the better estimate of its wall time on idle cores).
    """
    for _ in range(warmup):
        function()
    runs = []
    cpu = []
    for _ in range(repeats):
        start = time.perf_counter()
        cpu0 = time.process_time()
        function()
        cpu.append(time.process_time() - cpu0)
        runs.append(time.perf_counter() - start)
    return {"median_s": statistics.median(runs), "min_s": min(runs), "runs_s": runs,
            "cpu_median_s": statistics.median(cpu), "cpu_s": cpu}


def once(function: Callable[[], Any]) -> tuple[float, Any]:
    """Wall time (seconds) of a single call, and its result."""
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def cpu_busy(interval: float = 1.0) -> float:
    """Fraction of all CPUs busy over ``interval`` seconds (from /proc/stat)."""
    def sample():
        with open("/proc/stat", encoding="ascii") as handle:
            fields = [int(v) for v in handle.readline().split()[1:]]
        idle = fields[3] + fields[4]
        return sum(fields), idle

    try:
        total0, idle0 = sample()
        time.sleep(interval)
        total1, idle1 = sample()
    except OSError:
        return float("nan")
    return 1.0 - (idle1 - idle0) / max(1, total1 - total0)


def wait_for_quiet(max_wait: float, threshold: float = 0.15) -> dict[str, float]:
    """Wait (up to ``max_wait`` s) until other processes leave the CPUs idle.

    Benchmarks on a shared machine are only as good as the moment they run
    in; returns the busy fraction seen last and how long it waited.
    """
    start = time.perf_counter()
    busy = cpu_busy()
    while busy > threshold and time.perf_counter() - start < max_wait:
        busy = cpu_busy(2.0)
    waited = time.perf_counter() - start
    if busy > threshold:
        print(f"note: CPUs {busy:.0%} busy with other work; figures will be slower "
              "and noisier", flush=True)
    return {"busy_before": busy, "waited_s": waited}


# --- memory -----------------------------------------------------------------


def _status_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def rss_mb() -> float:
    """Current resident set size of this process, in MB (10^6 bytes)."""
    kib = _status_kib("VmRSS")
    return float("nan") if kib is None else kib * 1024 / 1e6


def peak_rss_mb() -> float:
    """Peak resident set size of this process since start or the last reset, in MB."""
    kib = _status_kib("VmHWM")
    if kib is None:
        kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib * 1024 / 1e6


def reset_peak_rss() -> bool:
    """Reset this process's peak RSS to its current RSS (Linux ``clear_refs`` 5)."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as handle:
            handle.write("5")
        return True
    except OSError:
        return False


def run_worker(args: Sequence[str], env: dict[str, str] | None = None,
               timeout: float = 3600.0) -> dict[str, Any]:
    """Run ``python <args>`` in a child process and wait for it with ``os.wait4``.

    The child prints one JSON object as its last line of stdout.  Returns that
    object with ``child_maxrss_mb`` (the peak RSS of that one child, from the
    rusage ``os.wait4`` returns) and ``child_wall_s`` added.
    """
    import tempfile

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, env=env,
                                text=True)
        deadline = start + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                os.wait4(proc.pid, 0)
                raise TimeoutError(f"worker {' '.join(args)} timed out")
            time.sleep(0.01)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if proc.returncode != 0:
        raise RuntimeError(f"worker {' '.join(args)} failed ({proc.returncode}):\n{stderr[-4000:]}")
    lines = [line for line in stdout.strip().splitlines() if line.startswith("{")]
    if not lines:
        raise RuntimeError(f"worker {' '.join(args)} printed no JSON:\n{stdout[-2000:]}\n"
                           f"{stderr[-2000:]}")
    answer = json.loads(lines[-1])
    answer["child_wall_s"] = wall
    answer["child_maxrss_mb"] = usage.ru_maxrss * 1024 / 1e6
    return answer


def worker_reply(payload: dict[str, Any]) -> None:
    """Print a worker's answer (with its own peak RSS) as the last stdout line."""
    payload.setdefault("self_peak_rss_mb", peak_rss_mb())
    payload.setdefault("self_ru_maxrss_mb",
                       resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6)
    print(json.dumps(payload), flush=True)


# --- envmap ---------------------------------------------------------------------


def plain_bilinear() -> dict[str, Any]:
    """Keyword arguments of ``envmap.convert`` for one bilinear tap per texel.

    That is what the other libraries do: no supersampling, no mip pyramid
    (``quality="fast"`` where convert has quality levels).
    """
    import inspect

    import envmap

    params = inspect.signature(envmap.convert).parameters
    kwargs: dict[str, Any] = {"filter": "bilinear"}
    if "quality" in params:
        kwargs["quality"] = "fast"
    if "supersample" in params:
        kwargs["supersample"] = 1
    if "prefilter" in params:
        kwargs["prefilter"] = False
    return kwargs


# --- inputs -----------------------------------------------------------------


def scene(dirs: np.ndarray) -> np.ndarray:
    """Smooth RGB test radiance of unit directions (..., 3) -> (..., 3) float32.

    Smooth enough that texel-grid conventions (edge-inclusive grids, fixed
    point weights) change values by ~1e-3 while a wrong face or a mirror
    changes them by ~0.1: the comparison tells orientation errors apart.
    """
    x = dirs[..., 0]
    y = dirs[..., 1]
    z = dirs[..., 2]
    out = np.empty(dirs.shape[:-1] + (3,), dtype=np.float32)
    out[..., 0] = 0.5 + 0.3 * np.sin(3.0 * x + 1.0) * np.cos(2.0 * y)
    out[..., 1] = 0.5 + 0.3 * np.cos(4.0 * z - y)
    out[..., 2] = 0.5 + 0.2 * x + 0.1 * y * z + 0.1 * np.sin(5.0 * y)
    return out


def latlong_scene(width: int, rows_per_chunk: int = 256) -> np.ndarray:
    """(width/2, width, 3) float32 lat-long of :func:`scene`, built in row chunks.

    Directions follow docs/conventions.md §3 directly (texel centres, ``lon = pi (1 - 2u)``,
    ``lat = pi (1/2 - v)``), so a 16384-wide input needs no full-size
    direction array.
    """
    height = width // 2
    out = np.empty((height, width, 3), dtype=np.float32)
    lon = np.pi * (1.0 - 2.0 * (np.arange(width) + 0.5) / width)
    sin_lon, cos_lon = np.sin(lon), np.cos(lon)
    for start in range(0, height, rows_per_chunk):
        rows = np.arange(start, min(height, start + rows_per_chunk))
        lat = np.pi * (0.5 - (rows + 0.5) / height)
        c = np.cos(lat)[:, None]
        dirs = np.empty((rows.size, width, 3), dtype=np.float64)
        dirs[..., 0] = sin_lon[None, :] * c
        dirs[..., 1] = np.sin(lat)[:, None]
        dirs[..., 2] = cos_lon[None, :] * c
        out[rows] = scene(dirs)
    return out


# --- reporting --------------------------------------------------------------


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True,
                              check=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def machine_info() -> dict[str, Any]:
    """What the figures were measured on and with."""
    import numpy

    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "numpy": numpy.__version__,
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "openblas_env": {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
                         if k in os.environ},
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import numba

        info["numba"] = numba.__version__
        info["numba_threads"] = numba.config.NUMBA_NUM_THREADS
    except ImportError:
        pass
    try:
        import envmap

        info["envmap"] = envmap.__version__
        info["envmap_path"] = str(Path(envmap.__file__).parent)
    except ImportError:
        pass
    info["git_head"] = _git("rev-parse", "HEAD")
    dirty = _git("status", "--porcelain", "--", "envmap")
    info["envmap_tree_dirty"] = bool(dirty) if dirty is not None else None
    if os.environ.get("ENVMAP_BENCH_REVISION"):
        # set when the benchmark runs against an exported snapshot of a commit
        info["envmap_revision"] = os.environ["ENVMAP_BENCH_REVISION"]
    return info


def write_json(name: str, data: dict[str, Any]) -> Path:
    """Write ``benchmarks/results/<name>.json`` with machine info attached."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    payload = {"machine": machine_info(), **data}
    path.write_text(json.dumps(payload, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    return path


def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A plain-text table with right-aligned numeric columns."""
    cells = [[str(h) for h in headers]] + [["" if v is None else str(v) for v in row]
                                           for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = []
    for n, row in enumerate(cells):
        lines.append("  ".join(value.ljust(widths[i]) if i == 0 else value.rjust(widths[i])
                               for i, value in enumerate(row)))
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def ms(seconds: float | None) -> str:
    """Seconds as a millisecond string."""
    return "n/a" if seconds is None else f"{seconds * 1e3:.1f}"

"""Running the command line in a subprocess and checking what a user would see."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ENVMAP = [sys.executable, "-m", "envmap_cli.main"]
"""The command line in a fresh interpreter, as ``python -m envmap_cli.main`` runs it."""

ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "COLUMNS": "200"}
"""One compute thread per subprocess: the lanes run on two cores."""

OK, USAGE, FAILED = 0, 2, 1
"""Exit statuses: done, refused (one line), some batch input failed."""


@dataclass
class Outcome:
    args: list[str]
    status: int
    stdout: str
    stderr: str

    def describe(self) -> str:
        return f"envmap {' '.join(self.args)} -> {self.status}\n{self.stderr[-3000:]}"


def listing(folder: Path) -> list[str]:
    """Every file and folder under `folder`, hidden ones included, relative."""
    if not folder.exists():
        return []
    return sorted(str(path.relative_to(folder)) for path in folder.rglob("*"))


def run(args: list[str], cwd: Path, timeout: float = 120.0) -> Outcome:
    done = subprocess.run([*ENVMAP, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=ENV, check=False)
    return Outcome(args, done.returncode, done.stdout, done.stderr)


def check(outcome: Outcome, out: Path, before: list[str],
          allowed: tuple[int, ...] = (OK, USAGE)) -> None:
    """What every run must give: an expected status, no traceback, clean failures.

    A refusal (any status but 0) is exactly one line on stderr and leaves no
    new file in the output folder; a success writes only complete files (no
    hidden temporary file).
    """
    text = outcome.describe()
    assert outcome.status in allowed, text
    assert "Traceback" not in outcome.stderr, text
    after = listing(out)
    assert not [name for name in after if ".tmp-" in name], text
    if outcome.status != OK:
        lines = outcome.stderr.splitlines()
        assert len(lines) == 1, text
        assert lines[0].startswith("envmap: error: "), text
        if outcome.status == USAGE:
            assert after == before, text
    for line in outcome.stderr.splitlines():
        assert line.strip(), text

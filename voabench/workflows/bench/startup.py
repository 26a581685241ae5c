"""The ``startup`` table: the wall time of a command, launch to exit, in fresh processes."""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from voabench.workflows.bench.case import BenchCase, BenchSettings

#: the commands timed: what a user types first (``run`` writes into an empty folder each time)
COMMANDS: tuple[tuple[str, ...], ...] = (("--help",), ("validate", "quick"), ("run", "quick"))

#: fresh processes per command; the median is reported (one slow start on a shared machine
#: moves it little)
REPEAT = 5


def _argv(command: Sequence[str], folder: Path, i: int) -> list[str]:
    argv = [sys.executable, "-m", "voabench", *command]
    if command[0] == "run":
        argv += ["--out", str(folder / f"run-{i}"), "--quiet"]
    return argv


def wall_time(argv: Sequence[str]) -> float:
    """Seconds from launching ``argv`` to its exit (its output discarded); raises
    CalledProcessError with its stderr if it fails."""
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - t0


def startup_table(
    commands: Sequence[Sequence[str]] = COMMANDS, repeat: int = REPEAT
) -> pd.DataFrame:
    """Per command, the median wall time of ``repeat`` fresh ``python -m voabench`` processes
    with a warm numba cache (one untimed ``run quick`` fills it first); the repetitions of the
    commands are interleaved, so that a change of load reaches every command alike."""
    times: dict[str, list[float]] = {" ".join(c): [] for c in commands}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        wall_time(_argv(("run", "quick"), folder, -1))
        for i in range(repeat):
            for command in commands:
                times[" ".join(command)].append(wall_time(_argv(command, folder, i)))
    return pd.DataFrame(
        {
            "command": [f"voabench {c}" for c in times],
            "wall_s_median": [statistics.median(t) for t in times.values()],
        }
    )


def table(case: BenchCase, settings: BenchSettings) -> pd.DataFrame:
    """The ``startup`` table (its own fresh processes: neither the case nor the settings)."""
    return startup_table()

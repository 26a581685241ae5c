"""The VOA/DAQP tick of two source trees of voabench, timed in alternating fresh processes.

Usage::

    python benchmarks/bench_paired_tick.py OLD_TREE NEW_TREE [--rounds 8] [--runs 5]
        [--scheme voa] [--solver daqp]

Each tree is a checkout of the repository (``git worktree add /tmp/old REV`` makes one). A
round starts one process per tree (the order alternates between rounds, so a drift of the
machine's load falls on both), each with ``PYTHONPATH`` set to its tree: a warm-up run of the
paper's circle (the default bench case), then ``--runs`` timed runs, and prints the median
tick. The figures are the medians over the rounds and their ratio, new over old: how a change
moves the built-in fast path, paired in one sitting. The first round of a tree compiles its
kernels into its own cache (minutes once). A benchmark, not a test: numbers depend on the
machine.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

#: what each timed process runs: the median tick of ``runs`` runs of the default bench case
CHILD = """
import sys
import numpy as np
import voabench
from voabench.workflows.bench.case import default_case, run_case
scheme, solver, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
case = default_case()
run_case(case, scheme, solver, "default")
meds = [float(np.median(run_case(case, scheme, solver, "default").ticks.tick_us))
        for _ in range(runs)]
print(voabench.__file__, np.median(meds))
"""


def tick_median(tree: Path, scheme: str, solver: str, runs: int) -> float:
    """One fresh process of ``tree``: its median tick [us]."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, "-c", CHILD, scheme, solver, str(runs)],
        env=env,
        cwd=tree,  # `-c` puts the working folder first on sys.path
        capture_output=True,
        text=True,
        check=True,
    )
    where, median = done.stdout.split()
    if not Path(where).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"{tree}: the process imported voabench from {where}")
    return float(median)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--scheme", default="voa")
    parser.add_argument("--solver", default="daqp")
    args = parser.parse_args()
    trees = {"old": args.old, "new": args.new}
    ticks: dict[str, list[float]] = {k: [] for k in trees}
    for i in range(args.rounds):
        for name in list(trees) if i % 2 == 0 else list(trees)[::-1]:
            t = tick_median(trees[name], args.scheme, args.solver, args.runs)
            ticks[name].append(t)
            print(f"round {i + 1}: {name} {t:.3f} us", flush=True)
    old, new = np.median(ticks["old"]), np.median(ticks["new"])
    print(
        f"{args.scheme}/{args.solver} median tick: old {old:.3f} us, new {new:.3f} us, "
        f"ratio {new / old:.4f} ({args.rounds} rounds, load {os.getloadavg()[0]:.2f})"
    )


if __name__ == "__main__":
    main()

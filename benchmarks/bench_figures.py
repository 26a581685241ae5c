"""Wall time of the report step (report.md, figures, report.html) on existing output folders.

Usage: ``python benchmarks/bench_figures.py DIR [DIR ...] [--repeat N]``; each DIR is copied to a
temporary folder (the original is not touched) and ``write_outputs`` is timed there, N times
(median and all values printed), after one untimed warm-up call that pays the imports.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    from voabench.workflows.pipeline import write_outputs

    for src in args.dirs:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / src.name
            shutil.copytree(src, out, ignore=shutil.ignore_patterns("runs"))
            write_outputs(out)
            walls = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                write_outputs(out)
                walls.append(time.perf_counter() - start)
            shown = " ".join(f"{w:.2f}" for w in walls)
            print(f"{src}: report step median {statistics.median(walls):.2f} s ({shown})")


if __name__ == "__main__":
    main()

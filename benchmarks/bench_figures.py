"""Wall time of the report step (report.md, figures, report.html) on existing output folders.

Usage: ``python benchmarks/bench_figures.py DIR [DIR ...] [--repeat N]``; each DIR is copied to a
temporary folder (the original is not touched) and ``write_outputs`` is timed there, N times
(median and all values printed), after a first call that pays the drawing modules' imports
(printed too). ``--serial`` draws in the calling process only (where the code has that knob).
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
    parser.add_argument("--serial", action="store_true", help="draw in the calling process only")
    args = parser.parse_args()
    start = time.perf_counter()
    from voabench.workflows.pipeline import write_outputs

    print(f"import voabench.workflows.pipeline: {time.perf_counter() - start:.2f} s")
    if args.serial:
        import voabench.reporting.drawing as drawing

        drawing.MAX_FIGURE_WORKERS = 1

    for src in args.dirs:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / src.name
            shutil.copytree(src, out, ignore=shutil.ignore_patterns("runs"))
            start = time.perf_counter()
            write_outputs(out)
            first = time.perf_counter() - start
            walls = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                write_outputs(out)
                walls.append(time.perf_counter() - start)
            shown = " ".join(f"{w:.2f}" for w in walls)
            median = statistics.median(walls)
            print(f"{src}: report step first {first:.2f} s, then median {median:.2f} s ({shown})")


if __name__ == "__main__":
    main()

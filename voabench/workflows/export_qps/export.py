"""A run's QP sequence as a qpbenchmark test set.

:func:`export_qps` drives the robot of each (scenario, scheme) of a config with one solver,
records the QP of every tick and writes two files into the output directory:

- ``<name>.parquet``: the problems in qpbenchmark's Parquet ``ProblemList`` layout (see
  :mod:`voabench.workflows.export_qps.qpset`), named ``<scenario>-<scheme>-<tick>``, with the
  extra columns
  ``scenario``, ``scheme``, ``tick``, ``t`` and the labels ``driver`` (the driving solver),
  ``found`` (whether it solved the tick's QP: false on an infeasible QP), ``status`` (what
  voabench did on the tick: solved, relaxed, hold), ``solver_status`` (the driver's own word
  where it found none) and ``x`` (the driver's solution, null where it found none).
  qpbenchmark's format has no place for an expected status or solution; its reader ignores
  extra columns, and its results join on the problem name;
- ``<name>.py``: a ``qpbenchmark.ParquetTestSet`` subclass reading it, so that
  ``python <name>.py run`` benchmarks every qpsolvers backend on the sequence (qpbenchmark
  >= 2.7.1: 2.3.0 fails on import, 2.4.0 writes no results, 2.7.0 exits 1).

What happens to the output directory: it is locked for the export (as ``voabench run``
locks its DIR); absent or empty, the files are written there; holding an earlier export
(its :data:`EXPORT_MARKER` lists the files it wrote), those files may be replaced; otherwise
it is refused (:class:`~voabench.errors.OutputRefused`, exit 2) unless ``force``. Even
with ``force``, an existing ``<name>.parquet`` or ``<name>.py`` that no export wrote is never
overwritten (refused, exit 2): a file of that name is someone's own work.

qpbenchmark finds the class by the file's name (``qps_quick.py`` -> ``QpsQuick``), so ``name``
is a lowercase identifier. Importing the generated file defines the class and nothing else; run
as a script, it writes to ``results/<name>.csv`` beside itself (creating ``results/``).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

from qpsolvers import Problem

from voabench.config import Experiment, SolverSpec
from voabench.errors import OutputRefused
from voabench.harness.outdir import contents, output_lock
from voabench.harness.scene import build_scene
from voabench.sim import run_closed_loop
from voabench.solvers import make_adapter
from voabench.workflows.export_qps.qpset import write_problem_list

#: the files ``export-qps`` wrote into a directory: the only ones a later export may replace
EXPORT_MARKER = ".voabench-export.json"


@dataclass(frozen=True)
class Export:
    """What :func:`export_qps` wrote."""

    parquet: Path
    test_set: Path
    class_name: str
    n_problems: int
    drivers: tuple[str, ...]


def test_set_name(config_name: str) -> str:
    """``qps_<config>`` as a lowercase identifier."""
    base = re.sub(r"[^a-z0-9_]+", "_", config_name.lower()).strip("_") or "config"
    return f"qps_{base}"


def class_name_of(name: str) -> str:
    """The class name qpbenchmark derives from a test-set file name."""
    return name.title().replace("_", "")


_TEMPLATE = '''"""voabench QP sequence {config!r} as a qpbenchmark test set.

{n} problems, one per control tick, written by `voabench export-qps` from config {config!r}
(hash {hash}); driving solvers: {drivers}. Problems are named <scenario>-<scheme>-<tick>.
On {n_unfound} of them the driving solver found no solution (the tick's QP is infeasible, or
the solver failed): the Parquet file's extra columns say which (`found`; `status`, what
voabench did on that tick; `solver_status`, the driver's word), with the driver's solution of
every other problem (`x`).
qpbenchmark reads only the problem columns; join its results on `problem` = `name`.

Run (qpbenchmark >= 2.7.1; results and report go to results/ beside this file):

    python {name}.py run --solver daqp --author YOUR_GITHUB_NAME

Leave out --settings: qpbenchmark's report needs results for all four of its settings groups
(default, low_accuracy, mid_accuracy, high_accuracy) and stops with a KeyError otherwise.
The qpbenchmark command works too, given where to write (here: the current directory):
qpbenchmark {name}.py --results-path {name}.csv run --solver daqp --author NAME
"""

import os

from qpbenchmark import ParquetTestSet

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS_PATH = os.path.join(HERE, "results", "{name}.csv")


class {cls}(ParquetTestSet):
    """Velocity-level obstacle-avoidance QPs of a wheelchair-mounted manipulator."""

    def __init__(self):
        super().__init__(os.path.join(HERE, "{name}.parquet"))

    @property
    def description(self) -> str:
        return {description!r}

    @property
    def title(self) -> str:
        return {title!r}

    @property
    def sparse_only(self) -> bool:
        return False


if __name__ == "__main__":
    import sys

    from qpbenchmark.benchmark import main

    if {{"run", "report"}} & set(sys.argv[1:]):  # the commands that write results/
        os.makedirs(os.path.dirname(RESULTS_PATH), exist_ok=True)
    main(test_set_path=os.path.abspath(__file__), results_path=RESULTS_PATH)
'''


def _driver(
    scenario_solvers: tuple[SolverSpec, ...], reference: SolverSpec, mode: str, solver: str | None
) -> SolverSpec:
    if solver is not None:
        for spec in scenario_solvers:
            if spec.name == solver:
                return spec
        return SolverSpec(name=solver, solver=solver)
    return reference if mode == "replay" else scenario_solvers[0]


def _exported(out: Path) -> list[str] | None:
    """The files earlier exports wrote into ``out`` (from its marker), or None."""
    path = out / EXPORT_MARKER
    if path.is_symlink() or not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("outputs") if isinstance(data, dict) else None
    if not isinstance(files, list):
        return None
    return [f for f in files if isinstance(f, str) and f and "/" not in f and f[0] != "."]


def _check_out(out: Path, targets: tuple[str, ...], force: bool) -> list[str]:
    """Refuse a foreign non-empty ``out`` (unless ``force``) and any target file no export
    wrote; return the files earlier exports wrote there."""
    own = _exported(out)
    if own is None and [p for p in contents(out) if p.name != EXPORT_MARKER] and not force:
        raise OutputRefused(
            out,
            "not empty and not an export-qps output (--force writes into it, overwriting "
            "nothing of what is there)",
        )
    for name in targets:
        if os.path.lexists(out / name) and name not in (own or []):
            raise OutputRefused(
                out,
                f"{out / name} exists and export-qps did not write it; refusing to overwrite "
                "it (move it away, or choose another --name)",
            )
    return own or []


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def export_qps(
    experiment: Experiment,
    out: Path,
    solver: str | None = None,
    name: str | None = None,
    every: int = 1,
    force: bool = False,
) -> Export:
    """Record and write the QP sequence of every (scenario, scheme) of ``experiment``.

    ``solver`` picks the driving solver by label (default: the reference in replay mode, else
    the first listed solver); ``every`` keeps one tick in ``every``; ``force`` writes into a
    non-empty directory that is not an export's (see the module docstring).
    """
    name = name or test_set_name(experiment.name)
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise ValueError(f"test-set name must be a lowercase identifier, got {name!r}")
    targets = (f"{name}.parquet", f"{name}.py")
    with output_lock(out):
        own = _check_out(out, targets, force)
        result = _export(experiment, out, solver, name, every)
        _atomic_text(
            out / EXPORT_MARKER,
            json.dumps({"voabench": "export-qps", "outputs": sorted({*own, *targets})}) + "\n",
        )
    return result


def _export(experiment: Experiment, out: Path, solver: str | None, name: str, every: int) -> Export:
    problems: list[tuple[str, Problem]] = []
    labels = ("driver", "found", "status", "solver_status", "x")
    extra: dict[str, list[object]] = {k: [] for k in ("scenario", "scheme", "tick", "t", *labels)}
    drivers: list[str] = []
    for s in experiment.scenarios:
        spec = _driver(tuple(s.solvers), s.reference, s.mode, solver)
        drivers.append(spec.name)
        seed = s.seeds[0]
        for scheme in s.scheme_names:
            scene = build_scene(s, scheme, seed)
            adapter = make_adapter(spec.solver, s.solver_accuracy(spec), **spec.options)
            result = run_closed_loop(
                scene.builder, scene.path, adapter, scene.initial, scene.control, record_qps=True
            )
            qps = result.qps or []
            if len(qps) != len(result.ticks):
                raise RuntimeError(
                    f"{s.name}/{scheme}: {len(qps)} QPs recorded for {len(result.ticks)} ticks"
                )
            x_cols = [f"theta_dot_{i}" for i in range(1, scene.builder.n + 1)]
            found = result.ticks["found"].to_numpy(dtype=bool)
            status = result.ticks["status"].astype(str).to_numpy()
            solver_status = result.ticks["solver_status"].astype(str).to_numpy()
            xs = result.ticks[x_cols].to_numpy(dtype=float)
            for k, qp in enumerate(qps):
                if k % every:
                    continue
                problems.append((f"{s.name}-{scheme}-{k:06d}", qp))
                extra["scenario"].append(s.name)
                extra["scheme"].append(scheme)
                extra["tick"].append(k)
                extra["t"].append(k * s.control.dt)
                extra["driver"].append(spec.name)
                extra["found"].append(bool(found[k]))
                extra["status"].append(str(status[k]))
                extra["solver_status"].append(str(solver_status[k]))
                extra["x"].append(xs[k].copy() if found[k] else None)
    parquet = out / f"{name}.parquet"
    tmp = parquet.with_name(f".{parquet.name}.tmp-{os.getpid()}")
    write_problem_list(tmp, problems, extra)
    os.replace(tmp, parquet)
    cls = class_name_of(name)
    unique_drivers = tuple(dict.fromkeys(drivers))
    text = _TEMPLATE.format(
        config=experiment.name,
        n=len(problems),
        n_unfound=sum(not f for f in extra["found"]),
        hash=experiment.hash[:16],
        drivers=", ".join(unique_drivers),
        name=name,
        cls=cls,
        description=(
            f"{len(problems)} QPs (8 variables, 3 equalities, obstacle rows, bounds) recorded "
            f"tick by tick from voabench config {experiment.name!r}"
        ),
        title=f"voabench {experiment.name} QP sequence",
    )
    test_set = out / f"{name}.py"
    _atomic_text(test_set, text)
    return Export(parquet, test_set, cls, len(problems), unique_drivers)

"""A run's QP sequence as a qpbenchmark test set.

:func:`export_qps` drives the robot of each (scenario, scheme) of a config with one solver,
records the QP of every tick and writes two files into the output directory:

- ``<name>.parquet``: the problems in qpbenchmark's Parquet ``ProblemList`` layout (see
  :mod:`voabench.qpset`), named ``<scenario>-<scheme>-<tick>``, with the extra columns
  ``scenario``, ``scheme``, ``tick`` and ``t``;
- ``<name>.py``: a ``qpbenchmark.ParquetTestSet`` subclass reading it, so that
  ``qpbenchmark <name>.py run`` benchmarks every qpsolvers backend on the sequence.

qpbenchmark finds the class by the file's name (``qps_quick.py`` -> ``QpsQuick``), so ``name``
is a lowercase identifier. The generated file also gives qpbenchmark's command line the two
defaults it lacks — a results file (``results/<name>.csv`` beside the test set) and a report
author — so that the bare ``qpbenchmark <name>.py run`` completes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from qpsolvers import Problem

from voabench.config import Experiment, SolverSpec
from voabench.harness.scene import build_scene
from voabench.qpset import write_problem_list
from voabench.sim import run_closed_loop
from voabench.solvers import make_adapter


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

Run:  qpbenchmark {name}.py run [--solver daqp] [--settings default]
Results go to results/{name}.csv beside this file unless --results-path says otherwise.
"""

import getpass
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


def _use_defaults():
    """Fill in qpbenchmark's missing defaults: a results file and a report author."""
    try:
        from qpbenchmark import benchmark
    except ImportError:
        return
    results_cls = benchmark.Results
    report_fn = benchmark.report
    if getattr(results_cls, "_voabench_default", False):
        return

    class ResultsBesideTestSet(results_cls):
        _voabench_default = True

        def __init__(self, file_path, test_set):
            if file_path is None:
                os.makedirs(os.path.dirname(RESULTS_PATH), exist_ok=True)
                file_path = RESULTS_PATH
            super().__init__(file_path, test_set)

    def report_with_author(args, results, test_set_path):
        if not getattr(args, "author", None):
            try:
                args.author = getpass.getuser()
            except Exception:
                args.author = "voabench"
        report_fn(args, results, test_set_path)

    benchmark.Results = ResultsBesideTestSet
    benchmark.report = report_with_author


_use_defaults()

if __name__ == "__main__":
    from qpbenchmark.benchmark import main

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


def export_qps(
    experiment: Experiment,
    out: Path,
    solver: str | None = None,
    name: str | None = None,
    every: int = 1,
) -> Export:
    """Record and write the QP sequence of every (scenario, scheme) of ``experiment``.

    ``solver`` picks the driving solver by label (default: the reference in replay mode, else
    the first listed solver); ``every`` keeps one tick in ``every``.
    """
    name = name or test_set_name(experiment.name)
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise ValueError(f"test-set name must be a lowercase identifier, got {name!r}")
    problems: list[tuple[str, Problem]] = []
    extra: dict[str, list[object]] = {"scenario": [], "scheme": [], "tick": [], "t": []}
    drivers: list[str] = []
    for s in experiment.scenarios:
        spec = _driver(tuple(s.solvers), s.reference, s.mode, solver)
        drivers.append(spec.name)
        seed = s.seeds[0]
        for scheme in s.schemes:
            scene = build_scene(s, scheme, seed)
            adapter = make_adapter(spec.solver, s.solver_accuracy(spec), **spec.options)
            result = run_closed_loop(
                scene.builder, scene.path, adapter, scene.initial, scene.control, record_qps=True
            )
            for k, qp in enumerate(result.qps or []):
                if k % every:
                    continue
                problems.append((f"{s.name}-{scheme}-{k:06d}", qp))
                extra["scenario"].append(s.name)
                extra["scheme"].append(scheme)
                extra["tick"].append(k)
                extra["t"].append(k * s.control.dt)
    out.mkdir(parents=True, exist_ok=True)
    parquet = out / f"{name}.parquet"
    write_problem_list(parquet, problems, extra)
    cls = class_name_of(name)
    unique_drivers = tuple(dict.fromkeys(drivers))
    text = _TEMPLATE.format(
        config=experiment.name,
        n=len(problems),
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
    test_set.write_text(text, encoding="utf-8")
    return Export(parquet, test_set, cls, len(problems), unique_drivers)

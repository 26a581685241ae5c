"""Running an experiment, then writing what is read from its tables.

The harness runs and stores (``summary.csv``, ``ticks.parquet``, ``runs/``); the manifest,
report, figures and view (``report.html``) modules read stored data and what they are handed.
This module is the one place that puts them in order, for ``voabench run`` and ``voabench
report``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from voabench.config import Experiment
from voabench.figures import SceneModels, write_figures
from voabench.harness import plan, run_experiment
from voabench.harness.scene import build_path, build_robot
from voabench.manifest import ManifestRun, write_manifest
from voabench.report import write_report
from voabench.view import write_report_html

#: how figures rebuild a scenario's robot and path: exactly as the runs built them
SCENE_MODELS = SceneModels(robot=build_robot, path=build_path)


def manifest_runs(experiment: Experiment) -> list[ManifestRun]:
    """The manifest's run list: every planned run, in plan order."""
    return [
        ManifestRun(
            run_id=r.run_id,
            scenario=r.coords.scenario,
            scheme=r.coords.scheme,
            solver=r.coords.solver,
            seed=r.coords.seed,
            repeat=r.coords.repeat,
            key=r.key,
            fingerprint=r.fingerprint,
        )
        for job in plan(experiment)
        for r in job.runs
    ]


def write_outputs(out: Path) -> tuple[Path, list[Path]]:
    """(Re)write ``report.md``, ``figures/`` and ``report.html`` of ``out`` from its stored
    tables and manifest; return the report's path and the figures'."""
    report, figures = write_report(out), write_figures(out, SCENE_MODELS)
    write_report_html(out, SCENE_MODELS)
    return report, figures


def run_and_report(
    experiment: Experiment,
    out: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: bool = True,
    command: Sequence[str] = (),
) -> pd.DataFrame:
    """Run ``experiment`` into ``out`` (see :func:`~voabench.harness.run_experiment`), then write
    ``manifest.json``, ``report.md``, ``figures/`` and ``report.html``; return the summary
    table."""
    summary = run_experiment(experiment, out, jobs=jobs, resume=resume, progress=progress)
    write_manifest(out, experiment, command, manifest_runs(experiment))
    write_outputs(out)
    return summary

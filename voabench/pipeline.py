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
from voabench.harness.runner import finish, restrict, work_dir
from voabench.harness.scene import build_path, build_robot
from voabench.harness.store import (
    MANIFEST_FILE,
    REPORT_HTML_FILE,
    manifest_outputs,
    read_summary_table,
)
from voabench.manifest import ManifestRun, read_manifest, write_manifest
from voabench.report import write_report
from voabench.study_report import (
    PAIRED_FILE,
    STATS_FILE,
    WORST_FILE,
    is_study,
    write_study_outputs,
)
from voabench.view import write_report_html

#: how figures rebuild a scenario's robot and path: exactly as the runs built them
SCENE_MODELS = SceneModels(robot=build_robot, path=build_path)


def manifest_runs(experiment: Experiment) -> list[ManifestRun]:
    """The manifest's run list: every planned run, in plan order (none for a study: its runs
    are the rows of summary.parquet, each with its sample index)."""
    if experiment.sample is not None:
        return []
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
    tables and manifest (a study: ``report.md``, its aggregate figures, ``stats.csv``,
    ``paired.csv`` and ``worst_cases.csv``); return the report's path and the figures'."""
    if is_study(read_manifest(out)):
        names = write_study_outputs(out)
        return out / "report.md", [out / n for n in names if n.startswith("figures/")]
    report, figures = write_report(out), write_figures(out, SCENE_MODELS)
    write_report_html(out, SCENE_MODELS)
    return report, figures


def _written(out: Path, report: Path, figures: list[Path]) -> list[str]:
    names = [MANIFEST_FILE, report.name, *(f"figures/{p.name}" for p in figures)]
    extra = (STATS_FILE, PAIRED_FILE, WORST_FILE, REPORT_HTML_FILE)
    names += [n for n in extra if (out / n).is_file()]
    return names


def run_and_report(
    experiment: Experiment,
    out: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: bool = True,
    command: Sequence[str] = (),
    executor: str = "local",
    scheduler: str | None = None,
    chunk: int | None = None,
    force: bool = False,
    only: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Run ``experiment`` into ``out`` (see :mod:`voabench.harness.runner` for what happens to
    ``out``), then write ``manifest.json``, ``report.md`` and ``figures/`` (and a study's
    tables); return the summary table."""
    if only:
        experiment = restrict(experiment, only)
    work = work_dir(out, resume, force)
    previous = manifest_outputs(out) if work == out else None
    written = run_experiment(
        experiment,
        work,
        jobs=jobs,
        resume=resume,
        progress=progress,
        executor=executor,
        scheduler=scheduler,
        chunk=chunk,
        only=only,
    )
    write_manifest(work, experiment, command, manifest_runs(experiment))
    report, figures = write_outputs(work)
    finish(out, work, [*written, *_written(work, report, figures)], previous)
    return read_summary_table(out)

"""Running an experiment, then writing what is read from its tables.

The harness runs and stores (``summary.csv``, ``ticks.parquet``, ``runs/``); the manifest,
report, figures and view (``report.html``) modules read stored data and what they are handed.
This module is the one place that puts them in order, for ``voabench run`` and ``voabench
report``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import pandas as pd

from voabench.config import Experiment
from voabench.harness import plan, run_experiment
from voabench.harness.compile import compile_kernels
from voabench.harness.executors import WORKER_TIMEOUT_S, forks, keep_pools
from voabench.harness.outdir import finish, output_lock, recover, work_dir
from voabench.harness.runner import restrict
from voabench.harness.scene import build_path, build_robot
from voabench.harness.store import (
    MANIFEST_FILE,
    REPORT_HTML_FILE,
    manifest_outputs,
    read_summary_table,
)
from voabench.reporting.figures import SceneModels, figure_jobs, start_drawing
from voabench.reporting.html import prepare_report_html, write_report_html
from voabench.reporting.manifest import ManifestRun, read_manifest, write_manifest
from voabench.reporting.markdown import write_report
from voabench.reporting.study import (
    PAIRED_FILE,
    PAIRED_METRICS_FILE,
    STATS_FILE,
    WORST_DIR,
    WORST_FILE,
    StudyTables,
    is_study,
    write_study_outputs,
)
from voabench.results.stats import WORST_COLUMNS, worst_cases
from voabench.workflows.report_host import host_settings, report_host

#: how figures rebuild a scenario's robot and path: exactly as the runs built them
SCENE_MODELS = SceneModels(robot=build_robot, path=build_path)

#: runs of a study rerun with every tick stored, per (scheme, solver), to be watched: the worst
#: one (smallest min distance), so the reruns' cost does not grow with the study
WORST_RERUNS = 1


def rerun_worst(
    experiment: Experiment,
    work: Path,
    command: Sequence[str],
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    worker_timeout: float = WORKER_TIMEOUT_S,
) -> list[str]:
    """Rerun a study's :data:`WORST_RERUNS` worst runs per (scheme, solver) alone, every tick
    stored, into ``work/worst`` (a voabench output: tables, ticks, report.md and a report.html
    with their replay); return its files, relative to ``work``. The reruns are chunks on the
    study's executor (a local pool kept from the study,
    :func:`~voabench.harness.executors.keep_pools`). Their per-run figures are not drawn: a
    figure set per worst run cost several times the study's own report (seconds per scheme and
    solver); ``voabench report DIR/worst`` draws them."""
    summary = pd.read_parquet(work / "summary.parquet", columns=list(WORST_COLUMNS))
    ids = list(worst_cases(summary, WORST_RERUNS)["run_id"])
    if not ids:
        return []
    stored = replace(
        experiment,
        scenarios=tuple(s.model_copy(update={"ticks_every": 1}) for s in experiment.scenarios),
    )
    out = work / WORST_DIR
    run_and_report(
        stored, out, jobs=jobs, progress=False,
        command=[*command, f"(worst cases: --only {' '.join(ids)})"], executor=executor,
        scheduler=scheduler, force=True, only=ids, worker_timeout=worker_timeout,
        figures=False, page=True,
    )  # fmt: skip
    return [f"{WORST_DIR}/{name}" for name in manifest_outputs(out) or []]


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


def write_outputs(
    out: Path, figures: bool = True, page: bool | None = None, study: StudyTables | None = None
) -> tuple[Path, list[Path]]:
    """(Re)write ``report.md``, ``figures/`` and ``report.html`` of ``out`` from its stored
    tables and manifest (a study: ``report.md``, its aggregate figures, ``stats.csv``,
    ``paired.csv``, ``paired_metrics.csv`` and ``worst_cases.csv``); return the report's path
    and the figures'. Without ``figures``: the tables and ``report.md``, and ``report.html``
    (tables and replay) only with ``page`` (by default, ``page`` is ``figures``). ``study``:
    a study's statistics already computed (:func:`~voabench.reporting.study.study_tables`)."""
    if is_study(read_manifest(out)):
        names = write_study_outputs(out, figures=figures, tables=study)
        return out / "report.md", [out / n for n in names if n.endswith(".png")]
    if not figures:
        report = write_report(out, figures=False)
        if page:
            write_report_html(out, SCENE_MODELS, figures=False)
        return report, []
    drawing = start_drawing(figure_jobs(out, SCENE_MODELS))  # drawn while the reports are written
    report = write_report(out)
    write_page = prepare_report_html(out, SCENE_MODELS)  # its tables and replay
    drawn = drawing.wait()
    write_page()  # embeds the figures' SVG
    return report, drawn


def rewrite_outputs(out: Path) -> tuple[Path, list[Path]]:
    """``voabench report``: rewrite the outputs of ``out`` (:func:`write_outputs`) and add the
    files written to its manifest's list (a figure drawn now, for a run made without figures,
    and what ``worst/`` lists, for a study), so that a later run into ``out`` removes them
    with the rest."""
    from voabench.harness.outdir import record_outputs

    report, drawn = write_outputs(out)
    worst = out / WORST_DIR
    nested = manifest_outputs(worst) if is_study(read_manifest(out)) and worst.is_dir() else None
    listed = [
        *(manifest_outputs(out) or []),
        *_written(out, report, drawn),
        *(f"{WORST_DIR}/{name}" for name in nested or []),
    ]
    record_outputs(out, listed)
    return report, drawn


def _written(out: Path, report: Path, figures: list[Path]) -> list[str]:
    """The files the report step wrote: each figure's PNG and the SVG beside it."""
    svgs = [p.with_suffix(".svg") for p in figures]
    names = [MANIFEST_FILE, report.name]
    names += [f"figures/{p.name}" for p in [*figures, *svgs] if p.is_file()]
    extra = (STATS_FILE, PAIRED_FILE, PAIRED_METRICS_FILE, WORST_FILE, REPORT_HTML_FILE)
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
    worker_timeout: float = WORKER_TIMEOUT_S,
    figures: bool = True,
    compile_note: bool = False,
    page: bool | None = None,
) -> pd.DataFrame:
    """Run ``experiment`` into ``out``, locked for the whole run (see
    :mod:`voabench.harness.outdir` for what happens to ``out``), then write ``manifest.json``,
    ``report.md`` and ``figures/`` (and a study's tables); return the summary table. Without
    ``figures`` no figure is drawn: no ``figures/``, no ``report.html`` (but with ``page``,
    see :func:`write_outputs`), and a study's worst runs are not rerun. With an empty numba
    cache the kernels are compiled first, in this process
    (:func:`~voabench.harness.compile.compile_kernels`; said on stderr with ``compile_note``)."""
    if only:
        experiment = restrict(experiment, only)
    with output_lock(out):
        recover(out)
        work = work_dir(out, resume, force)
        previous = manifest_outputs(out) if work == out else None
        # the report step made ready beside the warm-up and the runs (a study's statistics too)
        settings = host_settings(experiment.sample is not None, figures, jobs, executor)
        with (
            report_host(write_outputs, *settings) as host,
            keep_pools(),  # a study's worst runs are rerun on its workers
        ):
            here = executor == "local" and (jobs <= 1 or forks())  # the runs use this warm-up
            compile_kernels(experiment, show=compile_note, bar=progress, warm_here=here)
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
                worker_timeout=worker_timeout,
            )
            write_manifest(work, experiment, command, manifest_runs(experiment))
            study = is_study(read_manifest(work))
            if host is not None and study:
                host.start_study(work, figures)  # its statistics beside the worst runs
            if figures and study:
                worst = rerun_worst(
                    experiment, work, command, jobs, executor, scheduler, worker_timeout
                )
                written = [*written, *worst]
            write = write_outputs if host is None else host.write_outputs
            report, drawn = write(work, figures=figures, page=page)
        finish(out, work, [*written, *_written(work, report, drawn)], previous)
        return read_summary_table(out)

"""An experiment -> the runs of its matrix, grouped into jobs that can run independently.

Closed-loop mode: one job per run (scenario x scheme x solver x seed x repeat). Replay mode: one
job per (scenario, scheme, seed, repeat), in which the reference drives once and every solver
replays its QPs; each solver still gets its own run row.

:func:`iter_jobs` generates the jobs one scenario at a time (a sampled scenario is drawn and
validated when its turn comes), so a plan of a million runs costs memory for one scenario, and
the first job is ready at once.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from voabench.config import ConfigError, Experiment, Scenario, SolverSpec, canonical_hash
from voabench.config.expand import SampledScenarios
from voabench.results.summary import RunCoordinates


@dataclass(frozen=True)
class RunSpec:
    """One run: its coordinates, its scenario and its solver."""

    index: int
    coords: RunCoordinates
    scenario: Scenario
    solver: SolverSpec
    #: extra summary columns of the run (a sampled scene's index and drawn values)
    columns: tuple[tuple[str, Any], ...] = ()
    #: why the run cannot start (a drawn scene the schema rejects): recorded as a failed run
    setup_error: str = ""
    #: SHA-256 of each plugin file of the experiment, by path: their code decides the run too
    plugin_inputs: tuple[tuple[str, str], ...] = ()

    @property
    def run_id(self) -> str:
        return self.coords.run_id

    @property
    def fingerprint(self) -> str:
        """Hash of everything that determines the run: resume skips a stored run only if equal.

        The files the scenario reads and the plugin files count by their content (a run
        without any hashes as it always did), and so do its scheme's parameters."""
        try:
            inputs = self.scenario.input_files()
        except ValueError as exc:  # the file went since validation: the run fails on it
            inputs = {"error": str(exc)}
        if self.plugin_inputs:
            inputs = {**inputs, **dict(self.plugin_inputs)}
        scheme = self.scenario.scheme_spec(self.coords.scheme)
        return canonical_hash(
            {
                "scenario": self.scenario.model_dump(mode="json"),
                "scheme": self.coords.scheme,
                "solver": self.solver.model_dump(mode="json"),
                "seed": self.coords.seed,
                "repeat": self.coords.repeat,
                # a scheme's own label or parameters (a bare name hashes as it always did)
                **({} if scheme.plain else {"scheme_spec": scheme.model_dump(mode="json")}),
                **({"setup_error": self.setup_error} if self.setup_error else {}),
                **({"inputs": inputs} if inputs else {}),
            }
        )

    @property
    def key(self) -> str:
        """A file name for the run: readable, and unique through a short hash of the run id."""
        safe = re.sub(r"[^A-Za-z0-9_.=-]+", "_", self.run_id).strip("_")[:80]
        return f"{self.index:05d}_{safe}_{hashlib.sha1(self.run_id.encode()).hexdigest()[:8]}"


@dataclass(frozen=True)
class Job:
    """Runs executed together (one, or a replay group sharing the reference trajectory)."""

    runs: tuple[RunSpec, ...]

    @property
    def scenario(self) -> Scenario:
        return self.runs[0].scenario

    @property
    def scheme(self) -> str:
        return self.runs[0].coords.scheme

    @property
    def seed(self) -> int:
        return self.runs[0].coords.seed


def run_id(scenario: Scenario, scheme: str, solver: str, seed: int, repeat: int) -> str:
    parts = [scenario.name, scheme, solver]
    if len(scenario.seeds) > 1:
        parts.append(f"seed{seed}")
    if scenario.repeat > 1:
        parts.append(f"rep{repeat}")
    return "/".join(parts)


def _scenarios(experiment: Experiment) -> Iterator[tuple[Scenario, dict[str, Any], str]]:
    """``(scenario, extra columns, setup error)`` in plan order."""
    scenarios = experiment.scenarios
    if not isinstance(scenarios, SampledScenarios):
        for s in scenarios:
            yield s, {}, ""
        return
    n = scenarios.sample.n
    for k in range(len(scenarios)):
        columns = scenarios.columns(k)
        try:
            yield scenarios.build(k), columns, ""
        except ConfigError as exc:
            template = scenarios.templates[k // n]
            yield template.model_copy(update={"name": scenarios.name(k)}), columns, f"config: {exc}"


def iter_jobs(experiment: Experiment) -> Iterator[Job]:
    """The jobs of the experiment in a fixed order (the order of the summary rows), generated."""
    index = 0
    plugin_inputs = tuple(experiment.plugin_inputs().items())
    for s, columns, error in _scenarios(experiment):
        extra = tuple(columns.items())
        for seed in s.seeds:
            for repeat in range(s.repeat):
                for scheme in s.scheme_names:
                    group: list[RunSpec] = []
                    for spec in s.solvers:
                        coords = RunCoordinates(
                            run_id=run_id(s, scheme, spec.name, seed, repeat),
                            scenario=s.name,
                            scheme=scheme,
                            solver=spec.name,
                            adapter=spec.solver,
                            accuracy=s.solver_accuracy(spec),
                            mode=s.mode,
                            reference=s.reference.name if s.mode == "replay" else "",
                            seed=seed,
                            repeat=repeat,
                            expected_ticks=s.n_ticks,
                            d1=s.avoidance.d1,
                            d2=s.avoidance.d2,
                            success_tolerance=s.success_tolerance,
                            agreement_tolerance=s.agreement_tolerance,
                            infeasible_tolerance=s.infeasible_tolerance,
                            orientation_tolerance=(
                                s.task.orientation_tolerance
                                if s.task.orientation != "none"
                                else math.nan
                            ),
                        )
                        group.append(RunSpec(index, coords, s, spec, extra, error, plugin_inputs))
                        index += 1
                    if s.mode == "replay":
                        yield Job(tuple(group))
                    else:
                        yield from (Job((r,)) for r in group)


def plan(experiment: Experiment) -> list[Job]:
    """All jobs of the experiment in a fixed order (the order of the summary rows)."""
    return list(iter_jobs(experiment))

"""An experiment -> the runs of its matrix, grouped into jobs that can run independently.

Closed-loop mode: one job per run (scenario x scheme x solver x seed x repeat). Replay mode: one
job per (scenario, scheme, seed, repeat), in which the reference drives once and every solver
replays its QPs; each solver still gets its own run row.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass

from voabench.config import Experiment, Scenario, SolverSpec, canonical_hash
from voabench.results import RunCoordinates


@dataclass(frozen=True)
class RunSpec:
    """One run: its coordinates, its scenario and its solver."""

    index: int
    coords: RunCoordinates
    scenario: Scenario
    solver: SolverSpec

    @property
    def run_id(self) -> str:
        return self.coords.run_id

    @property
    def fingerprint(self) -> str:
        """Hash of everything that determines the run: resume skips a stored run only if equal."""
        return canonical_hash(
            {
                "scenario": self.scenario.model_dump(mode="json"),
                "scheme": self.coords.scheme,
                "solver": self.solver.model_dump(mode="json"),
                "seed": self.coords.seed,
                "repeat": self.coords.repeat,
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


def plan(experiment: Experiment) -> list[Job]:
    """All jobs of the experiment in a fixed order (the order of the summary rows)."""
    jobs: list[Job] = []
    index = 0
    for s in experiment.scenarios:
        for seed in s.seeds:
            for repeat in range(s.repeat):
                for scheme in s.schemes:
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
                        )
                        group.append(RunSpec(index, coords, s, spec))
                        index += 1
                    if s.mode == "replay":
                        jobs.append(Job(tuple(group)))
                    else:
                        jobs.extend(Job((r,)) for r in group)
    return jobs

"""The experiment a bench table times (``BenchCase``), the settings it runs under, its builders."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from voabench.schemes import ProblemBuilder
from voabench.sim import ControlSettings, InitialState, RunResult, run_closed_loop
from voabench.solvers import make_adapter
from voabench.tasks import Path


@dataclass(frozen=True)
class BenchCase:
    """One experiment to time: a builder per scheme, the path, the start and the loop settings."""

    name: str
    make_builder: Callable[[str], ProblemBuilder]
    path: Path
    initial: InitialState
    control: ControlSettings


@dataclass(frozen=True)
class BenchSettings:
    """What the command line asks of every table: the matrix, the repeats, the run length."""

    schemes: Sequence[str]
    solvers: Sequence[str]
    repeat: int
    accuracy: str
    duration: float | None
    study_runs: int


def run_case(
    case: BenchCase, scheme: str, solver: str, accuracy: str, **options: object
) -> RunResult:
    """One closed-loop run of ``case`` with ``scheme`` and a fresh ``solver`` adapter."""
    builder = case.make_builder(scheme)
    adapter = make_adapter(solver, accuracy=accuracy, **options)
    return run_closed_loop(builder, case.path, adapter, case.initial, case.control)


def case_from_config(
    config: str,
    scenario: str | None = None,
    duration: float | None = None,
    overrides: dict[str, object] | None = None,
) -> BenchCase:
    """A bench case from a config file or embedded name (its first or named scenario), with
    ``overrides`` (dotted keys) applied."""
    from voabench.config.load import load_experiment
    from voabench.harness.scene import build_scene

    overrides = dict(overrides or {})
    if duration is not None:
        overrides.update({"task.duration": duration, "control.duration": None})
    experiment = load_experiment(config, overrides or None)
    scenarios = {s.name: s for s in experiment.scenarios}
    if scenario is not None and scenario not in scenarios:
        raise ValueError(f"scenario {scenario!r} not in {config}; known: {', '.join(scenarios)}")
    s = scenarios[scenario] if scenario is not None else experiment.scenarios[0]
    scene = build_scene(s, "woa", s.seeds[0])

    def make_builder(scheme: str) -> ProblemBuilder:
        return build_scene(s, scheme, s.seeds[0]).builder

    return BenchCase(
        f"{experiment.name}/{s.name}", make_builder, scene.path, scene.initial, scene.control
    )


def default_case(duration: float | None = None) -> BenchCase:
    """The paper's circle experiment (the embedded ``paper_circle`` config)."""
    return case_from_config("paper_circle", duration=duration)


#: the scene with bodies the closed-loop table times beside the default one: the JACO2 with
#: its wheelchair and rider (twelve bodies on the platform) and its eight link-link pairs,
#: starting from self_collision.yaml's open pose (the paper's theta(0) folds the wrist within
#: 2 cm of the upper arm, inside d1 from the first tick)
BODIES_CONFIG = "wheelchair_rider"
BODIES_OVERRIDES: dict[str, object] = {
    "self_collision.pairs": "auto",
    "initial.theta_pi": None,
    "initial.theta": [-4.755, 4.123, 0.875, 3.755, 2.111, 2.276],
}


def bodies_case(duration: float | None = None) -> BenchCase:
    """:data:`BODIES_CONFIG` with self-collision on (:data:`BODIES_OVERRIDES`)."""
    case = case_from_config(BODIES_CONFIG, duration=duration, overrides=BODIES_OVERRIDES)
    return replace(case, name=f"{case.name}+self_collision")

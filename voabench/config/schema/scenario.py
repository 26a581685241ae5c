"""The :class:`Scenario` (one whole experiment) and the schema's lists of models and keys."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    Field,
    PlainValidator,
    SerializeAsAny,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from voabench._support.constants import PAPER_THETA0_PI, Accuracy, InfeasiblePolicy
from voabench.config.errors import KeyedError, short
from voabench.config.memory import TICK_BYTES, format_bytes, memory_limit_bytes
from voabench.config.schema._types import Positive, Section, non_empty
from voabench.config.schema.control import (
    AvoidanceSection,
    ControlSection,
    LimitsSection,
    SelfCollisionSection,
)
from voabench.config.schema.initial import InitialSection, JitterSection
from voabench.config.schema.obstacles import (
    MOTION_TAGS,
    PAPER_OBSTACLE,
    CircularMotion,
    LinearMotion,
    ObstacleSection,
    PointCloudSection,
    WaypointMotion,
    obstacle_entries,
)
from voabench.config.schema.robot import (
    BASE_RATE_NAMES,
    DHSection,
    RobotSection,
    UrdfBaseSection,
    UrdfRobotSection,
    robot_section,
)
from voabench.config.schema.schemes import SchemeSpec, scheme_entries
from voabench.config.schema.solvers import SolverSpec, reference_entry, solver_entries
from voabench.config.schema.task import TASK_TAGS, CircleTask, Task, task_models
from voabench.obstacles.rider import RIDER_PLATFORMS, RIDERS
from voabench.obstacles.shapes import check_extent, cloud_file

#: keys left out of the resolved config while they hold their default (None), so that config
#: hashes and run fingerprints stay those of configs from before the keys
_OMITTED_WHEN_NONE = ("self_collision", "rider")

#: tags pydantic puts in the error location of a tagged union field, by field
UNION_TAGS: dict[str, frozenset[str]] = {
    "task": frozenset(TASK_TAGS),
    "motion": frozenset(MOTION_TAGS),
}

Mode = Literal["closed_loop", "replay"]


def _default_obstacles() -> list[ObstacleSection]:
    return [ObstacleSection(position=list(PAPER_OBSTACLE))]


def _links_form(v: Any) -> Any:
    if v == "all" or (
        isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
    ):
        return v
    raise KeyedError(f"links: must be 'all' or a list of 1-based link numbers, got {short(v)}")


def _default_task(v: Any) -> Any:
    if isinstance(v, dict) and "path" not in v:
        return {"path": "circle", **v}
    return v


class Scenario(Section):
    """One fully specified experiment (docs/design.md, section 10); defaults: the paper's circle."""

    name: str = Field("base", description="scenario name in tables and run ids")
    robot: Annotated[SerializeAsAny[Section], PlainValidator(robot_section)] = Field(
        RobotSection(), description="robot preset and overrides, or a URDF robot (urdf: ...)"
    )
    initial: InitialSection = Field(InitialSection(), description="state at t = 0")
    task: Annotated[Task, BeforeValidator(_default_task)] = Field(
        CircleTask(), description=f"reference path ({' | '.join(TASK_TAGS)}) and duration"
    )
    obstacles: Annotated[list[ObstacleSection], BeforeValidator(obstacle_entries)] = Field(
        default_factory=_default_obstacles,
        description="obstacle points (paper's circle: [0.45, -0.05, 0.85])",
    )
    point_cloud: PointCloudSection | None = Field(
        None, description="static point-cloud obstacles beside the listed ones"
    )
    self_collision: SelfCollisionSection | None = Field(
        None, description="link-link pairs of the arm with avoidance rows (default none)"
    )
    rider: str | None = Field(
        None,
        description=(
            f"a preset body set attached to the platform ({', '.join(RIDERS)}): the "
            "wheelchair's seat and its seated rider (voabench/obstacles/rider.py)"
        ),
    )
    links: Annotated[Literal["all"] | list[int], BeforeValidator(_links_form)] = Field(
        "all", description="vulnerable links, 1-based (paper: all six)"
    )
    avoidance: AvoidanceSection = Field(
        AvoidanceSection(), description="avoidance thresholds and options"
    )
    limits: LimitsSection = Field(LimitsSection(), description="physical-limit parameters")
    control: ControlSection = Field(ControlSection(), description="control-loop parameters")
    infeasible: InfeasiblePolicy = Field(
        "relax",
        description=(
            "policy for a QP without solution (relax: the task becomes a penalty, docs/design.md)"
        ),
    )
    schemes: Annotated[
        list[SchemeSpec], BeforeValidator(scheme_entries), AfterValidator(non_empty)
    ] = Field(
        default_factory=lambda: [SchemeSpec(name=n, scheme=n) for n in ("woa", "toa", "voa")],
        description=(
            "avoidance schemes: names or {name: {parameters}} (the paper compares woa, toa, voa)"
        ),
    )
    solvers: Annotated[
        list[SolverSpec], BeforeValidator(solver_entries), AfterValidator(non_empty)
    ] = Field(
        default_factory=lambda: [SolverSpec(name="daqp", solver="daqp")],
        description=(
            "solvers: names, {name: {options}} or variants "
            "(default daqp: exact and fastest on these QPs)"
        ),
    )
    accuracy: Accuracy = Field(
        "default", description="accuracy profile (default: each solver's own tolerances)"
    )
    warm_start: bool = Field(
        True, description="persistent solvers reuse the previous tick (what a controller does)"
    )
    mode: Mode = Field(
        "closed_loop", description="closed_loop: each solver drives; replay: the reference drives"
    )
    reference: Annotated[SolverSpec, BeforeValidator(reference_entry)] = Field(
        SolverSpec(name="reference", solver="reference"),
        description="replay mode's driving solver (CVXPY + Clarabel at high accuracy)",
    )
    success_tolerance: Positive = Field(
        1e-3, description="largest position error of a successful run [m] (the paper's claim)"
    )
    agreement_tolerance: Positive = Field(
        1e-4,
        description=(
            "replay: largest |x - x_ref|_inf of an agreeing solver "
            "[rad/s] (tight enough to see default tolerances)"
        ),
    )
    infeasible_tolerance: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = Field(
        0.0,
        description=(
            "largest fraction of ticks without a solution of their QP in a successful run "
            "(0: a run that needed the infeasibility policy once is not a success)"
        ),
    )
    repeat: Annotated[int, Field(ge=1)] = Field(1, description="timing repetitions of every run")
    ticks_every: Annotated[int, Field(ge=0)] = Field(
        1,
        description=(
            "ticks.parquet keeps every N-th tick of a run and its last (summaries use every "
            "tick; 1 keeps all, for full-resolution figures; 0 keeps none, for studies)"
        ),
    )
    seeds: Annotated[list[int], AfterValidator(non_empty)] = Field(
        [0], description="one run per seed; each seed draws initial.jitter"
    )
    memory_limit_gb: Positive | None = Field(
        None,
        description=(
            "largest memory a run's ticks may need [GB] (about 2.5 KB per tick); default this "
            "machine's physical memory"
        ),
    )

    @field_validator("schemes")
    @classmethod
    def _unique_schemes(cls, v: list[SchemeSpec]) -> list[SchemeSpec]:
        # the names are checked against the scheme registry by config.expand.check_registries
        names = [s.name for s in v]
        if len(set(names)) != len(names):
            raise KeyedError(
                f"schemes: listed twice: {sorted({s for s in names if names.count(s) > 1})}"
            )
        for s in v:
            if "/" in s.name or not s.name.strip() or any(ord(c) < 32 for c in s.name):
                raise KeyedError(
                    f"schemes: {short(s.name)} is not a usable name "
                    "(no '/', no control characters, not empty)"
                )
        return v

    @field_validator("solvers")
    @classmethod
    def _unique_solvers(cls, v: list[SolverSpec]) -> list[SolverSpec]:
        names = [s.name for s in v]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise KeyedError(
                f"solvers: {short(dup[0])} listed twice; give a variant its own name, "
                f"e.g. {{{dup[0]}_2: {{solver: {dup[0]}, ...}}}}"
            )
        for s in v:
            if "/" in s.name or not s.name.strip() or any(ord(c) < 32 for c in s.name):
                raise KeyedError(
                    f"solvers: {short(s.name)} is not a usable name "
                    "(no '/', no control characters, not empty)"
                )
        return v

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        if any(x < 0 for x in v):
            raise KeyedError(
                f"seeds: must be whole numbers >= 0 (random generator seeds), got {short(v)}"
            )
        dup = sorted({x for x in v if v.count(x) > 1})
        if dup:
            raise KeyedError(f"seeds: {dup[0]} listed twice (two runs would share one run id)")
        return v

    @field_validator("links")
    @classmethod
    def _links_shape(cls, v: Literal["all"] | list[int]) -> Literal["all"] | list[int]:
        if isinstance(v, list):
            if not v:
                raise ValueError("must list at least one link (or be 'all')")
            if len(set(v)) != len(v):
                raise ValueError(f"must not repeat a link, got {short(v)}")
        return v

    @model_validator(mode="after")
    def _check_robot_sizes(self) -> Scenario:
        n_arm = self.robot.n_arm()
        init = self.initial
        arm = "one per arm joint"
        base = BASE_RATE_NAMES[self.robot.base_kind()]
        for key, vec, n, what in (
            ("initial.theta", init.theta, n_arm, arm),
            ("initial.theta_pi", init.theta_pi, n_arm, arm),
            (
                "robot.rate_limits",
                self.robot.rate_limits,
                n_arm + self.robot.n_base(),
                f"{n_arm} arm joints, then {base}" if base else f"{n_arm} arm joints",
            ),
            ("robot.angle_lower", self.robot.angle_lower, n_arm, arm),
            ("robot.angle_upper", self.robot.angle_upper, n_arm, arm),
        ):
            if vec is not None and len(vec) != n:
                raise KeyedError(f"{key}: must have {n} entries ({what}), got {len(vec)}")
        if init.theta is None and init.theta_pi is None and n_arm != len(PAPER_THETA0_PI):
            raise KeyedError(f"initial.theta: required for a robot with {n_arm} joints")
        lo, hi = self.robot.angle_lower, self.robot.angle_upper
        if lo is not None and hi is not None and any(a >= b for a, b in zip(lo, hi, strict=True)):
            raise KeyedError(f"robot.angle_lower must be below robot.angle_upper ({lo} / {hi})")
        if isinstance(self.links, list) and (min(self.links) < 1 or max(self.links) > n_arm):
            raise KeyedError(
                f"links: must be 1-based link numbers in 1..{n_arm}, got {short(self.links)}"
            )
        radius = self.avoidance.link_radius
        n_links = n_arm if self.links == "all" else len(self.links)
        if isinstance(radius, list) and len(radius) not in (1, n_links):
            raise KeyedError(
                f"avoidance.link_radius: must have one entry per vulnerable link ({n_links}), "
                f"got {len(radius)}"
            )
        if self.point_cloud is not None and self.avoidance.nu_mode == "latched":
            raise KeyedError("avoidance.nu_mode: 'latched' is not available with a point_cloud")
        if self.point_cloud is not None:
            cloud = cloud_file(self.point_cloud.file)
            if cloud.n:
                try:  # the grid's cells are d2 wide at the finest
                    check_extent(cloud.lo, cloud.hi, self.avoidance.d2)
                except ValueError as exc:
                    raise KeyedError(f"point_cloud: {exc}") from None
        if self.control.dt > self.duration:
            raise KeyedError(
                f"control.dt must not exceed the duration ({self.control.dt} > {self.duration})"
            )
        need = self.duration / self.control.dt * TICK_BYTES
        limit = memory_limit_bytes(self.memory_limit_gb)
        if need > limit:
            key = "control.duration" if self.control.duration is not None else "task.duration"
            raise KeyedError(
                f"{key}: {self.duration:g} s at control.dt {self.control.dt:g} s is "
                f"{self.duration / self.control.dt:.3g} ticks, about {format_bytes(need)} of "
                f"memory per run; the limit is {format_bytes(limit)} (key memory_limit_gb)"
            )
        return self

    @model_validator(mode="after")
    def _bodies(self) -> Scenario:
        if self.rider is not None:
            if self.rider not in RIDERS:
                raise KeyedError(
                    f"rider: unknown body set {short(self.rider)}; known: {', '.join(RIDERS)}"
                )
            preset = getattr(self.robot, "preset", None)
            if preset not in RIDER_PLATFORMS:
                raise KeyedError(
                    f"rider: {self.rider} sits on the {', '.join(RIDER_PLATFORMS)} platform, "
                    f"not on robot {short(preset or 'urdf')}"
                )
        sc = self.self_collision
        if sc is not None and sc.pairs != "auto":
            n_arm = self.robot.n_arm()
            seen: set[tuple[int, int]] = set()
            for i, j in sc.pairs:
                if not (1 <= i <= n_arm and 1 <= j <= n_arm):
                    raise KeyedError(
                        f"self_collision.pairs: [{i}, {j}] must be arm links in 1..{n_arm}"
                    )
                if abs(i - j) < 2:
                    what = "the same link" if i == j else "adjacent links (they share a joint)"
                    raise KeyedError(f"self_collision.pairs: [{i}, {j}] are {what}")
                key = (min(i, j), max(i, j))
                if key in seen:
                    raise KeyedError(f"self_collision.pairs: [{i}, {j}] listed twice")
                seen.add(key)
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        out = handler(self)
        for key in _OMITTED_WHEN_NONE:
            if out.get(key, 0) is None:
                del out[key]
        return out

    @model_validator(mode="after")
    def _motion_start(self) -> Scenario:
        for i, o in enumerate(self.obstacles):
            start = o.motion_start()
            # 1 nm: a position written out from the motion's own numbers matches
            if start is not None and not np.allclose(o.position, start, rtol=0.0, atol=1e-9):
                kind = o.motion.type if o.motion is not None else ""
                raise KeyedError(
                    f"obstacles[{i}].position: {short(o.position)} is not where its {kind} "
                    f"motion starts ({short([round(x, 9) for x in start])}); the motion gives "
                    "the position at t = 0: leave position out"
                )
        return self

    # -- derived values ----------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Run length [s]: control.duration if given, else task.duration."""
        return self.control.duration if self.control.duration is not None else self.task.duration

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration / self.control.dt))

    @property
    def scheme_names(self) -> list[str]:
        """The schemes' labels, in order (the ``scheme`` column of the tables)."""
        return [s.name for s in self.schemes]

    def scheme_spec(self, name: str) -> SchemeSpec:
        """The scheme entry labelled ``name``; a name the config does not list is that
        registered scheme with its defaults (what a benchmark asks for by name)."""
        for s in self.schemes:
            if s.name == name:
                return s
        return SchemeSpec(name=name, scheme=name)

    def solver_accuracy(self, spec: SolverSpec) -> str:
        return spec.accuracy or self.accuracy

    def input_files(self) -> dict[str, str]:
        """SHA-256 of every file the scenario reads, by its path as the config gives it (the
        point cloud's, a URDF's, a waypoint file's; a file's name alone would not tell an edited
        file from the old one)."""
        out = {**self.robot.input_files(), **self.task.input_files()}
        if self.point_cloud is not None:
            out[self.point_cloud.file] = self.point_cloud.sha256()
        return out


def section_models() -> list[type[BaseModel]]:
    """Every model of the schema (for key listings and suggestions)."""
    return [
        Scenario,
        RobotSection,
        UrdfRobotSection,
        UrdfBaseSection,
        DHSection,
        InitialSection,
        JitterSection,
        *task_models(),
        ObstacleSection,
        LinearMotion,
        CircularMotion,
        WaypointMotion,
        PointCloudSection,
        AvoidanceSection,
        LimitsSection,
        ControlSection,
        SelfCollisionSection,
        SolverSpec,
        SchemeSpec,
    ]


def known_keys() -> set[str]:
    """Every key name the schema knows, at any depth (plus the file-level ones)."""
    keys = {"scenarios", "sweep", "description"}
    for model in section_models():
        keys.update(model.model_fields)
    return keys

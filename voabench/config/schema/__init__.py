"""The experiment schema (docs/design.md, section 10): one pydantic model per YAML section.

A :class:`Scenario` is one fully specified experiment: robot, initial state, task, obstacles,
avoidance and limit parameters, control settings, the schemes and solvers to run, and how. Every
model forbids unknown keys. Each field's description says what it is and, for a value the paper
does not give, why the default is what it is.

Vectors are checked for NaN and length here; lengths that depend on the robot (joint angles,
rate limits) are checked against its joint count in :meth:`Scenario._check_robot_sizes`.

One module per section: :mod:`._types` (the base model and checked types), :mod:`.robot`,
:mod:`.initial`, :mod:`.task`, :mod:`.obstacles` (motions, obstacles, point cloud),
:mod:`.control` (avoidance, limits, control), :mod:`.schemes`, :mod:`.solvers` and
:mod:`.scenario`.
"""

from voabench._support.constants import PAPER_THETA0_PI
from voabench.config.schema._types import Section
from voabench.config.schema.control import AvoidanceSection, ControlSection, LimitsSection
from voabench.config.schema.initial import InitialSection, JitterSection
from voabench.config.schema.obstacles import (
    MOTION_MODELS,
    MOTION_TAGS,
    PAPER_OBSTACLE,
    CircularMotion,
    LinearMotion,
    Motion,
    ObstacleSection,
    PointCloudSection,
    WaypointMotion,
)
from voabench.config.schema.robot import (
    DHSection,
    RobotSection,
    UrdfBaseSection,
    UrdfRobotSection,
)
from voabench.config.schema.scenario import UNION_TAGS, Scenario, known_keys, section_models
from voabench.config.schema.schemes import SchemeSpec, scheme_entries, scheme_entry
from voabench.config.schema.solvers import SOLVER_VARIANTS, SolverSpec, solver_entries, solver_entry
from voabench.config.schema.task import (
    TASK_MODELS,
    TASK_TAGS,
    CircleTask,
    LineTask,
    LissajousTask,
    Task,
    TaskSection,
    WaypointsTask,
    task_model,
    task_models,
    task_section,
)

__all__ = [
    "MOTION_MODELS",
    "MOTION_TAGS",
    "PAPER_OBSTACLE",
    "PAPER_THETA0_PI",
    "SOLVER_VARIANTS",
    "TASK_MODELS",
    "TASK_TAGS",
    "UNION_TAGS",
    "AvoidanceSection",
    "CircleTask",
    "CircularMotion",
    "ControlSection",
    "DHSection",
    "InitialSection",
    "JitterSection",
    "LimitsSection",
    "LineTask",
    "LinearMotion",
    "LissajousTask",
    "Motion",
    "ObstacleSection",
    "PointCloudSection",
    "RobotSection",
    "Scenario",
    "SchemeSpec",
    "Section",
    "SolverSpec",
    "Task",
    "TaskSection",
    "UrdfBaseSection",
    "UrdfRobotSection",
    "WaypointMotion",
    "WaypointsTask",
    "known_keys",
    "scheme_entries",
    "scheme_entry",
    "section_models",
    "solver_entries",
    "solver_entry",
    "task_model",
    "task_models",
    "task_section",
]

"""The ``task`` section: one model per registered path type, selected by ``path``.

The path types are those of the registry :data:`voabench.tasks.PATHS`: each one's model is its
``Params`` with ``path`` (the tag) and ``duration`` added (:func:`task_section`), made when
first asked for, so that a path registered after this module was imported (a plugin's) is
validated the same way as the built-in ones.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    Field,
    PlainValidator,
    SerializeAsAny,
    SerializerFunctionWrapHandler,
    ValidationInfo,
    model_serializer,
    model_validator,
)

from voabench.config.errors import KeyedError, short
from voabench.config.schema._types import NonNegative, Positive, Section
from voabench.config.schema.files import config_path, file_sha256
from voabench.tasks import PATHS, Circle, Line, Lissajous, Path, Waypoints
from voabench.tasks.orientation import (
    ORIENTATION_TOLERANCE,
    ORIENTATION_WEIGHT,
    OrientationMode,
    OrientationTask,
)

#: the orientation keys of a task, left out of its resolved config when orientation is none
ORIENTATION_KEYS = (
    "orientation",
    "orientation_weight",
    "orientation_gain",
    "orientation_tolerance",
)


class TaskSection(Section):
    """A reference path. Each subclass is one registered path type (its ``path`` tag) and says
    how it becomes a :class:`voabench.tasks.Path` and how a report names it."""

    #: the path type this model describes
    path_type: ClassVar[type[Path]]

    duration: Positive = Field(
        10.0, description="run length [s] (one revolution of the paper's circle)"
    )
    orientation: OrientationMode = Field(
        "none",
        description=(
            "the tool's orientation: none (position only, the paper's 3 rows), hold (keep the "
            "starting one), follow (the path's frame or its waypoints' rotations)"
        ),
    )
    orientation_weight: Positive = Field(
        ORIENTATION_WEIGHT,
        description=(
            "w [m/rad] scaling the 3 angular equality rows (1: a rad/s weighs as a m/s, as "
            "mink's and Pink's frame tasks with equal costs)"
        ),
    )
    orientation_gain: NonNegative | None = Field(
        None,
        description=(
            "k_o [1/s] of the orientation feedback; default control.feedback_gain (both "
            "errors decay at the same rate)"
        ),
    )
    orientation_tolerance: Positive = Field(
        ORIENTATION_TOLERANCE,
        description="largest orientation error of a successful run [rad] (0.06 degree)",
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # a position-only task is left as it was before the orientation keys, so config
        # hashes and run fingerprints stay those of the committed results
        out = handler(self)
        if out.get("orientation") == "none":
            for key in ORIENTATION_KEYS:
                out.pop(key, None)
        return out

    def orientation_task(self, feedback_gain: float) -> OrientationTask | None:
        """The task's orientation rows (None: position only); ``feedback_gain`` is k_p, the
        default k_o."""
        if self.orientation == "none":
            return None
        gain = feedback_gain if self.orientation_gain is None else self.orientation_gain
        return OrientationTask(
            self.orientation, self.orientation_weight, float(gain), self.orientation_tolerance
        )

    @classmethod
    def tag(cls) -> str:
        """The ``path`` value that selects this model."""
        return cls.path_type.name

    @model_validator(mode="before")
    @classmethod
    def _files_from_the_config_folder(cls, data: Any, info: ValidationInfo) -> Any:
        keys = [k for k in getattr(cls, "path_type", Path).file_keys if isinstance(data, dict)]
        if keys and any(isinstance(data.get(k), str) for k in keys):
            data = dict(data)
            for k in keys:
                if isinstance(data.get(k), str):
                    data[k] = config_path(data[k], info)
        return data

    def to_path(self, duration: float) -> Path:
        """The path object, for a run of ``duration`` seconds."""
        return self.path_type.from_params(self, duration)

    def summary(self) -> str:
        """One short line for reports."""
        line = self.path_type.describe(self)
        return line if self.orientation == "none" else f"{line}, orientation {self.orientation}"

    def input_files(self) -> dict[str, str]:
        """SHA-256 of every file the path reads, by its path as stored."""
        files = (getattr(self, k) for k in self.path_type.file_keys)
        return {f: file_sha256(f) for f in files if f is not None}

    def __reduce__(self) -> Any:
        # a plugin's model is made at run time, not a module attribute: rebuilt by its tag
        return (_rebuilt, (self.tag(), self.model_dump()))


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_")) + "Task"


@functools.cache
def task_section(path_type: type[Path]) -> type[TaskSection]:
    """The config model of a path type: its ``Params`` plus ``path`` and ``duration``."""
    name = path_type.name
    namespace: dict[str, Any] = {
        "__module__": __name__,
        "__qualname__": _camel(name),
        "__doc__": path_type.Params.__doc__ or f"The {name} path.",
        "__annotations__": {"path": Literal[name]},  # type: ignore[valid-type]
        "path": Field(name, description=f"path type ({name})"),
        "path_type": path_type,
        "model_config": Section.model_config,
    }
    return type(_camel(name), (TaskSection, path_type.Params), namespace)


CircleTask = task_section(Circle)
LissajousTask = task_section(Lissajous)
LineTask = task_section(Line)
WaypointsTask = task_section(Waypoints)

#: the built-in path types' models, in table order (plugins add theirs to the registry)
TASK_MODELS: tuple[type[TaskSection], ...] = (CircleTask, LissajousTask, LineTask, WaypointsTask)
#: the built-in ``path`` tags, in table order
TASK_TAGS: tuple[str, ...] = tuple(m.tag() for m in TASK_MODELS)


def task_models() -> tuple[type[TaskSection], ...]:
    """The model of every registered path type (the built-in ones first)."""
    return tuple(task_section(cls) for cls in PATHS.values())


def _task(v: Any, info: ValidationInfo | None) -> TaskSection:
    if isinstance(v, TaskSection):
        return v
    if not isinstance(v, dict):
        raise KeyedError(f"task: must be a mapping with a path, got {short(v)}")
    tag = v.get("path", "circle")
    if not isinstance(tag, str) or tag not in PATHS:
        known = ", ".join(repr(t) for t in PATHS)
        raise KeyedError(f"task.path: unknown value {short(tag)}; known: {known}")
    context = info.context if info is not None else None
    return task_section(PATHS[tag]).model_validate(v, context=context)


#: the ``task`` field's type: the model of the ``path`` named, looked up when validated
Task = Annotated[SerializeAsAny[TaskSection], PlainValidator(_task)]


def task_model(data: Mapping[str, Any]) -> TaskSection:
    """A stored task (a resolved config's ``task`` mapping) as its model."""
    return _task(dict(data), None)


def _rebuilt(tag: str, data: dict[str, Any]) -> TaskSection:
    return task_section(PATHS[tag]).model_validate(data)

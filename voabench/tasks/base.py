"""The reference-path base class and the registry that ``task: {path: NAME}`` looks names up in.

A path type is a subclass of :class:`Path` with a ``name`` (its ``path:`` tag), a pydantic model
of its config keys (``Params``) and the two functions of time every control tick reads:
``position(t) = r_d(t)`` and ``velocity(t) = rdot_d(t)``. :func:`register_path` makes it
available to configs; the built-in paths are registered the same way. Two more functions are
optional: ``acceleration(t)`` (default a central difference of the velocity), which gives a
full-pose task's path frame, and ``rotation(t)`` (default none), tool rotations the path gives
for ``orientation: follow``. A plugin module (or any code run before the config is read)
registers its own::

    class Spiral(Path):
        name = "spiral"

        class Params(PathParams):
            radius: float = 0.2

        def __init__(self, radius: float) -> None: ...
        def position(self, t): ...
        def velocity(self, t): ...

    register_path(Spiral)
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict

from voabench._support.origin import BUILT_IN, module_origin

#: a path's name: what ``task: {path: NAME}`` is written with
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")
#: keys of every task, which a path's parameters cannot reuse
TASK_KEYS = frozenset(
    {
        "path",
        "duration",
        "orientation",
        "orientation_weight",
        "orientation_gain",
        "orientation_tolerance",
    }
)


class PathParams(BaseModel):
    """A base for a path's parameter model: unknown keys are errors, values immutable (the
    config schema's rules; the schema applies them to any parameter model)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class Path(ABC):
    """A time-parametrised end-effector path ``r_d(t)`` with its velocity ``rdot_d(t)``.

    Class attributes of a registered path type:
        name: the ``task: {path: ...}`` tag.
        Params: the pydantic model of its config keys (besides ``path`` and ``duration``).
        file_keys: the parameters that name files: read relative to the config's folder and
            counted by their content in each run's fingerprint.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[BaseModel]] = PathParams
    file_keys: ClassVar[tuple[str, ...]] = ()

    @abstractmethod
    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        """``r_d(t)`` [m]: a scalar or an array of times, x, y, z on the trailing axis."""

    @abstractmethod
    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        """``rdot_d(t)`` [m/s], shaped as :meth:`position`."""

    #: time step of the central difference of :meth:`acceleration`'s default [s]
    acceleration_step: ClassVar[float] = 1e-5

    def acceleration(self, t: ArrayLike) -> NDArray[np.float64]:
        """``rddot_d(t)`` [m/s^2], shaped as :meth:`position` (default: the central difference
        of :meth:`velocity`; a path with an analytic one overrides it)."""
        tt = np.asarray(t, dtype=float)
        h = self.acceleration_step
        return (self.velocity(tt + h) - self.velocity(tt - h)) / (2.0 * h)

    def rotation(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The tool rotations ``R_d(t)`` (T, 3, 3) and world rates ``omega_d(t)`` (T, 3) the
        path gives for ``task: {orientation: follow}``, or None (default: the path gives none,
        and follow tracks its tangent, normal and binormal; :mod:`voabench.tasks.orientation`)."""
        return None

    @classmethod
    def from_params(cls, params: Any, duration: float) -> Path:
        """The path a config's keys describe, for a run of ``duration`` seconds (default: the
        parameters as keyword arguments of the class)."""
        return cls(**{k: getattr(params, k) for k in cls.Params.model_fields})

    @classmethod
    def describe(cls, params: Any) -> str:
        """One short line for reports (default: the name and every parameter)."""
        shown = ", ".join(f"{k}={getattr(params, k)}" for k in cls.Params.model_fields)
        return f"{cls.name} {shown}".strip()


#: every registered path type by name, built-in ones first
PATHS: dict[str, type[Path]] = {}


def _origin(cls: type) -> str:
    where = module_origin(cls.__module__)
    if where == BUILT_IN or where == cls.__module__:
        return f"{cls.__module__}.{cls.__qualname__}"
    return f"{where}:{cls.__qualname__}"  # a plugin: its file, module or entry point


def register_path(cls: type[Path]) -> type[Path]:
    """Make ``cls`` the path type of ``task: {path: cls.name}`` (usable as a class decorator).

    ValueError if it is not a complete :class:`Path` subclass or its name is taken.
    """
    if not isinstance(cls, type) or not issubclass(cls, Path):
        raise ValueError(f"register_path: {cls!r} is not a subclass of voabench.tasks.Path")
    where = _origin(cls)
    name = cls.__dict__.get("name", "")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ValueError(
            f"path {where}: name must be lower-case letters, digits and '_', got {name!r}"
        )
    if getattr(cls, "__abstractmethods__", None):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise ValueError(f"path {name!r} ({where}) does not define {missing}")
    params = cls.Params
    if not isinstance(params, type) or not issubclass(params, BaseModel):
        raise ValueError(f"path {name!r} ({where}): Params must be a pydantic model class")
    clash = TASK_KEYS & set(params.model_fields)
    if clash:
        raise ValueError(f"path {name!r} ({where}): Params may not define {sorted(clash)}")
    for key in cls.file_keys:
        if key not in params.model_fields:
            raise ValueError(f"path {name!r} ({where}): file key {key!r} is not in its Params")
    # the same class of the same origin again (an edited plugin file loaded anew) replaces it
    if name in PATHS and PATHS[name] is not cls and _origin(PATHS[name]) != where:
        raise ValueError(
            f"path {name!r} of {where} clashes with the registered {_origin(PATHS[name])}"
        )
    PATHS[name] = cls
    return cls


def path_class(name: str) -> type[Path]:
    """The registered path type called ``name`` (KeyError if none)."""
    return PATHS[name]

"""Solver adapters: a QP in (``qpsolvers.Problem``), a :class:`SolveResult` out.

Each adapter lives in its own module and is registered here by a guarded import, so a backend
that is not installed is absent from :data:`ADAPTERS` rather than an ``ImportError``:

- native, persistent: ``osqp``, ``proxqp``, ``piqp``, ``clarabel``, ``daqp``
- the paper's solver: ``lvi_pdnn`` (discrete by default, ``mode="continuous"`` for the network)
- ``reference``: CVXPY + Clarabel at high accuracy, the ground truth for agreement
- ``qpsolvers:<name>`` for every entry of ``qpsolvers.available_solvers`` (cold call per tick)
- the solvers plugins register (:mod:`voabench.solvers.plugins`)

Use :func:`make_adapter` to build one and :func:`backend_table` to list them.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from dataclasses import dataclass
from typing import Any

from voabench.errors import MissingExtraError
from voabench.solvers.base import ACCURACY_PROFILES, SolverAdapter, SolveResult, rejected_option

#: registry name -> adapter class (installed backends only)
ADAPTERS: dict[str, type[SolverAdapter]] = {}


@dataclass(frozen=True)
class _Known:
    name: str
    module: str
    cls: str
    backend: str
    supports_warm_start: bool
    persistent: bool
    #: a persistent adapter around a third-party QP backend (one of the "native" adapters)
    native: bool = False
    note: str = ""


#: every adapter this package knows, installed or not (backend_table lists them all)
KNOWN: tuple[_Known, ...] = (
    _Known("lvi_pdnn", "lvi_pdnn", "LVIPDNNAdapter", "numba", True, True),
    _Known("osqp", "osqp_", "OSQPAdapter", "osqp", True, True, native=True),
    _Known("proxqp", "proxqp_", "ProxQPAdapter", "proxsuite", True, True, native=True),
    _Known("piqp", "piqp_", "PIQPAdapter", "piqp", False, True, native=True),
    _Known("clarabel", "clarabel_", "ClarabelAdapter", "clarabel", False, True, native=True),
    _Known("daqp", "daqp_", "DAQPAdapter", "daqp", True, True, native=True),
    _Known("reference", "reference", "ReferenceAdapter", "cvxpy", False, False),
)

_IMPORT_ERRORS: dict[str, str] = {}
#: adapters whose backend is an extra that is not installed: the error naming the extra
_MISSING_EXTRAS: dict[str, MissingExtraError] = {}

for _k in KNOWN:
    try:
        _mod = importlib.import_module(f"voabench.solvers.{_k.module}")
    except ImportError as _exc:  # backend not installed: the adapter is simply absent
        _IMPORT_ERRORS[_k.name] = str(_exc)
        if isinstance(_exc, MissingExtraError):
            _MISSING_EXTRAS[_k.name] = _exc
        continue
    ADAPTERS[_k.name] = getattr(_mod, _k.cls)

try:
    from voabench.solvers.generic import generic_adapter, qpsolvers_names
except ImportError as _exc:
    _IMPORT_ERRORS["qpsolvers:*"] = str(_exc)
else:
    for _solver in qpsolvers_names():
        ADAPTERS[f"qpsolvers:{_solver}"] = generic_adapter(_solver)


#: the installed native adapters, in registry order
NATIVE: tuple[str, ...] = tuple(k.name for k in KNOWN if k.native and k.name in ADAPTERS)


def available_adapters() -> list[str]:
    """Names of the adapters whose backend is installed, native first, plugins last."""
    from voabench.solvers.plugins import PLUGIN_ADAPTERS

    return [*ADAPTERS, *PLUGIN_ADAPTERS]


def make_adapter(name: str, accuracy: str = "default", **options: Any) -> SolverAdapter:
    """Build the adapter ``name`` under an accuracy profile, with backend-specific ``options``.

    Raises ValueError for an unknown or not-installed adapter (naming the available ones), for
    an unknown accuracy profile, and for an option the backend rejects (the adapter is tried on
    a two-variable QP first when options are given, :func:`~voabench.solvers.base.rejected_option`);
    MissingExtraError, naming the extra to install, for an adapter whose backend is an extra.
    """
    if accuracy not in ACCURACY_PROFILES:
        raise ValueError(f"accuracy must be one of {sorted(ACCURACY_PROFILES)}, got {accuracy!r}")
    from voabench.solvers.plugins import PLUGIN_ADAPTERS

    cls = ADAPTERS.get(name) or PLUGIN_ADAPTERS.get(name)
    if cls is None and name in _MISSING_EXTRAS:
        raise MissingExtraError(str(_MISSING_EXTRAS[name]))
    if cls is None:
        known = {k.name for k in KNOWN}
        why = "not installed" if name in known or name.startswith("qpsolvers:") else "unknown"
        raise ValueError(f"solver {name!r} is {why}; available: {', '.join(available_adapters())}")
    why = rejected_option(cls, accuracy, options)
    if why is not None:
        raise ValueError(why)
    return cls(accuracy=accuracy, **options)


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def backend_table() -> list[dict[str, Any]]:
    """One row per known adapter, installed or not.

    Keys: ``name``, ``backend`` (the package), ``version`` (``None`` if not installed),
    ``supports_warm_start``, ``persistent``, ``installed``, ``note``, ``origin`` (``built-in``,
    or the plugin file, module or ``entry point DIST`` that registered it).
    """
    from voabench.solvers.plugins import plugin_rows

    rows: list[dict[str, Any]] = []
    for k in KNOWN:
        cls = ADAPTERS.get(k.name)
        rows.append(
            {
                "name": k.name,
                "backend": k.backend,
                "version": _version(k.backend) if cls is not None else None,
                "supports_warm_start": cls.supports_warm_start if cls else k.supports_warm_start,
                "persistent": cls.persistent if cls else k.persistent,
                "installed": cls is not None,
                "note": getattr(cls, "note", k.note) if cls else _IMPORT_ERRORS.get(k.name, ""),
                "origin": "built-in",
            }
        )
    for name, cls in ADAPTERS.items():
        if name.startswith("qpsolvers:"):
            rows.append(
                {
                    "name": name,
                    "backend": cls.backend,
                    "version": _version(cls.backend),
                    "supports_warm_start": cls.supports_warm_start,
                    "persistent": cls.persistent,
                    "installed": True,
                    "note": getattr(cls, "note", ""),
                    "origin": "built-in",
                }
            )
    return rows + plugin_rows()


__all__ = [
    "ACCURACY_PROFILES",
    "ADAPTERS",
    "NATIVE",
    "SolveResult",
    "SolverAdapter",
    "available_adapters",
    "backend_table",
    "make_adapter",
]

"""Solver adapters: a QP in (``qpsolvers.Problem``), a :class:`SolveResult` out.

Each adapter lives in its own module, known here by name and backend without being imported:
the module (and its backend) is imported the first time the adapter is looked up or made, so a
command pays only for the solvers it uses, and a backend that is not installed is absent from
:data:`ADAPTERS` rather than an ``ImportError``:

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
import importlib.util
import sys
from collections.abc import Collection, Iterator, MutableMapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from voabench._support import lazy_qpsolvers
from voabench._support.constants import ACCURACY_PROFILES
from voabench._support.lazy import lazy_names
from voabench.errors import MissingExtraError

if TYPE_CHECKING:
    from voabench.solvers.base import SolverAdapter, SolveResult

GENERIC_PREFIX = "qpsolvers:"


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
_BY_NAME = {k.name: k for k in KNOWN}


class _Adapters(MutableMapping[str, "type[SolverAdapter]"]):
    """Registry name -> adapter class, installed backends only; an adapter's module is imported
    on its first lookup, and listing the registry imports them all."""

    def __init__(self) -> None:
        self._classes: dict[str, type[SolverAdapter]] = {}
        #: why an adapter is absent: the import error's text (its backend is not installed)
        self.errors: dict[str, str] = {}
        #: adapters whose backend is an extra that is not installed: the error naming the extra
        self.missing_extras: dict[str, MissingExtraError] = {}
        self._added: dict[str, type[SolverAdapter]] = {}

    def _load(self, name: str) -> type[SolverAdapter] | None:
        if name in self._classes:
            return self._classes[name]
        if name in self.errors:
            return None
        known = _BY_NAME.get(name)
        try:
            if known is not None:
                module = importlib.import_module(f"voabench.solvers.{known.module}")
                cls = getattr(module, known.cls)
            elif name.startswith(GENERIC_PREFIX):
                solver = name.removeprefix(GENERIC_PREFIX)
                lazy_qpsolvers.solve_function(solver)  # ImportError when not installed
                from voabench.solvers.generic import generic_adapter

                cls = generic_adapter(solver)
            else:
                return None
        except ImportError as exc:  # backend not installed: the adapter is simply absent
            self.errors[name] = str(exc)
            if isinstance(exc, MissingExtraError):
                self.missing_extras[name] = exc
            return None
        self._classes[name] = cls
        return cls

    def __getitem__(self, name: str) -> type[SolverAdapter]:
        if name in self._added:
            return self._added[name]
        cls = self._load(name)
        if cls is None:
            raise KeyError(name)
        return cls

    def names(self) -> list[str]:
        """Every registered name, native first, then qpsolvers' backends (each imported)."""
        try:
            generic = [f"{GENERIC_PREFIX}{s}" for s in lazy_qpsolvers.available_solvers()]
        except ImportError as exc:
            self.errors[f"{GENERIC_PREFIX}*"] = str(exc)
            generic = []
        listed = [k.name for k in KNOWN] + generic
        return [n for n in listed if self._load(n) is not None] + list(self._added)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def __setitem__(self, name: str, cls: type[SolverAdapter]) -> None:
        self._added[name] = cls

    def __delitem__(self, name: str) -> None:
        del self._added[name]


#: registry name -> adapter class (installed backends only)
ADAPTERS = _Adapters()


def available_adapters() -> list[str]:
    """Names of the adapters whose backend is installed, native first, plugins last (imports
    them all)."""
    from voabench.solvers.plugins import PLUGIN_ADAPTERS

    return [*ADAPTERS, *PLUGIN_ADAPTERS]


def adapter_class(name: str) -> type[SolverAdapter]:
    """The adapter class ``name``, its module imported now; the errors of :func:`make_adapter`
    for a name that is unknown or not installed."""
    from voabench.solvers.plugins import PLUGIN_ADAPTERS

    cls = ADAPTERS.get(name) or PLUGIN_ADAPTERS.get(name)
    if cls is None and name in ADAPTERS.missing_extras:
        raise MissingExtraError(str(ADAPTERS.missing_extras[name]))
    if cls is None:
        why = "not installed" if name in _BY_NAME or name.startswith(GENERIC_PREFIX) else "unknown"
        raise ValueError(f"solver {name!r} is {why}; available: {', '.join(available_adapters())}")
    return cls


def make_adapter(name: str, accuracy: str = "default", **options: Any) -> SolverAdapter:
    """Build the adapter ``name`` under an accuracy profile, with backend-specific ``options``.

    Raises ValueError for an unknown or not-installed adapter (naming the available ones), for
    an unknown accuracy profile, and for an option the backend rejects (the adapter is tried on
    a two-variable QP first when options are given, :func:`~voabench.solvers.base.rejected_option`);
    MissingExtraError, naming the extra to install, for an adapter whose backend is an extra.
    """
    if accuracy not in ACCURACY_PROFILES:
        raise ValueError(f"accuracy must be one of {sorted(ACCURACY_PROFILES)}, got {accuracy!r}")
    cls = adapter_class(name)
    from voabench.solvers.base import rejected_option

    why = rejected_option(cls, accuracy, options)
    if why is not None:
        raise ValueError(why)
    return cls(accuracy=accuracy, **options)


def is_installed(name: str) -> bool:
    """Whether the backend of ``name`` is installed, without importing its adapter module (a
    qpsolvers backend is imported: a config that names it runs it)."""
    if name in ADAPTERS._added or name in ADAPTERS._classes:
        return True
    known = _BY_NAME.get(name)
    if known is not None:
        return importlib.util.find_spec(known.backend) is not None
    if name.startswith(GENERIC_PREFIX):
        try:
            lazy_qpsolvers.solve_function(name.removeprefix(GENERIC_PREFIX))
        except ImportError:
            return False
        return True
    # a plugin solver is registered by importing its plugin, which imports this module
    plugins = sys.modules.get("voabench.solvers.plugins")
    return plugins is not None and name in plugins.PLUGIN_ADAPTERS


def check_adapter(name: str, accuracy: str = "default", **options: Any) -> None:
    """Raise what :func:`make_adapter` would raise for these arguments, or nothing.

    Without options an adapter whose backend is installed is accepted without importing its
    module (the adapters import the compiled core, which checking a config does not need);
    with options it is made, since only the backend can tell whether it takes them.
    """
    if not options and accuracy in ACCURACY_PROFILES and is_installed(name):
        return
    make_adapter(name, accuracy, **options)


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def backend_table(names: Collection[str] | None = None) -> list[dict[str, Any]]:
    """One row per known adapter, installed or not (every adapter is imported), or per adapter
    of ``names`` (only those imported).

    Keys: ``name``, ``backend`` (the package), ``version`` (``None`` if not installed),
    ``supports_warm_start``, ``persistent``, ``installed``, ``note``, ``origin`` (``built-in``,
    or the plugin file, module or ``entry point DIST`` that registered it).
    """
    from voabench.solvers.plugins import plugin_rows

    rows: list[dict[str, Any]] = []
    for k in KNOWN:
        if names is not None and k.name not in names:
            continue
        cls = ADAPTERS.get(k.name)
        rows.append(
            {
                "name": k.name,
                "backend": k.backend,
                "version": _version(k.backend) if cls is not None else None,
                "supports_warm_start": cls.supports_warm_start if cls else k.supports_warm_start,
                "persistent": cls.persistent if cls else k.persistent,
                "installed": cls is not None,
                "note": getattr(cls, "note", k.note) if cls else ADAPTERS.errors.get(k.name, ""),
                "origin": "built-in",
            }
        )
    if names is None:
        generic = list(ADAPTERS.items())
    else:  # in qpsolvers' order, which is by name
        generic = [(n, ADAPTERS[n]) for n in sorted(names) if n in ADAPTERS]
    for name, cls in generic:
        if name.startswith(GENERIC_PREFIX):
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
    return rows + [r for r in plugin_rows() if names is None or r["name"] in names]


#: names loaded on first access: the adapter contract, and the installed native adapters
_LAZY = {"SolverAdapter": "voabench.solvers.base", "SolveResult": "voabench.solvers.base"}


_lazy = lazy_names(__name__, _LAZY, globals())


def __getattr__(name: str) -> Any:
    if name == "NATIVE":
        # the installed native adapters, in registry order (each imported to know it)
        return tuple(k.name for k in KNOWN if k.native and k.name in ADAPTERS)
    return _lazy(name)


__all__ = [
    "ACCURACY_PROFILES",
    "ADAPTERS",
    "NATIVE",
    "SolveResult",
    "SolverAdapter",
    "adapter_class",
    "available_adapters",
    "backend_table",
    "check_adapter",
    "is_installed",
    "make_adapter",
]

"""Plugins: the modules a config's ``plugins:`` lists and the installed entry points of the group
``voabench.plugins``, imported before the config is validated, in the client and in each worker.

A plugin is a Python module that registers what it defines when it is imported (solvers, paths,
schemes: :mod:`voabench.plugins`). It is found two ways:

- ``plugins:`` in a config, a list whose entries are a path to a ``.py`` file (relative to the
  config file's folder) or the name of an importable module;
- an installed distribution's entry point in the group :data:`ENTRY_POINT_GROUP` (its value
  names a module), loaded for every config.

A file is imported from its text under a module name made from its stem and the SHA-256 of its
bytes, so that a worker imports the text the client shipped to it (no shared filesystem is
assumed), once per process, and an edited file is a new module whose registrations replace the
old one's. A file's hash counts in each run's fingerprint and in the manifest's ``inputs``. A
module or an entry point must be importable where the workers run; a worker that cannot import
one fails its chunk with :class:`PluginUnavailable`, naming the plugin. A plugin that fails to
import in the client is a :class:`~voabench.config.errors.ConfigError` naming the entry and the
exception's first line.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import pickle
import re
import socket
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from voabench._support.origin import MODULE_ORIGINS, origin_of
from voabench.config.errors import ConfigError, short
from voabench.errors import VoabenchError, describe

#: the entry-point group installed plugins declare
ENTRY_POINT_GROUP = "voabench.plugins"

FILE, MODULE, ENTRY_POINT = "file", "module", "entry point"

#: a module name as ``import`` takes it
_MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")

#: the registries a failed plugin's partial registrations are taken out of: module, attribute
_REGISTRIES = (
    ("voabench.tasks.base", "PATHS"),
    ("voabench.solvers.plugins", "PLUGIN_ADAPTERS"),
    ("voabench.schemes.registry", "SCHEMES"),
    ("voabench.schemes.plugin", "PLUGIN_SCHEMES"),
)


class PluginUnavailable(VoabenchError, RuntimeError):
    """A plugin the client loaded cannot be loaded in a worker (not installed there, or its
    import fails there): the chunk's runs fail with this message."""


@dataclass(frozen=True)
class Plugin:
    """One plugin as the client found it: enough for a worker to load the same code."""

    #: how the user named it: the config's entry, or ``entry point NAME``
    entry: str
    #: :data:`FILE`, :data:`MODULE` or :data:`ENTRY_POINT`
    kind: str
    #: a file's absolute path, else the module's name
    target: str
    #: what lists and messages call it: the file's path, the module's name, ``entry point DIST``
    origin: str
    #: SHA-256 of a file's bytes
    sha256: str = ""
    #: a file's text, shipped to the workers
    source: str = field(default="", repr=False)

    @property
    def module_name(self) -> str:
        """The name the plugin is imported under (a file's: its stem and content hash)."""
        if self.kind != FILE:
            return self.target
        stem = re.sub(r"\W", "_", Path(self.target).stem)
        return f"voabench_plugin_{stem}_{self.sha256[:12]}"

    def describe(self) -> dict[str, str]:
        """The manifest's record of the plugin."""
        out = {"entry": self.entry, "kind": self.kind, "origin": self.origin}
        return {**out, "sha256": self.sha256} if self.kind == FILE else out


#: the plugins of an experiment, as the client found them
Plugins = tuple[Plugin, ...]

#: the plugin modules imported in this process, by module name
_LOADED: dict[str, ModuleType] = {}
#: the entry points loaded in this process (None: not looked for yet)
_ENTRY_POINTS: tuple[Plugin, ...] | None = None


def _drop_registrations(origin: str) -> None:
    """Take what a plugin that failed registered out of the registries."""
    for module, attr in _REGISTRIES:
        registry = getattr(sys.modules.get(module), attr, None)
        if isinstance(registry, dict):
            for name in [n for n, v in registry.items() if origin_of(v) == origin]:
                del registry[name]


def _check_solver_names(plugin: Plugin) -> None:
    """A plugin solver may not take a name the config reserves for a variant."""
    registry = getattr(sys.modules.get("voabench.solvers.plugins"), "PLUGIN_ADAPTERS", {})
    from voabench.config.schema.solvers import SOLVER_VARIANTS

    for name, cls in registry.items():
        if name in SOLVER_VARIANTS and origin_of(cls) == plugin.origin:
            adapter, options = SOLVER_VARIANTS[name]
            raise ValueError(
                f"solver {name!r} of {plugin.origin} clashes with the built-in variant "
                f"{name!r} ({adapter} {options})"
            )


def _named(plugin: Plugin) -> str:
    """The plugin in a message: its entry, an entry point with its distribution."""
    if plugin.kind != ENTRY_POINT:
        return plugin.entry
    return f"{plugin.entry} of {plugin.origin.removeprefix(ENTRY_POINT + ' ')}"


def _import(plugin: Plugin) -> ModuleType:
    """Import ``plugin`` (once per process); what it raises propagates."""
    name = plugin.module_name
    if name in _LOADED:
        return _LOADED[name]
    MODULE_ORIGINS[name] = plugin.origin
    try:
        if plugin.kind == FILE:
            spec = importlib.util.spec_from_loader(name, loader=None, origin=plugin.target)
            assert spec is not None
            module = importlib.util.module_from_spec(spec)
            module.__file__ = plugin.target
            # in sys.modules while it runs: dataclasses and pydantic look their module up
            sys.modules[name] = module
            try:
                exec(compile(plugin.source, plugin.target, "exec"), module.__dict__)
            except BaseException:
                sys.modules.pop(name, None)
                raise
        else:
            module = importlib.import_module(name)
        _check_solver_names(plugin)
    except BaseException:
        _drop_registrations(plugin.origin)
        raise
    _LOADED[name] = module
    return module


def _file_plugin(entry: str, folder: str | None) -> Plugin:
    path = Path(entry).expanduser()
    if not path.is_absolute() and folder is not None:
        path = Path(folder) / path
    path = path.resolve()
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"plugins: {entry}: cannot read the file ({describe(exc)})") from None
    try:
        source = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"plugins: {entry}: not a UTF-8 text file") from None
    sha = hashlib.sha256(data).hexdigest()
    return Plugin(entry, FILE, str(path), str(path), sha, source)


def config_plugins(value: Any, folder: str | None) -> tuple[Plugin, ...]:
    """The ``plugins:`` key of a config read from ``folder`` -> its plugins (not imported)."""
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(e, str) and e for e in value):
        raise ConfigError(
            "plugins: must be a list of module names or paths to .py files, got " + short(value)
        )
    out = []
    for entry in value:
        if entry.endswith(".py") or "/" in entry or "\\" in entry:
            out.append(_file_plugin(entry, folder))
        elif _MODULE_NAME.fullmatch(entry):
            out.append(Plugin(entry, MODULE, entry, entry))
        else:
            raise ConfigError(
                f"plugins: {short(entry)} is neither a module name nor a path to a .py file"
            )
    return tuple(dict.fromkeys(out))


def load(plugins: tuple[Plugin, ...]) -> None:
    """Import ``plugins`` in this process (the client); ConfigError naming the failing entry."""
    for plugin in plugins:
        try:
            _import(plugin)
        except Exception as exc:
            raise ConfigError(f"plugins: {_named(plugin)}: {describe(exc)}") from None


def load_config_plugins(value: Any, folder: str | None) -> tuple[Plugin, ...]:
    """The installed entry points and the ``plugins:`` of a config, imported; ConfigError."""
    own = config_plugins(value, folder)
    found = (*entry_point_plugins(), *own)
    load(own)
    return found


def entry_point_plugins() -> tuple[Plugin, ...]:
    """The entry points of :data:`ENTRY_POINT_GROUP`, imported (once per process)."""
    global _ENTRY_POINTS
    if _ENTRY_POINTS is not None:
        return _ENTRY_POINTS
    found = []
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=_ep_key):
        dist = ep.dist.name if ep.dist is not None else "?"
        found.append(
            Plugin(f"entry point {ep.name}", ENTRY_POINT, ep.module, f"entry point {dist}")
        )
    plugins = tuple(dict.fromkeys(found))
    load(plugins)
    _ENTRY_POINTS = plugins
    return plugins


def _ep_key(ep: importlib.metadata.EntryPoint) -> tuple[str, str]:
    return (ep.name, ep.value)


def forget_entry_points() -> None:
    """Look for the entry points again at the next config (after installing a plugin)."""
    global _ENTRY_POINTS
    _ENTRY_POINTS = None


def load_in_worker(plugins: tuple[Plugin, ...]) -> None:
    """Import the client's plugins in a worker, once per process (a file from the text the
    client shipped); :class:`PluginUnavailable` naming the plugin if one cannot be loaded."""
    for plugin in plugins:
        if plugin.module_name in _LOADED:
            continue
        where = socket.gethostname()
        if plugin.kind == ENTRY_POINT:
            names = {ep.name for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}
            if plugin.entry.removeprefix("entry point ") not in names:
                raise PluginUnavailable(
                    f"plugin {_named(plugin)} is not installed on the worker at {where}: "
                    "install it where the workers run"
                )
        try:
            _import(plugin)
        except Exception as exc:
            raise PluginUnavailable(
                f"plugin {_named(plugin)} cannot be loaded on the worker at {where}: "
                f"{describe(exc)}"
            ) from None


def load_recorded(records: list[dict[str, Any]]) -> None:
    """Import the plugins a manifest lists (to rebuild a report from stored results: a
    plugin's path is needed to read the stored task); ConfigError naming a failing one."""
    entry_point_plugins()
    for record in records:
        kind, origin = record.get("kind"), record.get("origin", "")
        if kind == FILE:
            load(config_plugins([origin], None))
        elif kind == MODULE:
            load(config_plugins([origin], None))


def shipped(work: Any, plugins: tuple[Plugin, ...]) -> tuple[Any, ...]:
    """The arguments that send ``work`` to a worker: itself, or with plugins its pickle and
    the plugins (a worker must load them before it can unpickle what refers to them, such as
    a plugin path's task)."""
    if not plugins:
        return (work,)
    return (pickle.dumps(work, protocol=pickle.HIGHEST_PROTOCOL), plugins)


def received(work: Any, plugins: tuple[Plugin, ...] = ()) -> Any:
    """What :func:`shipped` sent, in the worker: the plugins loaded, then the work unpickled."""
    if not isinstance(work, bytes):
        return work
    load_in_worker(plugins)
    return pickle.loads(work)

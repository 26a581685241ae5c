"""A config file -> the list of scenarios it describes.

The file's top level is a base :class:`~voabench.config.schema.Scenario` plus four file-level
keys: ``name``, ``description``, ``scenarios`` (a list of partial overrides of the base, each
with a ``name``) and ``sweep`` (a mapping from dotted keys such as ``avoidance.d2`` or
``robot.mount`` to lists of values, expanded as a cartesian product). With both, every listed
scenario is swept. Command-line overrides (dotted keys too) are applied last, to every scenario.

Overrides merge into the base key by key; lists are replaced whole. Two rules keep partial
overrides meaningful: a ``task`` with a different ``path`` replaces the base task, and setting
one of ``initial.theta`` / ``initial.theta_pi`` (or ``initial.base`` / ``initial.place_base``)
drops the other.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

from pydantic import ValidationError

from voabench._support.constants import BUILTIN_SCHEMES
from voabench.config.errors import ConfigError, KeyedError, format_validation_error, short
from voabench.config.memory import TICK_BYTES, memory_limit_bytes
from voabench.config.plugins import Plugin, load_config_plugins
from voabench.config.sample import Sample
from voabench.config.schema import UNION_TAGS, Scenario, SolverSpec, known_keys, solver_entries
from voabench.config.schema.files import folder_context
from voabench.config.schema.schemes import select_schemes
from voabench.errors import UnknownName
from voabench.obstacles.shapes import cloud_file

FILE_KEYS = ("name", "description", "scenarios", "sweep", "sample", "plugins")

#: a config name (the default output directory's name): letters, digits, ``_ . + -``, not
#: starting with a dot, so that it can never name a parent, the current directory or a path
NAME_PATTERN = re.compile(r"[A-Za-z0-9_+-][A-Za-z0-9_.+-]{0,127}")


def check_name(name: Any, key: str = "name") -> str:
    """``name`` if it is usable as a directory name (see :data:`NAME_PATTERN`), else ConfigError."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError(
            f"{key}: must be a non-empty string without '/' or control characters: 1-128 "
            f"letters, digits or '_ . + -', not starting with '.', got {short(name)}"
        )
    return name


#: sampled scenes validated by ``validate`` (all of them up to this many scenes in all)
VALIDATE_ALL_UP_TO = 20_000
#: otherwise the first scenes of each sweep point; a later scene whose draws the schema
#: rejects becomes a failed run with the reason
VALIDATE_FIRST = 1_000


class SampledScenarios(Sequence[Scenario]):
    """The scenes of a ``sample:``, generated on demand: ``n`` per template (sweep point),
    template-major. Scene ``k`` is template ``k // n`` with the draws of scene ``k % n``."""

    def __init__(
        self,
        templates: tuple[Scenario, ...],
        data: tuple[dict[str, Any], ...],
        sample: Sample,
        overrides: Mapping[str, Any],
        single: bool,
        folder: str | None = None,
    ) -> None:
        self.templates = templates
        self._data = data
        self.sample = sample
        self._overrides = dict(overrides)
        self._single = single
        self._folder = folder

    def __len__(self) -> int:
        return len(self.templates) * self.sample.n

    def name(self, k: int) -> str:
        t, i = divmod(k, self.sample.n)
        label = self.sample.name(i)
        return label if self._single else f"{self.templates[t].name}:{label}"

    def columns(self, k: int) -> dict[str, Any]:
        """Summary columns of scene ``k``: its sample index and drawn values."""
        return self.sample.columns(k % self.sample.n)

    def build(self, k: int) -> Scenario:
        """Scene ``k`` validated; ConfigError naming the scene if its draws are invalid."""
        if not 0 <= k < len(self):
            raise IndexError(k)
        t, i = divmod(k, self.sample.n)
        data = copy.deepcopy(self._data[t])
        for key, value in self.sample.draws(i).items():
            set_dotted(data, key, copy.deepcopy(value))
        _apply_overrides(data, self._overrides)
        return _validate(data, self.name(k), f"scenario '{self.name(k)}'", self._folder)

    @overload
    def __getitem__(self, k: int) -> Scenario: ...
    @overload
    def __getitem__(self, k: slice) -> list[Scenario]: ...
    def __getitem__(self, k: int | slice) -> Scenario | list[Scenario]:
        if isinstance(k, slice):
            return [self.build(j) for j in range(*k.indices(len(self)))]
        return self.build(k if k >= 0 else k + len(self))

    def __iter__(self) -> Iterator[Scenario]:
        for k in range(len(self)):
            yield self.build(k)


_EXCLUSIVE = (("theta", "theta_pi"), ("base", "place_base"))


@dataclass(frozen=True)
class Experiment:
    """A validated config: its scenarios in order, and where it came from."""

    name: str
    description: str
    source: str
    raw: dict[str, Any]
    scenarios: Sequence[Scenario]
    overrides: dict[str, Any] = field(default_factory=dict)
    #: the plugins loaded for it (entry points and its ``plugins:``), for the workers
    plugins: tuple[Plugin, ...] = ()

    @property
    def sample(self) -> Sample | None:
        """The ``sample:`` of the config, or None."""
        return self.scenarios.sample if isinstance(self.scenarios, SampledScenarios) else None

    @property
    def templates(self) -> Sequence[Scenario]:
        """The scenarios before any draw (the scenarios themselves without ``sample:``)."""
        if isinstance(self.scenarios, SampledScenarios):
            return self.scenarios.templates
        return self.scenarios

    def resolved(self) -> dict[str, Any]:
        """Everything that determines the runs, as plain JSON-able data (with ``sample:``,
        the scenarios before the draws and the sample that draws them)."""
        out: dict[str, Any] = {
            "name": self.name,
            "scenarios": [s.model_dump(mode="json") for s in self.templates],
        }
        if self.sample is not None:
            out["sample"] = self.sample.describe()
        inputs = self.inputs()
        if inputs:
            out["inputs"] = inputs
        if self.plugins:
            out["plugins"] = [p.origin for p in self.plugins]
        return out

    def plugin_inputs(self) -> dict[str, str]:
        """SHA-256 of every plugin file, by its absolute path."""
        return {p.target: p.sha256 for p in self.plugins if p.sha256}

    def inputs(self) -> dict[str, str]:
        """SHA-256 of every file the runs read, by path as the config gives it: the files of
        the scenarios, with ``sample:`` every point-cloud file a scene can draw, and every
        plugin file."""
        out: dict[str, str] = {}
        for s in self.templates:
            out.update(s.input_files())
        for v in self.sample.variables if self.sample is not None else ():
            if v.key == "point_cloud.file":
                files = list(v.choices)
            elif v.key == "point_cloud":
                files = [c.get("file") for c in v.choices if isinstance(c, dict)]
            else:
                continue
            for f in files:
                try:
                    out[f] = cloud_file(f).sha256
                except (TypeError, ValueError):  # a scene drawing it fails, naming the file
                    pass
        out.update(self.plugin_inputs())
        return dict(sorted(out.items()))

    @property
    def hash(self) -> str:
        """SHA-256 of :meth:`resolved` in canonical JSON."""
        return canonical_hash(self.resolved())

    @property
    def n_runs(self) -> int:
        per = self.sample.n if self.sample is not None else 1
        return per * sum(
            len(s.schemes) * len(s.solvers) * len(s.seeds) * s.repeat for s in self.templates
        )


def canonical_hash(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


# --- dotted keys and merging ------------------------------------------------------------------


def _parts(key: str) -> list[str | int]:
    return [int(p) if p.isdigit() else p for p in key.split(".")]


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``data[a][b]...`` for ``key = "a.b..."`` (integers index lists), creating mappings."""
    parts = _parts(key)
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ConfigError(f"{key}: no entry {part} to set (give the whole list)")
            if i == 1 and parts[0] == "obstacles" and isinstance(node[part], list):
                node[part] = {"position": node[part]}  # [x, y, z] is {position: [x, y, z]}
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise ConfigError(f"{key}: cannot set '{part}' inside a {type(node).__name__}")
        if not isinstance(node.get(part), dict | list):
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
        if part == "task" and not isinstance(nxt, int) and isinstance(node, dict):
            node.setdefault("path", "circle")
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ConfigError(f"{key}: no entry {last} to set (give the whole list)")
        node[last] = value
    elif isinstance(node, dict):
        _assign(node, parts[-2] if len(parts) > 1 else None, last, value)
    else:
        raise ConfigError(f"{key}: cannot set a key inside {type(node).__name__}")


def _assign(node: dict[str, Any], parent: Any, key: str, value: Any) -> None:
    if parent == "initial":
        for group in _EXCLUSIVE:
            if key in group:
                for other in group:
                    if other != key:
                        node.pop(other, None)
    node[key] = value


def merge(
    base: dict[str, Any], override: Mapping[str, Any], parent: str | None = None
) -> dict[str, Any]:
    """``base`` with ``override`` merged in (see the module docstring for the rules)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key == "task" and isinstance(value, dict) and isinstance(out.get("task"), dict):
            if value.get("path", out["task"].get("path", "circle")) != out["task"].get(
                "path", "circle"
            ):
                out["task"] = copy.deepcopy(value)
                continue
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value, key)
        else:
            _assign(out, parent, key, copy.deepcopy(value))
    return out


# --- expansion ------------------------------------------------------------------------------


def _control(text: str) -> bool:
    """Whether ``text`` holds a control character (a NUL byte cannot be in a file name)."""
    return any(ord(c) < 32 or ord(c) == 127 for c in text)


def _label(value: Any, index: int) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float | str) and value is not None:
        return str(value)
    return f"#{index}"


def _sweep_points(sweep: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    axes = []
    for key, values in sweep.items():
        if not isinstance(key, str) or not key:
            raise ConfigError(f"sweep: keys must be dotted config keys, got {short(key)}")
        head = key.split(".")[0]
        if head not in Scenario.model_fields or head == "name":
            raise ConfigError(f"sweep: unknown key '{key}'")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"sweep.{key}: must be a non-empty list of values")
        axes.append([(f"{key}={_label(v, i)}", key, v) for i, v in enumerate(values)])
    points = []
    for combo in itertools.product(*axes):
        name = ",".join(label for label, _, _ in combo)
        points.append((name, {key: value for _, key, value in combo}))
    return points


def config_folder(source: str) -> str | None:
    """The folder a config's relative file keys are read from: the config file's own (an
    embedded config's is the package's config folder; None: the working directory)."""
    if source.startswith("embedded:"):
        from importlib import resources

        return str(resources.files("voabench.configs"))
    return str(Path(source).resolve().parent) if source else None


def _validate(raw: dict[str, Any], name: str, where: str, folder: str | None = None) -> Scenario:
    data = dict(raw)
    data["name"] = name
    try:
        return Scenario.model_validate(data, context=folder_context(folder))
    except ValidationError as exc:
        line = format_validation_error(exc, known_keys(), union_tags=UNION_TAGS)
        raise ConfigError(f"{where}: {line}" if where else line) from None
    except KeyedError as exc:
        raise ConfigError(f"{where}: {exc}" if where else str(exc)) from None


def check_schemes(scenario: Scenario, where: str = "") -> None:
    """Every scheme must be known and take its parameters; a Python scheme's rows must pass a
    probe pair with them (:func:`~voabench.schemes.plugin.probe_rows`), and it runs in the
    Python loop only. The registry imports the compiled core, the schema does not."""
    if all(s.scheme in BUILTIN_SCHEMES and not s.params for s in scenario.schemes):
        return  # nothing to check: the built-in schemes, without the compiled core they import
    from voabench.schemes import SCHEMES
    from voabench.schemes.plugin import is_python_scheme, probe_rows, scheme_params

    prefix = f"{where}: " if where else ""
    n = scenario.robot.n_arm() + scenario.robot.n_base()
    for spec in scenario.schemes:
        cls = SCHEMES.get(spec.scheme)
        if cls is None:
            key = "schemes" if spec.scheme == spec.name else f"schemes.{spec.name}.scheme"
            raise UnknownName("scheme", spec.scheme, SCHEMES, where=f"{prefix}{key}")
        key = f"{prefix}schemes.{spec.name}"
        if not is_python_scheme(cls):
            if spec.params:
                raise ConfigError(
                    f"{key}: unknown parameter {short(next(iter(spec.params)))} (the built-in "
                    f"scheme {spec.scheme!r} takes none)"
                )
            continue
        if scenario.control.loop == "compiled":
            raise ConfigError(
                f"{prefix}control.loop: compiled cannot run the Python scheme {spec.name!r} "
                "(its rows are Python calls); use auto or python"
            )
        if scenario.avoidance.nu_mode == "latched":
            raise ConfigError(
                f"{prefix}avoidance.nu_mode: 'latched' is not available with the Python scheme "
                f"{spec.name!r}"
            )
        params = scheme_params(cls, spec.params, where=key)
        probe = (cls, repr(sorted(params.items())), n)
        if probe not in _PROBED:
            probe_rows(cls, params, n)
            _PROBED.add(probe)


#: (scheme class, parameters' hash, decision variables) already probed in this process
_PROBED: set[tuple[type, str, int]] = set()


def check_registries(scenario: Scenario, where: str = "") -> None:
    """Every scheme must be known (:func:`check_schemes`); every solver (and the replay
    reference) must be installed and accept its options. The registries import the compiled
    core, the schema does not; a config of built-in schemes and of solvers without options is
    checked without it."""
    from voabench import solvers as registry

    prefix = f"{where}: " if where else ""
    check_schemes(scenario, where)
    specs: list[tuple[str, SolverSpec]] = [("solvers", s) for s in scenario.solvers]
    if scenario.mode == "replay":
        specs.append(("reference", scenario.reference))
    for key, spec in specs:
        if not registry.is_installed(spec.solver):
            try:
                registry.adapter_class(spec.solver)
            except ValueError as exc:
                raise ConfigError(f"{prefix}{key}: {exc}") from None
        try:
            registry.check_adapter(spec.solver, scenario.solver_accuracy(spec), **spec.options)
        except (TypeError, ValueError) as exc:
            label = f"{key}.{spec.name}" if key == "solvers" else key
            raise ConfigError(f"{prefix}{label}: {exc}") from None


def check_stored_memory(scenarios: list[Scenario]) -> None:
    """The stored ticks of every run are assembled into one table: refuse an experiment whose
    table would not fit the memory limit (each run alone is checked by the schema)."""
    stored = sum(
        (s.n_ticks // s.ticks_every + 1 if s.ticks_every else 0)  # 0: no tick is stored
        * len(s.schemes)
        * len(s.solvers)
        * len(s.seeds)
        * s.repeat
        for s in scenarios
    )
    need = stored * TICK_BYTES
    limit = memory_limit_bytes(scenarios[0].memory_limit_gb) if scenarios else need
    if need > limit:
        raise ConfigError(
            f"ticks_every: the runs store {stored:.3g} ticks in all, about {need / 1e9:.3g} GB "
            f"of memory to assemble, over the limit of {limit / 1e9:.3g} GB (key "
            "memory_limit_gb); store fewer ticks (ticks_every) or run fewer at once"
        )


def select_solvers(raw_solvers: Any, names: list[str]) -> list[Any]:
    """The ``--solvers`` override: keep a listed variant's options, else use the bare name."""
    try:
        entries = solver_entries(raw_solvers) if raw_solvers is not None else []
    except KeyedError:
        entries = []
    by_name = {e["name"]: e for e in entries if isinstance(e, dict) and "name" in e}
    return [by_name.get(n, n) for n in names]


def expand(
    raw: Mapping[str, Any],
    default_name: str,
    source: str = "",
    overrides: Mapping[str, Any] | None = None,
) -> Experiment:
    """Validate ``raw`` (a config file's mapping) into an :class:`Experiment`.

    ``overrides`` maps dotted keys to values, applied to every scenario; the keys ``solvers``
    and ``schemes`` take a list of names (see :func:`select_solvers`, :func:`select_schemes`).
    Raises :class:`ConfigError`.
    """
    raw = dict(raw)
    name = check_name(raw.get("name", default_name))
    folder = config_folder(source)
    # first: a plugin's solvers, schemes and paths are names the rest may use
    plugins = load_config_plugins(raw.get("plugins"), folder)
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description: must be a string")
    scenarios_raw = raw.get("scenarios")
    sweep = raw.get("sweep")
    sample = Sample.parse(raw["sample"]) if "sample" in raw else None
    base = {k: v for k, v in raw.items() if k not in FILE_KEYS}

    listed: list[tuple[str, dict[str, Any]]] = []
    if scenarios_raw is None:
        listed.append(("base", {}))
    else:
        if not isinstance(scenarios_raw, list) or not scenarios_raw:
            raise ConfigError(
                "scenarios: must be a non-empty list of partial configs, each with a name"
            )
        for i, item in enumerate(scenarios_raw):
            if not isinstance(item, dict) or not isinstance(item.get("name"), str):
                raise ConfigError(f"scenarios[{i}]: must be a mapping with a name")
            for key in ("scenarios", "sweep", "description"):
                if key in item:
                    raise ConfigError(f"scenarios[{i}].{key}: only allowed at the top level")
            listed.append((item["name"], {k: v for k, v in item.items() if k != "name"}))
    points: list[tuple[str, dict[str, Any]]] = [("", {})]
    if sweep is not None:
        if not isinstance(sweep, dict) or not sweep:
            raise ConfigError("sweep: must be a mapping from dotted keys to lists of values")
        points = _sweep_points(sweep)
    if sample is not None:
        sample.check_keys(sweep if isinstance(sweep, dict) else ())

    scenarios: list[Scenario] = []
    template_data: list[dict[str, Any]] = []
    checked: set[tuple[Any, ...]] = set()
    for scen_name, override in listed:
        merged = merge(base, override)
        for point_name, assignments in points:
            if not point_name:
                full_name = scen_name
            elif scenarios_raw is None:
                full_name = point_name
            else:
                full_name = f"{scen_name}:{point_name}"
            if not full_name.strip() or "/" in full_name or _control(full_name):
                raise ConfigError(
                    f"scenarios: {short(full_name)} is not a usable name "
                    "(no '/', no control characters, not empty)"
                )
            data = copy.deepcopy(merged)
            for key, value in assignments.items():
                set_dotted(data, key, copy.deepcopy(value))
            template_data.append(copy.deepcopy(data))
            _apply_overrides(data, overrides or {})
            where = (
                ""
                if full_name == "base" and len(listed) * len(points) == 1
                else f"scenario '{full_name}'"
            )
            scenario = _validate(data, full_name, where, folder)
            solver_key = (
                tuple(repr(x) for x in scenario.schemes),
                scenario.control.loop,
                scenario.avoidance.nu_mode,
                scenario.robot.n_arm() + scenario.robot.n_base(),
                tuple(repr(x) for x in scenario.solvers),
                scenario.accuracy,
                scenario.mode,
                repr(scenario.reference),
            )
            if solver_key not in checked:  # adapters are built once per distinct matrix
                check_registries(scenario, where)
                checked.add(solver_key)
            scenarios.append(scenario)
    dup = first_duplicate(s.name for s in scenarios)
    if dup is not None:
        raise ConfigError(f"scenarios: duplicate name {short(dup)}")
    check_stored_memory(scenarios)
    result: Sequence[Scenario] = tuple(scenarios)
    if sample is not None:
        sampled = SampledScenarios(
            tuple(scenarios),
            tuple(template_data),
            sample,
            overrides or {},
            single=len(scenarios) == 1 and scenarios_raw is None and sweep is None,
            folder=folder,
        )
        first = sample.n if len(sampled) <= VALIDATE_ALL_UP_TO else VALIDATE_FIRST
        for t in range(len(scenarios)):
            for i in range(min(first, sample.n)):
                sampled.build(t * sample.n + i)
        result = sampled
    return Experiment(
        name=name,
        description=description,
        source=source,
        raw=dict(raw),
        scenarios=result,
        overrides=dict(overrides or {}),
        plugins=plugins,
    )


def first_duplicate(names: Iterator[str] | Sequence[str]) -> str | None:
    """The first name seen twice (O(N)), or None."""
    seen: set[str] = set()
    for n in names:
        if n in seen:
            return n
        seen.add(n)
    return None


def _apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    for key, value in overrides.items():
        if key == "solvers":
            data["solvers"] = select_solvers(data.get("solvers"), list(value))
        elif key == "schemes":
            data["schemes"] = select_schemes(data.get("schemes"), list(value))
        else:
            set_dotted(data, key, copy.deepcopy(value))

"""Reading a config: a YAML file, or the name of a config embedded in the package.

``CONFIG`` on the command line is a path to a YAML file or the name of one of the configs
shipped in ``voabench/configs/`` (``quick``, ``paper_circle``, ...), so ``voabench run quick``
works without a checkout. The YAML is read with two strictnesses beyond PyYAML's safe loader:
a key given twice in one mapping is an error, and ``1e-3`` (exponent without a dot) is a
number, not a string.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from voabench.config.errors import ConfigError
from voabench.config.expand import Experiment, check_name, expand, first_duplicate

EMBEDDED_PACKAGE = "voabench.configs"


class _StrictLoader(yaml.SafeLoader):
    """Safe loader that rejects duplicate keys and reads 1e-3 as a float."""


def _mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} given twice (line {mark.line + 1})", mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def embedded_names() -> list[str]:
    """Names of the configs shipped with the package."""
    root = resources.files(EMBEDDED_PACKAGE)
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def read_text(config: str) -> tuple[str, str, str]:
    """``(text, source, stem)`` of a config path or embedded name; ConfigError if neither."""
    path = Path(config)
    if path.is_file():
        try:
            return path.read_text(encoding="utf-8"), str(path), path.stem
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{config}: cannot read the file ({exc})") from None
    if path.exists():
        raise ConfigError(f"{config}: not a file")
    name = path.name[:-5] if path.name.endswith(".yaml") else path.name
    if path.parent == Path(".") and name in embedded_names():
        text = (
            resources.files(EMBEDDED_PACKAGE).joinpath(f"{name}.yaml").read_text(encoding="utf-8")
        )
        return text, f"embedded:{name}", name
    raise ConfigError(
        f"{config}: no such file, and no embedded config of that name "
        f"(embedded: {', '.join(embedded_names())})"
    )


def parse_yaml(text: str, source: str) -> dict[str, Any]:
    """The top-level mapping of a YAML text; ConfigError naming the line of a syntax error."""
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = exc.problem or exc.context or "invalid YAML"
        raise ConfigError(f"{source}: YAML error{where}: {what}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: YAML error: {str(exc).splitlines()[0]}") from None
    if data is None or data == {}:
        raise ConfigError(
            f"{source}: the config is empty; give at least a name (an empty config would run "
            "the paper's whole default experiment)"
        )
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: the top level must be a mapping of config keys, got {type(data).__name__}"
        )
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise ConfigError(f"{source}: keys must be strings, got {bad[0]!r}")
    return data


#: keys a config that includes others may have
INCLUDE_KEYS = ("name", "description", "include")


def load_experiment(
    config: str, overrides: Mapping[str, Any] | None = None, _seen: tuple[str, ...] = ()
) -> Experiment:
    """Read, validate and expand ``config`` (a path or an embedded name).

    A config with an ``include:`` list (paths relative to it, or embedded names) runs the
    scenarios of every listed config, each renamed ``<config name>`` (or
    ``<config name>:<scenario>`` where the included config has several); ``overrides`` apply
    to all of them.
    """
    text, source, stem = read_text(config)
    raw = parse_yaml(text, source)
    if "include" not in raw:
        return expand(raw, stem, source, overrides)
    extra = sorted(set(raw) - set(INCLUDE_KEYS))
    if extra:
        raise ConfigError(f"{source}: a config with include: takes no other key, got '{extra[0]}'")
    items = raw["include"]
    if not isinstance(items, list) or not items or not all(isinstance(i, str) for i in items):
        raise ConfigError(f"{source}: include: must be a non-empty list of config names or paths")
    name = check_name(raw.get("name", stem))
    description = raw.get("description", "")
    here = Path(source).parent if not source.startswith("embedded:") else None
    scenarios = []
    included = {}
    for item in items:
        target = str(here / item) if here is not None and (here / item).is_file() else item
        if target in _seen or target == config:
            raise ConfigError(f"{source}: include: {item} includes itself")
        try:
            sub = load_experiment(target, overrides, (*_seen, config))
        except ConfigError as exc:
            raise ConfigError(f"{source}: include {item}: {exc}") from None
        if sub.sample is not None:
            raise ConfigError(f"{source}: include {item}: a config with sample: runs on its own")
        included[sub.name] = sub.raw
        for scen in sub.scenarios:
            label = sub.name if len(sub.scenarios) == 1 else f"{sub.name}:{scen.name}"
            scenarios.append(scen.model_copy(update={"name": label}))
    dup = first_duplicate([s.name for s in scenarios])
    if dup is not None:
        raise ConfigError(f"{source}: include: two scenarios named {dup!r}")
    return Experiment(
        name,
        description,
        source,
        {**raw, "included": included},
        tuple(scenarios),
        dict(overrides or {}),
    )

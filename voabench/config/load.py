"""Reading a config: a YAML file, or the name of a config embedded in the package.

``CONFIG`` on the command line is a path to a YAML file or the name of one of the configs
shipped in ``voabench/configs/`` (``quick``, ``paper_circle``, ...), so ``voabench run quick``
works without a checkout. The YAML is read with PyYAML's safe loader (on libyaml where PyYAML
has it) and stricter: a key given twice in one mapping is an error, ``1e-3`` (exponent without
a dot) is a number, not a string, and the file's size, its nesting and what its aliases expand
to are limited (:data:`MAX_CONFIG_BYTES`, :data:`MAX_DEPTH`, :data:`MAX_NODES`). Merge keys
(``<<: *base``) are read as YAML 1.1 defines them.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from voabench.config.errors import ConfigError, short
from voabench.config.expand import Experiment, check_name, config_folder, expand, first_duplicate
from voabench.config.plugins import load_config_plugins
from voabench.errors import first_line

EMBEDDED_PACKAGE = "voabench.configs"


#: largest config file read [bytes]: listed obstacles are evaluated for every link on every
#: tick, so a config this large (some 150,000 listed obstacles) is a point cloud in disguise;
#: parsing and validating it would take minutes (a ``point_cloud:`` file loads in milliseconds)
MAX_CONFIG_BYTES = 5_000_000
#: deepest nesting of mappings and lists (the top-level mapping is level 1): the deepest
#: config key path has 8 (scenarios, obstacles, motion, points, a point); deeper YAML is a
#: mistake or an attack, and would exhaust Python's recursion limit further on
MAX_DEPTH = 100
#: largest number of YAML nodes a config may expand to through aliases (each use of an alias
#: counts its whole value): a few lines of nested aliases otherwise expand to billions
MAX_NODES = 1_000_000

MERGE_TAG = "tag:yaml.org,2002:merge"
_TOO_DEEP = f"nesting too deep (limit {MAX_DEPTH})"


class _PureStrictLoader(yaml.SafeLoader):
    """Safe loader on PyYAML's pure-Python parser (used where PyYAML was built without
    libyaml)."""

    _depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        # the pure-Python composer recurses once per level: stop before Python's own limit
        # (levels count mappings and lists, as in _check_tree; an alias is measured there)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH and not self.check_event(yaml.ScalarEvent, yaml.AliasEvent):
                raise yaml.composer.ComposerError(
                    None, None, _TOO_DEEP, self.peek_event().start_mark
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


#: the loaders configs can be read with, the first one used: libyaml's parser where PyYAML
#: has it (several times faster; it stops at 1000 levels of nesting itself)
STRICT_LOADERS: tuple[type[Any], ...] = (_PureStrictLoader,)
if getattr(yaml, "CSafeLoader", None) is not None:

    class _CStrictLoader(yaml.CSafeLoader):  # type: ignore[misc, name-defined]
        """Safe loader on libyaml's parser."""

    STRICT_LOADERS = (_CStrictLoader, _PureStrictLoader)

for _loader in STRICT_LOADERS:
    _loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )


_STR_TAG = "tag:yaml.org,2002:str"


def _children(node: yaml.Node) -> list[yaml.Node]:
    """The mappings and lists directly inside ``node`` (its scalars left out)."""
    if isinstance(node, yaml.SequenceNode):
        items = node.value
    elif isinstance(node, yaml.MappingNode):
        items = [n for pair in node.value for n in pair]
    else:
        return []
    return [c for c in items if c.__class__ is not yaml.ScalarNode]


def _n_scalars(node: yaml.Node) -> int:
    if isinstance(node, yaml.SequenceNode):
        return sum(c.__class__ is yaml.ScalarNode for c in node.value)
    if isinstance(node, yaml.MappingNode):
        return sum(c.__class__ is yaml.ScalarNode for pair in node.value for c in pair)
    return 0


def _fail(problem: str, node: yaml.Node) -> None:
    raise yaml.constructor.ConstructorError(None, None, problem, node.start_mark)


def _check_keys(loader: Any, node: yaml.MappingNode) -> None:
    """A key given twice in one mapping is an error (merged keys, ``<<``, may be overridden)."""
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.__class__ is not yaml.ScalarNode or key_node.tag == MERGE_TAG:
            continue  # a non-scalar key is unhashable: PyYAML's constructor names it
        key = key_node.value if key_node.tag == _STR_TAG else loader.construct_object(key_node)
        if key in seen:
            mark = key_node.start_mark
            _fail(f"key {short(key)} given twice (line {mark.line + 1})", key_node)
        seen.add(key)


def _check_tree(loader: Any, root: yaml.Node) -> None:
    """Duplicate keys and depth of a document without aliases (every node is visited once)."""
    stack = [(root, 1)]
    while stack:
        node, level = stack.pop()
        if level > MAX_DEPTH:
            _fail(_TOO_DEEP, node)
        if isinstance(node, yaml.MappingNode):
            _check_keys(loader, node)
        stack.extend((c, level + 1) for c in _children(node))


def _check_graph(loader: Any, root: yaml.Node) -> None:
    """Duplicate keys, depth and expanded size of a document with aliases: one pass over its
    distinct nodes (an alias's value is measured once, and counted at every use)."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            children = _children(node)
            n = _n_scalars(node)
            size[key] = 1 + n + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            open_.discard(key)
            if depth[key] > MAX_DEPTH:
                _fail(_TOO_DEEP, node)
            if size[key] > MAX_NODES:
                _fail(f"alias expansion exceeds {MAX_NODES:,} nodes", node)
            continue
        if key in size:
            continue
        if key in open_:
            _fail("an alias refers to a mapping or list that contains it", node)
        open_.add(key)
        if isinstance(node, yaml.MappingNode):
            _check_keys(loader, node)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in size)


def _load(text: str, loader_class: type[Any]) -> Any:
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        # the checks run on the composed nodes, before any value is built; without an alias
        # (no '*' in the text) the document is a tree and its size is bounded by the file's
        (_check_graph if "*" in text else _check_tree)(loader, node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def embedded_names() -> list[str]:
    """Names of the configs shipped with the package."""
    root = resources.files(EMBEDDED_PACKAGE)
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def _too_large(source: str, n_bytes: int) -> str:
    return (
        f"{source}: the config is {n_bytes / 1e6:.3g} MB, over the limit of "
        f"{MAX_CONFIG_BYTES / 1e6:g} MB; give a large obstacle set as a point_cloud: file "
        "(.npy or .parquet)"
    )


def read_text(config: str) -> tuple[str, str, str]:
    """``(text, source, stem)`` of a config path or embedded name; ConfigError if neither."""
    path = Path(config)
    if path.is_file():
        try:
            n_bytes = path.stat().st_size
            if n_bytes > MAX_CONFIG_BYTES:
                raise ConfigError(_too_large(str(path), n_bytes))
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


def parse_yaml(text: str, source: str, loader: type[Any] | None = None) -> dict[str, Any]:
    """The top-level mapping of a YAML text; ConfigError naming the line of a syntax error.

    Strict beyond PyYAML's safe loader: a key given twice in one mapping, nesting deeper than
    :data:`MAX_DEPTH` and aliases expanding past :data:`MAX_NODES` are errors; ``1e-3`` is a
    float; merge keys (``<<: *base``) are read. ``loader`` picks one of :data:`STRICT_LOADERS`.
    """
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(_too_large(source, len(text)))
    try:
        data = _load(text, loader or STRICT_LOADERS[0])
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = exc.problem or exc.context or "invalid YAML"
        if "nesting depth" in what:  # libyaml's own limit, above ours
            what = _TOO_DEEP
        if what == _TOO_DEEP:
            where = ""
        raise ConfigError(f"{source}: YAML error{where}: {what}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: YAML error: {first_line(exc)}") from None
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
        raise ConfigError(f"{source}: keys must be strings, got {short(bad[0])}")
    return data


def _identity(config: str) -> str:
    """What ``config`` (a path or an embedded name) reads, whatever way the path is spelled."""
    path = Path(config)
    if path.is_file():
        return str(path.resolve())
    return f"embedded:{path.name.removesuffix('.yaml')}" if path.parent == Path(".") else config


#: keys a config that includes others may have
INCLUDE_KEYS = ("name", "description", "include", "plugins")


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
    plugins = list(load_config_plugins(raw.get("plugins"), config_folder(source)))
    me = _identity(config)
    scenarios = []
    included = {}
    for item in items:
        target = str(here / item) if here is not None and (here / item).is_file() else item
        if _identity(target) == me:
            raise ConfigError(f"{source}: include: {item} includes itself")
        if _identity(target) in _seen:
            raise ConfigError(f"{source}: include: {item} closes an include cycle")
        try:
            sub = load_experiment(target, overrides, (*_seen, me))
        except ConfigError as exc:
            raise ConfigError(f"{source}: include {item}: {exc}") from None
        if sub.sample is not None:
            raise ConfigError(f"{source}: include {item}: a config with sample: runs on its own")
        included[sub.name] = sub.raw
        plugins.extend(p for p in sub.plugins if p not in plugins)
        for scen in sub.scenarios:
            label = sub.name if len(sub.scenarios) == 1 else f"{sub.name}:{scen.name}"
            scenarios.append(scen.model_copy(update={"name": label}))
    dup = first_duplicate([s.name for s in scenarios])
    if dup is not None:
        raise ConfigError(f"{source}: include: two scenarios named {short(dup)}")
    return Experiment(
        name,
        description,
        source,
        {**raw, "included": included},
        tuple(scenarios),
        dict(overrides or {}),
        tuple(plugins),
    )

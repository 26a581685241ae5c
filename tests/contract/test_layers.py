"""The package's layers: no import cycle, no upward import, and a config loads no compiled code.

Imports are read from the source with :mod:`ast`, function-local ones included (an import
deferred into a function still ties the modules together). Importing ``a.b.c`` from outside the
package ``a.b`` also runs ``a/b/__init__.py``, so that counts as an import of ``a.b`` too.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import REPO_ROOT

ROOT = REPO_ROOT
PACKAGE = ROOT / "voabench"

#: rank of each folder (and root module) of the package, by its name. A module may import a
#: module of its own folder, or one of a lower rank; never one of a higher rank, nor one of
#: another folder of the same rank (siblings stay independent: the harness runs, the reporting
#: modules read). The package root (``voabench/__init__.py``) holds the version, below every
#: layer; its public API is imported lazily, on first attribute access, so its edges are not
#: import-time edges and the graph leaves them out (a test checks it imports nothing eagerly).
LAYERS: dict[str, int] = {
    "errors": 0,
    "_support": 0,
    "kernel": 1,
    "results": 1,
    "configs": 1,
    "robot": 2,
    "obstacles": 2,
    "tasks": 2,
    "solvers": 2,
    "schemes": 3,
    "sim": 4,
    "config": 4,
    "plugins": 4,
    "harness": 5,
    "reporting": 5,
    "workflows": 6,
    "testing": 6,
    "cli": 7,
    "__main__": 8,
}


def module_files() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _package_of(module: str, path: Path) -> str:
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def imports_of(module: str, path: Path, modules: set[str]) -> set[str]:
    """The voabench modules ``module`` imports, anywhere in its source."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = _package_of(module, path)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in modules]
            # ``from pkg import submodule`` needs the submodule; any other name needs pkg
            targets = subs if len(subs) == len(node.names) else [target, *subs]
        else:
            continue
        for t in targets:
            if t.split(".")[0] != "voabench":
                continue
            while t not in modules:  # ``import voabench.x.y`` where y is an attribute
                t = t.rpartition(".")[0]
            found.add(t)
            # entering a package from outside runs its __init__ (and its parents')
            parent = t.rpartition(".")[0]
            while parent and not (module == parent or module.startswith(parent + ".")):
                found.add(parent)
                parent = parent.rpartition(".")[0]
    found.discard(module)
    return found


def import_graph() -> dict[str, set[str]]:
    files = module_files()
    names = set(files)
    graph = {m: imports_of(m, p, names) for m, p in files.items()}
    graph["voabench"] = set()  # the lazy public API (see LAYERS)
    return graph


def layer_of(module: str) -> tuple[int, str]:
    """(rank, folder) of a module: its folder's rank, by the folder's name."""
    if module == "voabench":
        return (-1, "")
    folder = module.split(".")[1]
    return (LAYERS[folder], folder)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for a, targets in sorted(graph.items()):
        ra, ga = layer_of(a)
        for b in sorted(targets):
            rb, gb = layer_of(b)
            if ga != gb and rb >= ra:
                bad.append(f"{a} -> {b}")
    return bad


def test_every_module_has_a_layer() -> None:
    missing = []
    for m in import_graph():
        try:
            layer_of(m)
        except KeyError:
            missing.append(m)
    assert missing == [], f"place these in tests/contract/test_layers.py LAYERS: {missing}"


def test_no_import_cycle() -> None:
    assert cycles(import_graph()) == []


def test_no_upward_or_sideways_import() -> None:
    assert upward_imports(import_graph()) == []


def test_harness_does_not_import_reporting_and_reporting_does_not_import_harness() -> None:
    graph = import_graph()
    reporting = {
        "voabench.reporting.markdown",
        "voabench.reporting.figures",
        "voabench.reporting.manifest",
    }
    harness_out = {b for a, bs in graph.items() if a.startswith("voabench.harness") for b in bs}
    assert harness_out & reporting == set()
    reporting_out = {b for a in reporting for b in graph[a]}
    assert {b for b in reporting_out if b.startswith("voabench.harness")} == set()


def test_no_module_imports_a_private_name_of_another_module() -> None:
    files = module_files()
    bad = []
    for m, path in files.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                # a private module (``solvers._common``) serves its package; a private name
                # inside a module serves that module only
                for a in node.names:
                    private = a.name.startswith("_") and not a.name.startswith("__")
                    if private and f"{node.module}.{a.name}" not in files:
                        bad.append(f"{m}: {node.module}.{a.name}")
    assert bad == []


def test_the_checks_see_a_cycle_and_an_upward_import() -> None:
    # the detectors themselves, on a graph with one of each
    graph = {
        "voabench.harness.runner": {"voabench.reporting.figures"},
        "voabench.reporting.figures": {"voabench.harness.scene"},
        "voabench.harness.scene": {"voabench.harness.runner"},
    }
    assert cycles(graph) == [sorted(graph)]
    assert upward_imports(graph) == [
        "voabench.harness.runner -> voabench.reporting.figures",
        "voabench.reporting.figures -> voabench.harness.scene",
    ]


def test_the_reader_sees_function_local_and_package_imports(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text(
        "def f():\n    from voabench.harness.scene import build_path\n"
        "    from voabench.schemes import voa\n",
        encoding="utf-8",
    )
    names = {"voabench.harness", "voabench.harness.scene", "voabench.schemes.voa"}
    names |= {"voabench.schemes"}
    got = imports_of("voabench.reporting.figures", src, names)
    assert got == names


@pytest.mark.parametrize("config", ["paper_circle", "paper_lissajous", "quick"])
def test_validating_a_config_loads_no_compiled_code(config: str) -> None:
    code = f"""
import sys
from importlib import resources
from voabench.config import Scenario, parse_yaml
text = (resources.files("voabench") / "configs" / "{config}.yaml").read_text(encoding="utf-8")
raw = parse_yaml(text, "{config}")
raw.pop("description", None)
Scenario.model_validate(raw)
heavy = ("numba", "voabench.schemes", "voabench.solvers", "voabench.sim", "voabench.harness")
print(sorted(m for m in sys.modules if m.startswith(heavy)))
"""
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"

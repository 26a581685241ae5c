"""Plugins: a config's ``plugins:`` (module names, files relative to the config) and installed
entry points, loaded before the config is validated; a broken plugin, a clash of names and a
rejected option are one-line errors (exit 2); a plugin file counts in the run fingerprints."""

from __future__ import annotations

import hashlib
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_helpers import one_line_error, write

from voabench._support import origin
from voabench.cli import main
from voabench.config import load_experiment
from voabench.config import plugins as loader
from voabench.config.plugins import ENTRY_POINT, Plugin, PluginUnavailable, load_in_worker
from voabench.harness.plan import iter_jobs
from voabench.solvers import available_adapters, backend_table, make_adapter
from voabench.solvers.plugins import PLUGIN_ADAPTERS
from voabench.tasks.base import PATHS

#: a function solver: the projection of -q on the box when P = I and there are no rows (the
#: test QPs here are solved by voabench only through the probe, whose answer is x = 0)
SOLVER = """\
import numpy as np
import qpsolvers
from voabench.plugins import solver

@solver({name!r})
def solve(problem, *, eps=1e-9):
    \"\"\"OSQP through qpsolvers.\"\"\"
    return qpsolvers.solve_problem(problem, solver="osqp", eps_abs=eps, eps_rel=eps)
"""

CONFIG = """\
name: plg
{plugins}
task: {{duration: 0.01}}
schemes: [voa]
solvers: [{solvers}]
"""


@pytest.fixture(autouse=True)
def clean_registries() -> Iterator[None]:
    """Each test starts and ends with the package's own registries only."""
    saved = (dict(PLUGIN_ADAPTERS), dict(PATHS), dict(origin.MODULE_ORIGINS), dict(loader._LOADED))
    modules = set(sys.modules)
    loader.forget_entry_points()
    yield
    for registry, before in zip(
        (PLUGIN_ADAPTERS, PATHS, origin.MODULE_ORIGINS, loader._LOADED), saved, strict=True
    ):
        registry.clear()
        registry.update(before)
    for name in set(sys.modules) - modules:
        if name.startswith(("voabench_plugin_", "tp_")):
            del sys.modules[name]
    loader.forget_entry_points()


def _config(tmp_path: Path, plugins: str, solvers: str, name: str = "cfg.yaml") -> str:
    return write(tmp_path, CONFIG.format(plugins=plugins, solvers=solvers), name)


def test_a_module_plugin_registers_a_solver_the_config_names(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "tp_mod_solvers.py").write_text(SOLVER.format(name="tp_fn"), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "tp_fn" not in available_adapters()
    exp = load_experiment(_config(tmp_path, "plugins: [tp_mod_solvers]", "tp_fn"))
    assert [s.solver for s in exp.scenarios[0].solvers] == ["tp_fn"]
    assert "tp_fn" in available_adapters()
    row = next(r for r in backend_table() if r["name"] == "tp_fn")
    assert row["origin"] == "tp_mod_solvers" and row["installed"]
    # the plugin's origin marks its own solver alone; the package's keep theirs
    assert [r["name"] for r in backend_table() if r["origin"] == "tp_mod_solvers"] == ["tp_fn"]
    assert next(r for r in backend_table() if r["name"] == "daqp")["origin"] == "built-in"
    # a module plugin has no file of the config's to hash
    assert exp.inputs() == {}


def test_a_file_plugin_is_read_relative_to_the_config_and_counts_in_the_fingerprint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "study"
    (folder / "lib").mkdir(parents=True)
    plugin = folder / "lib" / "mine.py"
    plugin.write_text(SOLVER.format(name="tp_file"), encoding="utf-8")
    cfg = _config(folder, "plugins: [lib/mine.py]", "tp_file")
    monkeypatch.chdir(tmp_path)  # the working directory is not the config's folder
    exp = load_experiment(cfg)
    sha = hashlib.sha256(plugin.read_bytes()).hexdigest()
    assert exp.inputs() == {str(plugin.resolve()): sha}
    assert exp.resolved()["inputs"] == {str(plugin.resolve()): sha}
    assert next(r for r in backend_table() if r["name"] == "tp_file")["origin"] == str(
        plugin.resolve()
    )
    before = [r.fingerprint for j in iter_jobs(exp) for r in j.runs]

    # the same config: the same fingerprints; an edited plugin: new ones, and it replaces
    # its own earlier registration (same file) instead of clashing with it
    assert [r.fingerprint for j in iter_jobs(load_experiment(cfg)) for r in j.runs] == before
    plugin.write_text(SOLVER.format(name="tp_file") + "# edited\n", encoding="utf-8")
    after = [r.fingerprint for j in iter_jobs(load_experiment(cfg)) for r in j.runs]
    assert after != before and len(after) == len(before)


def test_an_entry_point_plugin_is_loaded_for_every_config(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    site = tmp_path / "site"
    dist = site / "tp_ep_dist-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: tp-ep-dist\nVersion: 1.0\n", encoding="utf-8"
    )
    (dist / "entry_points.txt").write_text(
        "[voabench.plugins]\ntp_ep = tp_ep_module\n", encoding="utf-8"
    )
    (site / "tp_ep_module.py").write_text(SOLVER.format(name="tp_ep_fn"), encoding="utf-8")
    monkeypatch.syspath_prepend(str(site))
    exp = load_experiment(_config(tmp_path, "", "tp_ep_fn"))  # no plugins: key
    assert [p.origin for p in exp.plugins] == ["entry point tp-ep-dist"]
    assert next(r for r in backend_table() if r["name"] == "tp_ep_fn")["origin"] == (
        "entry point tp-ep-dist"
    )
    # a worker with the same installation loads it; one without fails, naming it
    load_in_worker(exp.plugins)
    ghost = Plugin("entry point ghost", ENTRY_POINT, "ghost_module", "entry point ghost-dist")
    with pytest.raises(
        PluginUnavailable,
        match="plugin entry point ghost of ghost-dist is not installed on the worker",
    ):
        load_in_worker((ghost,))


def test_a_broken_plugin_is_one_line_naming_the_entry_and_leaves_nothing_registered(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "broken.py").write_text(
        SOLVER.format(name="tp_half") + "raise RuntimeError('boom here\\nsecond line')\n",
        encoding="utf-8",
    )
    cfg = _config(tmp_path, "plugins: [./broken.py]", "daqp")
    assert main(["validate", cfg]) == 2
    assert one_line_error(capsys) == ("config error: plugins: ./broken.py: RuntimeError: boom here")
    assert "tp_half" not in available_adapters()  # its registration before the error is gone
    # a module that is not there, and an entry that is neither a module nor a file
    assert main(["validate", _config(tmp_path, "plugins: [tp_no_such_module]", "daqp")]) == 2
    assert one_line_error(capsys) == (
        "config error: plugins: tp_no_such_module: ModuleNotFoundError: "
        "No module named 'tp_no_such_module'"
    )
    assert main(["validate", _config(tmp_path, "plugins: ./broken.py", "daqp")]) == 2
    assert "plugins: must be a list" in one_line_error(capsys)


def test_a_name_clash_is_refused_naming_both_origins(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a.py").write_text(SOLVER.format(name="tp_dup"), encoding="utf-8")
    (tmp_path / "b.py").write_text(SOLVER.format(name="tp_dup"), encoding="utf-8")
    (tmp_path / "c.py").write_text(SOLVER.format(name="osqp"), encoding="utf-8")
    a, b, c = (str((tmp_path / f).resolve()) for f in ("a.py", "b.py", "c.py"))
    assert main(["validate", _config(tmp_path, "plugins: [./a.py, ./b.py]", "tp_dup")]) == 2
    assert one_line_error(capsys) == (
        f"config error: plugins: ./b.py: ValueError: solver 'tp_dup' of {b} clashes with the "
        f"solver 'tp_dup' of {a}"
    )
    assert main(["validate", _config(tmp_path, "plugins: [./c.py]", "osqp")]) == 2
    assert one_line_error(capsys) == (
        f"config error: plugins: ./c.py: ValueError: solver 'osqp' of {c} clashes with the "
        "built-in solver 'osqp'"
    )
    path = textwrap.dedent(
        """\
        from voabench.plugins import Path, register_path

        @register_path
        class MyCircle(Path):
            name = "circle"
            def position(self, t): ...
            def velocity(self, t): ...
        """
    )
    (tmp_path / "p.py").write_text(path, encoding="utf-8")
    p = str((tmp_path / "p.py").resolve())
    assert main(["validate", _config(tmp_path, "plugins: [./p.py]", "daqp")]) == 2
    assert one_line_error(capsys) == (
        f"config error: plugins: ./p.py: ValueError: path 'circle' of {p}:MyCircle clashes "
        "with the registered voabench.tasks.paths.Circle"
    )


def test_an_option_the_plugin_solver_does_not_take_is_exit_2_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "s.py").write_text(SOLVER.format(name="tp_opt"), encoding="utf-8")
    good = "{loose: {solver: tp_opt, eps: 1.0e-6}}"
    assert main(["validate", _config(tmp_path, "plugins: [./s.py]", good)]) == 0
    capsys.readouterr()
    bad = "{loose: {solver: tp_opt, bogus: 1}}"
    assert main(["validate", _config(tmp_path, "plugins: [./s.py]", bad)]) == 2
    assert one_line_error(capsys) == (
        "config error: solvers.loose: option bogus=1 rejected by tp_opt: TypeError: "
        "solve() got an unexpected keyword argument 'bogus'"
    )
    # the function receives the options, less those the adapter's checks take
    adapter = make_adapter("tp_opt", sanity_tol=1e-3, eps=1e-7)
    assert adapter.kwargs == {"eps": 1e-7}

"""The package's shape: a root of entry points and folders, small modules, a lazy public API,
one error root."""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import subprocess
import sys

import pytest
from repo_paths import REPO_ROOT

import voabench
from voabench import errors

PACKAGE = REPO_ROOT / "voabench"
ROOT_MODULES = {"__init__.py", "__main__.py", "errors.py", "plugins.py", "testing.py"}
MAX_LINES = 600


def test_the_package_root_holds_entry_points_and_folders_only() -> None:
    loose = sorted(
        p.name for p in PACKAGE.iterdir() if p.suffix == ".py" and p.name not in ROOT_MODULES
    )
    assert loose == []


def test_no_module_is_over_the_line_limit() -> None:
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}


def test_every_module_says_what_it_is_for() -> None:
    missing = []
    for p in sorted(PACKAGE.rglob("*.py")):
        text = p.read_text(encoding="utf-8").lstrip()
        if not text.startswith(('"""', "'''", 'r"""')):
            missing.append(str(p.relative_to(PACKAGE)))
    assert missing == []


def test_the_root_api_is_what_each_module_defines() -> None:
    from voabench import (
        ConfigError,
        ProblemBuilder,
        Scheme,
        SolverAdapter,
        VoabenchError,
        load_experiment,
        make_adapter,
        run_and_report,
        run_closed_loop,
    )
    from voabench.config.load import load_experiment as defined_load
    from voabench.schemes.builder import ProblemBuilder as defined_builder
    from voabench.sim.closed_loop import run_closed_loop as defined_loop
    from voabench.solvers import make_adapter as defined_make
    from voabench.workflows.pipeline import run_and_report as defined_run

    assert load_experiment is defined_load and run_and_report is defined_run
    assert make_adapter is defined_make and ProblemBuilder is defined_builder
    assert run_closed_loop is defined_loop
    assert VoabenchError is errors.VoabenchError and ConfigError is errors.ConfigError
    assert inspect.isclass(Scheme) and inspect.isclass(SolverAdapter)
    assert sorted(voabench.__all__) == sorted([*voabench._API, "__version__"])
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        voabench.nothing_here  # noqa: B018


def test_importing_the_root_loads_no_layer() -> None:
    code = (
        "import sys, voabench\n"
        "heavy = ('numpy', 'numba', 'pandas', 'pydantic', 'scipy', 'qpsolvers')\n"
        "def loaded(m):  # a deferred qpsolvers package has run no code of its own yet\n"
        "    return '__getattr__' not in vars(sys.modules[m])\n"
        "print(sorted(m for m in sys.modules if m.startswith('voabench')))\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy and loaded(m)))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120
    )
    assert done.returncode == 0, done.stderr
    loaded, heavy = done.stdout.splitlines()
    # qpsolvers is put in sys.modules as a deferred package (no __init__ run, no backend):
    # voabench._support.lazy_qpsolvers
    assert loaded == str(
        [
            "voabench",
            "voabench._support",
            "voabench._support.lazy",
            "voabench._support.lazy_qpsolvers",
            "voabench._support.numba_cache",
        ]
    )
    assert heavy == "[]"


def test_every_error_derives_from_the_root_and_has_an_exit_code() -> None:
    classes = [
        c
        for c in vars(errors).values()
        if inspect.isclass(c) and issubclass(c, BaseException) and c.__module__ == errors.__name__
    ]
    assert len(classes) >= 7
    for cls in classes:
        assert issubclass(cls, errors.VoabenchError), cls
        assert cls.exit_code in (errors.EXIT_ERROR, errors.EXIT_USAGE), cls
    # the classes code catches by their standard base still are those
    assert issubclass(errors.ConfigError, ValueError)
    assert issubclass(errors.OutputRefused, ValueError)
    assert issubclass(errors.MissingExtraError, ImportError)


def test_unknown_name_lists_the_known_ones_and_cuts_a_long_name_short() -> None:
    exc = errors.UnknownName("scheme", "zoa", ["woa", "voa"], where="schemes")
    assert str(exc) == "schemes: unknown scheme 'zoa'; known: voa, woa"
    assert isinstance(exc, errors.ConfigError)
    long = errors.UnknownName("solver", "x" * 10_000, ["daqp"])
    assert len(str(long)) < 300


def test_first_line_and_describe() -> None:
    assert errors.first_line(ValueError("  two\nlines ")) == "two"
    assert errors.first_line(ValueError()) == ""
    assert errors.describe(KeyError("k")) == "KeyError: 'k'"
    assert errors.describe(RuntimeError()) == "RuntimeError"


def _commands() -> dict[str, object]:
    from voabench.cli import build_parser

    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: p.get_default("func") for name, p in sub.choices.items()}


def test_every_command_has_its_own_module_under_cli() -> None:
    funcs = _commands()
    assert list(funcs) == [
        "run", "report", "solvers", "validate", "export-qps", "view", "bench"
    ]  # fmt: skip
    for name, func in funcs.items():
        module = name.replace("-", "_")
        assert (PACKAGE / "cli" / f"{module}.py").is_file(), name
        assert getattr(func, "__module__", None) == f"voabench.cli.{module}", name
        assert callable(importlib.import_module(f"voabench.cli.{module}").register)


#: each error's exit code and what the command line prints before its message
EXITS = {
    "ConfigError": (2, "config error: "),
    "UnknownName": (2, "config error: "),
    "UsageError": (2, "error: "),
    "OutputRefused": (2, "error: "),
    "DirectoryInUse": (2, "error: "),
    "ViewError": (2, "error: "),
    "MissingExtraError": (2, "error: "),
    "Interrupted": (1, ""),
    "ClusterLost": (1, "error: "),
}


def _instance(cls: type[errors.VoabenchError]) -> errors.VoabenchError:
    if cls is errors.OutputRefused:
        return cls("some/dir", "is not a directory")
    if cls is errors.UnknownName:
        return cls("scheme", "zoa", ["voa", "woa"], where="schemes")
    return cls(f"what went wrong ({cls.__name__})")


def _family() -> list[type[errors.VoabenchError]]:
    return [
        c
        for c in vars(errors).values()
        if inspect.isclass(c)
        and issubclass(c, errors.VoabenchError)
        and c is not errors.VoabenchError
    ]


@pytest.mark.parametrize("name", sorted(EXITS))
def test_the_command_line_maps_each_error_to_its_exit_code_and_prefix(
    name: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from voabench.cli import main

    exc = _instance(getattr(errors, name))

    def stub(args: object, argv: object) -> int:
        raise exc

    # the parser is built on each call, from the module's ``run`` of that moment
    monkeypatch.setattr(importlib.import_module("voabench.cli.solvers"), "run", stub)
    code, prefix = EXITS[name]
    assert main(["--traceback", "solvers"]) == code  # a family error is never a traceback
    out = capsys.readouterr()
    assert out.err == f"{prefix}{exc}\n" and out.out == ""


def test_every_error_of_the_family_has_its_exit_at_the_command_line() -> None:
    assert sorted(c.__name__ for c in _family()) == sorted(EXITS)


def test_an_unexpected_error_is_one_line_naming_its_type(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from voabench.cli import main

    def stub(args: object, argv: object) -> int:
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(importlib.import_module("voabench.cli.solvers"), "run", stub)
    assert main(["solvers"]) == 1
    assert capsys.readouterr().err == "error: RuntimeError: boom (--traceback shows where)\n"
    with pytest.raises(RuntimeError, match="boom"):
        main(["--traceback", "solvers"])


def test_the_error_family_is_mapped_in_one_handler() -> None:
    tree = ast.parse((PACKAGE / "cli" / "__init__.py").read_text(encoding="utf-8"))
    (func,) = (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_main")
    family = {c.__name__ for c in _family()} | {"VoabenchError"}
    caught = [
        ast.unparse(h.type)
        for h in ast.walk(func)
        if isinstance(h, ast.ExceptHandler) and h.type is not None
    ]
    assert [c for c in caught if c in family] == ["VoabenchError"]


def test_help_loads_no_config_numba_or_solver() -> None:
    code = (
        "import contextlib, io, sys\n"
        "from voabench.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['--help']) == 0 and main(['run', '--help']) == 0\n"
        "heavy = ('numpy', 'numba', 'pydantic', 'qpsolvers', 'daqp', 'osqp')\n"
        "def loaded(m):  # a deferred qpsolvers package has run no code of its own yet\n"
        "    return '__getattr__' not in vars(sys.modules[m])\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy and loaded(m)\n"
        "             or m.startswith(('voabench.config.', 'voabench.solvers'))\n"
        "             or m == 'voabench.config'))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"

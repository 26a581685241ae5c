"""The first run with an empty numba cache says it compiles, how long it should take, and does
it once before the runs; a run with a filled cache says nothing of it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from voabench._support import numba_cache
from voabench.cli import main
from voabench.harness import compile as compile_step
from voabench.solvers import available_adapters

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"


def test_is_empty_sees_a_kernel_of_the_package_only(tmp_path: Path) -> None:
    package = tmp_path / "voabench"
    (package / "__pycache__").mkdir(parents=True)
    other = tmp_path / "cache" / "elsewhere"
    other.mkdir(parents=True)
    (other / "f.nbi").write_bytes(b"")
    roots = [package, tmp_path / "cache"]
    assert numba_cache.is_empty(package, roots)  # another package's kernel does not count
    (package / "__pycache__" / "kernels.f-1.py311.nbi").write_bytes(b"")
    assert not numba_cache.is_empty(package, roots)


def test_an_empty_cache_is_announced_with_its_estimate_and_compiled_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    package = tmp_path / "pkg"
    (package / "__pycache__").mkdir(parents=True)
    from voabench.harness import execute

    monkeypatch.setattr(numba_cache, "PACKAGE", package)  # the estimate is kept there
    monkeypatch.setattr(numba_cache, "is_empty", lambda *a, **k: True)
    monkeypatch.setattr(execute, "_WARM", set())  # as in a fresh process
    warmed: list[tuple[str, str]] = []
    real = compile_step.warm_up
    monkeypatch.setattr(
        compile_step,
        "warm_up",
        lambda spec, scene: (
            warmed.append((spec.coords.scheme, spec.coords.solver)) or real(spec, scene)
        ),
    )
    out = tmp_path / "out"
    args = ["run", "quick", "--out", str(out), "--duration", "0.05", "--solvers", DAQP]
    assert main(args) == 0
    err = capsys.readouterr().err
    first = f"compiling the kernels (once, about {compile_step.FIRST_COMPILE_S:.0f} s)"
    assert err.splitlines()[0] == first
    assert re.search(r"^compiled the kernels in \d+ s$", err, re.M)
    assert warmed == [("woa", DAQP), ("toa", DAQP), ("voa", DAQP)]  # each pair once
    # the time it took is the next estimate
    took = float((package / "__pycache__" / compile_step.DURATION_FILE).read_text())
    assert compile_step.estimate_s() == took >= 0
    # --quiet: compiled all the same, not said
    assert main([*args, "--quiet"]) == 0
    assert "compiling" not in capsys.readouterr().err


def test_a_filled_cache_compiles_nothing_up_front(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(numba_cache, "is_empty", lambda *a, **k: False)
    out = tmp_path / "out"
    assert main(["run", "quick", "--out", str(out), "--duration", "0.05", "--schemes", "voa"]) == 0
    assert "compil" not in capsys.readouterr().err


def test_a_kernel_the_cache_lacks_is_announced_before_it_compiles(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A filled cache that lacks a kernel the config needs (a solver not run before): numba's
    compile event says so before the compilation, and the time it took after; an uncached
    numba function called in the warm-up stands for that kernel."""
    import numba

    @numba.njit(cache=False)
    def uncached(x: float) -> float:
        return 2.0 * x

    from voabench.harness import execute

    monkeypatch.setattr(numba_cache, "is_empty", lambda *a, **k: False)
    monkeypatch.setattr(execute, "_WARM", set())  # as in a fresh process
    real = compile_step.warm_up
    order: list[str] = []

    def warm(spec, scene):  # noqa: ANN001, ANN202
        if not order:
            order.append(capsys.readouterr().err)  # before the compile: nothing said
            uncached(1.0)
            order.append(capsys.readouterr().err)  # said as it started
        return real(spec, scene)

    monkeypatch.setattr(compile_step, "warm_up", warm)
    out = tmp_path / "out"
    args = ["run", "quick", "--out", str(out), "--duration", "0.05", "--solvers", DAQP]
    assert main([*args, "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "compiling" not in order[0]
    assert order[1].startswith("compiling kernels the cache lacks (once, at most about ")
    assert re.search(r"^compiled the kernels in \d+ s$", err, re.M)

"""What a command imports: ``voabench --help`` and ``validate quick`` load no compiled core, no
QP backend but the one the config names, and no plotting library (each in a fresh process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from repo_paths import REPO_ROOT

#: top-level packages that neither command needs: the compiler, the plotting libraries, CVXPY
#: and every QP backend qpsolvers can call (import names, from qpsolvers' documentation)
HEAVY = (
    "numba",
    "llvmlite",
    "matplotlib",
    "plotly",
    "cvxpy",
    "clarabel",
    "cvxopt",
    "daqp",
    "ecos",
    "gurobipy",
    "highspy",
    "hpipm_python",
    "jaxopt",
    "kvxopt",
    "mosek",
    "osqp",
    "piqp",
    "proxsuite",
    "qpalm",
    "qpoases",
    "qpSWIFT",
    "quadprog",
    "scs",
)

#: the command as the ``voabench`` program runs it (``voabench.cli.console`` calls ``main``,
#: then exits without the interpreter's teardown), then the names of every module it imported
PROBE = """
import json, sys
from voabench.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print("\\n" + json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def imported_by(*argv: str) -> set[str]:
    """The modules ``voabench ARGV`` imports, in a fresh interpreter."""
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *argv],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=env,
        timeout=300,
    )
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["code"] in (0, None), done.stderr
    return set(report["modules"])


def heavy(modules: set[str], allowed: tuple[str, ...] = ()) -> list[str]:
    """The modules of ``HEAVY`` packages (and qpsolvers' backend modules) among ``modules``."""
    tops = {m.split(".")[0] for m in modules}
    found = [p for p in HEAVY if p in tops and p not in allowed]
    backends = [m for m in modules if m.startswith("qpsolvers.solvers.")]
    return sorted(found + backends)


@pytest.mark.parametrize("argv", [("--help",), ("validate", "quick")], ids=" ".join)
def test_help_and_validate_import_no_compiler_backend_or_plotting(argv: tuple[str, ...]) -> None:
    modules = imported_by(*argv)
    # quick names DAQP: its backend may be imported, no other
    allowed = ("daqp",) if argv[0] == "validate" else ()
    assert heavy(modules, allowed) == []


def test_the_probe_sees_what_a_run_imports() -> None:
    # the same probe on a command that does load them: the check above can fail
    modules = imported_by("solvers")
    assert {"numba", "osqp", "daqp"} <= {m.split(".")[0] for m in modules}
    assert "qpsolvers.solvers.osqp_" in modules

"""qpsolvers behind voabench: ``Problem`` without the backends, every other name as a plain
``import qpsolvers`` gives it (each check in a fresh interpreter)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from repo_paths import REPO_ROOT

BACKENDS = ("osqp", "clarabel", "highspy", "proxsuite", "piqp", "scs", "daqp", "cvxpy")


def _run(code: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_problem_imports_no_backend_and_one_backend_imports_alone() -> None:
    got = _run(
        """
import json, sys
import voabench
from qpsolvers import Problem, Solution
before = sorted(m for m in sys.modules if m.split(".")[0] in BACKENDS)
from voabench._support.lazy_qpsolvers import solve_function
solve_function("daqp")
after = sorted(m.split(".")[0] for m in sys.modules if m.split(".")[0] in BACKENDS)
print(json.dumps({"before": before, "after": sorted(set(after))}))
""".replace("BACKENDS", repr(BACKENDS))
    )
    assert got == {"before": [], "after": ["daqp"]}


def test_every_other_name_is_the_plain_packages() -> None:
    code = """
import json, sys
SETUP
import numpy as np
import qpsolvers
from qpsolvers import solve_problem, solve_qp
p = qpsolvers.Problem(np.eye(2), np.array([-3.0, 0.5]), lb=np.zeros(2), ub=np.ones(2))
x = solve_problem(p, solver="daqp").x
y = solve_qp(np.eye(2), np.array([-3.0, 0.5]), lb=np.zeros(2), ub=np.ones(2), solver="daqp")
names = sorted(n for n in dir(qpsolvers) if not n.startswith("_"))
print(json.dumps({"x": list(x), "y": list(y), "available": qpsolvers.available_solvers,
                  "names": names}))
"""
    lazy = _run(code.replace("SETUP", "import voabench"))
    plain = _run(code.replace("SETUP", ""))
    # min 1/2 |x|^2 + q.x over the unit box: x = clip(-q, 0, 1) = (1, 0)
    assert lazy["x"] == plain["x"] == lazy["y"] == [1.0, 0.0]
    assert lazy["available"] == plain["available"] and "daqp" in lazy["available"]
    assert lazy["names"] == plain["names"]

from pathlib import Path

import numpy as np
import pytest

from voabench.robot import jaco2_wheelchair


@pytest.fixture
def robot():
    return jaco2_wheelchair(wheel_radius=0.10, half_track=0.25, mount=(0.15, 0.0, 0.42))


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def circle_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper's circle (10 s at 1 kHz) with WOA, TOA and VOA solved by DAQP (qpsolvers'
    DAQP where the native adapter is missing): WOA collides near the end, TOA loses the path."""
    from voabench.cli import main
    from voabench.solvers import available_adapters

    solver = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
    out = tmp_path_factory.mktemp("circle") / "out"
    assert main(["run", "paper_circle", "--solvers", solver, "--out", str(out), "--quiet"]) == 0
    return out

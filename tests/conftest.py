import signal
from pathlib import Path

import numpy as np
import pytest

from voabench.robot import jaco2_wheelchair


def pytest_sessionstart(session: pytest.Session) -> None:
    """Ctrl-C reaches the suite even when it was started as a shell's background job, which
    starts with SIGINT ignored (POSIX): the interrupt tests send it to themselves and to the
    processes they start, which would inherit it ignored and, as designed, keep it so."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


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


STUDY_CONFIG = """\
name: small-study
task: {duration: 0.3}
schemes: [woa, voa]
solvers: [daqp]
obstacles: [{position: [0.45, -0.05, 0.85]}]
ticks_every: 0
sample:
  n: 4
  seed: 7
  vars:
    obstacles.0.position: {uniform: {low: [0.40, -0.10, 0.80], high: [0.50, 0.0, 0.90]}}
    initial.heading: {uniform: {low: 5.3, high: 5.5}}
"""


@pytest.fixture(scope="session")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A study of 4 scenes x (WOA, VOA) x DAQP, 0.3 s each: its tables, report.md and
    report.html, and its worst runs rerun with every tick into worst/."""
    from voabench.cli import main
    from voabench.solvers import available_adapters

    root = tmp_path_factory.mktemp("study")
    text = STUDY_CONFIG
    if "daqp" not in available_adapters():
        text = text.replace("solvers: [daqp]", "solvers: [qpsolvers:daqp]")
    (root / "study.yaml").write_text(text, encoding="utf-8")
    out = root / "out"
    assert main(["run", str(root / "study.yaml"), "--out", str(out), "--quiet"]) == 0
    return out

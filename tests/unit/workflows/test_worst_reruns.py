"""A study's worst runs are rerun on the study's executor, as chunks on its workers, not in the
client; the local pool is started once for both."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import write
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.harness import executors
from voabench.solvers import available_adapters

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"


def test_worst_runs_rerun_on_the_study_pool(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    text = (REPO_ROOT / "configs" / "study_circle_random.yaml").read_text(encoding="utf-8")
    text = text.replace("  n: 2000\n", "  n: 2\n").replace(
        "schemes: [woa, toa, voa, damper]", "schemes: [woa, voa]"
    )
    cfg = write(tmp_path, text, "study.yaml")
    in_client: list[int] = []
    real_chunk = executors.run_chunk
    monkeypatch.setattr(
        executors, "run_chunk", lambda jobs, *a: in_client.append(len(jobs)) or real_chunk(jobs, *a)
    )
    pools: list[int] = []
    real_pool = executors._Pool.__init__

    def counted(self: executors._Pool, workers: int, *args: object) -> None:
        pools.append(workers)
        real_pool(self, workers, *args)

    monkeypatch.setattr(executors._Pool, "__init__", counted)
    out = tmp_path / "out"
    args = ["run", cfg, "--out", str(out), "--jobs", "2", "--duration", "0.2"]
    assert main([*args, "--solvers", DAQP, "--quiet"]) == 0
    worst = pd.read_csv(out / "worst" / "summary.csv")
    assert sorted(worst.scheme) == ["voa", "woa"] and (worst.ticks > 0).all()
    assert in_client == [] and pools == [2]  # no run in this process; one pool for both
    assert not executors._kept  # shut down once the study is written

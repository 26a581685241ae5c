"""A stop request is never lost: a Ctrl-C whose KeyboardInterrupt a library swallowed still
stops the run at the next stored chunk, and one that lands in the swap of a finished result
waits for the swap to end (the output directory is never half old, half new)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from cli_helpers import write

from voabench import _interrupt
from voabench.cli import main
from voabench.results import read_summary

SWEEP = (
    "name: stop\ntask: {duration: 0.1}\nschemes: [woa, voa]\nsolvers: [daqp]\n"
    "sweep: {avoidance.d2: [0.08, 0.10, 0.12]}\n"
)


def _ctrl_c_swallowed() -> None:
    """A Ctrl-C delivered while a library that catches everything is running."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.2)  # the handler runs here
    except KeyboardInterrupt:
        pass


def test_a_swallowed_interrupt_stops_the_sweep_after_the_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import voabench.harness.executors as executors

    real = executors.run_chunk
    calls: list[int] = []

    def chunk(jobs: list, progress: object = None) -> object:
        calls.append(jobs[0].runs[0].index)
        if len(calls) == 2:
            _ctrl_c_swallowed()
        return real(jobs, progress)

    monkeypatch.setattr(executors, "run_chunk", chunk)
    out = tmp_path / "out"
    cfg = write(tmp_path, SWEEP)
    assert main(["run", cfg, "--out", str(out), "--quiet", "--chunk", "2"]) == 1
    assert calls == [0, 2]  # the chunk in flight finishes and is stored; nothing after it runs
    assert "interrupted: 4 of 6 run(s) are kept" in capsys.readouterr().err
    assert len(list((out / "runs").glob("part-*.parquet"))) == 2
    assert not (out / "summary.csv").exists()
    assert main(["run", cfg, "--out", str(out), "--quiet", "--resume"]) == 0
    assert len(read_summary(str(out / "summary.csv"))) == 6


def test_an_interrupt_during_the_swap_waits_for_the_swap_to_end(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import voabench.harness.runner as runner

    out = tmp_path / "out"
    first = write(tmp_path, SWEEP.replace("[woa, voa]", "[toa]"), "first.yaml")
    assert main(["run", first, "--out", str(out), "--quiet"]) == 0
    real = runner._remove_outputs

    def remove_then_ctrl_c(*args: object, **kwargs: object) -> None:
        real(*args, **kwargs)  # the earlier result's files are gone, the new ones not yet in
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.2)

    monkeypatch.setattr(runner, "_remove_outputs", remove_then_ctrl_c)
    cfg = write(tmp_path, SWEEP)
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 1
    assert "interrupted" in capsys.readouterr().err
    summary = read_summary(str(out / "summary.csv"))  # the new result, whole
    assert sorted(set(summary["scheme"])) == ["voa", "woa"] and len(summary) == 6
    assert (out / "report.md").is_file() and (out / "manifest.json").is_file()
    assert not (out / ".voabench-staging").exists()


def test_a_process_started_with_ctrl_c_ignored_keeps_it_ignored() -> None:
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        restore = _interrupt.install()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # nohup, background jobs
        assert signal.getsignal(signal.SIGTERM) is _interrupt._on_signal
        restore()
        assert signal.getsignal(signal.SIGTERM) is not _interrupt._on_signal
    finally:
        signal.signal(signal.SIGINT, before)

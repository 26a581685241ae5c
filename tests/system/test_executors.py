"""Executors: chunking, and a study on a real Dask cluster (scheduler and two workers on
127.0.0.1, started and stopped here by pid) that loses a worker mid-study."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import one_line_error, write
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.config import load_experiment
from voabench.harness.chunks import chunk_size, chunked, guided
from voabench.harness.plan import iter_jobs
from voabench.results.summary import DETERMINISTIC_COLUMNS

ROOT = REPO_ROOT

STUDY = """\
name: dk
task: {duration: 0.4}
schemes: [woa, voa]
solvers: [daqp]
obstacles: [{position: [0.45, -0.05, 0.85]}]
ticks_every: 0
sample:
  n: 10
  seed: 3
  vars:
    obstacles.0.position: {uniform: {low: [0.40, -0.10, 0.80], high: [0.50, 0.0, 0.90]}}
    initial.heading: {uniform: {low: 5.3, high: 5.5}}
"""


def test_chunks_hold_consecutive_runs_only(tmp_path: Path) -> None:
    jobs = list(iter_jobs(load_experiment(write(tmp_path, STUDY))))
    chunks = list(chunked(jobs, 3))
    assert [[j.runs[0].index for j in c] for c in chunks] == [
        [0, 1, 2],
        [3, 4, 5],
        [6, 7, 8],
        [9, 10, 11],
        [12, 13, 14],
        [15, 16, 17],
        [18, 19],
    ]
    gappy = [j for j in jobs if j.runs[0].index not in (4, 5)]
    assert [[j.runs[0].index for j in c] for c in chunked(gappy, 3)][1:3] == [[3], [6, 7, 8]]
    assert chunk_size(20, 2, study=False) == 1
    assert chunk_size(8000, 2, study=True) == 50 and chunk_size(40, 2, study=True) == 2


def test_guided_chunks_shrink_to_single_runs_at_the_end(tmp_path: Path) -> None:
    jobs = list(iter_jobs(load_experiment(write(tmp_path, STUDY.replace("n: 10", "n: 200")))))
    sizes = [len(c) for c in chunked(jobs, guided(len(jobs), 2, study=True))]
    indices = [j.runs[0].index for c in chunked(jobs, guided(len(jobs), 2, study=True)) for j in c]
    assert indices == list(range(400))  # every run once, in plan order
    # 400 runs for 2 workers: 25 (= 400 // 16) first, never growing, single runs at the end
    assert sizes[0] == 25 and all(a >= b for a, b in zip(sizes, sizes[1:], strict=False))
    assert sizes[-10:] == [1] * 10 and sum(sizes) == 400
    # a large study: capped chunks until the end nears
    assert [guided(10_000, 2, study=True)(d) for d in (0, 9_000, 9_990)] == [50, 50, 1]
    assert guided(10_000, 2, study=False)(0) == 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask(*args: str, log: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]],
        env=env,
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        cwd=ROOT,
    )


def _wait_for_workers(address: str, n: int, timeout: float = 120.0) -> None:
    from distributed import Client

    with Client(address, timeout="60s") as client:
        client.wait_for_workers(n, timeout=timeout)


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_a_study_on_a_dask_cluster_matches_local_and_survives_a_lost_worker(
    tmp_path: Path,
) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY)
    local = tmp_path / "local"
    assert main(["run", cfg, "--out", str(local), "--quiet"]) == 0

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen[bytes]] = []
    try:
        procs.append(
            _dask(
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
                log=tmp_path / "scheduler.log",
            )
        )
        for i in range(2):
            procs.append(
                _dask(
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                    log=tmp_path / f"worker{i}.log",
                )
            )
        _wait_for_workers(address, 2)
        out = tmp_path / "dask"
        run = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "voabench.cli",
                "run",
                cfg,
                "--out",
                str(out),
                "--quiet",
                "--executor",
                "dask",
                "--scheduler",
                address,
                "--chunk",
                "1",
            ],
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
        )
        runs = out / "runs"
        t0 = time.monotonic()
        while not (runs.is_dir() and len(list(runs.glob("part-*.parquet"))) >= 2):
            assert run.poll() is None, run.stderr.read().decode() if run.stderr else ""
            assert time.monotonic() - t0 < 240, "no chunk came back"
            time.sleep(0.05)
        procs[1].kill()  # one worker dies mid-study, by pid
        procs[1].wait()
        _, err = run.communicate(timeout=400)
        assert run.returncode == 0, err.decode()
    finally:
        _stop(procs)
    a = pd.read_parquet(local / "summary.parquet")
    b = pd.read_parquet(out / "summary.parquet")
    assert len(b) == 20 and b["run_id"].is_unique
    assert list(b["run_id"]) == list(a["run_id"])
    assert (b["status"] == "ok").all()
    cols = [*DETERMINISTIC_COLUMNS, "sample_index", "obstacles.0.position.0", "initial.heading"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert (out / "stats.csv").read_text() == (local / "stats.csv").read_text()
    assert (out / "paired.csv").read_text() == (local / "paired.csv").read_text()


def test_dask_without_a_scheduler_starts_a_local_cluster(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY.replace("n: 10", "n: 2"))
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", cfg, "--out", str(a), "--quiet"]) == 0
    args = ["run", cfg, "--out", str(b), "--quiet", "--executor", "dask", "--jobs", "2"]
    assert main(args) == 0
    cols = list(DETERMINISTIC_COLUMNS)
    pd.testing.assert_frame_equal(
        pd.read_parquet(a / "summary.parquet")[cols], pd.read_parquet(b / "summary.parquet")[cols]
    )
    assert main(["run", cfg, "--out", str(b), "--scheduler", "tcp://127.0.0.1:1"]) == 2


def test_a_dask_chunk_that_fails_after_its_retries_is_recorded_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    distributed = pytest.importorskip("distributed")
    import voabench.harness.executors as executors

    ran: list[str] = []  # every run of every chunk a worker started, retries included
    here: list[str] = []  # runs the client ran itself
    real = executors.run_chunk

    def chunk_or_raise(chunk: list, progress: object = None) -> object:
        ids = [r.run_id for j in chunk for r in j.runs]
        if threading.current_thread() is threading.main_thread():
            here.extend(ids)
            return real(chunk, progress)
        ran.extend(ids)
        first = chunk[0].runs[0].index
        if first == 2:
            raise RuntimeError("disk full on the worker")
        return real(chunk, progress)

    # an in-process cluster: its worker threads run this module's patched chunk function
    monkeypatch.setattr(executors, "run_chunk", chunk_or_raise)
    cfg = write(tmp_path, STUDY.replace("n: 10", "n: 3").replace("0.4", "0.2"))
    out = tmp_path / "out"
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        args = ["run", cfg, "--out", str(out), "--quiet", "--executor", "dask"]
        assert main([*args, "--scheduler", cluster.scheduler_address, "--chunk", "2"]) == 0
    summary = pd.read_parquet(out / "summary.parquet")
    assert len(summary) == 6 and summary["run_id"].is_unique
    # each chunk of two once, the failing one with its retries, then the study's worst runs
    # rerun on the cluster like any chunk (none in the client)
    ids = summary["run_id"].tolist()
    worst = pd.read_csv(out / "worst" / "summary.csv").run_id.tolist()
    expected = Counter(ids) + Counter(worst)
    for _ in range(executors.DASK_RETRIES):
        expected.update(ids[2:4])
    assert here == [] and len(worst) == 2
    assert Counter(ran) == expected
    bad = summary.iloc[2:4]
    assert (bad["status"] == "failed").all()
    assert (bad["reason"] == "dask worker failed: RuntimeError: disk full on the worker").all()
    assert (summary.drop(index=[2, 3])["status"] == "ok").all()


def test_an_interrupt_under_dask_cancels_the_outstanding_chunks_and_keeps_the_finished(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    distributed = pytest.importorskip("distributed")
    import voabench.harness.executors as executors

    started: list[int] = []
    real = executors.run_chunk

    def chunk_or_interrupt(chunk: list, progress: object = None) -> object:
        first = chunk[0].runs[0].index
        started.append(first)
        if first == 4:  # Ctrl-C while this chunk runs, once the client has stored the others
            t0 = time.monotonic()
            while len(list(out.glob("runs/part-*"))) < 2 and time.monotonic() - t0 < 60:
                time.sleep(0.02)
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        return real(chunk, progress)

    out = tmp_path / "out"
    monkeypatch.setattr(executors, "run_chunk", chunk_or_interrupt)
    cfg = write(tmp_path, STUDY.replace("n: 10", "n: 5").replace("0.4", "0.2"))
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        args = ["run", cfg, "--out", str(out), "--quiet", "--executor", "dask"]
        assert main([*args, "--scheduler", cluster.scheduler_address, "--chunk", "2"]) == 1
        time.sleep(1.5)  # the interrupted chunk's thread ends; nothing else may start
    assert started == [0, 2, 4]
    parts = sorted(p.name for p in (out / "runs").glob("part-*"))
    assert parts == ["part-000000000-000000001.parquet", "part-000000002-000000003.parquet"]
    assert not (out / "summary.parquet").exists()


def _cluster(tmp_path: Path, tag: str) -> tuple[str, list[subprocess.Popen[bytes]]]:
    """A scheduler and one single-threaded worker on 127.0.0.1, running; stop with _stop."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        _dask(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
            log=tmp_path / f"scheduler-{tag}.log",
        )
    ]
    try:
        procs.append(
            _dask(
                "worker",
                address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                log=tmp_path / f"worker-{tag}.log",
            )
        )
        _wait_for_workers(address, 1)
    except BaseException:
        _stop(procs)
        raise
    return address, procs


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "voabench.cli", *args]


def test_runs_lost_with_the_scheduler_are_not_stored_and_resume_runs_them(
    tmp_path: Path,
) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = ["run", cfg, "--out", str(out), "--quiet", "--executor", "dask", "--chunk", "1"]
    address, procs = _cluster(tmp_path, "a")
    try:
        run = subprocess.Popen(
            _cli(*args, "--scheduler", address),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
        )
        t0 = time.monotonic()
        while len(list((out / "runs").glob("part-*.parquet"))) < 3:
            assert run.poll() is None, run.stderr.read().decode() if run.stderr else ""
            assert time.monotonic() - t0 < 600, "no chunk came back"
            time.sleep(0.05)
        procs[0].kill()  # the scheduler dies mid-study, by pid
        procs[0].wait()
        _, err = run.communicate(timeout=300)
    finally:
        _stop(procs)
    assert run.returncode == 1, err.decode()
    parts = [pd.read_parquet(p) for p in sorted((out / "runs").glob("part-*.parquet"))]
    kept = pd.concat(parts)
    assert 3 <= len(kept) < 20
    assert (kept["status"] == "ok").all(), kept[["run_id", "status", "reason"]]
    text = err.decode()
    assert "Traceback" not in text
    assert text.strip().splitlines()[-1] == (
        f"lost the Dask scheduler {address}: {len(kept)} of 20 run(s) kept in "
        f"{out / 'runs'} (rerun with --resume)"
    )

    address, procs = _cluster(tmp_path, "b")  # a fresh cluster
    try:
        again = subprocess.run(
            _cli(*args, "--scheduler", address, "--resume"),
            env=env,
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=400,
        )
    finally:
        _stop(procs)
    assert again.returncode == 0, again.stderr
    summary = pd.read_parquet(out / "summary.parquet")
    assert len(summary) == 20 and summary["run_id"].is_unique
    assert (summary["status"] == "ok").all() and (summary["outcome"] != "failed").all()


@pytest.mark.parametrize("address", ["garbage!!", "http://127.0.0.1:1", "tcp://host:port"])
def test_a_malformed_scheduler_address_is_exit_2_and_writes_nothing(
    address: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY)
    out = tmp_path / "out"
    args = ["run", cfg, "--out", str(out), "--executor", "dask", "--scheduler", address]
    assert main(args) == 2
    line = one_line_error(capsys)
    assert line.startswith(f"error: --scheduler {address!r}: not a Dask scheduler address")
    assert not out.exists()


def test_an_unreachable_scheduler_leaves_no_output_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY.replace("n: 10", "n: 1"))
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    args = ["run", cfg, "--out", str(out), "--quiet", "--executor", "dask"]
    assert main([*args, "--scheduler", address]) == 1
    assert "Timed out trying to connect" in one_line_error(capsys)
    assert not out.exists()


def test_a_cluster_without_workers_is_given_up_after_the_worker_timeout(
    tmp_path: Path,
) -> None:
    pytest.importorskip("distributed")
    cfg = write(tmp_path, STUDY.replace("n: 10", "n: 1"))
    out = tmp_path / "out"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        _dask(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
            log=tmp_path / "scheduler.log",
        )
    ]
    try:
        _wait_for_scheduler(address)
        run = subprocess.run(
            _cli("run", cfg, "--out", str(out), "--quiet", "--executor", "dask")
            + ["--scheduler", address, "--worker-timeout", "3"],
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=300,
        )
    finally:
        _stop(procs)
    assert run.returncode == 1, run.stderr
    assert run.stderr.strip().splitlines() == [
        f"scheduler {address} has no workers; waiting up to 3 s (--worker-timeout)",
        f"scheduler {address} has no workers after 3 s (--worker-timeout): none of the 2 "
        "run(s) was kept",
    ]
    assert not out.exists()


def _wait_for_scheduler(address: str, timeout: float = 120.0) -> None:
    from distributed import Client

    with Client(address, timeout=f"{timeout}s"):
        pass


def test_the_worker_timeout_default_is_the_one_the_help_gives() -> None:
    from voabench.cli import build_parser
    from voabench.harness.executors import WORKER_TIMEOUT_S

    run = build_parser()._subparsers._group_actions[0].choices["run"]  # type: ignore[union-attr]
    text = " ".join(run.format_help().split())
    assert f"(default {WORKER_TIMEOUT_S:g}," in text

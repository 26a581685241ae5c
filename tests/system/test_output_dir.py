"""Nothing of the user's is ever lost: the output directory, config names, orphaned workers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_helpers import write
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.results.summary import read_summary

ROOT = REPO_ROOT
DAQP = "daqp"
CFG = f"name: od\ntask: {{duration: 0.1}}\nschemes: [woa, voa]\nsolvers: [{DAQP}]\n"


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_a_non_voabench_directory_is_refused_unless_forced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = write(tmp_path, CFG)
    mine = tmp_path / "mine"
    (mine / "figures").mkdir(parents=True)
    (mine / "figures" / "holiday_photo.png").write_bytes(b"\x89PNG my holiday")
    (mine / "runs").mkdir()
    (mine / "runs" / "notes.parquet").write_bytes(b"my data")
    (mine / "todo.txt").write_text("my list")
    before = _tree(mine)
    assert main(["run", cfg, "--out", str(mine), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--force" in err and "not a voabench output" in err
    assert _tree(mine) == before
    assert main(["run", cfg, "--out", str(mine), "--quiet", "--force"]) == 0
    after = _tree(mine)
    for name, data in before.items():
        assert after[name] == data, name
    assert "summary.csv" in after
    # a second run into it (now a voabench output) still leaves the user's files alone
    assert main(["run", cfg, "--out", str(mine), "--quiet", "--schemes", "voa"]) == 0
    again = _tree(mine)
    for name, data in before.items():
        assert again[name] == data, name
    assert list(read_summary(str(mine / "summary.csv"))["scheme"]) == ["voa"]


def test_a_rerun_removes_only_what_the_earlier_run_wrote(tmp_path: Path) -> None:
    cfg = write(tmp_path, CFG)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    (out / "figures" / "holiday_photo.png").write_bytes(b"\x89PNG mine")
    (out / "runs" / "mine.parquet").write_bytes(b"mine")
    (out / "notes.md").write_text("mine")
    old_parts = sorted(p.name for p in (out / "runs").glob("part-*"))
    assert main(["run", cfg, "--out", str(out), "--quiet", "--schemes", "toa"]) == 0
    assert (out / "figures" / "holiday_photo.png").read_bytes() == b"\x89PNG mine"
    assert (out / "runs" / "mine.parquet").read_bytes() == b"mine"
    assert (out / "notes.md").read_text() == "mine"
    assert list(read_summary(str(out / "summary.csv"))["scheme"]) == ["toa"]
    # the earlier run's parts are gone (its manifest listed them), the new run's are there
    parts = sorted(p.name for p in (out / "runs").glob("part-*"))
    assert parts and parts != old_parts or len(parts) == 1
    # nothing of the swap (its staging folder, the earlier files set aside, its journal) or of
    # the lock stays
    own = {".voabench-staging", ".voabench-old", ".voabench-swap.json", ".voabench.lock"}
    assert not {p.name for p in out.iterdir()} & own


SLOW = (
    "name: slow\ntask: {duration: 3.0}\nschemes: [woa, voa]\nsolvers: [daqp]\n"
    "sweep: {avoidance.d2: [0.08, 0.085, 0.09, 0.095, 0.10, 0.105, 0.11, 0.115, 0.12, 0.13]}\n"
)


def _start(cfg: str, out: Path, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "voabench.cli", "run", cfg, "--out", str(out), "--quiet", *extra],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )


def _wait_for(path: Path, pattern: str, n: int, proc: subprocess.Popen[bytes]) -> None:
    t0 = time.monotonic()
    while not (path.is_dir() and len(list(path.glob(pattern))) >= n):
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        assert time.monotonic() - t0 < 240, "nothing finished in time"
        time.sleep(0.02)


def test_an_interrupted_rerun_leaves_the_earlier_result_intact(tmp_path: Path) -> None:
    first_cfg = write(tmp_path, CFG.replace("name: od", "name: slow"), "first.yaml")
    out = tmp_path / "out"
    assert main(["run", first_cfg, "--out", str(out), "--quiet"]) == 0
    before = _tree(out)
    cfg = write(tmp_path, SLOW)
    proc = _start(cfg, out)
    _wait_for(out / ".voabench-staging" / "runs", "part-*.parquet", 1, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err.decode()
    after = _tree(out)
    assert {k: v for k, v in after.items() if not k.startswith(".voabench-staging")} == before
    # --resume finishes the staged rerun and swaps it in
    assert main(["run", cfg, "--out", str(out), "--quiet", "--resume"]) == 0
    summary = read_summary(str(out / "summary.csv"))
    assert len(summary) == 20 and not (out / ".voabench-staging").exists()


@pytest.mark.parametrize("name", ["..", ".", "a/b", "a\\\\b", "", ".hidden", "x\\u0000y", "a b"])
def test_config_names_must_be_usable_as_directory_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    cfg = write(tmp_path, f'name: "{name}"\n')
    assert main(["validate", cfg]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("config error: name:")


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid:
            kids.append(int(entry.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
def test_pool_workers_exit_when_the_parent_is_killed(tmp_path: Path) -> None:
    cfg = write(tmp_path, SLOW)
    out = tmp_path / "out"
    proc = _start(cfg, out, "--jobs", "2")
    _wait_for(out / "runs", "*.parquet", 1, proc)
    workers = _children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 30:
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    for w in left:  # do not leave them running if the check fails
        os.kill(w, signal.SIGKILL)
    assert left == [], "workers outlived their parent"
    parts = len(list((out / "runs").glob("*.parquet")))
    time.sleep(2.0)
    assert len(list((out / "runs").glob("*.parquet"))) == parts


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
def test_the_report_processes_end_with_a_killed_command(tmp_path: Path) -> None:
    """kill -9 of ``voabench run`` while it draws: the report host and the processes that draw
    end with it (none writes into DIR beside the next command)."""
    out = tmp_path / "out"
    proc = _start("quick", out)
    _wait_for(out, "**/figures/*.png", 1, proc)
    helpers = _children(proc.pid)
    helpers += [g for h in helpers for g in _children(h)]
    assert helpers, "no report host"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(0.2)  # what a helper had under way when it was killed
    files = sorted(str(p) for p in out.rglob("*"))
    t0 = time.monotonic()
    while any(_alive(h) for h in helpers) and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    left = [h for h in helpers if _alive(h)]
    for h in left:
        os.kill(h, signal.SIGKILL)
    assert left == [], "report processes outlived the command"
    # and nothing was written after the kill (the figures left to draw took a second)
    time.sleep(1.0)
    assert sorted(str(p) for p in out.rglob("*")) == files


def test_a_rerun_over_an_interrupted_first_run_removes_its_parts(tmp_path: Path) -> None:
    # an interrupted first run leaves its marker and its parts, and no manifest
    big = write(tmp_path, CFG.replace("schemes: [woa, voa]", "schemes: [woa, toa, voa]"), "b.yaml")
    done = tmp_path / "done"
    assert main(["run", big, "--out", str(done), "--quiet"]) == 0
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / ".voabench").write_bytes((done / ".voabench").read_bytes())
    stale = sorted(p.name for p in (done / "runs").iterdir())
    assert len([n for n in stale if n.startswith("part-")]) == 3
    for name in stale:
        (out / "runs" / name).write_bytes((done / "runs" / name).read_bytes())
    # files whose names the store does not write stay, even if they look like parts
    (out / "runs" / "part-1-2.parquet").write_bytes(b"mine")
    (out / "runs" / "mine.parquet").write_bytes(b"mine")
    cfg = write(tmp_path, CFG.replace("schemes: [woa, voa]", "schemes: [voa]"))
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    left = sorted(p.name for p in (out / "runs").iterdir())
    parts = [n for n in left if n.startswith("part-0")]
    assert len(parts) == 1 and (out / "runs" / "part-1-2.parquet").read_bytes() == b"mine"
    assert (out / "runs" / "mine.parquet").read_bytes() == b"mine"
    assert list(read_summary(str(out / "summary.csv"))["scheme"]) == ["voa"]
    # and a later --resume sees the one run, not the interrupted run's three
    assert main(["run", cfg, "--out", str(out), "--quiet", "--resume"]) == 0
    assert list(read_summary(str(out / "summary.csv"))["scheme"]) == ["voa"]

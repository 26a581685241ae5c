"""The report host (voabench.workflows.report_host): a forked process that writes the outputs;
the modules it is asked to import are imported there, not in the command, and a block inside
the command's host writes through it."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from voabench._support.parent import can_fork
from voabench.workflows.report_host import host_settings, report_host

pytestmark = pytest.mark.skipif(not can_fork(), reason="the host is forked (Linux)")


def _write(out: Path, figures: bool, page: bool | None, study: object) -> tuple[Path, list[Path]]:
    """Answers with the pid that wrote and whether the probe module was imported there."""
    probe = "voabench_host_probe" in sys.modules
    return out / f"{os.getpid()}-{probe}.md", []


def test_the_host_imports_what_it_is_asked_to_in_its_own_process(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "voabench_host_probe.py").write_text(
        "import os, pathlib\n"
        f"pathlib.Path({str(tmp_path)!r}, 'imported-by').write_text(str(os.getpid()))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with report_host(_write, imports=["voabench_host_probe"]) as host:
        assert host is not None
        report, drawn = host.write_outputs(tmp_path)
    pid, probe = report.stem.split("-")
    assert int(pid) != os.getpid() and probe == "True" and drawn == []
    assert (tmp_path / "imported-by").read_text() == pid  # the host imported it
    assert "voabench_host_probe" not in sys.modules  # the command did not


def test_a_block_inside_the_commands_host_writes_through_it(tmp_path: Path) -> None:
    with report_host(_write) as outer, report_host(_write, enabled=True) as inner:
        assert inner is outer
        first, _ = outer.write_outputs(tmp_path)
        second, _ = inner.write_outputs(tmp_path)
    assert first == second and int(first.stem.split("-")[0]) != os.getpid()


def test_host_settings() -> None:
    cores = os.cpu_count() or 1
    assert host_settings(False, False, 1, "local") == (False, False, False)  # nothing to write
    assert host_settings(True, False, 1, "local") == (True, True, cores <= 1)  # statistics
    assert host_settings(False, True, cores, "local") == (True, False, True)  # every core busy
    assert host_settings(False, True, cores, "dask") == (True, False, False)  # not this machine

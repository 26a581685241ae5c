"""The collector kept out of a command's start-up: off in the block and back as it was after
it; what the block made frozen in the ``voabench`` program only (each check in a fresh
interpreter: a freeze is for the whole process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import REPO_ROOT

PROBE = """
import gc, json, sys
from voabench._support import collector

if sys.argv[1] == "command":
    collector.for_command()
if sys.argv[2] == "empty":  # no kernel beside the sources either: a first run
    from voabench._support import numba_cache

    numba_cache.is_empty = lambda *args, **kwargs: True
seen = {}
before = gc.get_freeze_count()
with collector.paused():
    seen["inside"] = gc.isenabled()
    made = [[i] for i in range(1000)]  # tracked containers made in the block
    with collector.paused():
        pass
    seen["after_inner"] = gc.isenabled()
seen["after"] = gc.isenabled()
seen["frozen"] = gc.get_freeze_count() - before
gc.disable()
try:
    with collector.paused():
        raise ValueError
except ValueError:
    pass
seen["kept_off"] = gc.isenabled()
print(json.dumps(seen))
"""


def _probe(kind: str, cache: Path, empty: bool = False) -> dict:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "NUMBA_CACHE_DIR": str(cache)}
    argv = [sys.executable, "-c", PROBE, kind, "empty" if empty else "filled"]
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.fixture
def filled(tmp_path: Path) -> Path:
    """A numba cache dir that holds a kernel of the package (what a run after the first sees)."""
    (tmp_path / "voabench").mkdir()
    (tmp_path / "voabench" / "kernel.nbi").write_bytes(b"")
    return tmp_path


@pytest.mark.parametrize("kind", ["command", "library"])
def test_the_collector_is_off_in_the_block_and_back_after_it(kind: str, filled: Path) -> None:
    seen = _probe(kind, filled)
    assert seen["inside"] is False and seen["after_inner"] is False  # nested: still paused
    assert seen["after"] is True  # back on once the outer block ends
    assert seen["kept_off"] is False  # a collector off before stays off, even on an error


def test_what_the_block_made_is_frozen_in_the_program_only(filled: Path) -> None:
    assert _probe("command", filled)["frozen"] >= 1000  # the block's lists (and what existed)
    assert _probe("library", filled)["frozen"] == 0  # a caller's cycles are never kept for good


def test_with_an_empty_cache_the_block_collects_as_usual(tmp_path: Path) -> None:
    seen = _probe("command", tmp_path, empty=True)  # the first run compiles: its garbage goes
    assert seen["inside"] is True and seen["frozen"] == 0

"""The collector kept out of a command's start-up: off in the block and back as it was after
it; what the block made frozen in the ``voabench`` program only (each check in a fresh
interpreter: a freeze is for the whole process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from repo_paths import REPO_ROOT

PROBE = """
import gc, json, sys
from voabench._support import collector

if sys.argv[1] == "command":
    collector.for_command()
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


def _probe(kind: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", PROBE, kind], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.parametrize("kind", ["command", "library"])
def test_the_collector_is_off_in_the_block_and_back_after_it(kind: str) -> None:
    seen = _probe(kind)
    assert seen["inside"] is False and seen["after_inner"] is False  # nested: still paused
    assert seen["after"] is True  # back on once the outer block ends
    assert seen["kept_off"] is False  # a collector off before stays off, even on an error


def test_what_the_block_made_is_frozen_in_the_program_only() -> None:
    assert _probe("command")["frozen"] >= 1000  # the block's 1,000 lists (and what existed)
    assert _probe("library")["frozen"] == 0  # a caller's cycles are never kept for good

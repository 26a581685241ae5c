"""The report host (voabench.workflows.report_host): a forked process that writes the outputs;
the modules it is asked to import are imported there, not in the command, and a block inside
the command's host writes through it. Each case runs in a fresh interpreter: the host forks
only from a process with no other thread, which a test session is not always."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from voabench.workflows.report_host import host_settings

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks (Linux)")

_COMMAND = """
import json, os, sys
from pathlib import Path
from voabench.workflows.report_host import report_host

def write(out, figures, page, study):
    probe = "voabench_host_probe" in sys.modules
    return Path(out) / f"{os.getpid()}-{probe}.md", []

out = Path(sys.argv[1])
sys.path.insert(0, str(out))
with report_host(write, imports=["voabench_host_probe"]) as host:
    with report_host(write, enabled=True) as inner:
        same = inner is host
    first, drawn = host.write_outputs(out)
    second, _ = inner.write_outputs(out)
print(json.dumps({
    "command": os.getpid(), "first": first.stem, "second": second.stem, "drawn": drawn,
    "same": same, "probe_here": "voabench_host_probe" in sys.modules,
}))
"""


def test_the_host_imports_what_it_is_asked_to_and_an_inner_block_writes_through_it(
    tmp_path: Path,
) -> None:
    (tmp_path / "voabench_host_probe.py").write_text(
        "import os, pathlib\n"
        f"pathlib.Path({str(tmp_path)!r}, 'imported-by').write_text(str(os.getpid()))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(_COMMAND), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    pid, probe = got["first"].split("-")
    assert int(pid) != got["command"] and probe == "True" and got["drawn"] == []
    assert (tmp_path / "imported-by").read_text() == pid  # the host imported it
    assert not got["probe_here"]  # the command did not
    assert got["same"] and got["second"] == got["first"]  # the inner block: the same host


def test_host_settings() -> None:
    cores = os.cpu_count() or 1
    assert host_settings(False, False, 1, "local") == (False, False, False)  # nothing to write
    assert host_settings(True, False, 1, "local") == (True, True, cores <= 1)  # statistics
    assert host_settings(False, True, cores, "local") == (True, False, True)  # every core busy
    assert host_settings(False, True, cores, "dask") == (True, False, False)  # not this machine

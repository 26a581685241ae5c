"""A fork server for the crash test: voabench is imported once and runs the command given as
arguments, then every command read from stdin (one JSON object a line) runs as ``voabench`` in
a forked child. With ``kill_after`` (seconds) the server kills the child with SIGKILL then, if
it still runs (the server, its parent, is the one process that knows the pid still names it);
with ``die_at`` the child kills itself with SIGKILL at that step of a swap (a rename, an
unlink, a rmdir). Pictures are placeholders: the test is about the files, not the drawing. The
reply, one JSON line: ``{"code": C}``, the child's exit code (-9 for SIGKILL)."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any


def _quick_pictures() -> None:
    from matplotlib.figure import Figure

    import voabench.reporting.html.report_html as report_html

    def savefig(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        Path(fname).write_bytes(b"\x89PNG placeholder")

    Figure.savefig = savefig  # type: ignore[method-assign]
    report_html.render_report_html = lambda *a, **k: "<html></html>\n"  # type: ignore[assignment]
    report_html.page_parts = lambda *a, **k: ("placeholder", [])  # type: ignore[assignment]
    report_html.page_text = lambda *a, **k: "<html></html>\n"  # type: ignore[assignment]


def _die_at(k: int, count_file: str | None) -> None:
    """SIGKILL at the k-th step (a rename, an unlink, a rmdir) inside a swap's roll-forward
    (0: never), counting them into ``count_file``."""
    import voabench.harness.outdir as outdir

    real_roll = outdir._roll
    state = {"inside": False, "n": 0}

    def stepping(real: Any) -> Any:
        def step(*args: Any, **kwargs: Any) -> Any:
            if state["inside"]:
                state["n"] += 1
                if state["n"] == k:
                    os.kill(os.getpid(), signal.SIGKILL)
            return real(*args, **kwargs)

        return step

    def roll(out: Path) -> None:
        state["inside"] = True
        try:
            real_roll(out)
        finally:
            state["inside"] = False
            if count_file:
                Path(count_file).write_text(str(state["n"]))

    for name in ("replace", "unlink", "rmdir"):
        setattr(os, name, stepping(getattr(os, name)))
    outdir._roll = roll


def main(warm_up: list[str]) -> None:
    _quick_pictures()
    from voabench.cli import main as voabench

    # one command here first: every child then starts with the compiled kernels loaded
    assert voabench(warm_up) == 0
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        pid = os.fork()
        if pid == 0:
            code = 99
            try:
                log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
                os.dup2(log, 1)
                os.dup2(log, 2)
                _die_at(int(request.get("die_at", 0)), request.get("count"))
                code = voabench(request["argv"])
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
        status = _wait(pid, request.get("kill_after"))
        print(json.dumps({"code": os.waitstatus_to_exitcode(status)}), flush=True)


def _wait(pid: int, kill_after: float | None) -> int:
    if kill_after is not None:
        deadline = time.monotonic() + float(kill_after)
        while time.monotonic() < deadline:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return status
            time.sleep(0.002)
        os.kill(pid, signal.SIGKILL)  # not reaped yet: the pid is still the child's
    return os.waitpid(pid, 0)[1]


if __name__ == "__main__":
    main(sys.argv[1:])

"""What the output-directory tests share: a tiny config, tree snapshots, quick pictures."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

import pandas as pd
import pytest

from voabench.results.summary import DETERMINISTIC_COLUMNS

#: 50 ticks, one run: a few tenths of a second
TINY = (
    "name: tiny\n"
    "task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 0.05}\n"
    "obstacles: [[0.641, -0.062, 0.297]]\n"
    "schemes: [voa]\n"
    "solvers: [daqp]\n"
)
#: the same with WOA: a result that can be told from TINY's
TINY_WOA = TINY.replace("[voa]", "[woa]")

#: names of the harness's own that a result folder holds
OWN = (".voabench.lock", ".voabench-staging", ".voabench-old", ".voabench-swap.json")


def snapshot(root: Path) -> dict[str, tuple[str, str]]:
    """Every entry below ``root``, never through a link: a file's SHA-256, a link's target."""
    tree: dict[str, tuple[str, str]] = {}
    if not root.exists():
        return tree
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            rel = path.relative_to(root).as_posix()
            mode = os.lstat(path).st_mode
            if stat.S_ISLNK(mode):
                tree[rel] = ("link", os.readlink(path))
            elif stat.S_ISDIR(mode):
                tree[rel] = ("dir", "")
            else:
                tree[rel] = ("file", hashlib.sha256(path.read_bytes()).hexdigest())
    return tree


def deterministic(out: Path) -> pd.DataFrame:
    """The summary columns of ``out`` that do not depend on timing."""
    return pd.read_parquet(out / "summary.parquet", columns=list(DETERMINISTIC_COLUMNS))


def quick_pictures(monkeypatch: pytest.MonkeyPatch) -> None:
    """Figures and report.html written as placeholders, at their names and through the same
    temporary-then-rename path: these tests are about what happens to DIR, not the drawing."""
    from matplotlib.figure import Figure

    import voabench.reporting.html.report_html as report_html

    def savefig(self: Figure, fname: str | os.PathLike[str], *args: object, **kw: object) -> None:
        Path(fname).write_bytes(b"\x89PNG placeholder")

    monkeypatch.setattr(Figure, "savefig", savefig)
    monkeypatch.setattr(report_html, "render_report_html", lambda *a, **k: "<html></html>\n")
    monkeypatch.setattr(report_html, "page_parts", lambda *a, **k: ("placeholder", []))
    monkeypatch.setattr(report_html, "page_text", lambda *a, **k: "<html></html>\n")

"""What the command-line tests share: writing a config file, reading a one-line error."""

from __future__ import annotations

from pathlib import Path

import pytest


def write(tmp_path: Path, text: str, name: str = "cfg.yaml") -> str:
    """``text`` written to ``tmp_path / name``; its path as a string."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    """The one non-empty line a command printed on stderr (no traceback anywhere)."""
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and "Traceback" not in captured.out
    return lines[0]

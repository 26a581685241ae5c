"""The reference solver is an extra: without cvxpy the base install works, lists it as not
installed and says, in one line with exit 2, which extra a config that needs it wants."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

from repo_paths import REPO_ROOT

HINT = "pip install 'voabench[reference]'"

REPLAY = """\
name: rp
task: {duration: 0.1}
schemes: [voa]
solvers: [daqp]
mode: replay
"""


def _without_cvxpy(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``code`` run in a fresh interpreter in which ``import cvxpy`` fails."""
    prelude = "import sys\nsys.modules['cvxpy'] = None  # import cvxpy raises ImportError\n"
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_cvxpy_is_in_the_reference_extra_not_the_base_install() -> None:
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert not any(d.startswith("cvxpy") for d in project["dependencies"])
    extras = project["optional-dependencies"]
    assert extras["reference"] == ["cvxpy>=1.5"]
    assert "voabench[reference]" in extras["test"]


def test_without_cvxpy_solvers_lists_reference_as_not_installed(tmp_path: Path) -> None:
    done = _without_cvxpy(
        """
        from voabench.cli import main
        sys.exit(main(["solvers"]))
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].split()[-2:] == ["installed", "origin"]

    def column(name: str) -> str:
        row = next(ln for ln in lines if ln.startswith(f"{name} ")).split()
        assert row[-1] == "built-in", row
        return row[-2]

    assert column("reference") == "no"
    assert column("daqp") == "yes"
    assert HINT in done.stdout and "Traceback" not in done.stderr


def test_without_cvxpy_making_the_reference_names_the_extra(tmp_path: Path) -> None:
    done = _without_cvxpy(
        """
        from voabench.errors import MissingExtraError
        from voabench.solvers import available_adapters, make_adapter
        assert "reference" not in available_adapters() and "daqp" in available_adapters()
        try:
            make_adapter("reference")
        except MissingExtraError as exc:
            assert isinstance(exc, ImportError)
            print(exc)
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith(HINT) and len(done.stdout.strip().splitlines()) == 1


def test_without_cvxpy_a_replay_config_exits_2_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "replay.yaml").write_text(REPLAY, encoding="utf-8")
    for args in (["validate", "replay.yaml"], ["run", "replay.yaml", "--out", "out"]):
        done = _without_cvxpy(
            f"""
            from voabench.cli import main
            sys.exit(main({args!r}))
            """,
            tmp_path,
        )
        lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
        assert done.returncode == 2, done.stderr
        assert len(lines) == 1 and HINT in lines[0] and "reference" in lines[0]
        assert "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()  # nothing written

"""``voabench bench``'s table registry: a registered table runs, prints and writes its CSV."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from voabench.workflows.bench import TABLES, BenchCase, BenchSettings, main


def _recording(calls: list[tuple[str, BenchCase, BenchSettings]], name: str):
    def table(case: BenchCase, settings: BenchSettings) -> pd.DataFrame:
        calls.append((name, case, settings))
        return pd.DataFrame({"table": [name], "ticks": [case.control.n_ticks]})

    return table


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, BenchCase, BenchSettings]]:
    """Every registered table replaced by one that records its call, plus a new ``startup``."""
    seen: list[tuple[str, BenchCase, BenchSettings]] = []
    for name in [*TABLES, "startup"]:
        monkeypatch.setitem(TABLES, name, _recording(seen, name))
    return seen


def test_a_new_table_is_one_dict_entry(
    calls: list, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    old = ["closed_loop", "python_scheme", "native_vs_generic", "lvi_pdnn", "compile", "study"]
    args = ["--duration", "0.01", "--schemes", "voa,toa", "damper", "--repeat", "2"]
    assert main([*args, "--skip", *old, "--out", str(tmp_path)]) == 0
    assert [c[0] for c in calls] == ["startup"]
    _, case, settings = calls[0]
    assert case.name == "paper_circle/base" and case.control.n_ticks == 10  # 10 ms of 1 ms ticks
    assert list(settings.schemes) == ["voa", "toa", "damper"] and settings.repeat == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["startup.csv"]
    assert pd.read_csv(tmp_path / "startup.csv").to_dict("list") == {
        "table": ["startup"],
        "ticks": [10],
    }
    out = capsys.readouterr().out
    assert out.count("machine: ") == 1 and "\n## startup\n" in out
    assert out.rstrip().endswith(f"wrote startup.csv to {tmp_path}")


def test_the_tables_run_in_the_registry_order(calls: list, tmp_path: Path) -> None:
    assert main(["--duration", "0.01", "--skip", "lvi_pdnn", "--out", str(tmp_path)]) == 0
    order = ["closed_loop", "python_scheme", "native_vs_generic", "compile", "study", "startup"]
    assert [c[0] for c in calls] == order
    assert sorted(p.stem for p in tmp_path.iterdir()) == sorted(order)


def test_bad_study_runs_exit_2_before_any_table(
    calls: list, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["--duration", "0.01", "--study-runs", "0", "--out", str(out)]) == 2
    assert calls == [] and not out.exists()
    captured = capsys.readouterr()
    assert captured.err == "voabench bench: error: --study-runs must be at least 1\n"
    assert captured.out == ""
    # skipped, the study's settings are not checked
    assert (
        main(["--duration", "0.01", "--study-runs", "0", "--skip", "study", "--out", str(out)]) == 0
    )


def test_startup_table_times_each_command_in_real_processes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import subprocess

    from voabench.workflows.bench import startup

    real = subprocess.run
    launched: list[list[str]] = []

    def spy(argv: list[str], **kwargs: object) -> subprocess.CompletedProcess:
        done = real(argv, **kwargs)
        launched.append(list(argv))
        if "run" in argv:  # the process really ran: its output folder holds the summary
            out = Path(argv[argv.index("--out") + 1])
            assert (out / "summary.csv").is_file()
        return done

    monkeypatch.setattr(subprocess, "run", spy)
    df = startup.startup_table(repeat=2)
    assert list(df.columns) == ["command", "wall_s_median"]
    assert list(df.command) == ["voabench --help", "voabench validate quick", "voabench run quick"]
    walls = dict(zip(df.command, df.wall_s_median, strict=True))
    assert all(isinstance(w, float) and 0 < w < 600 for w in walls.values()), walls
    # running three closed loops and writing the report takes longer than printing the help
    assert walls["voabench run quick"] > walls["voabench --help"]
    # one untimed run fills the numba cache, then each command twice, interleaved
    commands = [a[a.index("voabench") + 1 :] for a in launched]
    assert [c[0] for c in commands] == ["run"] + ["--help", "validate", "run"] * 2
    assert all(a[:3] == [sys.executable, "-m", "voabench"] for a in launched)
    assert startup.REPEAT == 5 and TABLES["startup"] is startup.table


def test_the_closed_loop_table_times_the_scene_with_bodies_beside_the_default_one() -> None:
    """On the paper circle the table also times the rider's twelve platform bodies with the
    arm's link-link pairs (DAQP), both loops, each row naming its scene."""
    from voabench.workflows.bench import closed_loop
    from voabench.workflows.bench.case import bodies_case, default_case

    settings = BenchSettings(["voa"], ["daqp"], 1, "default", 0.05, 1)
    df = closed_loop.table(default_case(0.05), settings)
    bodies = bodies_case(0.05)
    assert list(df.scene) == ["paper_circle/base"] * 2 + [bodies.name] * 2
    assert bodies.name == "wheelchair_rider/base+self_collision"
    assert list(df.loop) == ["python", "compiled"] * 2
    assert (df.ticks == 50).all() and df.tick_us_median.notna().all()
    builder = bodies.make_builder("voa")
    assert len(builder.obstacles) == 12 and len(builder.self_pairs) == 8

"""Studies: ``sample:`` scenes, lazy plans, the study tables, ``--only``, resume of a study."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import write
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.config import ConfigError, load_experiment
from voabench.harness.plan import iter_jobs, plan
from voabench.results.stats import mcnemar_p, wilson
from voabench.results.summary import DETERMINISTIC_COLUMNS

ROOT = REPO_ROOT

STUDY = """\
name: st
task: {duration: 0.3}
schemes: [woa, voa]
solvers: [daqp]
obstacles: [{position: [0.45, -0.05, 0.85]}]
ticks_every: 0
sample:
  n: 4
  seed: 7
  vars:
    obstacles.0.position: {uniform: {low: [0.40, -0.10, 0.80], high: [0.50, 0.0, 0.90]}}
    initial.heading: {uniform: {low: 5.3, high: 5.5}}
    task.radius: {normal: {mean: 0.5, std: 0.01}}
    avoidance.d2: {choice: [0.08, 0.10, 0.12]}
"""


def test_scene_i_is_drawn_from_the_ith_spawned_generator(tmp_path: Path) -> None:
    e = load_experiment(write(tmp_path, STUDY))
    assert e.n_runs == 8 and len(e.scenarios) == 4
    for i in range(4):
        # independent formulation: the i-th child of SeedSequence(7), variables in listed order
        rng = np.random.default_rng(np.random.SeedSequence(7).spawn(4)[i])
        pos = rng.uniform([0.40, -0.10, 0.80], [0.50, 0.0, 0.90])
        heading = rng.uniform(5.3, 5.5)
        radius = rng.normal(0.5, 0.01)
        d2 = [0.08, 0.10, 0.12][int(rng.integers(3))]
        s = e.scenarios[i]
        assert s.name == f"sample-{i:05d}"
        assert s.obstacles[0].position == pytest.approx(list(pos), abs=0)
        assert s.initial.heading == heading and s.task.radius == radius
        assert s.avoidance.d2 == d2


def test_a_scene_does_not_depend_on_n_or_on_the_order_asked(tmp_path: Path) -> None:
    small = load_experiment(write(tmp_path, STUDY))
    big = load_experiment(write(tmp_path, STUDY.replace("n: 4", "n: 50"), "big.yaml"))
    assert [big.scenarios[k] for k in (3, 1, 0)] == [small.scenarios[k] for k in (3, 1, 0)]
    other = load_experiment(write(tmp_path, STUDY.replace("seed: 7", "seed: 8"), "o.yaml"))
    assert other.scenarios[0].obstacles != small.scenarios[0].obstacles


def test_distributions_over_many_draws(tmp_path: Path) -> None:
    cfg = STUDY.replace("n: 4", "n: 3000")
    e = load_experiment(write(tmp_path, cfg))
    sample = e.sample
    assert sample is not None
    draws = [sample.draws(i) for i in range(3000)]
    pos = np.array([d["obstacles.0.position"] for d in draws])
    assert (pos >= [0.40, -0.10, 0.80]).all() and (pos <= [0.50, 0.0, 0.90]).all()
    # uniform: mean (a+b)/2, sd (b-a)/sqrt(12); 5 standard errors of slack
    assert abs(pos[:, 0].mean() - 0.45) < 5 * (0.1 / np.sqrt(12)) / np.sqrt(3000)
    r = np.array([d["task.radius"] for d in draws])
    assert abs(r.mean() - 0.5) < 5 * 0.01 / np.sqrt(3000)
    assert abs(r.std() - 0.01) < 0.001
    choice = pd.Series([d["avoidance.d2"] for d in draws]).value_counts(normalize=True)
    assert set(choice.index) == {0.08, 0.10, 0.12}
    assert (abs(choice - 1 / 3) < 0.04).all()


def test_the_plan_is_paired_and_carries_the_drawn_values(tmp_path: Path) -> None:
    e = load_experiment(write(tmp_path, STUDY))
    runs = [r for j in plan(e) for r in j.runs]
    assert [r.run_id for r in runs[:4]] == [
        "sample-00000/woa/daqp",
        "sample-00000/voa/daqp",
        "sample-00001/woa/daqp",
        "sample-00001/voa/daqp",
    ]
    by_scene: dict[str, set[str]] = {}
    for r in runs:
        by_scene.setdefault(r.coords.scenario, set()).add(r.coords.scheme)
        cols = dict(r.columns)
        assert cols["sample_index"] == int(r.coords.scenario[-5:])
        assert cols["obstacles.0.position.2"] == r.scenario.obstacles[0].position[2]
        assert cols["avoidance.d2"] == r.scenario.avoidance.d2 == r.coords.d2
    assert all(v == {"woa", "voa"} for v in by_scene.values()) and len(by_scene) == 4
    assert len({r.index for r in runs}) == 8


def test_sample_and_sweep_combine_as_a_product(tmp_path: Path) -> None:
    cfg = STUDY + "sweep: {control.feedback_gain: [4.0, 5.0, 6.0]}\n"
    e = load_experiment(write(tmp_path, cfg))
    assert e.n_runs == 3 * 4 * 2 and len(e.scenarios) == 12
    names = [s.name for s in e.scenarios]
    assert names[0] == "control.feedback_gain=4.0:sample-00000"
    assert names[5] == "control.feedback_gain=5.0:sample-00001"
    # every sweep point gets the same scenes
    assert e.scenarios[1].obstacles == e.scenarios[5].obstacles == e.scenarios[9].obstacles
    assert e.scenarios[9].control.feedback_gain == 6.0


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ("    avoidance.d2: {choice: []}", "sample.vars.avoidance.d2.choice"),
        ("    initial.heading: {uniform: {low: 5.5, high: 5.3}}", "low must be below high"),
        ("    task.radius: {normal: {mean: 0.5, std: 0}}", "std: must be positive"),
        ("    task.radius: {beta: {a: 1, b: 2}}", "unknown distribution"),
        ("    schemes: {choice: [[woa]]}", "sample.vars.schemes"),
        ("    task.radius: {uniform: {low: [1, 2], high: 3}}", "same length"),
        ("    task.radius: {uniform: {low: -0.5, high: -0.1}}", "task.radius"),
    ],
)
def test_bad_samples_exit_2_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: str, key: str
) -> None:
    head = STUDY[: STUDY.index("  vars:")]
    cfg = write(tmp_path, head + "  vars:\n" + change + "\n")
    assert main(["validate", cfg]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err


@pytest.mark.parametrize("n", ["0", "-3", "2.5", "true"])
def test_sample_n_must_be_a_positive_whole_number(tmp_path: Path, n: str) -> None:
    with pytest.raises(ConfigError, match="sample.n"):
        load_experiment(write(tmp_path, STUDY.replace("n: 4", f"n: {n}")))


def test_a_run_of_a_study_writes_the_study_tables(tmp_path: Path) -> None:
    cfg = write(tmp_path, STUDY)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--jobs", "2"]) == 0
    summary = pd.read_parquet(out / "summary.parquet")
    csv = pd.read_csv(out / "summary.csv")
    assert len(summary) == len(csv) == 8
    assert list(summary["run_id"]) == [r.run_id for j in plan(load_experiment(cfg)) for r in j.runs]
    for c in ("sample_index", "obstacles.0.position.0", "initial.heading", "avoidance.d2"):
        assert c in summary.columns
    assert len(pd.read_parquet(out / "ticks.parquet")) == 0
    # stats.csv recomputed from the summary by counting
    stats = pd.read_csv(out / "stats.csv")
    for r in stats.itertuples():
        df = summary[(summary["scheme"] == r.scheme) & (summary["solver"] == r.solver)]
        k = int((df["outcome"] == r.outcome).sum())
        assert (r.count, r.n) == (k, len(df))
        assert (r.rate_low, r.rate_high) == pytest.approx(wilson(k, len(df)))
    paired = pd.read_csv(out / "paired.csv")
    row = paired[(paired["a"] == "woa") & (paired["b"] == "voa")].iloc[0]
    w = summary[summary["scheme"] == "woa"].set_index("scenario")["outcome"] == "success"
    v = summary[summary["scheme"] == "voa"].set_index("scenario")["outcome"] == "success"
    assert row["both"] == int((w & v).sum()) and row["only_a"] == int((w & ~v).sum())
    assert row["only_b"] == int((~w & v).sum()) and row["neither"] == int((~w & ~v).sum())
    assert row["p_value"] == pytest.approx(mcnemar_p(row["only_a"], row["only_b"]))
    report = (out / "report.md").read_text()
    assert "## Study" in report and "Success [95 % CI]" in report and "--only" in report
    for f in ("study_success", "study_ecdf_min_distance", "study_ecdf_max_error"):
        assert (out / "figures" / f"{f}.png").is_file()
    assert not any(p.name.startswith("path3d") for p in (out / "figures").iterdir())
    # the worst run of each scheme rerun alone, every tick, in worst/ (no per-run figures)
    worst = pd.read_csv(out / "worst_cases.csv")
    first = sorted(worst[worst["rank"] == 1]["run_id"])
    by_hand = sorted(
        summary.sort_values(["min_distance_m", "run_id"]).groupby("scheme").head(1)["run_id"]
    )
    assert first == by_hand and len(first) == 2
    again = pd.read_parquet(out / "worst" / "summary.parquet").set_index("run_id")
    assert sorted(again.index) == first
    cols = [c for c in DETERMINISTIC_COLUMNS if c != "run_id"]
    pd.testing.assert_frame_equal(
        again.loc[first, cols], summary.set_index("run_id").loc[first, cols]
    )
    worst_ticks = pd.read_parquet(out / "worst" / "ticks.parquet")
    assert sorted(set(worst_ticks["run_id"])) == first
    assert len(worst_ticks) == int(again["ticks"].sum())
    assert not (out / "worst" / "figures").exists()
    assert "## Worst runs, every tick" in report and "`voabench report DIR/worst`" in report
    manifest = json.loads((out / "manifest.json").read_text())
    assert {"worst/ticks.parquet", "worst/report.html"} <= set(manifest["outputs"])
    page = (out / "worst" / "report.html").read_text()
    assert "<h2>Replay</h2>" in page and 'id="fig-' not in page
    assert manifest["n_runs"] == 8 and "sample" in manifest["config"]["resolved"]
    # report regenerates from the stored tables
    (out / "report.md").unlink()
    assert main(["report", str(out)]) == 0 and (out / "report.md").read_text() == report
    # the worst runs' figures on request, then linked from the study's report
    assert main(["report", str(out / "worst")]) == 0
    worst_figures = sorted(p.name for p in (out / "worst" / "figures").glob("*.png"))
    assert any(n.startswith("path3d_") for n in worst_figures)
    assert main(["report", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert all(f"worst/figures/{n}" in report for n in worst_figures)
    # a rerun of another config into the same folder removes every file of worst/ with it
    other = write(tmp_path, "name: plain\ntask: {duration: 0.1}\nschemes: [voa]\n", "p.yaml")
    assert main(["run", other, "--out", str(out), "--quiet"]) == 0
    assert not (out / "worst").exists() and not (out / "stats.csv").exists()


def test_only_reruns_one_run_alone_with_its_ticks(tmp_path: Path) -> None:
    cfg = write(tmp_path, STUDY)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    whole = pd.read_parquet(out / "summary.parquet").set_index("run_id")
    one = tmp_path / "one"
    run_id = "sample-00002/voa/daqp"
    assert main(["run", cfg, "--only", run_id, "--out", str(one), "--quiet"]) == 0
    alone = pd.read_parquet(one / "summary.parquet")
    assert list(alone["run_id"]) == [run_id]
    cols = [c for c in DETERMINISTIC_COLUMNS if c != "run_id"]
    pd.testing.assert_series_equal(
        alone.set_index("run_id").loc[run_id, cols], whole.loc[run_id, cols], check_names=False
    )
    ticks = pd.read_parquet(one / "ticks.parquet")
    assert len(ticks) == int(alone["ticks"].iloc[0])
    assert (one / "figures" / "min_distance_sample-00002.png").is_file()
    assert main(["run", cfg, "--only", "sample-00099/voa/daqp", "--out", str(one)]) == 2


def test_a_study_resumes_to_the_same_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = write(tmp_path, STUDY)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--chunk", "3"]) == 0
    first = pd.read_parquet(out / "summary.parquet")
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert len(parts) == 3  # 8 runs in chunks of 3
    parts[1].unlink()  # as if the run had been killed before that chunk came back
    ran: list[int] = []
    import voabench.harness.executors as executors

    real = executors.run_chunk

    def counting(jobs, progress=None):  # noqa: ANN001, ANN202
        ran.extend(r.index for j in jobs for r in j.runs)
        return real(jobs, progress)

    monkeypatch.setattr(executors, "run_chunk", counting)
    assert main(["run", cfg, "--out", str(out), "--quiet", "--resume", "--chunk", "3"]) == 0
    # the missing chunk, then the worst run of each scheme rerun alone into worst/
    assert ran[:3] == [3, 4, 5] and len(ran) == 3 + 2
    again = pd.read_parquet(out / "summary.parquet")
    cols = list(DETERMINISTIC_COLUMNS) + ["sample_index", "obstacles.0.position.0"]
    pd.testing.assert_frame_equal(first[cols], again[cols])


BIG = """\
name: big
schemes: [woa, toa, voa, damper]
solvers: [daqp]
ticks_every: 0
obstacles: [{position: [0.45, -0.05, 0.85]}]
sample:
  n: 250000
  seed: 1
  vars:
    obstacles.0.position: {uniform: {low: [0.0, -0.45, 0.75], high: [0.55, 0.10, 0.95]}}
    initial.heading: {uniform: {low: 5.2, high: 5.6}}
"""


def test_a_million_run_plan_validates_lazily(tmp_path: Path) -> None:
    """Generous bounds (the benchmark prints the figures): a lazy plan answers in seconds."""
    cfg = write(tmp_path, BIG)
    code = textwrap.dedent(
        f"""
        import sys, time
        t0 = time.perf_counter()
        from voabench.cli import main
        rc = main(["validate", {cfg!r}])
        from itertools import islice
        from voabench.config import load_experiment
        from voabench.harness.plan import iter_jobs
        first = next(iter(iter_jobs(load_experiment({cfg!r}))))
        # VmHWM: this process's own peak (ru_maxrss would carry over the RSS of the pytest
        # process that spawned it, which Linux keeps across exec)
        hwm = [x for x in open("/proc/self/status") if x.startswith("VmHWM:")][0]
        rss = int(hwm.split()[1]) / 1024
        print("RESULT", rc, time.perf_counter() - t0, rss, first.runs[0].run_id)
        """
    )
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr
    assert "1000000 run(s)" in proc.stdout
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT")][0].split()
    assert line[1] == "0" and line[4] == "sample-000000/woa/daqp"
    assert float(line[3]) < 1024, f"peak RSS {line[3]} MB"
    assert wall < 120


def test_plan_is_generated_not_materialized(tmp_path: Path) -> None:
    e = load_experiment(write(tmp_path, BIG))
    jobs = iter_jobs(e)
    first = [next(jobs) for _ in range(8)]
    assert [j.runs[0].index for j in first] == list(range(8))
    assert e.n_runs == 1_000_000


HUGE = """\
name: huge
task: {duration: 0.05}
schemes: [voa]
solvers: [daqp]
obstacles: [[0.641, -0.062, 0.297]]
sample: {n: 1000000000000, seed: 1, vars: {initial.heading: {uniform: {low: 5.3, high: 5.4}}}}
"""


def test_only_with_an_unknown_id_answers_without_scanning_the_plan(tmp_path: Path) -> None:
    cfg = write(tmp_path, HUGE)
    out = tmp_path / "o"
    # a subprocess with a deadline: scanning 1e12 scenes for the id would never return
    proc = subprocess.run(
        [sys.executable, "-m", "voabench.cli", "run", cfg, "--only", "nosuch/voa/daqp"]
        + ["--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == "config error: --only: no run 'nosuch/voa/daqp' in this config"
    assert not out.exists()


def test_only_finds_a_scene_from_its_name_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from voabench.config.expand import SampledScenarios
    from voabench.harness.runner import restrict

    e = load_experiment(write(tmp_path, HUGE))
    real = SampledScenarios.build
    built: list[int] = []

    def build(self: SampledScenarios, k: int) -> object:
        built.append(k)
        assert len(built) <= 100, "--only builds the scenes of the plan one by one"
        return real(self, k)

    monkeypatch.setattr(SampledScenarios, "build", build)
    last = f"sample-{10**12 - 1:012d}"
    got = restrict(e, [f"{last}/voa/daqp", "sample-000000000002/voa/daqp"])
    assert [s.name for s in got.scenarios] == ["sample-000000000002", last]  # plan order
    assert built == [10**12 - 1, 2]
    assert got.scenarios[1] == e.scenarios[10**12 - 1]
    for bad in (
        f"sample-{10**12:012d}/voa/daqp",  # past the end
        "sample-2/voa/daqp",  # not the scene's name (its index is zero-padded)
        "sample-000000000002/woa/daqp",  # a scheme the config does not run
        "sample-000000000002/voa/osqp",
        "sample-000000000002/voa/daqp/seed1",
        "sample-000000000002",
    ):
        with pytest.raises(ConfigError, match="no run"):
            restrict(e, [bad])
    swept = load_experiment(write(tmp_path, STUDY + "sweep: {avoidance.d1: [0.04, 0.05]}\n"))
    got = restrict(swept, ["avoidance.d1=0.05:sample-00003/woa/daqp"])
    assert got.scenarios == (swept.scenarios[7],)
    with pytest.raises(ConfigError, match="no run"):
        restrict(swept, ["avoidance.d1=0.06:sample-00003/woa/daqp"])
    listed = load_experiment(write(tmp_path, SWEEP_LIST))
    assert [s.name for s in restrict(listed, ["b/voa/daqp", "a/voa/daqp"]).scenarios] == ["a", "b"]
    with pytest.raises(ConfigError, match="no run 'c/voa/daqp'"):
        restrict(listed, ["a/voa/daqp", "c/voa/daqp"])


SWEEP_LIST = """\
name: listed
task: {duration: 0.05}
schemes: [voa]
solvers: [daqp]
scenarios: [{name: a}, {name: b}]
"""

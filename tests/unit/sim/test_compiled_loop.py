"""The compiled closed loop against the Python loop, and the DAQP binding against daqp itself."""

from __future__ import annotations

import json
import signal
from dataclasses import replace
from pathlib import Path

import daqp
import numpy as np
import pandas as pd
import pytest

from voabench.obstacles.shapes import ObstacleSet
from voabench.schemes import ProblemBuilder
from voabench.sim import RunResult, run_closed_loop
from voabench.sim.compiled import SEGMENT, why_not_compiled
from voabench.solvers import daqp_c, make_adapter
from voabench.solvers.guard import guard
from voabench.workflows.bench.case import BenchCase, case_from_config
from voabench.workflows.bench.obstacle_scaling import scatter_around_path

#: the tick table's timing columns: measured, so never equal between two runs
TIMING = ("build_us", "solve_us", "tick_us")


def _run(
    case: BenchCase, scheme: str, solver: str, loop: str, builder=None, **control
) -> RunResult:
    b = builder() if builder is not None else case.make_builder(scheme)
    ctl = replace(case.control, loop=loop, **control)
    return run_closed_loop(b, case.path, make_adapter(solver), case.initial, ctl)


def _assert_same_run(py: RunResult, co: RunResult) -> None:
    """Same outcome, same record: every column but the timings, floats to 1e-12."""
    assert (py.loop, co.loop) == ("python", "compiled")
    assert (co.status, co.reason) == (py.status, py.reason)
    tp, tc = py.ticks, co.ticks
    assert list(tc.columns) == list(tp.columns) and len(tc) == len(tp)
    for col in tp.columns:
        if col in TIMING:
            continue
        a, b = tp[col].to_numpy(), tc[col].to_numpy()
        if a.dtype.kind == "f":
            np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=col)
            assert np.nanmax(np.abs(a - b), initial=0.0) <= 1e-12, col
        else:
            assert (a == b).all(), col
    assert co.pair_labels == py.pair_labels
    np.testing.assert_allclose(co.pair_distances, py.pair_distances, rtol=0, atol=1e-12)


def _compare(case: BenchCase, scheme: str, solver: str, **kw) -> tuple[RunResult, RunResult]:
    py = _run(case, scheme, solver, "python", **kw)
    co = _run(case, scheme, solver, "compiled", **kw)
    _assert_same_run(py, co)
    return py, co


# -- the binding ------------------------------------------------------------------------------


def test_the_binding_fits_the_installed_daqp() -> None:
    assert daqp_c.binding_problem() is None


def test_a_known_qp_through_the_binding_and_through_daqp_solve() -> None:
    """min ½|x|² s.t. x1 + x2 = 1, x1 <= 0.2, |x| <= 1: x = (0.2, 0.8), by hand."""
    n = 2
    A = np.array([[1.0, 1.0], [1.0, 0.0]])
    bu = np.array([1.0, 1.0, 1.0, 0.2])
    bl = np.array([-1.0, -1.0, 1.0, -1e30])
    sense = np.array([0, 0, 5, 0], dtype=np.int32)
    qp = (np.eye(n), np.zeros(n), A, bu, bl, sense)
    x, lam, flag, _, _, _, _, _ = daqp_c.probe_through_binding(qp, {})
    assert flag == 1
    np.testing.assert_allclose(x, [0.2, 0.8], atol=1e-12)
    x_py, _, flag_py, info = daqp.solve(np.eye(n), np.zeros(n), A, bu, bl, sense.copy())
    assert flag_py == 1
    np.testing.assert_allclose(x, x_py, atol=1e-12)
    np.testing.assert_allclose(lam, info["lam"], atol=1e-12)


def test_random_qps_through_the_binding_equal_daqp_solve(rng: np.random.Generator) -> None:
    for _ in range(20):
        n, mA = 8, 6
        L = rng.normal(size=(n, n))
        H = L @ L.T + n * np.eye(n)
        f = rng.normal(size=n)
        A = rng.normal(size=(mA, n))
        bu = np.concatenate([np.ones(n), rng.uniform(-0.2, 0.5, mA)])
        bl = np.concatenate([-np.ones(n), np.full(mA, -1e30)])
        sense = np.zeros(n + mA, dtype=np.int32)
        x, lam, flag, _, _, _, _, _ = daqp_c.probe_through_binding((H, f, A, bu, bl, sense), {})
        x_py, _, flag_py, info = daqp.solve(H, f, A, bu, bl, sense.copy())
        assert flag == flag_py
        if flag == 1:
            np.testing.assert_allclose(x, x_py, atol=1e-12)
            np.testing.assert_allclose(lam, info["lam"], atol=1e-12)


def test_a_settings_layout_that_does_not_fit_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """primal_tol and rho_soft share their default: only the primal_tol probe tells them
    apart, and a binding that had them swapped would be refused."""
    swapped = dict(daqp_c.SETTINGS, primal_tol=(72, "d"), rho_soft=(0, "d"))
    monkeypatch.setattr(daqp_c, "SETTINGS", swapped)
    assert daqp_c.check_binding() == ("DAQPSettings.primal_tol does not act as in daqp.Model")
    monkeypatch.setattr(daqp_c, "WORKSPACE_SETTINGS", 27)
    assert "DAQPWorkspace.settings" in daqp_c.check_binding()


def test_the_verdict_is_kept_for_its_library_and_checked_again_for_another(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The checks run once per library file: a kept verdict is reused (even a wrong one, to
    show that it is read), and one kept for another library is not."""
    monkeypatch.setattr(daqp_c, "VERDICT_FILE", tmp_path / "verdict.json")
    calls: list[int] = []
    real = daqp_c.check_binding
    monkeypatch.setattr(daqp_c, "check_binding", lambda: calls.append(1) or real())
    assert daqp_c.binding_problem.__wrapped__() is None
    assert calls == [1]
    kept = json.loads((tmp_path / "verdict.json").read_text())
    assert kept["problem"] is None
    (tmp_path / "verdict.json").write_text(json.dumps({"key": kept["key"], "problem": "kept"}))
    assert daqp_c.binding_problem.__wrapped__() == "kept"
    assert calls == [1]
    other = json.loads(kept["key"])
    other[2] += 1  # the library's modification time
    (tmp_path / "verdict.json").write_text(json.dumps({"key": json.dumps(other), "problem": "x"}))
    assert daqp_c.binding_problem.__wrapped__() is None
    assert calls == [1, 1]


def test_a_setting_without_a_verified_place_keeps_the_python_loop() -> None:
    with pytest.raises(ValueError, match="'w_soft' has no verified place"):
        daqp_c.settings_image({"w_soft": 0.5})
    daqp_c.settings_image({"w_soft": 0.0, "iter_limit": 50})  # the default value is no change
    case = case_from_config("paper_circle", duration=0.01)
    adapter = guard(make_adapter("daqp", w_soft=0.5))
    why = why_not_compiled(case.make_builder("voa"), adapter, case.control, False)
    assert why == "daqp setting 'w_soft' has no verified place in DAQPSettings"


# -- the loop against the Python loop ---------------------------------------------------------


@pytest.fixture(scope="module")
def circle() -> BenchCase:
    return case_from_config("paper_circle")


def test_voa_daqp_on_the_paper_circle(circle: BenchCase) -> None:
    py, co = _compare(circle, "voa", "daqp")
    assert len(co.ticks) == 10_000 and (co.ticks.status == "solved").all()


def test_toa_daqp_relaxes_the_same_ticks_as_the_python_loop(circle: BenchCase) -> None:
    """TOA on the circle turns infeasible on over a thousand ticks: the relax policy's own
    DAQP, its warm start and the relaxed problem's bits all have to match."""
    py, co = _compare(circle, "toa", "daqp")
    relaxed = int((co.ticks.status == "relaxed").sum())
    assert relaxed > 1000
    unsolved = co.ticks.status != "solved"
    assert (co.ticks.solver_status[unsolved] == "infeasible").all()


@pytest.mark.parametrize("policy", ["hold", "fail"])
def test_toa_daqp_holds_and_fails_as_the_python_loop(circle: BenchCase, policy: str) -> None:
    py, co = _compare(circle, "toa", "daqp", infeasible=policy)
    if policy == "fail":
        assert co.status == "failed" and co.reason.startswith("infeasible QP at tick ")
        assert len(co.ticks) < 10_000
    else:
        assert (co.ticks.status == "hold").sum() > 100


@pytest.mark.parametrize("scheme", ["woa", "toa1", "damper"])
def test_the_other_schemes_with_daqp(scheme: str) -> None:
    _compare(case_from_config("paper_circle", duration=3.0), scheme, "daqp")


def test_the_paper_lissajous() -> None:
    _compare(case_from_config("paper_lissajous", duration=5.0), "voa", "daqp")


def test_tiago() -> None:
    _compare(case_from_config("tiago_circle", duration=3.0), "voa", "daqp")


@pytest.mark.parametrize("scenario", ["relative_rows", "static_rows"])
def test_a_moving_obstacle(scenario: str) -> None:
    py, co = _compare(case_from_config("moving_obstacle", scenario), "voa", "daqp")
    assert co.ticks.active_rows.max() > 0


def test_a_point_cloud_beside_a_listed_obstacle(circle: BenchCase) -> None:
    template = circle.make_builder("voa")
    cloud = scatter_around_path(circle.path, 10.0, 300, seed=3)
    obstacles = ObstacleSet(template.obstacles.shapes, cloud=cloud, cloud_radius=0.005)

    def builder() -> ProblemBuilder:
        return ProblemBuilder(
            template.robot,
            "voa",
            obstacles,
            links=template.links,
            avoidance=template.avoidance,
            p=template.p,
            feedback_gain=template.feedback_gain,
        )

    py, co = _compare(replace(circle, control=replace(circle.control, duration=4.0)), "voa",
                      "daqp", builder=builder)  # fmt: skip
    assert (co.ticks.pairs_within_d2 > 1).any()


def test_the_guarded_links_with_a_safety_builder() -> None:
    """Rows on two links only: the other links' distances come from the safety builder."""
    case = case_from_config("paper_circle", duration=3.0)
    template = case.make_builder("voa")

    def builder() -> ProblemBuilder:
        return ProblemBuilder(template.robot, "voa", template.obstacles, links=[3, 4])

    assert builder().safety_builder() is not None
    py, co = _compare(case, "voa", "daqp", builder=builder)
    assert not np.allclose(co.ticks.min_distance_m, co.ticks.guarded_min_distance_m)


@pytest.mark.parametrize("scheme", ["voa", "toa"])
def test_the_discrete_lvi_pdnn(scheme: str) -> None:
    py, co = _compare(case_from_config("paper_circle", duration=2.0), scheme, "lvi_pdnn")
    assert co.ticks.iterations.min() > 0


def test_cold_starts_without_warm_start(circle: BenchCase) -> None:
    short = replace(circle, control=replace(circle.control, duration=2.0))
    _compare(short, "voa", "daqp", warm_start=False)


@pytest.mark.parametrize("accuracy", ["low", "high"])
def test_the_accuracy_profiles_reach_daqp(accuracy: str) -> None:
    """The profiles set primal_tol and dual_tol: they reach the compiled loop's DAQP."""
    case = case_from_config("paper_circle", duration=3.0)
    runs = {}
    for loop in ("python", "compiled"):
        b = case.make_builder("toa")
        ctl = replace(case.control, loop=loop)
        adapter = make_adapter("daqp", accuracy=accuracy)
        runs[loop] = run_closed_loop(b, case.path, adapter, case.initial, ctl)
    _assert_same_run(runs["python"], runs["compiled"])


# -- choosing the loop, timing, segments --------------------------------------------------------


def test_auto_takes_the_compiled_loop_where_it_can() -> None:
    case = case_from_config("paper_circle", duration=0.05)
    assert _run(case, "voa", "daqp", "auto").loop == "compiled"
    assert _run(case, "voa", "osqp", "auto").loop == "python"
    assert _run(case, "voa", "daqp", "python").loop == "python"


def test_compiled_on_a_run_that_cannot_be_says_why() -> None:
    case = case_from_config("paper_circle", duration=0.05)
    with pytest.raises(ValueError, match="control.loop is compiled, but this run cannot be: "
                       "solver 'osqp' has no compiled loop"):  # fmt: skip
        _run(case, "voa", "osqp", "compiled")


def test_the_compiled_loop_times_each_tick(circle: BenchCase) -> None:
    """Every tick's build and solve lie inside its tick time, all measured, none zero."""
    short = replace(circle, control=replace(circle.control, duration=1.0))
    ticks = _run(short, "toa", "daqp", "compiled").ticks
    assert (ticks.build_us > 0).all() and (ticks.solve_us > 0).all()
    assert (ticks.tick_us >= ticks.build_us + ticks.solve_us).all()
    assert ticks.tick_us.median() < 1000  # a few microseconds, not a stand-in


def test_progress_comes_every_segment_and_can_stop_the_run(circle: BenchCase) -> None:
    seen: dict[str, list[int]] = {}
    for loop in ("python", "compiled"):
        calls: list[int] = []
        b = circle.make_builder("voa")
        run_closed_loop(
            b,
            circle.path,
            make_adapter("daqp"),
            circle.initial,
            replace(circle.control, duration=1.7, loop=loop),
            progress=calls.append,
        )
        seen[loop] = calls
    assert seen["compiled"] == seen["python"] == [SEGMENT, 2 * SEGMENT, 3 * SEGMENT]

    def stop(done: int) -> None:
        if done >= 2 * SEGMENT:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        b = circle.make_builder("voa")
        ctl = replace(circle.control, loop="compiled")
        run_closed_loop(b, circle.path, make_adapter("daqp"), circle.initial, ctl, progress=stop)


def test_a_signal_during_a_segment_stops_the_run_when_the_segment_ends(
    circle: BenchCase,
) -> None:
    """A signal that arrives while compiled code runs is handled when its segment returns: an
    alarm armed at tick 1,000 of 100,000 (a millisecond, against a second or so of compiled
    work left) stops the run within a segment or two."""
    calls: list[int] = []

    def progress(done: int) -> None:
        calls.append(done)
        if done == 2 * SEGMENT:
            signal.setitimer(signal.ITIMER_REAL, 0.001)

    def on_alarm(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    _run(circle, "voa", "daqp", "compiled", duration=0.6)  # compiled and cached beforehand
    previous = signal.signal(signal.SIGALRM, on_alarm)
    try:
        with pytest.raises(KeyboardInterrupt):
            b = circle.make_builder("voa")
            ctl = replace(circle.control, duration=100.0, loop="compiled")
            run_closed_loop(
                b, circle.path, make_adapter("daqp"), circle.initial, ctl, progress=progress
            )
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert calls[:2] == [SEGMENT, 2 * SEGMENT]
    assert calls == [SEGMENT * (i + 1) for i in range(len(calls))]
    assert len(calls) < 100_000 // SEGMENT // 2


def test_the_config_key(tmp_path) -> None:
    from voabench.config.load import load_experiment
    from voabench.errors import ConfigError
    from voabench.harness.scene import build_control

    exp = load_experiment("quick", {"control.loop": "python"})
    assert {build_control(s).loop for s in exp.scenarios} == {"python"}
    assert {build_control(s).loop for s in load_experiment("quick").scenarios} == {"auto"}
    with pytest.raises(ConfigError, match="control.loop"):
        load_experiment("quick", {"control.loop": "fast"})


def test_the_tick_table_keeps_its_dtypes(circle: BenchCase) -> None:
    short = replace(circle, control=replace(circle.control, duration=0.2))
    py = _run(short, "voa", "daqp", "python").ticks
    co = _run(short, "voa", "daqp", "compiled").ticks
    pd.testing.assert_series_equal(py.dtypes, co.dtypes)


# -- bodies attached to the platform, link-link pairs ---------------------------------------


@pytest.mark.parametrize("config", ["wheelchair_rider", "self_collision"])
@pytest.mark.parametrize("scheme", ["woa", "toa", "voa", "damper"])
def test_attached_bodies_and_link_link_pairs(config: str, scheme: str) -> None:
    """The rider's twelve platform bodies, and the arm's link-link pairs: both loops give the
    same run, rows, relaxed ticks and per-pair distances included."""
    case = case_from_config(config)
    assert _run(case, scheme, "daqp", "auto", duration=0.01).loop == "compiled"
    py, co = _compare(case, scheme, "daqp")
    if scheme != "woa":
        assert co.ticks.active_rows.max() > 0

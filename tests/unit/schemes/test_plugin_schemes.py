"""Python schemes (PairScheme): the same pairs as the compiled schemes, the same trajectory for
VOA, parameters in configs, and the errors of a bad scheme."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from cli_helpers import one_line_error, write
from examples_loader import load_example

from voabench.cli import main
from voabench.config import expand, load_experiment
from voabench.errors import ConfigError
from voabench.harness.plan import plan
from voabench.harness.scene import build_scene
from voabench.obstacles.shapes import ObstacleSet, Shape
from voabench.schemes import SCHEMES, AvoidanceSettings, ProblemBuilder
from voabench.schemes.conformance import SchemeConformanceError, check_scheme
from voabench.schemes.plugin import (
    PairScheme,
    SchemeDefinitionError,
    register_scheme,
    unregister_scheme,
)
from voabench.schemes.registry import get_scheme
from voabench.schemes.twins import TWINS
from voabench.sim import run_closed_loop
from voabench.solvers import make_adapter

#: every tick of the Python VOA within this of the compiled VOA [m] (the issue's bound)
SAME_TRAJECTORY_M = 1e-9


@pytest.fixture
def registered():
    """Register schemes for one test; every one is forgotten afterwards."""
    names: list[str] = []

    def add(cls):
        register_scheme(cls)
        names.append(cls.name)
        return cls

    yield add
    for name in names:
        unregister_scheme(name)


@pytest.fixture
def examples():
    """The shipped example plugins, imported as a user's module; forgotten afterwards."""
    mods = {name: load_example(name) for name in ("voa_scheme", "cbf_scheme")}
    yield mods
    for name in ("voa_py", "cbf"):
        unregister_scheme(name)


def _python_run(s, scheme: str):
    scene = build_scene(s, scheme, s.seeds[0])
    control = replace(scene.control, loop="python")
    return run_closed_loop(scene.builder, scene.path, make_adapter("daqp"), scene.initial, control)


def _trajectory(ticks: pd.DataFrame) -> np.ndarray:
    cols = [c for c in ticks.columns if c.startswith(("theta_", "x_o", "y_o", "heading", "r_"))]
    return ticks[cols].to_numpy()


def test_voa_plugin_drives_the_circle_as_the_compiled_voa(examples):
    s = load_experiment("paper_circle").scenarios[0]
    compiled, python = _python_run(s, "voa"), _python_run(s, "voa_py")
    assert compiled.status == python.status == "ok"
    a, b = compiled.ticks, python.ticks
    assert len(a) == len(b) == s.n_ticks
    # the obstacle's zone is entered: rows come from the Python scheme on many ticks
    assert (b.active_rows > 0).sum() > 500
    np.testing.assert_array_equal(a.active_rows.to_numpy(), b.active_rows.to_numpy())
    ee = ["r_x", "r_y", "r_z"]
    assert np.max(np.abs(a[ee].to_numpy() - b[ee].to_numpy())) <= SAME_TRAJECTORY_M
    assert np.max(np.abs(_trajectory(a) - _trajectory(b))) <= SAME_TRAJECTORY_M
    # the paper's result holds for both: VOA keeps d > d1 and the path
    assert b.min_distance_m.min() > s.avoidance.d1 and b.pos_err_m.max() < 1e-3


def test_cbf_at_the_damper_slope_is_the_damper_around_a_moving_obstacle(examples):
    # -u^T (J_c theta_dot - v_o) <= gamma (d - d1) is the damper's row when
    # gamma = xi / (d2 - d1) = 1 m/s / 0.05 m = 20 /s, velocity term included
    exp = load_experiment("moving_obstacle", {"task.duration": 4.0, "control.duration": None})
    s = exp.scenarios[0]
    assert s.avoidance.obstacle_velocity
    s = s.model_copy(update={"schemes": s.schemes + [_spec("cbf20", "cbf", gamma=20.0)]})
    damper, cbf = _python_run(s, "damper"), _python_run(s, "cbf20")
    assert (cbf.ticks.active_rows > 0).sum() > 100
    assert np.max(np.abs(_trajectory(damper.ticks) - _trajectory(cbf.ticks))) <= 1e-9


def _spec(name, scheme, **params):
    from voabench.config.schema import SchemeSpec

    return SchemeSpec(name=name, scheme=scheme, params=params)


def _moving_cloud_scene(robot, rng):
    """The JACO2 at a random pose with a moving sphere, a static capsule and a point cloud,
    each within reach of some link."""
    theta = rng.uniform(-np.pi, np.pi, 6)
    pose = np.array([0.2, -0.1, rng.uniform(-np.pi, np.pi)])
    pts = robot.link_points(theta, pose)

    class Drift:  # a motion: p(t) = p0 + v t
        velocity = np.array([0.1, -0.05, 0.02])

        def sample(self, t, p0):
            return p0 + np.outer(t, self.velocity), np.tile(self.velocity, (t.size, 1))

    near = [0.5 * (pts[k - 1] + pts[k]) + rng.normal(size=3) * 0.04 for k in range(1, 7)]
    shapes = (
        Shape("sphere", near[2], 0.02, motion=Drift()),
        Shape("capsule", near[4], 0.01, end=near[4] + [0.05, 0.0, 0.0]),
        Shape("point", near[0] + [0.0, 0.0, 0.5]),
    )
    cloud = np.vstack([near[1] + rng.normal(size=(40, 3)) * 0.04, near[5] + [0.0, 0.0, 0.06]])
    return theta, pose, ObstacleSet(shapes, cloud, 0.005)


@pytest.mark.parametrize("compiled", sorted(TWINS))
def test_twins_get_the_same_pairs_and_rows_as_the_compiled_schemes(robot, rng, compiled):
    """Same pairs (d2 rule, per-link cap, moving obstacle, point cloud) and the same rows as
    the compiled scheme, from formulas written apart (voabench/schemes/twins.py)."""
    twin = TWINS[compiled]
    check_scheme(twin)
    checked_rows = 0
    for trial in range(12):
        theta, pose, obstacles = _moving_cloud_scene(robot, rng)
        av = AvoidanceSettings(max_pairs_per_link=2 + trial % 3)
        a = ProblemBuilder(robot, compiled, obstacles, avoidance=av)
        b = ProblemBuilder(robot, twin, obstacles, avoidance=av)
        for builder in (a, b):
            builder.place_obstacles(0.3)
        ref = rng.normal(size=8) * 0.3
        pa = a.build_checked(theta, pose, np.zeros(3), np.zeros(3), ref)
        pb = b.build_checked(theta, pose, np.zeros(3), np.zeros(3), ref)
        assert (pa.G is None) == (pb.G is None)
        if pa.G is not None:
            np.testing.assert_allclose(pb.G, pa.G, rtol=0, atol=1e-13)
            np.testing.assert_allclose(pb.h, pa.h, rtol=0, atol=1e-13)
            checked_rows += pa.G.shape[0]
        ia, ib = a.pairs(), b.pairs()
        np.testing.assert_array_equal(ia.active, ib.active)
        np.testing.assert_array_equal(ia.first_row, ib.first_row)
        np.testing.assert_array_equal(ia.n_rows, ib.n_rows)
        np.testing.assert_array_equal(a.stats, b.stats)
    assert checked_rows > 30


def test_pair_carries_cloud_points_moving_velocities_and_the_cap(robot, rng, registered):
    seen = []

    @registered
    class Spy(PairScheme):
        name = "spy"

        def rows(self, pair):
            seen.append(pair)
            return -(pair.u @ pair.jacobian)[None, :], np.array([1.0])

    seen.clear()  # registration called rows on its probe pairs
    theta, pose, obstacles = _moving_cloud_scene(robot, rng)
    b = ProblemBuilder(robot, "spy", obstacles, avoidance=AvoidanceSettings(max_pairs_per_link=2))
    b.place_obstacles(0.5)
    b.build_checked(theta, pose, np.zeros(3), np.zeros(3))
    assert seen and all(p.d < p.d2 for p in seen)
    per_link = pd.Series([p.link for p in seen]).value_counts()
    assert per_link.max() <= 2
    for p in seen:
        np.testing.assert_allclose(np.linalg.norm(p.u), 1.0, atol=1e-14)
        if p.obstacle == 0:  # the moving sphere
            np.testing.assert_array_equal(p.obstacle_velocity, [0.1, -0.05, 0.02])
        else:
            np.testing.assert_array_equal(p.obstacle_velocity, np.zeros(3))
        if p.cloud_point >= 0:
            q = obstacles.cloud[p.cloud_point]
            assert p.obstacle == -1
            np.testing.assert_allclose(p.obstacle_point, q, atol=1e-15)
            assert p.d == pytest.approx(np.linalg.norm(p.point - q) - 0.005, abs=1e-12)
        assert not p.jacobian.flags.writeable and not p.rates_prev.flags.writeable
    assert any(p.cloud_point >= 0 for p in seen)


# -- errors ---------------------------------------------------------------------------------


def _faulty(name: str, fault: str):
    """A VOA that goes wrong only on pairs at 0.095 m < d < 0.097 m, which the probe pairs
    miss and the paper's circle meets."""

    class Faulty(PairScheme):
        def rows(self, pair):
            g = -(pair.u @ pair.jacobian)[None, :]
            h = pair.smooth * np.maximum(g @ pair.rates_prev, 0.0)  # VOA, static obstacle
            if 0.095 < pair.d < 0.097:
                if fault == "shape":
                    return np.vstack([g, g]), np.array([0.0, 0.0])
                h = np.array([np.nan])
            return g, h

    Faulty.name = name
    return Faulty


@pytest.mark.parametrize("fault", ["shape", "nan"])
def test_bad_rows_at_run_time_fail_the_run_with_its_reason(registered, fault):
    registered(_faulty("faulty", fault))
    s = load_experiment("paper_circle").scenarios[0]
    result = _python_run(s, "faulty")
    assert result.status == "failed"
    assert "scheme 'faulty'" in result.reason and "\n" not in result.reason
    assert ("shape (2, 8)" if fault == "shape" else "not finite") in result.reason
    # every tick before the fault is recorded, and no row of the faulty tick
    k = int(result.reason.split("tick ")[1].split(" ")[0])
    assert len(result.ticks) == k > 0
    assert np.isfinite(result.ticks[["r_x", "theta_dot_1"]].to_numpy()).all()


def test_a_sweep_goes_on_past_a_failing_scheme(registered, tmp_path, capsys):
    registered(_faulty("faulty_nan", "nan"))
    cfg = write(
        tmp_path,
        "robot: {preset: jaco2_wheelchair, wheel_radius: 0.1, half_track: 0.25, "
        "mount: [0.15, 0.0, auto], rate_limits: [1, 1, 1, 1, 1, 1, 5, 5]}\n"
        "initial: {theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77], heading: 5.4}\n"
        "task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, "
        "period: 10.0, duration: 10.0}\n"
        "obstacles: [[0.45, -0.05, 0.85]]\n"
        "schemes: [faulty_nan, voa]\nsolvers: [daqp]\nticks_every: 0\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    summary = pd.read_csv(out / "summary.csv").set_index("scheme")
    assert summary.loc["faulty_nan", "status"] == "failed"
    assert "not finite" in summary.loc["faulty_nan", "reason"]
    assert summary.loc["voa", "status"] == "ok"


def test_wrong_shape_or_nan_on_the_probe_is_refused_at_registration():
    class TwoRows(PairScheme):
        name = "two_rows"

        def rows(self, pair):
            return np.zeros((2, pair.jacobian.shape[1])), np.zeros(2)

    class NaNRows(PairScheme):
        name = "nan_rows"

        def rows(self, pair):
            return np.zeros((1, pair.jacobian.shape[1])), np.array([np.nan])

    with pytest.raises(SchemeDefinitionError, match=r"shape \(2, 8\).*expected \(1, 8\)"):
        register_scheme(TwoRows)
    with pytest.raises(SchemeDefinitionError, match="not finite"):
        register_scheme(NaNRows)
    assert "two_rows" not in SCHEMES and "nan_rows" not in SCHEMES


def test_a_name_clash_names_both(registered):
    class MyVOA(PairScheme):
        name = "voa"

        def rows(self, pair):
            return np.zeros((1, pair.jacobian.shape[1])), np.zeros(1)

    with pytest.raises(SchemeDefinitionError) as err:
        register_scheme(MyVOA)
    text = str(err.value)
    assert (
        "built-in scheme 'voa'" in text and "MyVOA" in text and "voabench.schemes.voa.VOA" in text
    )
    assert get_scheme("voa").__module__ == "voabench.schemes.voa"

    class First(PairScheme):
        name = "mine"

        def rows(self, pair):
            return np.zeros((1, pair.jacobian.shape[1])), np.zeros(1)

    class Second(First):
        pass

    registered(First)
    with pytest.raises(SchemeDefinitionError, match=r"Second.*clashes.*plugin.*First"):
        register_scheme(Second)
    assert get_scheme("mine") is First


@pytest.mark.parametrize(
    ("attrs", "match"),
    [
        ({"name": "has space"}, "name must be"),
        ({"name": "ok", "rows_per_pair": 0}, "rows_per_pair must be an int >= 1"),
        ({"name": "ok", "rows_per_pair": True}, "rows_per_pair must be an int >= 1"),
        ({"name": "ok", "params": [1]}, "params must be a dict"),
    ],
)
def test_register_refuses_a_malformed_class(attrs, match):
    cls = type("Malformed", (PairScheme,), {"rows": lambda self, pair: None, **attrs})
    with pytest.raises(SchemeDefinitionError, match=match):
        register_scheme(cls)
    with pytest.raises(SchemeDefinitionError, match="not a subclass"):
        register_scheme(object)


def test_unknown_parameter_is_exit_2_naming_it(examples, tmp_path, capsys):
    cfg = write(tmp_path, "schemes: [voa, {cbf: {gama: 5.0}}]\nsolvers: [daqp]\n")
    assert main(["validate", cfg]) == 2
    line = one_line_error(capsys)
    assert "schemes.cbf" in line and "'gama'" in line and "gamma" in line
    cfg = write(tmp_path, "schemes: [{voa: {gamma: 5.0}}]\nsolvers: [daqp]\n", "b.yaml")
    assert main(["validate", cfg]) == 2
    assert "'gamma'" in one_line_error(capsys)
    cfg = write(tmp_path, "schemes: [{cbf: {gamma: fast}}]\nsolvers: [daqp]\n", "c.yaml")
    assert main(["validate", cfg]) == 2
    assert "'gamma'" in one_line_error(capsys)


def test_compiled_loop_with_a_python_scheme_is_exit_2(examples, tmp_path, capsys):
    cfg = write(tmp_path, "schemes: [voa, cbf]\nsolvers: [daqp]\ncontrol: {loop: compiled}\n")
    assert main(["validate", cfg]) == 2
    line = one_line_error(capsys)
    assert "control.loop" in line and "'cbf'" in line


def test_auto_loop_runs_a_python_scheme_in_python(examples):
    s = load_experiment("paper_circle", {"task.duration": 0.2}).scenarios[0]
    scene = build_scene(s, "voa_py", 0)
    result = run_closed_loop(
        scene.builder, scene.path, make_adapter("daqp"), scene.initial, scene.control
    )
    assert scene.control.loop == "auto" and result.loop == "python" and result.status == "ok"


def test_parameters_reach_the_scheme_the_config_and_the_fingerprint(examples):
    base = {"task": {"duration": 0.1}, "solvers": ["daqp"]}
    e5 = expand({**base, "schemes": ["voa", {"cbf": {"gamma": 5.0}}]}, "t")
    e6 = expand({**base, "schemes": ["voa", {"cbf": {"gamma": 6.0}}]}, "t")
    s = e5.scenarios[0]
    assert s.model_dump(mode="json")["schemes"] == [
        "voa",
        {"name": "cbf", "scheme": "cbf", "params": {"gamma": 5.0}},
    ]
    assert build_scene(s, "cbf", 0).builder.python_scheme.params["gamma"] == 5.0
    f5 = {r.run_id: r.fingerprint for j in plan(e5) for r in j.runs}
    f6 = {r.run_id: r.fingerprint for j in plan(e6) for r in j.runs}
    assert f5["base/cbf/daqp"] != f6["base/cbf/daqp"]
    # the stored form reads back to the same scenario
    again = expand({**base, "schemes": s.model_dump(mode="json")["schemes"]}, "t").scenarios[0]
    assert again.schemes == s.schemes
    # a label of its own: one scheme, two parameter sets
    two = expand(
        {
            **base,
            "schemes": [{"slow": {"scheme": "cbf", "gamma": 1.0}}, {"fast": {"scheme": "cbf"}}],
        },
        "t",
    ).scenarios[0]
    assert two.scheme_names == ["slow", "fast"]
    assert build_scene(two, "slow", 0).builder.python_scheme.params["gamma"] == 1.0
    assert build_scene(two, "fast", 0).builder.python_scheme.params["gamma"] == 5.0
    # --schemes keeps a listed entry's parameters
    over = expand(
        {**base, "schemes": ["voa", {"cbf": {"gamma": 2.0}}]}, "t", overrides={"schemes": ["cbf"]}
    )
    assert over.scenarios[0].schemes == [_spec("cbf", "cbf", gamma=2.0)]


def test_plain_scheme_names_resolve_as_before():
    s = expand({"solvers": ["daqp"]}, "t").scenarios[0]
    assert s.model_dump(mode="json")["schemes"] == ["woa", "toa", "voa"]
    assert s.scheme_names == ["woa", "toa", "voa"]
    with pytest.raises(ConfigError, match="listed twice"):
        expand({"schemes": ["voa", {"voa": None}], "solvers": ["daqp"]}, "t")


def test_check_scheme_catches_a_scheme_that_ignores_its_parameter():
    class Hardcoded(PairScheme):
        name = "hardcoded"
        params = {"gamma": 5.0}

        def rows(self, pair):
            return -(pair.u @ pair.jacobian)[None, :], np.array([5.0 * (pair.d - pair.d1)])

    with pytest.raises(SchemeConformanceError, match="'gamma' changes no row"):
        check_scheme(Hardcoded)

    class Random(PairScheme):
        name = "random_rows"

        def rows(self, pair):
            return np.random.default_rng().normal(size=(1, pair.jacobian.shape[1])), np.zeros(1)

    with pytest.raises(SchemeConformanceError, match="not deterministic"):
        check_scheme(Random)


def test_example_schemes_pass_the_conformance_checks(examples):
    check_scheme(examples["voa_scheme"].VOAPython)
    check_scheme(examples["cbf_scheme"].CBF, params={"gamma": 2.0})


def test_bench_prints_the_python_scheme_beside_the_compiled_voa(capsys):
    from voabench.workflows.bench.case import default_case
    from voabench.workflows.bench.python_scheme import python_scheme_table

    df = python_scheme_table(default_case(1.0), "daqp", 1, "default").set_index(["scheme", "loop"])
    assert set(df.index) == {("voa", "compiled"), ("voa", "python"), ("voa_twin", "python")}
    assert (df["max_dev_from_compiled_voa_m"] <= SAME_TRAJECTORY_M).all()
    assert (df["tick_us_median"] > 0).all()
    assert "voa_twin" not in SCHEMES  # registered for the table only
    assert "python_scheme voa_twin/daqp: median tick" in capsys.readouterr().out

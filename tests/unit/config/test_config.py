"""Config schema, loading, scenarios and sweeps (voabench.config)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from pydantic import BaseModel
from repo_paths import REPO_ROOT

from voabench.config import (
    ConfigError,
    Scenario,
    embedded_names,
    expand,
    load_experiment,
    merge,
    parse_yaml,
    set_dotted,
)
from voabench.config.schema import PAPER_OBSTACLE, PAPER_THETA0_PI, section_models
from voabench.config.schema.task import task_section
from voabench.solvers import available_adapters
from voabench.tasks.base import PATHS

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
OSQP = "osqp" if "osqp" in available_adapters() else "qpsolvers:osqp"


def ok(raw: dict, **overrides: object) -> list[Scenario]:
    return list(expand(raw, "t", overrides={"solvers": [DAQP], **overrides}).scenarios)


def error(raw: dict, **overrides: object) -> str:
    with pytest.raises(ConfigError) as info:
        expand(raw, "t", overrides=overrides or None)
    text = str(info.value)
    assert "\n" not in text
    return text


def test_defaults_are_the_papers_circle_experiment() -> None:
    (s,) = ok({})
    assert s.task.path == "circle" and s.task.radius == 0.5 and s.task.center[2] == 0.7
    assert s.task.duration == 10.0 and s.task.start_angle == 5.6 and s.task.direction == 1
    np.testing.assert_allclose(s.initial.theta_rad(), np.pi * np.array(PAPER_THETA0_PI))
    assert s.initial.heading == 5.4
    assert [o.position for o in s.obstacles] == [list(PAPER_OBSTACLE)]
    assert (s.avoidance.d1, s.avoidance.d2, s.avoidance.nu_mode) == (0.05, 0.10, "previous")
    assert (s.control.dt, s.control.feedback_gain, s.limits.p) == (0.001, 5.0, 2.0)
    assert s.scheme_names == ["woa", "toa", "voa"] and s.links == "all"
    assert s.infeasible == "relax" and s.mode == "closed_loop" and s.success_tolerance == 1e-3
    assert s.n_ticks == 10_000


def test_every_field_has_a_description() -> None:
    # a plugin's path (another test may have registered one) documents its own parameters
    plugin = {
        task_section(cls) for cls in PATHS.values() if not cls.__module__.startswith("voabench.")
    }
    own = [m for m in section_models() if m not in plugin]
    assert len(own) > 10
    for model in own:
        assert issubclass(model, BaseModel)
        for name, field in model.model_fields.items():
            if name == "path":
                continue
            assert field.description, f"{model.__name__}.{name} has no description"


def test_embedded_configs_load() -> None:
    assert "quick" in embedded_names()
    exp = load_experiment("quick", {"solvers": [DAQP]})
    assert exp.name == "quick" and exp.source == "embedded:quick"
    (s,) = exp.scenarios
    assert s.duration == 2.0 and s.scheme_names == ["woa", "toa", "voa"]
    assert exp.n_runs == 3


DESIGN_DOC = REPO_ROOT / "docs" / "design.md"


def design_example() -> str:
    """The example config of docs/design.md's contracts section, as the document shows it."""
    text = DESIGN_DOC.read_text(encoding="utf-8")
    blocks = re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1, "docs/design.md should show exactly one example config"
    return blocks[0]


def test_the_example_config_of_the_design_document_validates() -> None:
    raw = parse_yaml(design_example(), "docs/design.md")
    (s,) = expand(raw, "x", overrides={"solvers": [DAQP]}).scenarios
    assert s.robot.mount == [0.15, 0.0, "auto"] and s.robot.rate_limits == [1, 1, 1, 1, 1, 1, 5, 5]
    assert s.initial.place_base == "on_path_start" and s.reference.solver == "reference"
    if {"lvi_pdnn", "clarabel", "piqp", "proxqp"} <= set(available_adapters()):
        exp = expand(raw, "x")
        assert [x.name for x in exp.scenarios[0].solvers][:2] == ["lvi_pdnn", "osqp"]


def test_named_variant_resolves_to_its_adapter_and_options() -> None:
    if "lvi_pdnn" not in available_adapters():
        pytest.skip("lvi_pdnn is not installed")
    (s,) = expand({"solvers": ["lvi_pdnn", {"lvi_pdnn_continuous": {"lam": 1e4}}]}, "t").scenarios
    cont = s.solvers[1]
    assert (cont.name, cont.solver, cont.options) == (
        "lvi_pdnn_continuous",
        "lvi_pdnn",
        {"mode": "continuous", "lam": 1e4},
    )


def test_solver_forms_variants_and_options() -> None:
    (s,) = ok({}, solvers=[DAQP])
    assert [(x.name, x.solver) for x in s.solvers] == [(DAQP, DAQP)]
    raw = {"solvers": [DAQP, {"tight": {"solver": OSQP, "accuracy": "high"}}]}
    (s,) = list(expand(raw, "t").scenarios)
    assert [(x.name, x.solver, x.accuracy) for x in s.solvers] == [
        (DAQP, DAQP, None),
        ("tight", OSQP, "high"),
    ]
    assert (
        s.solver_accuracy(s.solvers[1]) == "high" and s.solver_accuracy(s.solvers[0]) == "default"
    )
    (s,) = list(expand({"solvers": {DAQP: None, "loose": {"solver": OSQP}}}, "t").scenarios)
    assert [x.name for x in s.solvers] == [DAQP, "loose"]
    # the --solvers override keeps a variant defined in the config
    (s,) = list(expand(raw, "t", overrides={"solvers": ["tight"]}).scenarios)
    assert [(x.name, x.solver, x.accuracy) for x in s.solvers] == [("tight", OSQP, "high")]


def test_sweep_is_a_cartesian_product_of_dotted_keys() -> None:
    raw = {"sweep": {"obstacles": [[[0.4, 0, 0.8]], [[0.5, 0, 0.8]]], "avoidance.d2": [0.08, 0.1]}}
    scen = ok(raw)
    assert [s.name for s in scen] == [
        "obstacles=#0,avoidance.d2=0.08",
        "obstacles=#0,avoidance.d2=0.1",
        "obstacles=#1,avoidance.d2=0.08",
        "obstacles=#1,avoidance.d2=0.1",
    ]
    assert [s.obstacles[0].position[0] for s in scen] == [0.4, 0.4, 0.5, 0.5]
    assert [s.avoidance.d2 for s in scen] == [0.08, 0.1, 0.08, 0.1]


def test_scenarios_override_the_base_and_combine_with_a_sweep() -> None:
    raw = {
        "avoidance": {"d1": 0.04},
        "robot": {"mount": [0.15, 0.0, 0.42]},
        "initial": {"theta_pi": list(PAPER_THETA0_PI)},
        "scenarios": [
            {"name": "near", "obstacles": [[0.45, -0.05, 0.80]]},
            {
                "name": "line",
                "task": {"path": "line", "start": [0, 0, 0.7], "end": [0.1, 0, 0.7]},
                "initial": {"theta": [0.1] * 6},
            },
        ],
        "sweep": {"robot.mount.2": [0.4, "auto"]},
    }
    scen = ok(raw)
    assert [s.name for s in scen] == [
        "near:robot.mount.2=0.4",
        "near:robot.mount.2=auto",
        "line:robot.mount.2=0.4",
        "line:robot.mount.2=auto",
    ]
    near, line = scen[0], scen[2]
    assert near.avoidance.d1 == 0.04 and near.obstacles[0].position[2] == 0.80
    assert near.task.path == "circle" and line.task.path == "line"
    assert line.initial.theta == [0.1] * 6 and line.initial.theta_pi is None
    assert near.robot.mount == [0.15, 0.0, 0.4] and scen[1].robot.mount == [0.15, 0.0, "auto"]


def test_merge_and_set_dotted_rules() -> None:
    base = {
        "initial": {"theta_pi": [1] * 6, "place_base": "on_path_start"},
        "task": {"radius": 0.4},
    }
    out = merge(base, {"initial": {"base": [0, 0]}, "task": {"path": "line", "start": [0, 0, 0]}})
    assert out["initial"] == {"theta_pi": [1] * 6, "base": [0, 0]}
    assert out["task"] == {"path": "line", "start": [0, 0, 0]}
    with pytest.raises(ConfigError, match="robot.mount.2: no entry 2"):
        set_dotted({}, "robot.mount.2", 0.4)
    data: dict = {"robot": {"mount": [0.1, 0.0, 0.4]}}
    set_dotted(data, "robot.mount.2", "auto")
    set_dotted(data, "avoidance.d2", 0.2)
    set_dotted(data, "initial.theta", [0] * 6)
    assert data == {
        "robot": {"mount": [0.1, 0.0, "auto"]},
        "avoidance": {"d2": 0.2},
        "initial": {"theta": [0] * 6},
    }


def test_cli_duration_override_wins_over_both_duration_keys() -> None:
    (s,) = ok({"control": {"duration": 3.0}}, **{"task.duration": 0.5, "control.duration": None})
    assert s.duration == 0.5 and s.n_ticks == 500


def test_hash_is_stable_and_tracks_content() -> None:
    a = expand({"avoidance": {"d2": 0.1}}, "t", overrides={"solvers": [DAQP]})
    b = expand({}, "t", overrides={"solvers": [DAQP]})
    c = expand({"avoidance": {"d2": 0.12}}, "t", overrides={"solvers": [DAQP]})
    assert a.hash == b.hash != c.hash


@pytest.mark.parametrize(
    ("raw", "overrides", "expected"),
    [
        (
            {"robot": {"wheel_raduis": 0.1}},
            {},
            "unknown key 'robot.wheel_raduis' (did you mean 'wheel_radius'?)",
        ),
        ({"avoidance": {"d1": "near"}}, {}, "avoidance.d1: input should be a valid number"),
        (
            {"avoidance": {"d1": 0.2, "d2": 0.1}},
            {},
            "avoidance.d1 must be below avoidance.d2 (0.2 >= 0.1)",
        ),
        ({"control": {"dt": 0}}, {}, "control.dt: input should be greater than 0"),
        ({"task": {"duration": -1}}, {}, "task.duration: input should be greater than 0"),
        ({"task": {"center": [0, math.nan, 0.7]}}, {}, "task.center: must be finite numbers"),
        ({"task": {"center": [0, 0.7]}}, {}, "task.center: must have 3 entries, got 2"),
        ({"initial": {"theta_pi": [1, 2]}}, {}, "initial.theta_pi: must have 6 entries"),
        ({"robot": {"rate_limits": [1] * 6}}, {}, "robot.rate_limits: must have 8 entries"),
        (
            {"obstacles": [[0.4, math.nan, 0.8]]},
            {},
            "obstacles[0].position: must be finite numbers",
        ),
        ({"schemes": ["voa", "zoa"]}, {}, "schemes: unknown scheme 'zoa'"),
        ({"solvers": ["gurobi"]}, None, "solvers: solver 'gurobi' is unknown; available:"),
        (
            {"solvers": ["qpsolvers:gurobi"]},
            None,
            "solvers: solver 'qpsolvers:gurobi' is not installed",
        ),
        ({"task": {"path": "spiral"}}, {}, "task.path: unknown value 'spiral'"),
        ({"task": {"path": "line", "end": [0, 0, 0]}}, {}, "task.start: required key is missing"),
        ({"robot": {"mount": ["auto", 0, 0.4]}}, {}, "robot.mount: only the height"),
        (
            {"initial": {"theta": [0] * 6, "theta_pi": [0] * 6}},
            {},
            "give initial.theta or initial.theta_pi",
        ),
        ({"links": [0, 7]}, {}, "links: must be 1-based link numbers in 1..6"),
        (
            {"control": {"dt": 0.5}, "task": {"duration": 0.1}},
            {},
            "control.dt must not exceed the duration",
        ),
        (
            {"sweep": {"avoidance.d3": [0.1]}},
            {},
            "scenario 'avoidance.d3=0.1': unknown key 'avoidance.d3'",
        ),
        ({"sweep": {"colour": [1]}}, {}, "sweep: unknown key 'colour'"),
        (
            {"scenarios": [{"name": "a", "avoidance": {"d2": 0.01}}]},
            {},
            "scenario 'a': avoidance.d1 must be below",
        ),
        ({"scenarios": [{"name": "a"}, {"name": "a"}]}, {}, "scenarios: duplicate name 'a'"),
        (
            {"mode": "replay", "reference": "qpsolvers:gurobi"},
            {},
            "reference: solver 'qpsolvers:gurobi' is not",
        ),
    ],
)
def test_bad_values_name_their_key(raw: dict, overrides: dict | None, expected: str) -> None:
    ov = {"solvers": [DAQP]} if overrides == {} else None
    assert expected in error(raw, **(ov or {}))


def test_duplicate_solver_label_asks_for_a_variant_name() -> None:
    assert "listed twice" in error({"solvers": [DAQP, DAQP]})


def test_yaml_reading_is_strict() -> None:
    assert parse_yaml("control: {dt: 1e-3}\n", "x")["control"]["dt"] == 0.001
    with pytest.raises(ConfigError, match="x: YAML error at line 3"):
        parse_yaml("a: 1\nb: [1, 2\nc: 3\n", "x")
    with pytest.raises(ConfigError, match="key 'a' given twice"):
        parse_yaml("a: 1\na: 2\n", "x")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        parse_yaml("- 1\n- 2\n", "x")
    for empty in ("", "null\n", "{}\n", "# nothing\n"):
        with pytest.raises(ConfigError, match="x: the config is empty; give at least a name"):
            parse_yaml(empty, "x")


def test_missing_file_names_the_file() -> None:
    with pytest.raises(ConfigError, match="nope.yaml: no such file, and no embedded config"):
        load_experiment("nope.yaml")


def test_include_runs_the_scenarios_of_the_listed_configs(tmp_path) -> None:
    from voabench.config.load import load_experiment

    paper = load_experiment("paper", {"schemes": ["voa"]})
    assert [s.name for s in paper.scenarios] == ["paper_circle", "paper_lissajous"]
    assert all(s.scheme_names == ["voa"] for s in paper.scenarios)
    circle = load_experiment("paper_circle").scenarios[0]
    assert paper.scenarios[0].model_dump(exclude={"name", "schemes"}) == circle.model_dump(
        exclude={"name", "schemes"}
    )
    assert paper.scenarios[1].task.path == "lissajous"

    (tmp_path / "a.yaml").write_text("name: a\nschemes: [woa]\nsolvers: [daqp]\n")
    (tmp_path / "b.yaml").write_text(
        "name: b\nsolvers: [daqp]\nscenarios: [{name: x}, {name: y, schemes: [voa]}]\n"
    )
    (tmp_path / "both.yaml").write_text("name: both\ninclude: [a.yaml, b.yaml]\n")
    both = load_experiment(str(tmp_path / "both.yaml"))
    assert [s.name for s in both.scenarios] == ["a", "b:x", "b:y"]

    (tmp_path / "bad.yaml").write_text("include: [a.yaml]\nschemes: [voa]\n")
    with pytest.raises(ConfigError, match="takes no other key, got 'schemes'"):
        load_experiment(str(tmp_path / "bad.yaml"))
    (tmp_path / "missing.yaml").write_text("include: [nope.yaml]\n")
    with pytest.raises(ConfigError, match="include nope.yaml"):
        load_experiment(str(tmp_path / "missing.yaml"))
    (tmp_path / "self.yaml").write_text("include: [self.yaml]\n")
    with pytest.raises(ConfigError, match="includes itself"):
        load_experiment(str(tmp_path / "self.yaml"))


#: the smallest valid task of each path type (a new path type adds its line here)
TASK_EXAMPLES = {
    "circle": {},
    "lissajous": {},
    "line": {"start": [0.3, 0.0, 0.7], "end": [0.3, 0.2, 0.7]},
    "waypoints": {"times": [0.0, 1.0], "points": [[0.3, 0.0, 0.7], [0.3, 0.2, 0.7]]},
}


def test_the_task_table_has_one_model_per_path_type() -> None:
    from voabench import tasks
    from voabench.config.schema import TASK_MODELS, TASK_TAGS, TaskSection

    # one model per built-in path (a test elsewhere registers a path of its own, as a plugin
    # would, and so adds a model)
    builtin = {
        c for c in TaskSection.__subclasses__() if c.model_fields["path"].default in TASK_EXAMPLES
    }
    assert builtin == set(TASK_MODELS)
    assert sorted(t for t in TASK_TAGS if t in TASK_EXAMPLES) == sorted(TASK_EXAMPLES)
    built = {}
    for tag in TASK_EXAMPLES:
        (s,) = ok({"task": {"path": tag, **TASK_EXAMPLES[tag]}})
        path = s.task.to_path(s.duration)
        built[tag] = type(path)
        # the path starts where the model says: the circle at its start angle, the line at start
        if tag == "circle":
            c, r, a = np.array(s.task.center), s.task.radius, s.task.start_angle
            expect = c + r * np.array([np.cos(a), np.sin(a), 0.0])
            np.testing.assert_allclose(path.position(0.0), expect, atol=1e-12)
        if tag == "line":
            np.testing.assert_allclose(path.position(0.0), s.task.start, atol=1e-12)
        if tag == "waypoints":
            np.testing.assert_allclose(path.position(0.0), s.task.points[0], atol=1e-12)
    # the package's own paths (a test elsewhere registers a path of its own, as a plugin would)
    own = {c for c in tasks.Path.__subclasses__() if c.__module__.startswith("voabench.")}
    assert set(built.values()) == own


def test_an_unknown_path_names_every_tag_of_the_table_and_errors_drop_the_tag() -> None:
    from voabench.config.schema import TASK_TAGS

    with pytest.raises(ConfigError) as info:
        ok({"task": {"path": "spiral"}})
    assert all(tag in str(info.value) for tag in TASK_TAGS)
    for tag in TASK_TAGS:
        with pytest.raises(ConfigError) as info:
            ok({"task": {"path": tag, **TASK_EXAMPLES[tag], "duration": -1}})
        assert str(info.value).startswith("task.duration:"), str(info.value)


TIAGO_THETA = [0.6, 0.1, -1.3, 1.7, 0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("robot", "expected"),
    [
        (
            {"preset": "tiago", "torso_lift": 0.5},
            "robot.torso_lift: torso_lift_joint: 0.5 is outside",
        ),
        ({"preset": "tiago", "torso_lift": -0.1}, "robot.torso_lift"),
        (
            {"preset": "jaco2_wheelchair", "torso_lift": 0.1},
            "robot.torso_lift: the jaco2_wheelchair",
        ),
        ({"preset": "tiago", "limits": "kinova"}, "robot.limits: the tiago preset has no limits"),
        ({"preset": "tiago", "dh": {"a": [0], "alpha": [0], "d": [0]}}, "robot.dh: the tiago"),
        ({"preset": "tiago", "rate_limits": [1] * 8}, "robot.rate_limits: must have 9 entries"),
    ],
)
def test_tiago_robot_keys_are_checked(robot: dict, expected: str) -> None:
    assert expected in error({"robot": robot, "initial": {"theta": TIAGO_THETA}})


def test_tiago_needs_its_seven_joint_values_and_takes_a_torso_lift() -> None:
    from voabench.harness.scene import build_robot

    assert "initial.theta: required for a robot with 7 joints" in error(
        {"robot": {"preset": "tiago"}}
    )
    (s,) = ok({"robot": {"preset": "tiago", "torso_lift": 0.3}, "initial": {"theta": TIAGO_THETA}})
    robot = build_robot(s)
    # the URDF's arm base at the lift (no auto height for tiago): 0.7375 m + lift
    assert robot.n_arm == 7 and robot.mount[2] == pytest.approx(0.7375 + 0.3, abs=1e-12)

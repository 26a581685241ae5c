"""The replay (voabench.reporting.html): frames, geometry recomputed from the stored state, run
choice, the HTML file and its command; report.html. The browser checks are in
test_view_browser.py."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from voabench.cli import main
from voabench.reporting.figures import figure_files, thin
from voabench.reporting.html import default_runs, load_replays
from voabench.reporting.html.geometry import platform_outline
from voabench.reporting.html.model import FRAME_INTERVAL, frame_rows
from voabench.reporting.html.page import replay_payload
from voabench.reporting.manifest import read_manifest
from voabench.results.summary import read_summary
from voabench.workflows.pipeline import SCENE_MODELS

# --- frames ----------------------------------------------------------------------------------


def test_frames_of_a_1khz_run_are_every_20th_tick_and_the_last() -> None:
    t = np.arange(10_000) * 1e-3
    rows, bins = frame_rows(t)
    expected = np.r_[np.arange(0, 9_980 + 1, 20), 9_999]
    expected = np.r_[expected[:-2], 9_999]  # the last bin (9.98-10 s) shows the last tick
    assert rows.tolist() == expected.tolist()
    assert bins.tolist() == list(range(500))
    assert len(rows) <= 10.0 * (1.0 / FRAME_INTERVAL)


def test_frames_of_sparse_ticks_are_every_stored_tick() -> None:
    t = np.r_[np.arange(0, 2.0, 0.05), 1.999]  # ticks_every 50 at 1 kHz, plus the last tick
    rows, bins = frame_rows(t)
    assert rows.tolist() == list(range(len(t)))  # 1.95 s and 1.999 s lie in different bins
    assert bins.tolist() == [int(v / 0.02 + 1e-9) for v in t]


def test_frames_never_exceed_fifty_per_second(rng: np.random.Generator) -> None:
    t = np.sort(rng.uniform(0.0, 3.0, 5_000))
    rows, bins = frame_rows(t)
    assert len(set(bins.tolist())) == len(rows) <= 150
    # each frame is the first tick of its bin except the last, which is the run's last tick
    for r, b in zip(rows[:-1], bins[:-1], strict=True):
        assert np.floor(t[r] / FRAME_INTERVAL) == b
        assert r == 0 or np.floor(t[r - 1] / FRAME_INTERVAL) < b
    assert rows[-1] == len(t) - 1


# --- the replay of the paper's circle ------------------------------------------------------------


@pytest.fixture(scope="module")
def replays(circle_dir: Path):
    summary = read_summary(str(circle_dir / "summary.csv"))
    return load_replays(circle_dir, summary, read_manifest(circle_dir), SCENE_MODELS)


def test_default_runs_of_a_small_output_are_one_per_scheme(circle_dir: Path, replays) -> None:
    assert [r.scheme for r in replays] == ["woa", "toa", "voa"]
    assert len({r.solver for r in replays}) == 1
    assert [r.outcome for r in replays] == ["collided", "lost_path", "success"]


def test_recomputed_end_effector_is_the_stored_one(circle_dir: Path, replays) -> None:
    ticks = pd.read_parquet(circle_dir / "ticks.parquet")
    for r in replays:
        t = ticks[ticks["run_id"] == r.run_id].sort_values("tick")
        stored = t[["r_x", "r_y", "r_z"]].to_numpy()[r.frame_rows]
        np.testing.assert_allclose(r.links[:, -1], stored, atol=1e-9)
        np.testing.assert_allclose(r.ee, stored, atol=0)


def test_critical_points_are_the_nearest_points_and_match_the_stored_distances(replays) -> None:
    s = np.linspace(0.0, 1.0, 4001)
    for r in replays:
        for f in range(0, len(r.frame_rows), 37):
            for j, pair in enumerate(r.pairs):
                a, b = r.links[f, pair.link - 1], r.links[f, pair.link]
                o = r.obstacles[f, pair.obstacle]
                brute = np.linalg.norm(a + s[:, None] * (b - a) - o, axis=1).min()
                c = r.critical[f, j]
                d = np.linalg.norm(c - o) - r.obstacle_radii[pair.obstacle]
                assert d == pytest.approx(brute, abs=1e-6)
                # the stored d_<pair> column (written by the simulator) is the same distance
                assert r.pair_distance[f, j] == pytest.approx(d, abs=1e-9)


def test_collision_time_and_link_come_from_the_stored_distances(circle_dir: Path, replays):
    woa = replays[0]
    ticks = pd.read_parquet(circle_dir / "ticks.parquet")
    t = ticks[ticks["run_id"] == woa.run_id].sort_values("tick")
    below = t[t["min_distance_m"] < woa.d1]
    assert woa.collision_time == pytest.approx(float(below["t"].iloc[0]))
    pairs = [c for c in t.columns if c.startswith("d_o0_l")]
    first = below.iloc[0]
    assert woa.collision_links[0] == int(min(pairs, key=lambda c: first[c]).split("_l")[1])
    assert f"collided at t = {woa.collision_time:.2f} s" in woa.title
    assert np.isnan(replays[2].collision_time) and replays[2].collision_links == ()


def test_platform_outline_puts_the_wheels_on_the_axle(robot) -> None:
    pose = np.array([[0.3, -0.2, 0.7], [-1.0, 2.0, -2.5]])
    outline, wheels = platform_outline(robot, pose)
    for k, (x, y, h) in enumerate(pose):
        side = np.array([-np.sin(h), np.cos(h)])  # the platform's y axis in the world
        for w, sign in ((0, -1.0), (1, 1.0)):
            centre = wheels[k, w].mean(axis=0)[:2]
            np.testing.assert_allclose(centre, [x, y] + sign * robot.half_track * side, atol=1e-12)
            length = np.linalg.norm(wheels[k, w, 1] - wheels[k, w, 0])
            assert length == pytest.approx(2 * robot.wheel_radius)
        np.testing.assert_allclose(outline[k, 0], outline[k, -1])
        assert np.all(outline[k, :, 2] == 0)


# --- choosing runs ----------------------------------------------------------------------------


def _summary(rows: list[tuple[str, str, str, str, float, float]]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "run_id": f"{sc}/{sch}/{so}",
                "scenario": sc,
                "scheme": sch,
                "solver": so,
                "outcome": out,
                "min_distance_m": d,
                "max_pos_err_m": e,
                "max_dev_ref": np.nan,
                "seed": 0,
                "repeat": 0,
                "ticks": 10,
            }
            for sc, sch, so, out, d, e in rows
        ]
    )


def test_default_runs_of_a_paper_output_are_its_first_solver_on_its_first_scenario() -> None:
    rows = [
        (sc, sch, so, "success", 0.09, 1e-5)
        for sc in ("circle", "lissajous")
        for sch in ("woa", "toa", "voa")
        for so in ("lvi_pdnn", "daqp")
    ]
    manifest = {"config": {"raw": {"name": "paper"}}}
    assert default_runs(_summary(rows), manifest) == [
        "circle/woa/lvi_pdnn",
        "circle/toa/lvi_pdnn",
        "circle/voa/lvi_pdnn",
    ]


def test_default_runs_of_a_study_are_the_worst_run_of_each_scheme() -> None:
    rows = [
        ("p1", "woa", "daqp", "collided", 0.030, 1e-5),
        ("p2", "woa", "daqp", "collided", 0.010, 1e-5),  # deepest
        ("p3", "woa", "daqp", "success", 0.080, 1e-5),
        ("p1", "toa", "daqp", "lost_path", 0.090, 0.02),
        ("p2", "toa", "daqp", "lost_path", 0.090, 0.30),  # largest error
        ("p3", "toa", "daqp", "success", 0.060, 1e-5),
        ("p1", "voa", "daqp", "success", 0.095, 1e-5),
        ("p2", "voa", "daqp", "success", 0.070, 1e-5),  # closest
        ("p3", "voa", "daqp", "lost_path", 0.099, 0.002),  # but a failure is worse
    ]
    manifest = {"config": {"raw": {"sweep": {"obstacles.0.position.0": [0.1, 0.2, 0.3]}}}}
    assert default_runs(_summary(rows), manifest) == ["p2/woa/daqp", "p2/toa/daqp", "p3/voa/daqp"]


# --- the file and the command -------------------------------------------------------------------


def test_view_writes_one_self_contained_file_under_10_mb(circle_dir: Path, tmp_path: Path):
    dest = tmp_path / "replay.html"
    assert main(["view", str(circle_dir), "--out", str(dest)]) == 0
    text = dest.read_text(encoding="utf-8")
    assert dest.stat().st_size <= 10e6  # three 10 s runs at 1 kHz
    assert text.count("plotly.js v") == 1  # the library's banner: embedded once
    assert not re.search(r"<script[^>]+src=", text)  # no script loaded from elsewhere
    data = re.search(r'id="voabench-replay-data">(.*?)</script>', text, re.S)
    payload = json.loads(data.group(1))
    assert [r["scheme"] for r in payload["runs"]] == ["woa", "toa", "voa"]
    assert payload["runs"][0]["title"].startswith("WOA")


def test_payload_arrays_decode_to_the_replay_values(replays) -> None:
    import base64

    payload = replay_payload(replays)
    woa, run = payload["runs"][0], replays[0]
    links = np.frombuffer(base64.b64decode(woa["links"]), dtype="<f4").reshape(run.links.shape)
    np.testing.assert_allclose(links, run.links, atol=1e-6)
    t = np.frombuffer(base64.b64decode(woa["t"]), dtype="<f4")
    assert len(t) == len(run.t) == 10_000  # the 2-D plots get every stored tick


def test_view_of_named_runs_and_bad_arguments(circle_dir: Path, tmp_path: Path, capsys) -> None:
    ids = read_summary(str(circle_dir / "summary.csv"))["run_id"].tolist()
    dest = tmp_path / "two.html"
    assert main(["view", str(circle_dir), "--runs", ids[2], ids[0], "--out", str(dest)]) == 0
    assert "voabench replay" in dest.read_text(encoding="utf-8")
    capsys.readouterr()
    bad = [
        (["--runs", "base/zoa/daqp"], "no run 'base/zoa/daqp'"),
        (["--runs", *ids, ids[0], ids[1]], "at most 4 runs"),
        (["--out", str(tmp_path)], "is a directory"),
        (["--out", str(tmp_path / "no" / "x.html")], "no such directory"),
    ]
    for args, message in bad:
        out = tmp_path / "bad.html"
        full = ["view", str(circle_dir), *args]
        if "--out" not in args:
            full += ["--out", str(out)]
        assert main(full) == 2, args
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
        assert not out.exists()
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    assert "no such directory" in capsys.readouterr().err


def test_no_stored_ticks_names_the_option_that_stores_them(
    circle_dir: Path, tmp_path: Path, capsys
) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(circle_dir, copy, ignore=shutil.ignore_patterns("runs", "*.html", "*.png"))
    ticks = pd.read_parquet(copy / "ticks.parquet")
    woa = ticks["run_id"].iloc[0]
    ticks[ticks["run_id"] != woa].to_parquet(copy / "ticks.parquet")
    assert main(["view", str(copy), "--runs", str(woa)]) == 2
    err = capsys.readouterr().err
    assert "no stored ticks" in err and "ticks_every" in err and "--ticks-every" in err
    (copy / "ticks.parquet").unlink()
    assert main(["view", str(copy)]) == 2
    assert "ticks_every" in capsys.readouterr().err
    assert not (copy / "replay.html").exists()


# --- report.html ---------------------------------------------------------------------------------


def test_report_html_holds_the_report_tables_figures_and_replay(circle_dir: Path) -> None:
    text = (circle_dir / "report.html").read_text(encoding="utf-8")
    md = (circle_dir / "report.md").read_text(encoding="utf-8")
    for heading in re.findall(r"^## (.*)$", md, re.M):
        assert f"<h2>{heading}</h2>" in text
    for run_id in read_summary(str(circle_dir / "summary.csv"))["run_id"]:
        assert f"<code>{run_id}</code>" in text
    assert 'id="voabench-replay-data"' in text
    for name in figure_files(read_summary(str(circle_dir / "summary.csv"))):
        stem = name.removesuffix(".png")
        svg = (circle_dir / "figures" / f"{stem}.svg").read_text(encoding="utf-8")
        assert f'<figure class="vb-fig" id="fig-{stem}"><svg' in text
        assert svg[svg.index("<svg") :] in text  # the drawn SVG itself, embedded
    assert text.count("plotly.js v") == 1  # the replay's only
    assert '<table class="vb-outcomes">' in text


def test_report_command_rewrites_report_html(circle_dir: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(circle_dir, copy, ignore=shutil.ignore_patterns("runs"))
    (copy / "report.html").unlink()
    assert main(["report", str(copy)]) == 0
    assert (copy / "report.html").read_text(encoding="utf-8") == (
        circle_dir / "report.html"
    ).read_text(encoding="utf-8")


def test_thinning_keeps_each_buckets_extremes(rng: np.random.Generator) -> None:
    t = np.arange(10_000) * 1e-3
    y = rng.normal(size=t.size).cumsum()
    y[4321] = 100.0
    y[77] = np.nan
    tt, yy = thin(t, y, 2000)
    assert len(tt) <= 2000 and np.all(np.diff(tt) > 0)
    assert 100.0 in yy and np.nanmin(yy) == np.nanmin(y)
    assert tt[0] == t[0] and tt[-1] == t[-1]
    size = -(-t.size // 666)
    for k in range(0, t.size, size):
        seg = y[k : k + size]
        kept = yy[(tt >= t[k]) & (tt <= t[min(k + size, t.size) - 1])]
        assert np.nanmax(seg) in kept and np.nanmin(seg) in kept


# --- obstacle shapes and motions ------------------------------------------------------------------

SHAPES_CONFIG = """
name: shapes
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 1.0}
obstacles:
  - {shape: box, position: [0.641, -0.062, 0.297], half_extents: [0.03, 0.02, 0.04],
     velocity: [0.0, 0.05, 0.0]}
  - {shape: capsule, position: [0.3, -0.4, 0.6], end: [0.3, -0.3, 0.8], radius: 0.02}
schemes: [woa]
solvers: [%s]
"""


@pytest.fixture(scope="module")
def shapes_run(tmp_path_factory: pytest.TempPathFactory):
    from voabench.solvers import available_adapters

    root = tmp_path_factory.mktemp("shapes")
    solver = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
    (root / "shapes.yaml").write_text(SHAPES_CONFIG % solver, encoding="utf-8")
    out = root / "out"
    assert main(["run", str(root / "shapes.yaml"), "--out", str(out), "--quiet"]) == 0
    summary = read_summary(str(out / "summary.csv"))
    (replay,) = load_replays(out, summary, read_manifest(out), SCENE_MODELS)
    return out, replay


def _box_distance(p: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.maximum(np.abs(p - centre) - half, 0.0), axis=-1)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    s = np.clip(((p - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[..., None] * (b - a)), axis=-1)


def test_moving_box_follows_its_velocity_and_shapes_are_kept(shapes_run) -> None:
    _, r = shapes_run
    assert r.obstacle_kinds == ("box", "capsule")
    t = r.frame_t
    np.testing.assert_allclose(
        r.obstacles[:, 0], np.array([0.641, -0.062, 0.297]) + t[:, None] * [0.0, 0.05, 0.0]
    )
    np.testing.assert_allclose(r.obstacles[:, 1], np.tile([0.3, -0.4, 0.6], (len(t), 1)))
    np.testing.assert_allclose(r.obstacle_extra, [[0.03, 0.02, 0.04], [0.0, 0.1, 0.2]])


def test_shape_distances_and_nearest_points_against_brute_force(shapes_run) -> None:
    _, r = shapes_run
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    half = np.array([0.03, 0.02, 0.04])
    for f in range(0, len(r.frame_rows), 7):
        box, cap_a = r.obstacles[f, 0], r.obstacles[f, 1]
        cap_b = cap_a + [0.0, 0.1, 0.2]
        for j, pair in enumerate(r.pairs):
            a, b = r.links[f, pair.link - 1], r.links[f, pair.link]
            samples = a + s * (b - a)
            c, o, d = r.critical[f, j], r.nearest[f, j], r.pair_distance[f, j]
            if pair.obstacle == 0:
                brute = _box_distance(samples, box, half).min()
                assert np.all(np.abs(o - box) <= half + 1e-12)  # O lies in the box
                assert d == pytest.approx(_box_distance(c, box, half), abs=1e-9)
            else:
                brute = _segment_distance(samples, cap_a, cap_b).min() - 0.02
                assert _segment_distance(o, cap_a, cap_b) == pytest.approx(0.0, abs=1e-12)
                assert d == pytest.approx(_segment_distance(c, cap_a, cap_b) - 0.02, abs=1e-9)
            assert d == pytest.approx(brute, abs=2e-5)  # the stored distance: sampling bound
            assert np.linalg.norm(c - o) - (0.02 if pair.obstacle else 0.0) == pytest.approx(
                d, abs=1e-9
            )


def test_point_cloud_pairs_are_the_nearest_cloud_points(tmp_path: Path) -> None:
    from voabench.solvers import available_adapters

    solver = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
    g = np.linspace(-0.04, 0.04, 5)
    cloud = np.array([[0.641 + x, -0.062 + y, 0.297] for x in g for y in g])
    np.save(tmp_path / "cloud.npy", cloud)
    cfg = tmp_path / "cloud.yaml"
    cfg.write_text(
        "name: cloud\ntask: {duration: 1.0}\nobstacles: []\n"
        f"point_cloud: {{file: {tmp_path / 'cloud.npy'}, radius: 0.01}}\n"
        f"schemes: [woa]\nsolvers: [{solver}]\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    summary = read_summary(str(out / "summary.csv"))
    (r,) = load_replays(out, summary, read_manifest(out), SCENE_MODELS)
    assert [p.label for p in r.pairs] == [f"cloud_l{k}" for k in range(1, 7)]
    np.testing.assert_allclose(r.cloud, cloud)
    checked = 0
    for f in range(len(r.frame_rows)):
        for j, pair in enumerate(r.pairs):
            d = r.pair_distance[f, j]  # the stored d_cloud_l<link> column
            if not d < r.d2:
                continue
            a, b = r.links[f, pair.link - 1], r.links[f, pair.link]
            brute = min(_segment_distance(p, a, b) for p in cloud) - 0.01
            assert d == pytest.approx(brute, abs=1e-9)
            assert np.linalg.norm(r.critical[f, j] - r.nearest[f, j]) - 0.01 == pytest.approx(d)
            assert any(np.allclose(r.nearest[f, j], p) for p in cloud)
            checked += 1
    assert checked > 20

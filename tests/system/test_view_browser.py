"""The replay and report.html in a real browser: headless Chromium (the system's ``chromium``)
driven by playwright, pages opened from file:// with every other request refused.

Skipped, with the reason, where no Chromium is installed (``.ci/run`` installs Debian's).
"""

from __future__ import annotations

import dataclasses
import io
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from voabench.reporting.html import load_replays, write_view
from voabench.reporting.html.page import replay_page
from voabench.reporting.manifest import read_manifest
from voabench.results.summary import read_summary
from voabench.workflows.pipeline import SCENE_MODELS

playwright_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
Image = pytest.importorskip("PIL.Image", reason="Pillow is not installed")

CHROMIUM = os.environ.get("VOABENCH_CHROMIUM") or next(
    (p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and os.path.exists(p)), None
)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium browser found (apt-get install chromium)"
)
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
VIEWPORT = {"width": 1280, "height": 1000}
LOAD_MS = 60_000


class Page:
    """A loaded page, its console errors and the requests it tried beyond file://."""

    def __init__(self, browser, path: Path, fragment: str = "", replay: bool = True) -> None:
        self.errors: list[str] = []
        self.remote: list[str] = []
        self.page = browser.new_page(viewport=VIEWPORT)
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)
        self.page.goto(path.resolve().as_uri() + fragment)
        if replay:
            self.page.wait_for_function(
                "window.voabenchView && window.voabenchView.rendered >= 0", timeout=LOAD_MS
            )

    def _route(self, route) -> None:
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            self.remote.append(route.request.url)
            route.abort()

    def pixels(self, selector: str, index: int = 0) -> np.ndarray:
        png = self.page.locator(selector).nth(index).screenshot()
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)

    def seek(self, index: int) -> None:
        self.page.evaluate(f"window.voabenchView.seek({index})")
        self.page.wait_for_function(f"window.voabenchView.rendered === {index}", timeout=LOAD_MS)

    def trace(self, scene: int, name: str) -> dict:
        return self.page.evaluate(
            "([k, name]) => { const t = document.getElementById('vb-scene-' + k).data"
            ".find(d => d.name === name); return {x: Array.from(t.x || []), "
            "colour: t.line ? Array.from(t.line.color || []) : []}; }",
            [scene, name],
        )


def drawn(pixels: np.ndarray) -> float:
    """Fraction of the region's pixels that differ from its most common (background) colour."""
    flat = pixels.reshape(-1, 3)
    values, counts = np.unique(flat, axis=0, return_counts=True)
    background = values[np.argmax(counts)]
    return float(np.mean(np.abs(flat - background).sum(axis=1) > 30))


def red(pixels: np.ndarray) -> int:
    """Pixels of the d1 red (#d62728) of a link inside d1, give or take shading."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return int(np.sum((r > 170) & (g < 80) & (b < 80)))


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def replay_file(circle_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_view(
        circle_dir, SCENE_MODELS, dest=tmp_path_factory.mktemp("view") / "replay.html"
    )


@pytest.fixture(scope="module")
def replay(browser, replay_file: Path) -> Page:
    return Page(browser, replay_file)


def test_replay_loads_offline_without_errors_and_draws_every_view(replay: Page) -> None:
    assert replay.errors == []
    assert replay.remote == []
    assert replay.page.locator(".vb-scene").count() == 3
    titles = replay.page.locator(".vb-title").all_inner_texts()
    assert [t.split(" ")[0] for t in titles] == ["WOA", "TOA", "VOA"]
    assert "collided" in titles[0] and "lost path" in titles[1] and "success" in titles[2]
    for k in range(3):
        assert drawn(replay.pixels(".vb-scene", k)) > 0.02, k
    assert drawn(replay.pixels("#vb-distance")) > 0.02
    assert drawn(replay.pixels("#vb-error")) > 0.02


def test_moving_the_slider_changes_the_frame(replay: Page) -> None:
    replay.seek(0)
    before = replay.pixels(".vb-scene", 0)
    cursor_js = "document.getElementById('vb-distance').layout.shapes[0].x0"
    cursor_before = replay.page.evaluate(cursor_js)
    slider = replay.page.locator("#vb-slider")
    slider.focus()
    slider.press("End")  # the user's way: the slider's own input event
    last = replay.page.evaluate("window.voabenchView.nFrames - 1")
    replay.page.wait_for_function(f"window.voabenchView.rendered === {last}", timeout=LOAD_MS)
    after = replay.pixels(".vb-scene", 0)
    assert np.abs(after - before).sum(axis=2).astype(bool).mean() > 0.001
    t_end = replay.page.evaluate("window.voabenchView.time")
    assert last == 499 and t_end == pytest.approx(9.999, abs=1e-6)  # 1 kHz: the last tick
    cursor = replay.page.evaluate(cursor_js)
    assert cursor == pytest.approx(t_end) and cursor_before == pytest.approx(0.0)
    assert replay.page.locator("#vb-clock").inner_text().startswith("t = 10.00 s")
    assert replay.errors == []


def test_woa_collision_shows_the_offending_link_in_red(replay: Page) -> None:
    times = replay.page.evaluate("window.voabenchView.times")
    run = replay.page.evaluate(
        "JSON.parse(document.getElementById('voabench-replay-data').textContent).runs[0]"
    )
    t_hit = run["collision_time"]
    index = max(i for i, t in enumerate(times) if t <= t_hit + 0.1)
    replay.seek(index)
    status = replay.page.locator(".vb-status").nth(0)
    assert "inside d1 (collision)" in status.inner_text()
    assert "vb-hit" in (status.get_attribute("class") or "")
    link = replay.trace(0, "link inside d2")
    assert link["x"] and min(c for c in link["colour"] if c is not None) < run["d1"]
    assert red(replay.pixels(".vb-scene", 0)) > 50
    # VOA at the same moment keeps every pair outside d1
    assert "inside d1" not in replay.page.locator(".vb-status").nth(2).inner_text()
    replay.seek(0)
    assert replay.trace(0, "link inside d2")["x"] == []
    assert replay.errors == []


def test_play_advances_robot_time(replay: Page) -> None:
    replay.seek(0)
    replay.page.select_option("#vb-speed", "4")
    replay.page.click("#vb-play")
    replay.page.wait_for_function("window.voabenchView.index > 5", timeout=LOAD_MS)
    replay.page.click("#vb-play")  # pause
    replay.page.wait_for_function("!window.voabenchView.playing", timeout=LOAD_MS)
    index = replay.page.evaluate("window.voabenchView.index")
    replay.page.wait_for_timeout(300)
    assert replay.page.evaluate("window.voabenchView.index") == index
    assert not replay.page.evaluate("window.voabenchView.playing")
    assert replay.errors == []


def test_capsules_a_box_obstacle_and_a_url_time(browser, circle_dir: Path, tmp_path: Path):
    """Links with radii are drawn as capsules, a box obstacle as a box with grown boxes for its
    shells; #t=SECONDS opens at that time."""
    summary = read_summary(str(circle_dir / "summary.csv"))
    (run,) = load_replays(
        circle_dir, summary, read_manifest(circle_dir), SCENE_MODELS, [summary.run_id[2]]
    )
    thick = dataclasses.replace(
        run,
        link_radii=np.full(run.link_radii.shape, 0.04),
        obstacle_kinds=("box",),
        obstacle_extra=np.array([[0.05, 0.03, 0.02]]),
    )
    path = tmp_path / "capsules.html"
    path.write_text(replay_page([thick], "capsules", "test"), encoding="utf-8")
    page = Page(browser, path, "#t=5")
    assert page.errors == [] and page.remote == []
    assert page.page.evaluate("window.voabenchView.time") == pytest.approx(5.0, abs=1e-6)
    sizes = page.page.evaluate(
        "Object.fromEntries(document.getElementById('vb-scene-0').data"
        ".filter(d => d.type === 'mesh3d').map(d => [d.name, [d.x.length, d.i.length]]))"
    )
    assert sizes["link capsules"] == [6 * 10 * 12, 6 * 9 * 12 * 2]  # 10 rings of 12 per link
    for name in ("obstacle volume", "d1 shell", "d2 shell"):
        assert sizes[name] == [8, 12], name  # a box: 8 corners, 6 faces of 2 triangles
    box = page.page.evaluate(
        "(() => { const d = document.getElementById('vb-scene-0').data"
        ".find(t => t.name === 'd2 shell'); return [Math.min(...d.x), Math.max(...d.x)]; })()"
    )
    centre_x = float(run.obstacles[0, 0, 0])
    assert box[0] == pytest.approx(centre_x - 0.05 - run.d2, abs=1e-6)
    assert box[1] == pytest.approx(centre_x + 0.05 + run.d2, abs=1e-6)
    assert drawn(page.pixels(".vb-scene")) > 0.02
    page.page.close()


def test_report_html_loads_with_its_figures(browser, circle_dir: Path) -> None:
    page = Page(browser, circle_dir / "report.html")
    assert page.errors == [] and page.remote == []
    for fig in ("min_distance_base", "pos_error_base", "rates_base", "performance_profile"):
        assert drawn(page.pixels(f"#fig-{fig} svg")) > 0.02, fig
    assert page.page.locator(".vb-scene").count() == 3
    page.page.close()


#: per embedded figure: its id, the labels of its curves and of its legend texts
FIGURE_LABELS_JS = """() => Array.from(document.querySelectorAll('figure.vb-fig')).map(f => {
  const ids = Array.from(f.querySelectorAll('svg [id]')).map(e => e.id);
  const pick = p => [...new Set(ids.filter(i => i.startsWith(p)).map(i => i.slice(p.length)))];
  const shown = e => e.getBoundingClientRect().width > 0;
  const legends = Array.from(f.querySelectorAll('svg [id^="legend:"]')).filter(shown);
  return {id: f.id, curves: pick('curve:'), legend: pick('legend:'), shownLegend: legends.length};
})"""


def test_study_report_html_legends_outcomes_and_worst_links(browser, study_dir: Path) -> None:
    """Every curve of every figure on the study page has a legend entry, the outcome table is
    there with its cells coloured, and the worst-run links open pages that load cleanly."""
    page = Page(browser, study_dir / "report.html", replay=False)
    assert page.errors == [] and page.remote == []
    figures = page.page.evaluate(FIGURE_LABELS_JS)
    assert {f["id"] for f in figures} >= {
        "fig-study_success",
        "fig-study_ecdf_min_distance",
        "fig-study_ecdf_max_error",
        "fig-study_obstacles",
        "fig-study_performance_profile",
    }
    for f in figures:
        assert f["curves"], f["id"]
        assert set(f["curves"]) <= set(f["legend"]), (f["id"], f["curves"], f["legend"])
        assert f["shownLegend"] >= len(f["curves"]), f["id"]
        assert drawn(page.pixels(f"#{f['id']} svg")) > 0.01, f["id"]
    table = page.page.locator("table.vb-outcomes")
    assert table.count() == 1
    heads = table.locator("th").all_inner_texts()
    assert heads == ["Scheme", "daqp"] or heads[1].endswith("daqp")
    assert table.locator("tbody tr").all_inner_texts()[0].startswith("woa")
    colours = page.page.evaluate(
        "Array.from(document.querySelectorAll('table.vb-outcomes td:nth-child(2)'))"
        ".map(td => getComputedStyle(td).backgroundColor)"
    )
    assert len(colours) == 2 and all(
        c not in ("rgba(0, 0, 0, 0)", "rgb(255, 255, 255)") for c in colours
    )
    links = page.page.evaluate(
        "Array.from(document.querySelectorAll('a[href^=\"worst/\"]')).map(a => a.href)"
    )
    assert any(h.endswith("worst/report.html") for h in links)
    page.page.close()
    for href in links:
        if href.endswith(".html"):
            worst = Page(browser, Path(href.removeprefix("file://")))
            assert worst.errors == [] and worst.remote == []
            assert worst.page.locator(".vb-scene").count() == 2  # the worst run of each scheme
            assert worst.page.locator("table.vb-outcomes").count() == 1
            worst.page.close()
        else:
            assert Path(href.removeprefix("file://")).is_file(), href

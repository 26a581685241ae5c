"""What an output is (study, sweep) and how outcomes are coloured: one definition each."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from matplotlib.figure import Figure
from repo_paths import REPO_ROOT

import voabench.reporting.study as study
from voabench.errors import ViewError
from voabench.reporting.figures import OUTCOME_COLOURS
from voabench.reporting.manifest import is_study, is_sweep_or_study, scenario_config
from voabench.results.summary import OUTCOMES


def _manifest(name: str) -> dict[str, Any]:
    return json.loads((REPO_ROOT / "results" / name / "manifest.json").read_text("utf-8"))


@pytest.mark.parametrize(
    ("name", "study_", "many"),
    [
        ("paper", False, False),
        ("moving_obstacle", False, False),
        ("robustness_circle", False, True),  # a sweep: many scenes, but not a sampled study
        ("study_circle_random", True, True),
    ],
)
def test_a_sweep_has_many_scenes_but_is_not_a_study(name: str, study_: bool, many: bool) -> None:
    manifest = _manifest(name)
    assert is_study(manifest) is study_
    assert is_sweep_or_study(manifest) is many


def test_every_outcome_has_one_colour_shared_by_the_study_figures() -> None:
    assert list(OUTCOME_COLOURS) == list(OUTCOMES)
    assert study.OUTCOME_COLOURS is OUTCOME_COLOURS


def test_the_study_obstacle_figure_draws_unsolved_runs(monkeypatch, tmp_path: Path) -> None:
    drawn: list[Figure] = []
    monkeypatch.setattr(study, "save_figure", lambda fig, path: drawn.append(fig))
    summary = pd.DataFrame(
        {
            "scheme": ["voa"] * 3,
            "outcome": ["success", "unsolved", "collided"],
            "obstacles.0.position.0": [0.1, 0.2, 0.3],
            "obstacles.0.position.1": [0.0, 0.1, 0.2],
        }
    )
    assert study._obstacle_figure(tmp_path / "study_obstacles.png", summary)
    (ax,) = drawn[0].axes
    (legend,) = drawn[0].legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["success", "collided", "unsolved"]
    unsolved = ax.collections[labels.index("unsolved")].get_offsets()
    assert unsolved.tolist() == [[0.2, 0.1]]


def test_a_scenario_missing_from_the_manifest_is_named() -> None:
    manifest = _manifest("paper")
    with pytest.raises(ViewError, match="'nowhere' is not in the manifest"):
        scenario_config(manifest, "nowhere")
    first = manifest["config"]["resolved"]["scenarios"][0]["name"]
    assert scenario_config(manifest, first).name == first

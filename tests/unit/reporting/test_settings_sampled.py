"""The Settings table of a study's report shows a drawn value as its distribution."""

from __future__ import annotations

import copy
import json
from typing import Any

from repo_paths import REPO_ROOT

from voabench.reporting.document import to_markdown
from voabench.reporting.markdown import settings_section

STUDY = REPO_ROOT / "results" / "study_circle_random"


def _manifest(extra: dict[str, Any] | None = None, method: str | None = None) -> dict[str, Any]:
    manifest = json.loads((STUDY / "manifest.json").read_text())
    sample = manifest["config"]["resolved"]["sample"]
    sample["vars"].update(copy.deepcopy(extra or {}))
    if method is not None:
        sample["method"] = method
    return manifest


def _row(text: str) -> dict[str, str]:
    """The first settings row as {column: cell}."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    return dict(zip(header, cells, strict=True))


def test_drawn_values_show_as_their_distributions_not_the_base_value() -> None:
    text = to_markdown(
        settings_section(
            _manifest(
                {
                    "avoidance.d2": {"choice": [0.08, 0.10, 0.12]},
                    "control.dt": {"uniform": {"low": 0.001, "high": 0.002}},
                }
            )
        )
    )
    row = _row(text)
    assert row["d2 [m]"] == "choice [0.08, 0.1, 0.12]"
    assert row["dt [ms]"] == "uniform [1, 2]"  # in the column's unit
    assert row["Obstacles [m]"] == "uniform [0, 0.45] x [-0.45, 0] x [0.82, 0.88]"
    assert row["Task"] == "circle r=normal(mean 0.5, std 0.01) m, T=10.0 s"
    # what is not drawn keeps its value
    assert row["d1 [m]"] == "0.05" and row["k_p [1/s]"] == "5.0"
    # the base config's values of drawn keys appear nowhere in the row
    assert "[0.45, -0.05, 0.85]" not in text and "r=0.5 m" not in text
    # every drawn variable listed, the ones the table has no column for too
    assert "| `initial.heading` | uniform [5.35, 5.45] |" in text
    assert "| `task.radius` | normal(mean 0.5, std 0.01) |" in text
    assert "2000 scenes drawn with seed 7, method random" in text


def test_a_drawn_vector_component_and_the_method() -> None:
    manifest = _manifest(method="lhs")
    sample = manifest["config"]["resolved"]["sample"]["vars"]
    del sample["obstacles.0.position"]
    sample["obstacles.0.position.1"] = {"uniform": {"low": -0.45, "high": 0.0}}
    text = to_markdown(settings_section(manifest))
    assert _row(text)["Obstacles [m]"] == "[0.45, uniform [-0.45, 0], 0.85]"
    assert "method lhs" in text


def test_a_run_without_sample_has_no_drawn_table() -> None:
    manifest = json.loads((REPO_ROOT / "results" / "paper" / "manifest.json").read_text())
    text = to_markdown(settings_section(manifest))
    assert "Drawn variable" not in text and "scenes drawn" not in text

"""``voabench run --no-figures``: the tables and report.md, no figure, no stale figure left."""

from __future__ import annotations

import json
from pathlib import Path

from cli_helpers import write
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.solvers import available_adapters

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
SHORT = ["--duration", "0.2", "--solvers", DAQP, "--quiet"]


def _outputs(out: Path) -> list[str]:
    return json.loads((out / "manifest.json").read_text(encoding="utf-8"))["outputs"]


def test_no_figures_writes_tables_and_report_and_removes_earlier_figures(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["run", "quick", "--out", str(out), "--schemes", "voa", *SHORT]) == 0
    assert (out / "report.html").is_file() and any((out / "figures").glob("*.png"))
    assert (
        main(["run", "quick", "--out", str(out), "--schemes", "voa", "--no-figures", *SHORT]) == 0
    )
    for name in ("summary.csv", "summary.parquet", "ticks.parquet", "report.md", "manifest.json"):
        assert (out / name).is_file(), name
    # the earlier run's figures and page are gone, not left beside tables they do not show
    assert not (out / "figures").exists() and not (out / "report.html").exists()
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Figures" not in report and "figures/" not in report and "voa" in report
    assert not any(n.startswith("figures/") or n == "report.html" for n in _outputs(out))
    # `voabench report` draws them later, and lists them in the manifest, so that a later
    # run into DIR removes them with the rest
    assert main(["report", str(out)]) == 0
    drawn = sorted(f"figures/{p.name}" for p in (out / "figures").iterdir())
    assert drawn and set(drawn) | {"report.html", "report.md"} <= set(_outputs(out))
    assert (
        main(["run", "quick", "--out", str(out), "--schemes", "voa", "--no-figures", *SHORT]) == 0
    )
    assert not (out / "figures").exists() and not (out / "report.html").exists()


def test_no_figures_study_writes_its_tables_and_reruns_no_worst_run(tmp_path: Path) -> None:
    text = (REPO_ROOT / "configs" / "study_circle_random.yaml").read_text(encoding="utf-8")
    text = text.replace("  n: 2000\n", "  n: 2\n").replace(
        "schemes: [woa, toa, voa, damper]", "schemes: [woa, voa]"
    )
    assert "  n: 2\n" in text and "schemes: [woa, voa]" in text
    cfg = write(tmp_path, text, "study.yaml")
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--no-figures", *SHORT]) == 0
    for name in ("stats.csv", "paired.csv", "paired_metrics.csv", "worst_cases.csv", "report.md"):
        assert (out / name).is_file(), name
    assert not (out / "figures").exists() and not (out / "worst").exists()
    assert "## Figures" not in (out / "report.md").read_text(encoding="utf-8")
    assert sum(1 for _ in open(out / "summary.csv", encoding="utf-8")) == 1 + 2 * 2

"""The outcome table at the top of every report: schemes (rows) by solvers (columns)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from voabench.reporting.document import Block, Heading, Para, Table
from voabench.reporting.figures import ordered
from voabench.results.summary import OUTCOMES

#: cell colours of the outcome table (HTML): light red at no success to light green at all
_NONE_RGB, _ALL_RGB = np.array([244, 199, 195]), np.array([200, 230, 201])


def outcome_cell(df: pd.DataFrame) -> tuple[str, str]:
    """The outcome table's cell of the runs ``df``: its text and its background colour."""
    counts = df["outcome"].value_counts()
    n = len(df)
    if n == 0:
        return "-", ""
    share = float(counts.get("success", 0)) / n
    rgb = np.round(_NONE_RGB + share * (_ALL_RGB - _NONE_RGB)).astype(int)
    css = f"background: rgb({rgb[0]}, {rgb[1]}, {rgb[2]})"
    if n == 1:
        return str(df["outcome"].iloc[0]), css
    others = ", ".join(f"{int(counts[o])} {o}" for o in OUTCOMES if o != "success" and o in counts)
    cell = f"{int(counts.get('success', 0))}/{n} success" + (f" ({others})" if others else "")
    return cell, css


def outcomes_section(summary: pd.DataFrame) -> list[Block]:
    """The outcome of every run at a glance: schemes (rows) by solvers (columns)."""
    if not len(summary):
        return []
    schemes, solvers = ordered(summary["scheme"]), ordered(summary["solver"])
    rows, styles = [], []
    for scheme in schemes:
        row: list[Any] = [scheme]
        css: list[str] = [""]
        for solver in solvers:
            cell, colour = outcome_cell(
                summary[(summary["scheme"] == scheme) & (summary["solver"] == solver)]
            )
            row.append(cell)
            css.append(colour)
        rows.append(row)
        styles.append(css)
    return [
        Heading(2, "Outcomes"),
        Para(
            (
                "Outcome of the runs of each scheme (rows) and solver (columns), over every "
                "scenario, seed and repetition: success, collided (min distance below d1), "
                "lost_path (max position error above the success tolerance), unsolved, disagrees, "
                "failed.",
            )
        ),
        Table(["Scheme", *solvers], rows, ["l"] * (len(solvers) + 1), styles, "vb-outcomes"),
    ]

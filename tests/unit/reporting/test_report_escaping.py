"""report.md and report.html show a config's strings literally: no tag, link or code span
from a hostile config reaches them (Markdown viewers render raw HTML)."""

from __future__ import annotations

import html
import re
from pathlib import Path

import yaml
from cli_helpers import write

from voabench.cli import main
from voabench.reporting.markdown import load_tables, render

DESCRIPTION = (
    "</script><script>alert('desc')</script><img src=x onerror=alert('d2')> "
    "[click](javascript:alert(3)) [ref]: javascript:alert(5) `x` \\`y` a|b & &lt;"
)

HOSTILE = {
    "name": "xss",
    "description": DESCRIPTION,
    "task": {"duration": 0.05},
    "obstacles": [[0.641, -0.062, 0.297]],
    "schemes": ["voa"],
    "solvers": [{"name": "<b onmouseover=alert(4)>", "solver": "daqp"}],
    "scenarios": [
        {"name": "<img src=x onerror=alert(1)>"},
        {"name": "<svg onload=alert(2)> | `` ` ``"},
    ],
}

#: the description as literal Markdown, written out by hand: entities for & < >, a backslash
#: before each backtick, backslash and link-closing ], the pipe as it is (not in a table)
DESCRIPTION_MD = (
    "&lt;/script&gt;&lt;script&gt;alert('desc')&lt;/script&gt;&lt;img src=x "
    "onerror=alert('d2')&gt; [click\\](javascript:alert(3)) [ref\\]: javascript:alert(5) "
    "\\`x\\` \\\\\\`y\\` a|b &amp; &amp;lt;"
)


def _outside_code_spans(md: str) -> str:
    """``md`` without its backslash escapes and code spans (CommonMark: a run of backticks up
    to the next run of the same length)."""
    md = re.sub(r"\\.", "", md)
    return re.sub(r"(?<!`)(`+)(?!`).*?(?<!`)\1(?!`)", "", md)


def test_no_raw_tag_link_or_code_span_of_a_hostile_config_reaches_the_reports(
    tmp_path: Path,
) -> None:
    cfg = write(tmp_path, yaml.safe_dump(HOSTILE))
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    md = (out / "report.md").read_text(encoding="utf-8")
    bare = _outside_code_spans(md)
    assert "<" not in bare and ">" not in bare and "`" not in bare
    assert "](javascript" not in bare and "]: javascript" not in bare
    assert f"\n{DESCRIPTION_MD}\n" in md
    # names in tables: escaped text, the pipe escaped for the table
    assert "| &lt;img src=x onerror=alert(1)&gt; |" in md
    assert "| &lt;svg onload=alert(2)&gt; \\| \\`\\` \\` \\`\\` |" in md
    # a run id in a code span fenced by more backticks than it holds (shown as written)
    assert "| ```<svg onload=alert(2)> \\| `` ` ``/voa/<b onmouseover=alert(4)>``` |" in md
    page = (out / "report.html").read_text(encoding="utf-8")
    # outside its scripts (the replay's data is JSON in a script element, escaped there)
    body = re.sub(r"<script\b[^>]*>.*?</script>", "", page, flags=re.S)
    # the embedded figures: matplotlib's SVG, the names in them as escaped text and attributes
    figures = re.findall(r'<figure class="vb-fig".*?</figure>', body, flags=re.S)
    assert figures
    for fig in figures:
        assert fig.count("<svg") == 1 and re.search(r"<svg[^>]*onload", fig) is None
        for tag in ("<img", "<b ", "<iframe"):
            assert tag not in fig, tag
    body = re.sub(r'<figure class="vb-fig".*?</figure>', "", body, flags=re.S)
    for tag in ("<img", "<svg", "<b ", "<iframe"):
        assert tag not in body, tag
    # report.html shows every string exactly as the config wrote it
    assert f"<p>{html.escape(DESCRIPTION)}</p>" in body
    assert f'<td class="l">{html.escape(HOSTILE["scenarios"][1]["name"])}</td>' in body
    run_id = f"{HOSTILE['scenarios'][1]['name']}/voa/<b onmouseover=alert(4)>"
    assert f"<code>{html.escape(run_id)}</code>" in body

    # a failure's reason, and a run id with backticks, in the list of failures
    summary, ticks, manifest = load_tables(out)
    summary.loc[0, "outcome"] = "failed"
    summary.loc[0, "reason"] = "solver crashed: <iframe src=javascript:alert(6)>"
    summary.loc[0, "run_id"] = "a``b/voa/daqp"
    text = render(summary, ticks, manifest)
    line = "- ```a``b/voa/daqp```: solver crashed: &lt;iframe src=javascript:alert(6)&gt;\n"
    assert line in text and "<" not in _outside_code_spans(text)

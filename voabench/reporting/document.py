"""A report's content as data (headings, paragraphs, tables, lists, figures), written by the
same code as Markdown (``report.md``) and as HTML (``report.html``): the page is built from the
tables, not parsed back from the Markdown text."""

from __future__ import annotations

import html
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote


@dataclass(frozen=True)
class Em:
    """Emphasised text."""

    text: str


@dataclass(frozen=True)
class Link:
    """A link to a file of the output, relative to the report; the page links ``page_href``
    instead where given (another page rather than its Markdown)."""

    text: str
    href: str
    page_href: str | None = None


#: a paragraph's pieces: plain text, code (:func:`voabench.reporting.markdown.code`), emphasis,
#: links
Inline = Any


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    parts: tuple[Inline, ...]


@dataclass(frozen=True)
class Table:
    """A table; ``align`` holds ``l`` or ``r`` per column; ``styles`` an inline CSS style per
    cell (HTML only: the coloured outcome table), or None."""

    header: Sequence[Any]
    rows: Sequence[Sequence[Any]]
    align: Sequence[str] | None = None
    styles: Sequence[Sequence[str]] | None = None
    cls: str = ""


@dataclass(frozen=True)
class Bullets:
    items: Sequence[tuple[Inline, ...]]


@dataclass(frozen=True)
class Figures:
    """Figures, each a PNG path relative to the report (its SVG beside it)."""

    names: Sequence[str]
    alt: Sequence[str] = field(default_factory=tuple)
    #: the page embeds the figures (their SVG); False: it links them
    embed: bool = True


@dataclass(frozen=True)
class Html:
    """A piece only the HTML page has (the replay); left out of the Markdown."""

    text: str


Block = Heading | Para | Table | Bullets | Figures | Html


# --- Markdown -----------------------------------------------------------------------------------


class Markdown(str):
    """Text that is already Markdown (a code span, a link): :func:`table` writes it as it is."""


#: what :func:`text` writes as entities: every HTML tag and entity starts with one of these
_HTML = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
#: ``]`` before one of these closes a link or image, or defines one
_LINK = re.compile(r"\](?=[(\[:])")


def text(value: Any) -> Markdown:
    """``value`` as literal Markdown text: no tag, entity, link, image or code span can start
    in it (a config's description and names reach the report, and Markdown viewers render raw
    HTML). A ``[`` that cannot open a link stays as it is: ``[0.45, -0.05, 0.85]``, ``[s]``."""
    out = str(value).replace("\\", "\\\\").replace("`", "\\`")
    out = "".join(_HTML.get(ch, ch) for ch in out)
    return Markdown(_LINK.sub(r"\\]", out))


class Code(Markdown):
    """A code span: its Markdown text, and in ``raw`` the text it shows (for the HTML page)."""

    raw: str


def code(value: Any) -> Code:
    """``value`` as a Markdown code span (shown literally whatever it holds): fenced by more
    backticks than the longest run inside it."""
    body = " ".join(str(value).splitlines())
    runs = [len(r) for r in re.findall(r"`+", body)]
    fence = "`" * (max(runs, default=0) + 1)
    pad = " " if body.startswith(("`", " ")) or body.endswith(("`", " ")) else ""
    out = Code(f"{fence}{pad}{body}{pad}{fence}")
    out.raw = body
    return out


def _cell(value: Any) -> str:
    cell = value if isinstance(value, Markdown) else text(value)
    # a cell is one line, and a | (even in a code span) would end it
    return " ".join(cell.splitlines()).replace("|", "\\|")


def table(
    header: Sequence[Any], rows: Iterable[Sequence[Any]], align: Sequence[str] | None = None
) -> str:
    """A Markdown table; ``align`` holds ``l`` or ``r`` per column (default: first left). Each
    cell is escaped with :func:`text` unless it is :class:`Markdown` already."""
    align = align or ["l"] + ["r"] * (len(header) - 1)
    lines = [
        "| " + " | ".join(_cell(h) for h in header) + " |",
        "|" + "|".join(":--" if a == "l" else "--:" for a in align) + "|",
    ]
    for row in rows:
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return "\n".join(lines) + "\n"


def _md_inline(parts: Sequence[Inline]) -> str:
    out = []
    for p in parts:
        if isinstance(p, Markdown):
            out.append(str(p))
        elif isinstance(p, Em):
            out.append(f"*{text(p.text)}*")
        elif isinstance(p, Link):
            out.append(f"[{text(p.text)}]({quote(p.href)})")
        else:
            out.append(text(p))
    return "".join(out)


def to_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as Markdown, a blank line between two."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {text(b.text)}\n")
        elif isinstance(b, Para):
            out.append(_md_inline(b.parts) + "\n")
        elif isinstance(b, Table):
            out.append(table(b.header, b.rows, b.align))
        elif isinstance(b, Bullets):
            out.append("".join(f"- {_md_inline(item)}\n" for item in b.items))
        elif isinstance(b, Figures):
            alts = list(b.alt) or [Path(n).stem for n in b.names]
            out.append(
                "\n".join(f"![{text(a)}]({quote(n)})\n" for a, n in zip(alts, b.names, strict=True))
            )
    return "\n".join(out)


# --- HTML ---------------------------------------------------------------------------------------


def _html_value(value: Any) -> str:
    if isinstance(value, Code):
        return f"<code>{html.escape(value.raw)}</code>"
    if isinstance(value, Em):
        return f"<em>{html.escape(value.text)}</em>"
    if isinstance(value, Link):
        href = value.page_href or value.href
        text = href if value.page_href else value.text
        return f'<a href="{html.escape(quote(href))}">{html.escape(text)}</a>'
    return html.escape(str(value))


def _html_inline(parts: Sequence[Inline]) -> str:
    return "".join(_html_value(p) for p in parts)


def _html_table(t: Table) -> str:
    align = list(t.align or ["l"] + ["r"] * (len(t.header) - 1))
    head = "".join(f"<th>{_html_value(h)}</th>" for h in t.header)
    body = []
    for i, row in enumerate(t.rows):
        cells = []
        for j, c in enumerate(row):
            a = align[j] if j < len(align) else "l"
            css = t.styles[i][j] if t.styles else ""
            attr = f' style="{html.escape(css)}"' if css else ""
            cells.append(f'<td class="{a}"{attr}>{_html_value(c)}</td>')
        body.append("<tr>" + "".join(cells) + "</tr>\n")
    cls = f' class="{html.escape(t.cls)}"' if t.cls else ""
    return f"<table{cls}><thead><tr>{head}</tr></thead><tbody>\n{''.join(body)}</tbody></table>\n"


_PROLOG = re.compile(r"^\s*<\?xml[^>]*\?>\s*(<!DOCTYPE[^>]*>\s*)?", re.S)


def inline_svg(path: Path) -> str | None:
    """The SVG file ``path`` as an element to embed in a page (its XML prolog and doctype
    dropped), or None if there is none."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    text = _PROLOG.sub("", text, count=1)
    return text if text.startswith("<svg") else None  # not an SVG: the page links the PNG


def _html_figures(b: Figures, root: Path) -> str:
    out = []
    alts = list(b.alt) or [Path(n).stem for n in b.names]
    if not b.embed:
        links = (
            f'<a href="{html.escape(quote(n))}">{html.escape(a)}</a>'
            for a, n in zip(alts, b.names, strict=True)
        )
        return f'<p class="vb-note">Figures: {", ".join(links)}.</p>\n' if b.names else ""
    for alt, name in zip(alts, b.names, strict=True):
        svg = inline_svg(root / Path(name).with_suffix(".svg"))
        stem = Path(name).with_suffix("").as_posix().removeprefix("figures/")
        fid = html.escape(re.sub(r"[^A-Za-z0-9_-]+", "-", stem))
        if svg is None:
            body = f'<img src="{html.escape(quote(name))}" alt="{html.escape(alt)}">'
        else:
            body = svg
        out.append(
            f'<figure class="vb-fig" id="fig-{fid}">{body}'
            f"<figcaption>{html.escape(alt)}</figcaption></figure>\n"
        )
    return "".join(out)


def to_html(blocks: Sequence[Block], root: Path) -> str:
    """The blocks as an HTML body; figures are embedded from their SVG files under ``root``."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{html.escape(b.text)}</h{b.level}>\n")
        elif isinstance(b, Para):
            out.append(f"<p>{_html_inline(b.parts)}</p>\n")
        elif isinstance(b, Table):
            out.append(_html_table(b))
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_html_inline(i)}</li>" for i in b.items) + "</ul>\n")
        elif isinstance(b, Figures):
            out.append(_html_figures(b, root))
        elif isinstance(b, Html):
            out.append(b.text)
    return "".join(out)

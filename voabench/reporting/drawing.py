"""How voabench draws a figure: fixed layouts, legends that name every curve, curve styles,
saving PNG and SVG, and drawing the figures of one output in parallel.

The layout is fixed (margins in inches, the legend in a column of its own): the constrained
layout solver cost more than the drawing. Every curve gets the SVG id ``curve:<label>`` and its
legend text ``legend:<label>``. Matplotlib draws through its Agg canvas, without pyplot, and is
imported by the functions that draw.
"""

from __future__ import annotations

import multiprocessing
import os
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from voabench._support.parent import can_fork

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: points per curve of a time plot: per bucket of ticks its first, smallest and largest value
#: are kept (a 10 s run at 1 kHz has 10,000 ticks; 2,000 points are more than a panel's pixels)
MAX_POINTS = 2000
#: raster resolution of the PNG figures [dots per inch]
DPI = 110
#: zlib level of the PNG figures: level 1 takes a third of the time of PIL's default (6), for
#: files about a tenth larger (plots of lines and text compress well at any level)
PNG_COMPRESS = 1
#: processes that draw the figures of one output at most (beside the caller); 1 draws in the
#: calling process. Forking is cheap (the drawing modules are already imported), a spawned
#: interpreter is not, so the figures are drawn serially where fork is unsafe (see
#: :func:`can_fork`).
MAX_FIGURE_WORKERS = 4
#: colour per scheme (the report.html replay's), then a cycle for other schemes and solvers
SCHEME_COLOURS = {
    "woa": "#d62728",
    "toa": "#ff7f0e",
    "toa1": "#8c564b",
    "voa": "#1f77b4",
    "damper": "#2ca02c",
}
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
#: matplotlib settings of every figure drawn: a title at a fixed height above its panel (the
#: automatic one measures every tick label of the panel at each save, a sixth of the drawing)
DRAW_RC = {"axes.titley": 1.0}
#: superscript digits of the tick labels of a log axis (mathtext would parse each label)
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
#: line styles and markers of the k-th curve of a panel: curves that coincide stay apart
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def colour(name: str, k: int) -> str:
    """The colour of scheme ``name`` (or of the k-th other curve)."""
    return SCHEME_COLOURS.get(name, CYCLE[k % len(CYCLE)])


def style(k: int, n: int, y: Any = None) -> dict[str, Any]:
    """Line style and markers of the k-th of n curves; markers at staggered places, so that
    curves lying on each other still show each one's markers. A curve ``y`` of fewer than two
    finite points gets none (matplotlib cannot space markers along it)."""
    if y is not None and np.isfinite(np.asarray(y, dtype=float)).sum() < 2:
        return {"ls": LINESTYLES[k % len(LINESTYLES)], "marker": MARKERS[k % len(MARKERS)]}
    return {
        "ls": LINESTYLES[k % len(LINESTYLES)],
        "marker": MARKERS[k % len(MARKERS)],
        "markevery": (0.02 + 0.1 * k / max(n, 1), 0.1),
        "ms": 4,
        "mfc": "none",
    }


# --- drawing helpers --------------------------------------------------------------------------


def new_figure(
    rows: int,
    cols: int,
    panel: tuple[float, float],
    *,
    legend_in: float = 1.9,
    title: bool = True,
    xlabel: bool = True,
    projection: str | None = None,
    share: bool = False,
) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` x ``cols`` panels of ``panel`` inches each, with fixed margins (in
    inches: room for tick labels and axis labels, a title, and a legend column of
    ``legend_in`` on the right); returns the figure and its 2-D array of axes."""
    from matplotlib.figure import Figure

    left, right, bottom = 0.75, legend_in + 0.15, 0.55 if xlabel else 0.35
    top = 0.55 if title else 0.2
    gap_w, gap_h = (0.25 if share else 0.7), 0.6
    if projection == "3d":
        left, gap_w, gap_h = 0.2, 0.3, 0.4
    w = left + right + cols * panel[0] + (cols - 1) * gap_w
    h = bottom + top + rows * panel[1] + (rows - 1) * gap_h
    fig = Figure(figsize=(w, h), dpi=DPI)
    grid = fig.add_gridspec(
        rows,
        cols,
        left=left / w,
        right=1 - right / w,
        bottom=bottom / h,
        top=1 - top / h,
        wspace=gap_w / panel[0],
        hspace=gap_h / panel[1],
    )
    axes = np.empty((rows, cols), dtype=object)
    for i in range(rows):
        for j in range(cols):
            kw: dict[str, Any] = {"projection": projection} if projection else {}
            if share and (i or j):
                kw.update(sharex=axes[0, 0], sharey=axes[0, 0])
            axes[i, j] = fig.add_subplot(grid[i, j], **kw)
    if share:
        for ax in axes.flat:
            ax.label_outer()  # shared axes: tick labels on the outer panels only
    return fig, axes


def log_scale(ax: Any, axis: str = "x", base: int = 10) -> None:
    """A log ``axis`` (``"x"`` or ``"y"``) of ``ax`` labelled in plain text: ``10⁻³`` at each
    power of ten (``1, 2, 4, ...`` in base 2), no labels between them."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    def label(v: float, _: Any) -> str:
        if not np.isfinite(v) or v <= 0:
            return ""
        k = round(float(np.log(v) / np.log(base)))
        if not np.isclose(v, float(base) ** k, rtol=1e-9):
            return ""
        if base == 2:
            return f"{v:g}"
        return f"{base}{str(k).translate(_SUPERSCRIPT)}"

    getattr(ax, f"set_{axis}scale")("log", base=base)
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_formatter(FuncFormatter(label))
    target.set_minor_formatter(NullFormatter())


def tag(artist: Any, label: str) -> Any:
    """Label ``artist`` for the legend and give it the SVG id ``curve:<label>``."""
    artist.set_label(label)
    # a container (bars, error bars) is no artist itself: its parts carry the id
    parts = artist.get_children() if not hasattr(artist, "set_gid") else [artist]
    for part in parts:
        part.set_gid(f"curve:{label}")
    return artist


def legend(
    fig: Figure,
    axes: Sequence[Any],
    title: str | None = None,
    extra: Sequence[tuple[Any, str]] = (),
    **kw: Any,
) -> Any:
    """One legend for the figure, in its right-hand column: every labelled artist of ``axes``,
    each label once, then the ``extra`` (proxy handle, label) entries; each text with the SVG
    id ``legend:<label>``."""
    handles: list[Any] = []
    labels: list[str] = []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    handles += [h for h, _ in extra]
    labels += [lab for _, lab in extra]
    top = max(ax.get_position().y1 for ax in axes) if axes else 0.95
    right = max(ax.get_position().x1 for ax in axes) if axes else 0.8
    lg = fig.legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(right + 0.012, top),
        fontsize=kw.pop("fontsize", 7.5),
        title=title,
        title_fontsize=7.5,
        frameon=False,
        **kw,
    )
    for text, lab in zip(lg.get_texts(), labels, strict=True):
        text.set_gid(f"legend:{lab}")
    return lg


def thin(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, ...]:
    """At most ``max_points`` points of the curve ``(t, y)`` keeping its extremes: the ticks
    are cut into ``max_points // 3`` runs of equal length and each keeps its first, smallest
    and largest point, in time order (plus the last tick)."""
    n = len(t)
    if n <= max_points:
        return t, y
    buckets = max(1, (max_points - 1) // 3)
    size = -(-n // buckets)
    pad = buckets * size - n
    v = np.concatenate([np.asarray(y, dtype=float), np.full(pad, np.nan)]).reshape(buckets, size)
    lo = np.argmin(np.where(np.isnan(v), np.inf, v), axis=1)
    hi = np.argmax(np.where(np.isnan(v), -np.inf, v), axis=1)
    base = np.arange(buckets) * size
    keep = np.unique(np.concatenate([base, base + lo, base + hi, [n - 1]]))
    keep = keep[keep < n]
    return t[keep], y[keep]


def save_figure(fig: Figure, path: Path, **options: Any) -> None:
    """Save ``fig`` as ``path`` (PNG) and beside it as SVG, each under a temporary name, then
    renamed: a symbolic link at either name is replaced, never written through, and no
    half-written figure stays. The SVG's ids are salted with the file name (unique on a page
    that embeds several figures) and it carries no date, so it is the same on every redraw."""
    import matplotlib

    options.setdefault("dpi", DPI)
    svg = path.with_suffix(".svg")
    for target, fmt in ((path, "png"), (svg, "svg")):
        tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
        try:
            if fmt == "svg":
                with matplotlib.rc_context({"svg.hashsalt": path.stem}):
                    fig.savefig(tmp, format="svg", metadata={"Date": None}, **options)
            else:
                png = {"compress_level": PNG_COMPRESS}
                fig.savefig(tmp, format="png", pil_kwargs=png, **options)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)


def profile_figure(
    path: Path, times: pd.DataFrame, what: str, title: str = "Performance profile"
) -> None:
    """The Dolan-Moré performance profile of ``times`` (rows problems, columns solvers)."""
    from voabench.results.profiles import performance_profile

    fig, axes = new_figure(1, 1, (5.0, 3.0), legend_in=2.8)
    ax = axes[0, 0]
    rho = performance_profile(times, max_taus=MAX_POINTS)
    top = float(rho.index.max()) if len(rho) else 1.0
    tau_max = max(2.0, top * 1.5)
    for k, solver in enumerate(rho.columns):
        x = np.r_[rho.index.to_numpy(), tau_max]
        y = np.r_[rho[solver].to_numpy(), rho[solver].to_numpy()[-1:]]
        (line,) = ax.step(
            x, y, where="post", lw=1.3, color=CYCLE[k % len(CYCLE)], **style(k, len(rho.columns))
        )
        tag(line, f"{solver} ({100 * y[-1]:.0f} % solved)")
    log_scale(ax, "x", base=2)
    ax.set_xlim(1.0, tau_max)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("τ: within this factor of the best solver's time [ratio]")
    ax.set_ylabel("fraction of problems [-]")
    ax.grid(alpha=0.3)
    legend(fig, [ax], title="solver")
    fig.suptitle(f"{title}: {len(times)} {what}", fontsize=10)
    save_figure(fig, path)


# --- drawing in parallel ------------------------------------------------------------------------


@dataclass(frozen=True)
class FigureJob:
    """One figure to draw: ``draw(path, *args)``."""

    draw: Callable[..., None]
    path: Path
    args: tuple[Any, ...]


#: the jobs forked drawing processes run, by index (inherited, so never pickled)
_JOBS: list[FigureJob] = []


def _run_job(index: int) -> tuple[bool, str]:
    """Draw job ``index`` of :data:`_JOBS`; ``(written, warning)``."""
    return _draw(_JOBS[index])


def _draw(job: FigureJob) -> tuple[bool, str]:
    """Draw one figure; data it cannot show (coordinates near the float range overflow a 3-D
    projection, say) leaves that figure out with a warning instead of failing the report."""
    import matplotlib

    try:
        with matplotlib.rc_context(DRAW_RC):
            job.draw(job.path, *job.args)
        return True, ""
    except (ValueError, ArithmeticError, RuntimeError, KeyError, IndexError) as exc:
        job.path.unlink(missing_ok=True)
        job.path.with_suffix(".svg").unlink(missing_ok=True)
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return False, f"figure {job.path.name} left out: {type(exc).__name__}: {text}"


def _ignore_signals(parent: int) -> None:
    """Drawing processes leave Ctrl-C and SIGTERM to the process that started them, and end
    with it."""
    import signal

    from voabench._support.parent import die_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    die_with_parent(parent)


class Drawing:
    """Figures being drawn; :meth:`wait` returns the files written."""

    def __init__(self, jobs: Sequence[FigureJob], workers: int | None = None) -> None:
        self.jobs = list(jobs)
        n = workers if workers is not None else min(MAX_FIGURE_WORKERS, os.cpu_count() or 1)
        n = min(n, len(self.jobs))
        self._pool: ProcessPoolExecutor | None = None
        self._futures: list[Future[tuple[bool, str]]] = []
        self._done: list[tuple[bool, str]] | None = None
        if n > 1 and can_fork():
            _JOBS[:] = self.jobs
            self._pool = ProcessPoolExecutor(
                n,
                mp_context=multiprocessing.get_context("fork"),
                initializer=_ignore_signals,
                initargs=(os.getpid(),),
            )
            self._futures = [self._pool.submit(_run_job, i) for i in range(len(self.jobs))]
        else:
            self._done = [_draw(job) for job in self.jobs]

    def wait(self) -> list[Path]:
        """Wait for every figure; warn of each one left out; return the PNG files written."""
        if self._done is None:
            assert self._pool is not None
            try:
                self._done = [f.result() for f in self._futures]
            finally:
                self._pool.shutdown(wait=True, cancel_futures=True)
                _JOBS.clear()
        for _, text in self._done:
            if text:
                warnings.warn(text, RuntimeWarning, stacklevel=2)
        return [j.path for j, (ok, _) in zip(self.jobs, self._done, strict=True) if ok]


def start_drawing(jobs: Sequence[FigureJob], workers: int | None = None) -> Drawing:
    """Start drawing ``jobs`` (in parallel where the process may fork; see
    :data:`MAX_FIGURE_WORKERS`); the caller goes on and calls :meth:`Drawing.wait`."""
    return Drawing(jobs, workers)

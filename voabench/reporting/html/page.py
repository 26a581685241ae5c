"""The replay as one self-contained HTML page: plotly.js embedded once, data inline, no server.

:func:`replay_payload` turns :class:`~voabench.reporting.html.model.RunReplay` values into the
JSON the page's controller (``replay.js``) reads; numeric arrays travel as base64 little-endian
float32 (a third of the size of decimal text, and exact to float32, which is below a micrometre over
these workspaces). :func:`html_page` wraps any body in a page with the library and the style.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from voabench.reporting.html.model import FRAME_INTERVAL, RunReplay

#: panel colour per scheme (the order the paper names them, then the peer scheme)
SCHEME_COLOURS = {
    "woa": "#d62728",
    "toa": "#ff7f0e",
    "toa1": "#8c564b",
    "voa": "#1f77b4",
    "damper": "#2ca02c",
}
OTHER_COLOURS = ("#9467bd", "#e377c2", "#17becf", "#bcbd22")

#: points of a point cloud drawn at most (every k-th point beyond that)
MAX_CLOUD_POINTS = 20_000

#: the arrays of a run's payload that are base64 float32
ARRAYS = (
    "t",
    "min_distance",
    "pos_err",
    "frame_t",
    "frame_bin",
    "frame_err",
    "links",
    "critical",
    "pair_distance",
    "obstacles",
    "footprint",
    "wheels",
    "ee_x",
    "ee_y",
    "ee_z",
    "desired_x",
    "desired_y",
    "desired_z",
    "pose_x",
    "pose_y",
    "link_radii",
    "nearest",
)

# Camera of the 3-D views: seen from above the floor, a little from the side (plotly's units).
CAMERA = {"eye": {"x": 1.3, "y": -1.3, "z": 0.9}, "up": {"x": 0, "y": 0, "z": 1}}

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 1.2em 2em;
       color: #222; }
h1 { font-size: 1.3em; margin: 0.6em 0 0.2em; }
h2 { font-size: 1.1em; margin: 1.4em 0 0.4em; border-bottom: 1px solid #ddd; }
h3 { font-size: 1em; }
.vb-note { color: #555; font-size: 0.85em; margin: 0.2em 0 0.6em; }
.vb-controls { position: sticky; top: 0; z-index: 10; background: #fff; display: flex;
               gap: 0.6em; align-items: center; padding: 0.4em 0; border-bottom: 1px solid #eee; }
.vb-controls input[type=range] { flex: 1; }
.vb-clock { font-variant-numeric: tabular-nums; min-width: 12em; }
.vb-jumps { font-size: 0.85em; margin: 0.3em 0; }
.vb-jumps button { margin-right: 0.4em; border: 2px solid #999; background: #fafafa;
                   border-radius: 4px; cursor: pointer; }
.vb-key { font-size: 0.78em; color: #333; margin: 0.2em 0 0.5em; }
.vb-key-item { margin-right: 1.1em; white-space: nowrap; }
.vb-swatch { display: inline-block; vertical-align: middle; margin-right: 0.35em; }
.vb-line { width: 1.6em; height: 3px; }
.vb-bar { width: 2.4em; height: 7px; }
.vb-dot { width: 0.7em; height: 0.7em; transform: rotate(45deg); }
.vb-panels { display: grid; gap: 0.6em; }
.vb-n1 { grid-template-columns: 1fr; }
.vb-n2, .vb-n4 { grid-template-columns: 1fr 1fr; }
.vb-n3 { grid-template-columns: 1fr 1fr 1fr; }
.vb-panel { border: 1px solid #e3e3e3; border-radius: 4px; padding: 0.3em; }
.vb-title { font-weight: 600; font-size: 0.9em; border-left: 6px solid #999; padding-left: 0.4em; }
.vb-scene { height: 430px; }
.vb-status { font-size: 0.8em; color: #333; min-height: 2.4em;
             font-variant-numeric: tabular-nums; }
.vb-status.vb-hit { color: #d62728; font-weight: 600; }
.vb-plots { display: grid; grid-template-columns: 1fr 1fr; gap: 0.6em; margin-top: 0.6em; }
.vb-plot { height: 320px; }
table { border-collapse: collapse; font-size: 0.8em; margin: 0.4em 0; }
th, td { border: 1px solid #ddd; padding: 0.15em 0.45em; }
th { background: #f4f4f4; }
td.r { text-align: right; font-variant-numeric: tabular-nums; }
code { font-size: 0.95em; }
figure.vb-fig { margin: 0.8em 0; }
figure.vb-fig svg { max-width: 100%; height: auto; }
figure.vb-fig figcaption { font-size: 0.8em; color: #555; }
table.vb-outcomes td { font-weight: 600; }
"""


def _b64(values: Any) -> str:
    arr = np.ascontiguousarray(np.asarray(values, dtype="<f4").ravel())
    return base64.b64encode(arr.tobytes()).decode("ascii")


def _num(x: float) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def run_colour(scheme: str, k: int) -> str:
    return SCHEME_COLOURS.get(scheme, OTHER_COLOURS[k % len(OTHER_COLOURS)])


def _event(r: RunReplay) -> tuple[str, float | None]:
    """The moment a jump button goes to: the collision, the largest error, the closest approach."""
    if math.isfinite(r.collision_time):
        return "collision", r.collision_time
    if r.outcome == "lost_path" and r.pos_err.size:
        return "largest error", float(r.t[int(np.nanargmax(r.pos_err))])
    if math.isfinite(r.min_time):
        return "closest approach", r.min_time
    return "", None


def _ranges(replays: Sequence[RunReplay]) -> dict[str, list[float]]:
    """Common axis ranges of every view: all drawn points, obstacles with their d2 shells."""
    pts = [np.zeros((1, 3))]
    for r in replays:
        pts += [r.links.reshape(-1, 3), r.desired, r.ee, r.footprint.reshape(-1, 3)]
        if r.obstacles.size:
            reach = (r.obstacle_radii + r.d2)[None, :, None]
            extra = np.zeros_like(r.obstacles[0]) if r.obstacle_extra is None else r.obstacle_extra
            kinds = r.obstacle_kinds or ("point",) * r.obstacles.shape[1]
            is_box = np.array([k == "box" for k in kinds])[:, None]
            is_capsule = np.array([k == "capsule" for k in kinds])[:, None]
            grow, far = np.where(is_box, extra, 0.0), np.where(is_capsule, extra, 0.0)
            lo_o = np.minimum(r.obstacles, r.obstacles + far) - grow - reach
            hi_o = np.maximum(r.obstacles, r.obstacles + far) + grow + reach
            pts += [lo_o.reshape(-1, 3), hi_o.reshape(-1, 3)]
    allp = np.vstack(pts)
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    pad = 0.04 * float((hi - lo).max()) + 1e-3
    return {k: [float(lo[i] - pad), float(hi[i] + pad)] for i, k in enumerate("xyz")}


def error_range(replays: Sequence[RunReplay]) -> list[float] | None:
    """Log-axis range of the position-error plot: from the decade under the 1st percentile of
    the positive errors (the first ticks' near-zero errors would squash the curves) to the
    decade above the largest."""
    v = np.concatenate([r.pos_err for r in replays]) if replays else np.zeros(0)
    v = v[np.isfinite(v) & (v > 0)]
    if not v.size:
        return None
    lo = 10.0 ** np.floor(np.log10(np.percentile(v, 1)))
    hi = 10.0 ** np.ceil(np.log10(v.max()))
    return [float(lo), float(max(hi, 10 * lo))]


def replay_payload(replays: Sequence[RunReplay]) -> dict[str, Any]:
    """The JSON object ``replay.js`` reads."""
    runs = []
    n_obstacles = replays[0].obstacles.shape[1] if replays else 0
    for k, r in enumerate(replays):
        label, time = _event(r)
        moving = bool(np.ptp(r.obstacles, axis=0).max() > 0) if r.obstacles.size else False
        obstacles = r.obstacles if moving else r.obstacles[:1]
        arrays = {
            "t": r.t,
            "min_distance": r.min_distance,
            "pos_err": r.pos_err,
            "frame_t": r.frame_t,
            "frame_bin": r.frame_bin,
            "frame_err": r.pos_err[r.frame_rows],
            "links": r.links,
            "critical": r.critical,
            "pair_distance": r.pair_distance,
            "obstacles": obstacles,
            "footprint": r.footprint,
            "wheels": r.wheels,
            "ee_x": r.ee[:, 0],
            "ee_y": r.ee[:, 1],
            "ee_z": r.ee[:, 2],
            "desired_x": r.desired[:, 0],
            "desired_y": r.desired[:, 1],
            "desired_z": r.desired[:, 2],
            "pose_x": r.pose[:, 0],
            "pose_y": r.pose[:, 1],
            "link_radii": r.link_radii,
            "nearest": r.critical * 0 if r.nearest is None else r.nearest,
        }
        entry: dict[str, Any] = {key: _b64(arrays[key]) for key in ARRAYS}
        entry.update(
            id=r.run_id,
            title=r.title,
            scheme=r.scheme,
            solver=r.solver,
            outcome=r.outcome,
            colour=run_colour(r.scheme, k),
            d1=r.d1,
            d2=r.d2,
            n_points=int(r.links.shape[1]),
            pair_link=[p.link for p in r.pairs],
            pair_obstacle=[p.obstacle for p in r.pairs],
            obstacles_moving=moving,
            has_capsules=bool(np.any(r.link_radii > 0)),
            collision_time=_num(r.collision_time),
            event_time=_num(time) if time is not None else None,
            event_label=label,
        )
        runs.append(entry)
    first = replays[0] if replays else None
    radii = first.obstacle_radii if first else np.zeros(0)
    kinds = list(first.obstacle_kinds) if first and first.obstacle_kinds else []
    kinds = kinds or ["sphere" if r > 0 else "point" for r in radii]
    extra = first.obstacle_extra if first and first.obstacle_extra is not None else None
    extra = np.zeros((len(radii), 3)) if extra is None else extra
    cloud = first.cloud if first is not None and first.cloud is not None else np.zeros((0, 3))
    step = max(1, -(-len(cloud) // MAX_CLOUD_POINTS))
    return {
        "cloud": _b64(cloud[::step]),
        "cloud_radius": float(first.cloud_radius) if first is not None else 0.0,
        "obstacle_kinds": kinds,
        "obstacle_extra": [[float(v) for v in row] for row in extra],
        "arrays": list(ARRAYS),
        "runs": runs,
        "n_obstacles": int(n_obstacles),
        "obstacle_radii": [float(v) for v in radii],
        "ranges": _ranges(replays),
        "error_range": error_range(replays),
        "camera": CAMERA,
        "frame_interval": FRAME_INTERVAL,
    }


def json_script(element_id: str, payload: Any) -> str:
    """``payload`` as an inline JSON script element (``</`` escaped so it cannot end it)."""
    text = json.dumps(payload, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def controller_js() -> str:
    return (
        resources.files("voabench.reporting.html").joinpath("replay.js").read_text(encoding="utf-8")
    )


def plotly_js() -> str:
    """The plotly.js bundle that ships with the plotly package (no network, no CDN)."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def frame_rule_text() -> str:
    rate = round(1.0 / FRAME_INTERVAL)
    return (
        f"The 3-D views show one frame per {FRAME_INTERVAL * 1e3:g} ms of robot time (at most "
        f"{rate} per second: the first stored tick of each {FRAME_INTERVAL * 1e3:g} ms bin, the "
        "last bin showing the run's last tick); the 2-D plots use every stored tick. Links, "
        "platform and critical points are recomputed from the stored joint angles and pose "
        "with the robot model; nothing is simulated again. A link inside d2 of an obstacle is "
        "drawn thick, coloured by its distance d from red (d ≤ d1) to yellow (d = d2), with the "
        "segment from its critical point to the obstacle. Drag a view to turn all of them; "
        "click a 2-D plot to go to that time; the address #t=SECONDS opens at that time."
    )


def replay_section(replays: Sequence[RunReplay]) -> str:
    """The replay's HTML (container, data, controller); needs plotly.js on the page."""
    return (
        '<div id="voabench-replay"></div>\n'
        + json_script("voabench-replay-data", replay_payload(replays))
        + "\n<script>\n"
        + controller_js()
        + "\n</script>\n"
    )


def html_page(title: str, body: str, scripts: str = "", plotly: bool = True) -> str:
    """A complete page: ``body`` and ``scripts`` after the style and, for a page with a
    replay (``plotly``), the embedded plotly.js."""
    library = f"<script>{plotly_js()}</script>\n" if plotly else ""
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n"
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<style>{STYLE}</style>\n"
        f"{library}"
        "</head>\n<body>\n"
        f"{body}\n{scripts}\n</body>\n</html>\n"
    )


def replay_page(replays: Sequence[RunReplay], title: str, source: str) -> str:
    """The page ``voabench view`` writes."""
    head = (
        f"<h1>{html.escape(title)}</h1>\n"
        f'<p class="vb-note">{html.escape(source)} · '
        + ", ".join(f"<code>{html.escape(r.run_id)}</code>" for r in replays)
        + f'</p>\n<p class="vb-note">{html.escape(frame_rule_text())}</p>\n'
    )
    return html_page(title, head + replay_section(replays))

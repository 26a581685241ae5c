"""Search for a moving-obstacle scene on the paper's circle (configs/moving_obstacle.yaml).

A sphere moves at constant velocity across the circle's path. It is aimed at a point of a
vulnerable link (not the end effector) of the WOA run: at a moment ``t*`` the sphere's centre
is on the link, so without avoidance the link hits it. The velocity is horizontal and
perpendicular to the link's own horizontal motion at that moment, so the sphere crosses the
link's path rather than following it.

For each candidate (moment, link, direction) the script runs WOA, VOA with the obstacle's
velocity in its rows, and VOA with the paper's static rows, all with DAQP, and prints the
minimum distance and the largest tracking error of each; candidates where WOA collides and VOA
with velocity keeps d >= d1 come first, ranked by VOA's error.

    python scripts/calibrate_moving_obstacle.py [--speed 0.2] [--radius 0.04]
"""

from __future__ import annotations

import argparse
import copy

import numpy as np

from voabench.config.expand import expand
from voabench.harness.scene import build_scene
from voabench.sim import run_closed_loop
from voabench.solvers import make_adapter

BASE = {
    "name": "moving_obstacle",
    "robot": {"preset": "jaco2_wheelchair", "mount": [0.15, 0.0, "auto"]},
    "initial": {"theta_pi": [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77], "heading": 5.4},
    "task": {"path": "circle", "center": [0, 0, 0.7], "radius": 0.5, "start_angle": 5.6},
    "obstacles": [[9.0, 9.0, 9.0]],
    "solvers": ["daqp"],
}


def run(raw: dict, scheme: str):  # noqa: ANN201
    (s,) = expand(raw, "moving_obstacle").scenarios
    scene = build_scene(s, scheme, 0)
    res = run_closed_loop(
        scene.builder, scene.path, make_adapter("daqp"), scene.initial, scene.control
    )
    return res, scene


def with_obstacle(start: np.ndarray, velocity: np.ndarray, radius: float, use_vel: bool) -> dict:
    raw = copy.deepcopy(BASE)
    raw["obstacles"] = [
        {"position": start.round(4).tolist(), "radius": radius, "velocity": velocity.tolist()}
    ]
    raw["avoidance"] = {"obstacle_velocity": use_vel}
    return raw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--speed", type=float, default=0.2, help="obstacle speed [m/s]")
    ap.add_argument("--radius", type=float, default=0.04, help="sphere radius [m]")
    ap.add_argument("--moments", type=float, nargs="+", default=[2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    ap.add_argument("--links", type=int, nargs="+", default=[2, 3, 4])
    args = ap.parse_args()
    woa, scene = run(BASE, "woa")
    robot = scene.robot
    ticks = woa.ticks
    dt = scene.control.dt
    rows = []
    for t_star in args.moments:
        k = int(round(t_star / dt))
        for link in args.links:

            def link_point(kk: int, link: int = link) -> np.ndarray:
                r = ticks.iloc[kk]
                th = r[[f"theta_{i}" for i in range(1, robot.n_arm + 1)]].to_numpy(float)
                p = robot.link_points(th, r[["x_o", "y_o", "heading"]].to_numpy(float))
                return 0.5 * (p[link - 1] + p[link])

            p_star = link_point(k)
            v_link = (link_point(k + 10) - link_point(k - 10)) / (20 * dt)
            horiz = np.array([-v_link[1], v_link[0], 0.0])
            if np.linalg.norm(horiz) < 1e-6:
                horiz = np.array([1.0, 0.0, 0.0])
            horiz /= np.linalg.norm(horiz)
            for sign in (1.0, -1.0):
                v_o = sign * args.speed * horiz
                start = p_star - t_star * v_o
                out = {"t_star": t_star, "link": link, "sign": sign, "start": start, "v": v_o}
                for label, scheme, use in (
                    ("woa", "woa", True),
                    ("voa", "voa", True),
                    ("static", "voa", False),
                ):
                    res, _ = run(with_obstacle(start, v_o, args.radius, use), scheme)
                    t = res.ticks
                    out[label] = (float(t.min_distance_m.min()), float(t.pos_err_m.max()))
                rows.append(out)
                print(
                    f"t*={t_star:.1f} link {link} {sign:+.0f}: woa d={out['woa'][0]:.4f}  "
                    f"voa d={out['voa'][0]:.4f} err={out['voa'][1]:.2e}  "
                    f"static d={out['static'][0]:.4f} err={out['static'][1]:.2e}",
                    flush=True,
                )
    good = [r for r in rows if r["woa"][0] < 0.05 and r["voa"][0] >= 0.05]
    good.sort(key=lambda r: r["voa"][1])
    print("\ncandidates (WOA collides, VOA with velocity keeps d >= d1), best first:")
    for r in good:
        print(
            f"  t*={r['t_star']} link {r['link']}: position {r['start'].round(4).tolist()}, "
            f"velocity {r['v'].round(4).tolist()}; voa {r['voa']}, static {r['static']}"
        )


if __name__ == "__main__":
    main()

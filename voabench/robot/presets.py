"""Robot presets: data, not code. Every unsourced value carries a one-line reason."""

from __future__ import annotations

from typing import Any

import numpy as np

from voabench.robot.dh import DHTable
from voabench.robot.model import WMRRM

# Kinova JACO2 6-DOF, non-spherical 60-degree wrist (j2n6s300), classic D-H, lengths in metres.
# Source: Kinova's published D-H table (also used by their ROS driver's arm kinematics).
JACO2_D1, JACO2_D2, JACO2_D3 = 0.2755, 0.4100, 0.2073
JACO2_D4, JACO2_D5, JACO2_D6 = 0.0741, 0.0741, 0.1600
JACO2_E2 = 0.0098
_AA = np.pi / 6.0
_SA, _S2A = np.sin(_AA), np.sin(2.0 * _AA)
JACO2_DH = DHTable(
    a=np.array([0.0, JACO2_D2, 0.0, 0.0, 0.0, 0.0]),
    alpha=np.array([np.pi / 2, np.pi, np.pi / 2, 2 * _AA, 2 * _AA, np.pi]),
    d=np.array(
        [
            JACO2_D1,
            0.0,
            -JACO2_E2,
            -(JACO2_D3 + _SA / _S2A * JACO2_D4),
            -(_SA / _S2A * JACO2_D4 + _SA / _S2A * JACO2_D5),
            -(_SA / _S2A * JACO2_D5 + JACO2_D6),
        ]
    ),
    # Kinova's conversion from the arm's physical joint angles: theta_DH = sign * q + offset.
    offset=np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, -np.pi, np.pi / 2]),
    sign=np.array([-1.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
)

# The paper's initial arm configuration (D-H variables), in units of pi.
PAPER_THETA0_PI = (-1.46, 1.44, 0.48, 1.27, 0.58, 0.77)
PAPER_THETA0 = np.pi * np.array(PAPER_THETA0_PI)

# The paper gives no platform geometry or limits; these defaults are ours:
JACO2_WHEELCHAIR_DEFAULTS: dict[str, Any] = {
    # typical powered-wheelchair drive wheel (about 8 in diameter)
    "wheel_radius": 0.10,
    # half of a 0.5 m track, the usual width between a wheelchair's drive wheels
    "half_track": 0.25,
    # arm on the side rail 0.15 m ahead of the axle; height puts the end effector at z = 0.7 m at
    # the paper's theta(0) (0.7 - 0.27840), the plane of both of the paper's paths
    "mount": (0.15, 0.0, 0.7 - 0.27840),
    # end effector at the last D-H frame origin (no gripper offset: the paper tracks that point)
    "tool": (0.0, 0.0, 0.0),
    # 1 rad/s is under the JACO2's rated joint speed (about 0.84-0.88 rad/s is the firmware cap;
    # 1 rad/s leaves the paths reachable); wheels 5 rad/s = 0.5 m/s, a slow indoor wheelchair
    "rate_limits": (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 5.0, 5.0),
    # no angle limits: the paper gives none and its theta(0) lies beyond +-pi in D-H variables
    "angle_lower": None,
    "angle_upper": None,
}


def jaco2_wheelchair(**overrides: Any) -> WMRRM:
    """The paper's robot: a differential-drive wheelchair carrying a Kinova JACO2 (j2n6).

    Any of :data:`JACO2_WHEELCHAIR_DEFAULTS` and ``dh`` may be overridden.
    """
    params: dict[str, Any] = {
        "dh": JACO2_DH,
        "name": "jaco2_wheelchair",
        **JACO2_WHEELCHAIR_DEFAULTS,
    }
    unknown = set(overrides) - set(params)
    if unknown:
        raise ValueError(f"jaco2_wheelchair: unknown parameter(s) {sorted(unknown)}")
    params.update(overrides)
    return WMRRM(**params)


PRESETS = {"jaco2_wheelchair": jaco2_wheelchair}

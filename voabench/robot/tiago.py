"""PAL Robotics' TIAGo (no hand) from the ``example-robot-data`` package's URDF.

A differential-drive base (wheels at +-0.2022 m, radius 0.0985 m) carrying a 7-DoF arm on a
torso lift. ``theta`` is the arm's seven URDF joint values in ``arm_1_joint..arm_7_joint``
order; the torso lift is held at a configured value; the end effector is the origin of
``arm_tool_link``; the platform frame is ``base_footprint`` (the axle midpoint on the floor).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from voabench.robot.model import WMRRM
from voabench.robot.urdf import UrdfRobot, example_robot_data_file, load_urdf_robot

TIAGO_URDF = "tiago_description/robots/tiago_no_hand.urdf"
TIAGO_ARM_JOINTS = tuple(f"arm_{i}_joint" for i in range(1, 8))
TIAGO_TIP = "arm_tool_link"
TIAGO_BASE = "base_footprint"
TIAGO_WHEELS = ("wheel_left_joint", "wheel_right_joint")
TIAGO_TORSO = "torso_lift_joint"

# Values the URDF does not fix; every other parameter (mount, wheel radius and track, joint
# and rate limits) is read from the URDF unless overridden.
TIAGO_DEFAULTS: dict[str, Any] = {
    # the middle of the lift's 0..0.35 m stroke: the arm reaches from the floor to a table top
    "torso_lift": 0.175,
    # end effector at the origin of arm_tool_link
    "tool": (0.0, 0.0, 0.0),
}
_OVERRIDABLE = (
    "wheel_radius",
    "half_track",
    "mount",
    "tool",
    "rate_limits",
    "angle_lower",
    "angle_upper",
    "collision_radii",
)


@lru_cache(maxsize=16)
def tiago_description(torso_lift: float) -> UrdfRobot:
    """The URDF's arm and base with the torso lift at ``torso_lift`` [m] (cached)."""
    return load_urdf_robot(
        example_robot_data_file(TIAGO_URDF),
        TIAGO_ARM_JOINTS,
        TIAGO_TIP,
        TIAGO_BASE,
        fixed={TIAGO_TORSO: torso_lift},
        wheels=TIAGO_WHEELS,
    )


def tiago(**overrides: Any) -> WMRRM:
    """TIAGo on its differential-drive base; ``torso_lift`` and any URDF value may be overridden.

    Needs the ``robots`` extra (pinocchio and example-robot-data).
    """
    unknown = set(overrides) - set(_OVERRIDABLE) - set(TIAGO_DEFAULTS)
    if unknown:
        raise ValueError(f"tiago: unknown parameter(s) {sorted(unknown)}")
    torso = overrides.pop("torso_lift", TIAGO_DEFAULTS["torso_lift"])
    if isinstance(torso, bool) or not isinstance(torso, int | float) or not np.isfinite(torso):
        raise ValueError(f"torso_lift: must be a number [m], got {torso!r}")
    try:
        desc = tiago_description(float(torso))
    except ValueError as err:
        if TIAGO_TORSO in str(err):
            raise ValueError(f"torso_lift: {err}") from None
        raise
    params: dict[str, Any] = {
        "chain": desc.chain,
        "wheel_radius": desc.wheel_radius,
        "half_track": desc.half_track,
        "mount": desc.mount,
        "tool": TIAGO_DEFAULTS["tool"],
        "rate_limits": desc.rate_limits,
        "angle_lower": desc.angle_lower,
        "angle_upper": desc.angle_upper,
        "collision_radii": desc.collision_radii,
        "name": "tiago",
    }
    params.update(overrides)
    return WMRRM(**params)

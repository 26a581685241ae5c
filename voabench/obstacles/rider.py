"""Preset body sets attached to the platform: the wheelchair's seat and its seated rider.

Every body is given in the platform frame O (origin the axle midpoint P_o on the floor, x
forward, y to the rider's left, z up) and moves with the base (``frame: platform``). The
rider's sizes are the 50th-percentile British man of Pheasant and Haslegrave, *Bodyspace*
(3rd ed., CRC Press, 2006), table of British adults aged 19-65 (the table most ergonomics
texts reprint; also at City University of Hong Kong's *Online Anthropometry*, chapter 2):
stature 1740 mm, sitting height 910, sitting shoulder height 595, sitting elbow height 245,
thigh thickness 160, buttock-knee length 595, popliteal height 440, shoulder breadth
(bideltoid) 465, hip breadth 360, chest depth 250, shoulder-elbow length 365, elbow-fingertip
length 475, head length 195. The wheelchair's sizes are those of a typical powered chair for
that rider (ISO 7176-5 measures them; the values are stated below, each with its reason).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from voabench.obstacles.shapes import Shape

# -- the wheelchair (platform frame, metres) -------------------------------------------------
#: seat top above the floor: popliteal height 440 mm plus 60 mm of footrest clearance
SEAT_HEIGHT = 0.50
#: seat front edge ahead of the axle: a mid-wheel-drive chair's seat is centred near the axle
SEAT_FRONT = 0.25
#: seat depth: buttock-popliteal length (495 mm) less 45 mm so the seat edge clears the knee
SEAT_DEPTH = 0.45
#: seat width: hip breadth 360 mm plus 100 mm of clothing and side clearance (an 18-inch seat)
SEAT_WIDTH = 0.46
#: seat cushion and pan thickness
SEAT_THICKNESS = 0.10
#: backrest thickness (a padded back over its frame)
BACK_THICKNESS = 0.05
#: backrest top above the seat: sitting shoulder height 595 mm, so it ends below the shoulders
BACK_HEIGHT = 0.60
#: armrest width (a padded pad)
ARMREST_WIDTH = 0.08
#: armrest top above the seat: sitting elbow height 245 mm, where the elbow rests
ARMREST_HEIGHT = 0.245
#: armrest pad thickness
ARMREST_THICKNESS = 0.06
#: armrest length: from the backrest to 50 mm short of the seat front (desk-length arms)
ARMREST_LENGTH = 0.40

# -- the rider (50th-percentile man of Bodyspace, above) -------------------------------------
#: torso depth: chest depth 250 mm
TORSO_DEPTH = 0.25
#: torso width: hip breadth 360 mm (the chest is about as wide as the hips)
TORSO_WIDTH = 0.36
#: torso top above the seat: sitting shoulder height 595 mm
TORSO_HEIGHT = 0.595
#: head radius: half the head length 195 mm, rounded up (the head as a sphere)
HEAD_RADIUS = 0.10
#: head top above the seat: sitting height 910 mm
SITTING_HEIGHT = 0.91
#: upper-arm radius: a 300 mm arm girth
UPPER_ARM_RADIUS = 0.048
#: shoulder joints' half spacing: half the bideltoid breadth 465 mm less the arm's radius
SHOULDER_HALF_SPAN = 0.465 / 2 - 0.048
#: forearm radius: a 250 mm forearm girth
FOREARM_RADIUS = 0.04
#: forearm length to the wrist: elbow-fingertip length 475 mm less a 190 mm hand
FOREARM_LENGTH = 0.285
#: thigh radius: half the thigh thickness 160 mm
THIGH_RADIUS = 0.08
#: thigh length: buttock-knee length 595 mm, from the backrest, less the thigh's radius
THIGH_LENGTH = 0.595 - 0.08
#: thighs' half spacing: a quarter of the hip breadth 360 mm
THIGH_HALF_SPAN = 0.09


def _box(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Shape:
    lo_a, hi_a = np.array(lo), np.array(hi)
    return Shape(
        "box", (lo_a + hi_a) / 2, half_extents=(hi_a - lo_a) / 2, frame="platform", name=name
    )


def _capsule(name: str, a: tuple[float, ...], b: tuple[float, ...], radius: float) -> Shape:
    return Shape("capsule", np.array(a), radius, end=np.array(b), frame="platform", name=name)


def seated_adult() -> tuple[Shape, ...]:
    """The wheelchair (seat, backrest, armrests) and a seated 50th-percentile man (torso, head,
    upper arms, forearms, thighs): twelve bodies in the platform frame."""
    zs = SEAT_HEIGHT
    back = SEAT_FRONT - SEAT_DEPTH  # the backrest's front face
    half_w = SEAT_WIDTH / 2
    bodies = [
        _box("seat", (back, -half_w, zs - SEAT_THICKNESS), (SEAT_FRONT, half_w, zs)),
        _box(
            "backrest",
            (back - BACK_THICKNESS, -half_w, zs),
            (back, half_w, zs + BACK_HEIGHT),
        ),
    ]
    arm_top = zs + ARMREST_HEIGHT
    for side, sign in (("right", -1.0), ("left", 1.0)):
        inner, outer = sign * half_w, sign * (half_w + ARMREST_WIDTH)
        bodies.append(
            _box(
                f"armrest_{side}",
                (back, min(inner, outer), arm_top - ARMREST_THICKNESS),
                (back + ARMREST_LENGTH, max(inner, outer), arm_top),
            )
        )
    torso_front = back + TORSO_DEPTH
    bodies.append(
        _box(
            "torso",
            (back, -TORSO_WIDTH / 2, zs),
            (torso_front, TORSO_WIDTH / 2, zs + TORSO_HEIGHT),
        )
    )
    head_x = back + TORSO_DEPTH / 2
    bodies.append(
        Shape(
            "sphere",
            np.array([head_x, 0.0, zs + SITTING_HEIGHT - HEAD_RADIUS]),
            HEAD_RADIUS,
            frame="platform",
            name="head",
        )
    )
    shoulder_z = zs + TORSO_HEIGHT - UPPER_ARM_RADIUS
    # the upper arm hangs from the shoulder to the elbow resting on the armrest pad (sitting
    # shoulder height less sitting elbow height, 350 mm, is the shoulder-elbow length 365 mm
    # less the elbow's flesh), and the forearm lies along the pad
    elbow_z = arm_top + FOREARM_RADIUS
    elbow_y = half_w + ARMREST_WIDTH / 2
    elbow_x = head_x
    for side, sign in (("right", -1.0), ("left", 1.0)):
        shoulder = (head_x, sign * SHOULDER_HALF_SPAN, shoulder_z)
        elbow = (elbow_x, sign * elbow_y, elbow_z)
        wrist = (elbow_x + FOREARM_LENGTH, sign * elbow_y, elbow_z)
        bodies.append(_capsule(f"upper_arm_{side}", shoulder, elbow, UPPER_ARM_RADIUS))
        bodies.append(_capsule(f"forearm_{side}", elbow, wrist, FOREARM_RADIUS))
    hip_z = zs + THIGH_RADIUS
    for side, sign in (("right", -1.0), ("left", 1.0)):
        hip = (back + THIGH_RADIUS, sign * THIGH_HALF_SPAN, hip_z)
        knee = (back + THIGH_RADIUS + THIGH_LENGTH, sign * THIGH_HALF_SPAN, hip_z)
        bodies.append(_capsule(f"thigh_{side}", hip, knee, THIGH_RADIUS))
    return tuple(bodies)


#: preset body sets by name (the config's ``rider:``)
RIDERS: dict[str, Callable[[], tuple[Shape, ...]]] = {"seated_adult": seated_adult}

#: the robot presets a rider set fits (its seat is placed for that wheelchair's platform)
RIDER_PLATFORMS = ("jaco2_wheelchair",)

"""The ``avoidance``, ``limits`` and ``control`` sections: thresholds, gains and the loop."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, SerializerFunctionWrapHandler, model_serializer, model_validator

from voabench._support.checks import ordered_thresholds
from voabench._support.constants import RELAX_WEIGHT, ControlLoop
from voabench.config.errors import KeyedError
from voabench.config.schema._types import NonNegative, Positive, Section


class AvoidanceSection(Section):
    """Thresholds and options of the obstacle-avoidance rows (docs/design.md, section 5)."""

    d1: NonNegative = Field(0.05, description="inner safety threshold [m] (paper)")
    d2: Positive = Field(
        0.10, description="outer threshold: a pair has rows only while d < d2 [m] (paper)"
    )
    nu_mode: Literal["previous", "latched"] = Field(
        "previous",
        description=(
            "theta_dot in nu: the previous tick's solution (reproduces "
            "the paper, docs/design.md) or the rate latched on entering d2"
        ),
    )
    extended_line: bool = Field(
        False,
        description=(
            "critical point on the link's extended line (the "
            "paper allows it; the segment is the link)"
        ),
    )
    damper_gain: NonNegative = Field(
        1.0, description="xi of the velocity damper [m/s] (the gain Robotics Toolbox's NEO uses)"
    )
    obstacle_velocity: bool = Field(
        True,
        description=(
            "rows of a moving obstacle use the critical point's velocity relative to it "
            "(false: the paper's static rows at its current place)"
        ),
    )
    max_pairs_per_link: Annotated[int, Field(ge=1)] = Field(
        8,
        description=(
            "rows kept per link: its k nearest pairs within d2 (8: a few tangent planes per "
            "link; one cloud surface gives many nearly parallel ones)"
        ),
    )
    link_radius: NonNegative | list[NonNegative] | Literal["robot"] = Field(
        0.0,
        description=(
            "capsule radius of each vulnerable link [m], one number or one per link; robot: "
            "the robot's collision radii (0: bare segments, the paper's links)"
        ),
    )

    @model_validator(mode="after")
    def _ordered(self) -> AvoidanceSection:
        try:
            ordered_thresholds(self.d1, self.d2)
        except ValueError as exc:
            raise KeyedError(str(exc)) from None
        return self


class SelfCollisionSection(Section):
    """Link-link pairs of the arm (docs/design.md, section 5.1): the same d1/d2 rule and rows."""

    pairs: Literal["auto"] | list[Annotated[list[int], Field(min_length=2, max_length=2)]] = Field(
        "auto",
        description=(
            "auto: every two arm links that are not adjacent and are joined by more than d2 "
            "of chain (closer ones are always within d2, as good as adjacent); or a list of "
            "[i, j], 1-based arm links, not adjacent"
        ),
    )
    margin: NonNegative = Field(
        0.0,
        description=(
            "extra radius of every link in its link-link pairs [m], on top of its capsule "
            "radius (0: the links as the obstacle pairs see them)"
        ),
    )


class LimitsSection(Section):
    """Physical-limit parameters (paper eq. 11)."""

    p: Positive = Field(
        2.0,
        description=(
            "gain turning angle limits into rate bounds (paper: "
            "'positive'; 2 stops 1 rad/s within 0.5 rad)"
        ),
    )


class ControlSection(Section):
    """The control loop (docs/design.md, section 4)."""

    dt: Positive = Field(
        0.001, description="control period [s] (1 ms keeps the paper's figures smooth)"
    )
    feedback_gain: NonNegative = Field(
        5.0,
        description=("k_p [1/s] (not in the paper; its tiny errors need some position feedback)"),
    )
    relax_weight: Positive = Field(
        RELAX_WEIGHT,
        description=(
            "task penalty of the relax policy (the task residual outweighs ½|x|² by four "
            "orders; larger weights make the relaxed QP ill-conditioned)"
        ),
    )
    duration: Positive | None = Field(
        None, description="run length [s]; overrides task.duration when given"
    )
    loop: ControlLoop = Field(
        "auto",
        description=(
            "auto: the whole closed loop as one compiled function where the run allows it "
            "(a built-in scheme with daqp or the discrete lvi_pdnn; same trajectory and "
            "record as the Python loop, faster), else the Python loop; python: always the "
            "Python loop; compiled: the compiled loop, a failed run saying why where it "
            "cannot run"
        ),
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # both loops give the same runs: the default loop is left out of the resolved config,
        # so config hashes and run fingerprints stay those of configs from before the key
        out = handler(self)
        if out.get("loop") == "auto":
            del out["loop"]
        return out

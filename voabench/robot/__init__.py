"""Kinematics of the wheeled mobile redundant robot manipulator."""

from voabench.robot.chain import Chain
from voabench.robot.dh import DHTable
from voabench.robot.model import WMRRM
from voabench.robot.presets import JACO2_DH, PAPER_THETA0, PRESETS, jaco2_wheelchair

__all__ = ["Chain", "DHTable", "WMRRM", "JACO2_DH", "PAPER_THETA0", "PRESETS", "jaco2_wheelchair"]

import numpy as np
import pytest

from voabench.robot import jaco2_wheelchair


@pytest.fixture
def robot():
    return jaco2_wheelchair(wheel_radius=0.10, half_track=0.25, mount=(0.15, 0.0, 0.42))


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)

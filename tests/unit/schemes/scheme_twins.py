"""Python twins of the compiled schemes (:class:`~voabench.schemes.plugin.PairScheme`), and the
shipped example plugins loaded as a user's module would be."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

import numpy as np
from repo_paths import REPO_ROOT

import voabench.schemes.plugin as plugin
from voabench.schemes.plugin import Pair, PairScheme

EXAMPLES = REPO_ROOT / "examples" / "plugins"


def load_example(name: str) -> ModuleType:
    """Import ``examples/plugins/<name>.py`` (it registers its scheme on import)."""
    try:
        import voabench.plugins  # noqa: F401
    except ImportError:  # before the plugin API module exists: its PairScheme is this one
        sys.modules["voabench.plugins"] = plugin
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sign_rows(pair: Pair) -> tuple[np.ndarray, np.ndarray]:
    """``-sgn(C - O) ⋄ J_c`` and its rows applied to ``-v_o``."""
    sg = np.sign(pair.u)
    return -sg[:, None] * pair.jacobian, sg * pair.obstacle_velocity


class TOA1Twin(PairScheme):
    """TOA-I: -sgn(C - O) ⋄ (J_c theta_dot - v_o) <= 0."""

    name = "toa1_twin"
    rows_per_pair = 3

    def rows(self, pair: Pair) -> tuple[np.ndarray, np.ndarray]:
        G, moving = sign_rows(pair)
        return G, -moving


class TOATwin(PairScheme):
    """TOA-II: the TOA-I rows <= S(d) max(their rate at theta_dot_prev, 0)."""

    name = "toa_twin"
    rows_per_pair = 3

    def rows(self, pair: Pair) -> tuple[np.ndarray, np.ndarray]:
        G, moving = sign_rows(pair)
        rate = G @ pair.rates_prev + moving
        return G, pair.smooth * np.maximum(rate, 0.0) - moving


class DamperTwin(PairScheme):
    """Velocity damper: -u^T (J_c theta_dot - v_o) <= xi (d - d1)/(d2 - d1)."""

    name = "damper_twin"
    rows_per_pair = 1
    #: xi [m/s], avoidance.damper_gain's default
    params = {"xi": 1.0}

    def rows(self, pair: Pair) -> tuple[np.ndarray, np.ndarray]:
        g = -(pair.u @ pair.jacobian)
        moving = float(pair.u @ pair.obstacle_velocity)
        xi = pair.params["xi"]
        return g[None, :], np.array([xi * (pair.d - pair.d1) / (pair.d2 - pair.d1) - moving])


#: each twin's compiled scheme
TWINS: dict[str, type[PairScheme]] = {
    "toa1": TOA1Twin,
    "toa": TOATwin,
    "damper": DamperTwin,
}

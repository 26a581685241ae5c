"""Conformance checks of a Python scheme, for a plugin author's own tests: :func:`check_scheme`.

    from voabench.testing import check_scheme
    from my_plugin import CBF

    def test_cbf():
        check_scheme(CBF, params={"gamma": 2.0})

Each check raises :class:`SchemeConformanceError` with one line saying what is wrong. The
package runs the same checks on a Python twin of each of its compiled schemes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from voabench.errors import ConformanceError
from voabench.obstacles.shapes import ObstacleSet
from voabench.robot.presets import jaco2_wheelchair
from voabench.schemes.base import AvoidanceSettings
from voabench.schemes.plugin import (
    Pair,
    PairScheme,
    SchemeDefinitionError,
    SchemeRowsError,
    check_rows,
    check_scheme_class,
    probe_pairs,
    scheme_params,
)

#: the paper's initial joint angles [rad] (theta(0) of the circle experiment)
_THETA0 = np.pi * np.array([-1.46, 1.44, 0.48, 1.27, 0.58, 0.77])
_POSE0 = np.array([0.3, -0.2, 5.4])


#: the error of every conformance check (also ``voabench.testing.ConformanceError``)
SchemeConformanceError = ConformanceError


def _fail(cls: type, text: str) -> None:
    raise SchemeConformanceError(f"scheme {getattr(cls, 'name', cls)!r}: {text}")


def _rows(scheme: PairScheme, pair: Pair, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        return check_rows(scheme, pair, scheme.rows(pair), n)
    except SchemeRowsError as exc:
        raise SchemeConformanceError(str(exc)) from None


def _frozen(pair: Pair) -> Pair:
    """``pair`` with read-only copies of its arrays, as the builder hands them out."""
    fields = {}
    for key, value in pair._asdict().items():
        if isinstance(value, np.ndarray):
            value = value.copy()
            value.flags.writeable = False
        fields[key] = value
    return Pair(**fields)


def _scene_builder(cls: type[PairScheme], params: Mapping[str, Any]) -> Any:
    """A builder of the JACO2 wheelchair with obstacles near some links and far from others."""
    from voabench.schemes.builder import ProblemBuilder

    robot = jaco2_wheelchair()
    pts = robot.link_points(_THETA0, _POSE0)
    av = AvoidanceSettings()
    points = []
    for k, offset in ((3, 0.7), (5, 0.3), (2, 4.0)):  # within d1..d2 of links 3, 5; far off
        mid = 0.5 * (pts[k - 1] + pts[k])
        axis = pts[k] - pts[k - 1]
        normal = np.cross(axis, [0.0, 0.0, 1.0])
        normal /= np.linalg.norm(normal)
        d = av.d1 + offset * (av.d2 - av.d1) if offset < 1 else offset * av.d2
        points.append(mid + d * normal)
    return ProblemBuilder(robot, cls, ObstacleSet.from_points(points), scheme_params=params)


def check_scheme(
    cls: type[PairScheme],
    params: Mapping[str, Any] | None = None,
    n: int = 8,
    check_params: bool = True,
) -> None:
    """Check a :class:`~voabench.schemes.plugin.PairScheme` subclass; raise
    :class:`SchemeConformanceError` (an ``AssertionError``) on the first problem.

    - the class: name, ``rows_per_pair``, ``params``, ``rows`` (as ``register_scheme`` does);
    - the parameters: ``params`` (default: the defaults) are accepted and reach ``pair.params``;
    - the rows of made-up pairs (inside ``d1``, in the blend, near ``d2``; static and moving
      obstacles) with ``n`` decision variables: shapes ``(rows_per_pair, n)`` and
      ``(rows_per_pair,)``, finite, the same on a second call, and the pair left unchanged;
    - with ``check_params``, each numeric parameter changes some row when it is changed (a
      scheme that reads its defaults rather than ``pair.params`` ignores the config);
    - in a real builder (the JACO2 wheelchair, obstacles near two links and one far off): rows
      come only for the pairs within ``d2``, ``rows_per_pair`` each, finite, and the same
      when the tick is built again.
    """
    try:
        check_scheme_class(cls)
        merged = scheme_params(cls, params)
    except SchemeDefinitionError as exc:
        raise SchemeConformanceError(str(exc)) from None
    scheme = cls(params)
    if dict(scheme.params) != merged:
        _fail(cls, f"its params are {dict(scheme.params)!r}, expected {merged!r}")
    pairs = [_frozen(p) for p in probe_pairs(n, scheme.params)]
    base = []
    for pair in pairs:
        if dict(pair.params) != merged:
            _fail(cls, "pair.params are not its parameters")
        before = {k: v.copy() for k, v in pair._asdict().items() if isinstance(v, np.ndarray)}
        G, h = _rows(scheme, pair, n)
        G2, h2 = _rows(scheme, pair, n)
        if not (np.array_equal(G, G2) and np.array_equal(h, h2)):
            _fail(cls, "rows differ between two calls on the same pair (not deterministic)")
        for k, v in before.items():
            if not np.array_equal(v, getattr(pair, k)):
                _fail(cls, f"rows changed pair.{k}")
        base.append((G, h))
    if check_params:
        for key, default in merged.items():
            if isinstance(default, bool) or not isinstance(default, int | float):
                continue
            other = dict(merged)
            other[key] = default * 2.0 + 1.0 if isinstance(default, float) else default * 2 + 1
            changed = cls(other)
            moved = False
            for pair, (G, h) in zip(pairs, base, strict=True):
                G2, h2 = _rows(changed, pair._replace(params=changed.params), n)
                moved = moved or not (np.array_equal(G, G2) and np.array_equal(h, h2))
            if not moved:
                _fail(
                    cls,
                    f"parameter {key!r} changes no row of the probe pairs (read it from "
                    "pair.params; or pass check_params=False if that is intended)",
                )
    _check_in_builder(cls, merged)


def _check_in_builder(cls: type[PairScheme], params: Mapping[str, Any]) -> None:
    """Rows in a real tick: only active pairs, ``rows_per_pair`` each, finite, repeatable."""
    builder = _scene_builder(cls, params)
    seen: list[Pair] = []
    scheme = builder.python_scheme
    rows = scheme.rows

    def spy(pair: Pair) -> Any:
        seen.append(pair)
        return rows(pair)

    scheme.rows = spy  # type: ignore[method-assign]
    r_d = builder.robot.link_points(_THETA0, _POSE0)[-1]
    try:
        n_rows = builder.build(_THETA0, _POSE0, r_d, np.zeros(3), np.full(builder.n, 0.1))
    except SchemeRowsError as exc:
        raise SchemeConformanceError(str(exc)) from None
    info = builder.pairs()
    within = info.distance[: builder.n_listed] < builder.avoidance.d2
    if not (within.any() and not within.all()):
        _fail(cls, "the check's scene has no pair within d2 or none beyond it")
    if len(seen) != int(within.sum()):
        _fail(cls, f"rows were asked for {len(seen)} pairs, not the {int(within.sum())} within d2")
    if any(not p.d < p.d2 for p in seen):
        _fail(cls, "rows were asked for a pair beyond d2")
    if n_rows != len(seen) * cls.rows_per_pair:
        _fail(cls, f"the tick has {n_rows} rows, expected {len(seen) * cls.rows_per_pair}")
    G = builder.G_full[:n_rows].copy()
    h = builder.h_full[:n_rows].copy()
    if not (np.isfinite(G).all() and np.isfinite(h).all()):
        _fail(cls, "the tick's rows are not finite")
    builder.build(_THETA0, _POSE0, r_d, np.zeros(3), np.full(builder.n, 0.1))
    if not (
        np.array_equal(G, builder.G_full[:n_rows]) and np.array_equal(h, builder.h_full[:n_rows])
    ):
        _fail(cls, "the same tick built twice gives other rows (not deterministic)")


__all__ = ["SchemeConformanceError", "check_scheme"]

"""Avoidance schemes written in Python: :class:`PairScheme`, the :class:`Pair` it receives and
:func:`register_scheme`.

A Python scheme says, as a compiled one does, how one active (obstacle, link) pair becomes
inequality rows ``G theta_dot <= h``; everything else of the tick is the compiled builder's.
The tick runs the compiled pair stage (:mod:`voabench.schemes.record`): the same pairs reach a
Python scheme as reach a compiled one (the ``d2`` rule, the per-link cap, moving obstacles with
their velocities, the point cloud), with the same critical points and Jacobians; then
:meth:`PairScheme.rows` is called once per kept pair, in the order the compiled rows have.

    class CBF(PairScheme):
        \"\"\"Control barrier function: -u^T (J_c theta_dot - v_o) <= gamma (d - d1).\"\"\"

        name = "cbf"
        rows_per_pair = 1
        params = {"gamma": 5.0}

        def rows(self, pair):
            g = -pair.u @ pair.jacobian
            h = pair.params["gamma"] * (pair.d - pair.d1) - pair.u @ pair.obstacle_velocity
            return g[None, :], np.array([h])

    register_scheme(CBF)

A registered scheme is known by name everywhere a built-in one is (configs, ``voabench
validate``, the tables); its parameters are given in a config as a solver's options are:
``schemes: [voa, {cbf: {gamma: 2.0}}]``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from voabench.errors import ConfigError, VoabenchError
from voabench.schemes import record, registry
from voabench.schemes.base import Scheme

#: what a scheme name may look like: it is a column value, part of run ids and file names
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")


class SchemeDefinitionError(ConfigError):
    """A Python scheme that cannot be used: a bad class, a name taken, bad parameters, or rows
    of the wrong shape on a probe pair (exit 2, before any tick)."""


class SchemeRowsError(VoabenchError, ValueError):
    """A Python scheme's ``rows`` returned something unusable during a run (the run fails)."""


class Pair(NamedTuple):
    """One active (obstacle, link) pair of a tick, as a :class:`PairScheme` receives it.

    Arrays are the scheme's own copies (changing them changes nothing else). Units: metres,
    seconds, radians.
    """

    #: surface distance between the link's capsule and the obstacle (``d < d2``)
    d: float
    #: inner threshold ``d1`` (``avoidance.d1``)
    d1: float
    #: outer threshold ``d2`` (``avoidance.d2``)
    d2: float
    #: the smoothing factor ``S(d)`` of paper eq. 8 (1 beyond d2, 0 inside d1)
    smooth: float
    #: unit vector from the obstacle to the critical point, ``(C - O)/|C - O|`` (3,)
    u: NDArray[np.float64]
    #: the critical point C on the link (3,)
    point: NDArray[np.float64]
    #: the obstacle's point nearest to C, O (3,)
    obstacle_point: NDArray[np.float64]
    #: J_c, the whole-body Jacobian of C held fixed on the link, (3, n)
    jacobian: NDArray[np.float64]
    #: the previous tick's theta_dot (zero at the first tick), (n,)
    rates_prev: NDArray[np.float64]
    #: the obstacle's velocity (3,): zero for a static obstacle, a cloud point, or with
    #: ``avoidance.obstacle_velocity: false``
    obstacle_velocity: NDArray[np.float64]
    #: the scheme's parameters: its defaults updated with the config's values (read-only)
    params: Mapping[str, Any]
    #: the link, a 1-based segment number (segment ``link`` joins frames ``link - 1``, ``link``)
    link: int
    #: the listed obstacle's index in ``obstacles``, or -1 for a point of the point cloud
    obstacle: int
    #: the point's row in the point-cloud file, or -1 for a listed obstacle
    cloud_point: int
    #: the critical point's parameter on the link segment, 0 at its start and 1 at its end
    s: float
    #: for a link-link pair (``self_collision``), the other link's 1-based segment number
    #: (``obstacle_point`` is then its point nearest C, ``jacobian`` the relative J_c - J_o,
    #: ``obstacle`` -1); -1 for an obstacle pair
    other_link: int = -1


class PairScheme(Scheme):
    """Base of a Python avoidance scheme: subclass it, set the class attributes, write ``rows``.

    Class attributes: ``name`` (how configs and tables call it; letters, digits and ``_``,
    starting with a letter), ``rows_per_pair`` (int >= 1: the rows ``rows`` returns), ``params``
    (a dict of parameter defaults; a config may override these and no others) and optionally
    ``summary`` (one line for reports; default the class docstring's first line).
    """

    rows_per_pair: ClassVar[int] = 1
    params: ClassVar[dict[str, Any]] = {}
    #: a Python scheme's tick runs the compiled recording pass, then ``rows``
    code: ClassVar[int] = record.CODE

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        #: the defaults updated with ``params`` (checked by :func:`scheme_params`)
        self.params: Mapping[str, Any] = MappingProxyType(scheme_params(type(self), params))

    def rows(self, pair: Pair) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(G, h)`` of one active pair: ``rows_per_pair`` rows ``G theta_dot <= h``, of
        shapes ``(rows_per_pair, n)`` and ``(rows_per_pair,)``."""
        raise NotImplementedError


def is_python_scheme(cls: type[Scheme]) -> bool:
    """Whether ``cls`` is a Python scheme (its rows come from :meth:`PairScheme.rows`)."""
    return isinstance(cls, type) and issubclass(cls, PairScheme)


def _origin(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _same_definition(a: type, b: type) -> bool:
    """The same class, or the same class of a module imported again (a plugin reloaded)."""
    return a is b or _origin(a) == _origin(b)


def check_scheme_class(cls: Any) -> None:
    """Raise :class:`SchemeDefinitionError` unless ``cls`` is a usable :class:`PairScheme`."""
    if not (isinstance(cls, type) and issubclass(cls, PairScheme)):
        raise SchemeDefinitionError(
            f"register_scheme: {short_name(cls)} is not a subclass of voabench.plugins.PairScheme"
        )
    where = _origin(cls)
    name = cls.__dict__.get("name", getattr(cls, "name", None))
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise SchemeDefinitionError(
            f"scheme {where}: name must be letters, digits and '_', starting with a letter "
            f"(at most 64), got {name!r}"
        )
    per_pair = cls.rows_per_pair
    if isinstance(per_pair, bool) or not isinstance(per_pair, int) or per_pair < 1:
        raise SchemeDefinitionError(
            f"scheme {name!r} ({where}): rows_per_pair must be an int >= 1, got {per_pair!r}"
        )
    params = cls.params
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise SchemeDefinitionError(
            f"scheme {name!r} ({where}): params must be a dict of defaults with str keys, "
            f"got {params!r}"
        )
    if not callable(getattr(cls, "rows", None)) or cls.rows is PairScheme.rows:
        raise SchemeDefinitionError(f"scheme {name!r} ({where}): rows(self, pair) is not defined")


def short_name(obj: Any) -> str:
    return _origin(obj) if isinstance(obj, type) else repr(obj)[:80]


def summary_of(cls: type[Scheme]) -> str:
    """A scheme's one-line description: its ``summary``, else its docstring's first line."""
    text = getattr(cls, "summary", None) or (cls.__doc__ or "").strip()
    return text.splitlines()[0] if text else cls.name


def register_scheme(cls: type[PairScheme]) -> type[PairScheme]:
    """Make ``cls`` known by its name (usable as a class decorator); returns ``cls``.

    Refuses a class that :func:`check_scheme_class` rejects, one whose rows fail on a probe
    pair (:func:`probe_rows`), and a name taken by a built-in scheme or by another plugin's
    (naming both). Registering again the same class, or the same class of a module imported
    again, replaces it.
    """
    check_scheme_class(cls)
    name = cls.name
    taken = registry.SCHEMES.get(name)
    if taken is not None and not _same_definition(taken, cls):
        if name in registry.BUILTIN:
            raise SchemeDefinitionError(
                f"scheme {name!r} of {_origin(cls)} clashes with the built-in scheme {name!r} "
                f"({_origin(taken)})"
            )
        raise SchemeDefinitionError(
            f"scheme {name!r} of {_origin(cls)} clashes with the scheme {name!r} of plugin "
            f"{_origin(taken)}"
        )
    probe_rows(cls)
    registry.SCHEMES[name] = cls
    return cls


def unregister_scheme(name: str) -> None:
    """Forget a Python scheme (a test's clean-up); a built-in scheme cannot be removed."""
    if name in registry.BUILTIN:
        raise ValueError(f"scheme {name!r} is built in")
    registry.SCHEMES.pop(name, None)


def scheme_params(
    cls: type[Scheme], given: Mapping[str, Any] | None, where: str = ""
) -> dict[str, Any]:
    """The scheme's defaults updated with ``given``; an unknown name, or a value of another
    kind than its default (a number for a number, a bool for a bool, a str for a str), is a
    :class:`SchemeDefinitionError` naming it."""
    defaults: dict[str, Any] = dict(getattr(cls, "params", {}) or {})
    given = dict(given or {})
    lead = f"{where}: " if where else f"scheme {cls.name!r}: "
    for key, value in given.items():
        if key not in defaults:
            known = ", ".join(sorted(defaults)) or "none"
            raise SchemeDefinitionError(
                f"{lead}unknown parameter {key!r} (parameters of {cls.name!r}: {known})"
            )
        default = defaults[key]
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, int | float):
            ok = (
                isinstance(value, int | float)
                and not isinstance(value, bool)
                and bool(np.isfinite(value))
            )
        elif isinstance(default, str):
            ok = isinstance(value, str)
        else:
            ok = True
        if not ok:
            raise SchemeDefinitionError(
                f"{lead}parameter {key!r} must be like its default {default!r}, got {value!r}"
            )
    return {**defaults, **given}


def check_rows(
    scheme: PairScheme, pair: Pair, out: Any, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``out`` as float arrays ``(G, h)`` of shapes ``(rows_per_pair, n)``, ``(rows_per_pair,)``
    with finite entries; else :class:`SchemeRowsError`, one line naming the scheme and pair."""
    r = scheme.rows_per_pair
    what = f"scheme {scheme.name!r}, rows for {describe_pair(pair)}"
    if not isinstance(out, tuple) or len(out) != 2:
        raise SchemeRowsError(f"{what}: must return a tuple (G, h), got {type(out).__name__}")
    try:
        G = np.asarray(out[0], dtype=np.float64)
        h = np.asarray(out[1], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SchemeRowsError(f"{what}: G and h must be real arrays ({exc})") from None
    if G.shape != (r, n) or h.shape != (r,):
        raise SchemeRowsError(
            f"{what}: G has shape {G.shape} and h {h.shape}; expected ({r}, {n}) and ({r},)"
        )
    if not (np.isfinite(G).all() and np.isfinite(h).all()):
        raise SchemeRowsError(f"{what}: G or h is not finite (NaN or inf)")
    return G, h


def describe_pair(pair: Pair) -> str:
    """``obstacle 0, link 3, d = 0.0712 m`` (or ``cloud point 17, ...``)."""
    if pair.other_link >= 0:
        who = f"link {pair.other_link}"
    elif pair.obstacle >= 0:
        who = f"obstacle {pair.obstacle}"
    else:
        who = f"cloud point {pair.cloud_point}"
    return f"{who}, link {pair.link}, d = {pair.d:.4g} m"


def probe_pairs(
    n: int, params: Mapping[str, Any], d1: float = 0.05, d2: float = 0.10
) -> list[Pair]:
    """A few made-up active pairs for ``n`` decision variables (fixed seed): inside ``d1``,
    in the blend, near ``d2``; static and moving obstacles; at rest and moving."""
    rng = np.random.default_rng(20)
    out = []
    frozen = MappingProxyType(dict(params))
    for i, d in enumerate((0.4 * d1, 0.5 * (d1 + d2), d1 + 0.95 * (d2 - d1))):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        point = rng.normal(size=3) * 0.3 + np.array([0.0, 0.0, 0.7])
        sm = 0.0 if d <= d1 else float(np.sin(0.5 * np.pi * (d - d1) / (d2 - d1)) ** 2)
        out.append(
            Pair(
                d=float(d),
                d1=d1,
                d2=d2,
                smooth=sm,
                u=u,
                point=point,
                obstacle_point=point - d * u,
                jacobian=rng.normal(size=(3, n)) * 0.4,
                rates_prev=np.zeros(n) if i == 0 else rng.normal(size=n) * 0.5,
                obstacle_velocity=np.zeros(3) if i != 1 else np.array([0.05, -0.02, 0.0]),
                params=frozen,
                link=1 + i,
                obstacle=i,
                cloud_point=-1,
                s=0.5,
            )
        )
    return out


def probe_rows(cls: type[PairScheme], params: Mapping[str, Any] | None = None, n: int = 8) -> None:
    """Call ``rows`` on the probe pairs (:func:`probe_pairs`) with these parameters: a
    :class:`SchemeDefinitionError` for what a run would fail on at its first active pair."""
    try:
        scheme = cls(params)
        for pair in probe_pairs(n, scheme.params):
            check_rows(scheme, pair, scheme.rows(pair), n)
    except SchemeDefinitionError:
        raise
    except SchemeRowsError as exc:
        raise SchemeDefinitionError(f"{exc} (a probe pair)") from None
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise SchemeDefinitionError(
            f"scheme {cls.name!r}: rows raised on a probe pair: {type(exc).__name__}: {first}"
        ) from None


__all__ = [
    "NAME_PATTERN",
    "Pair",
    "PairScheme",
    "SchemeDefinitionError",
    "SchemeRowsError",
    "check_rows",
    "check_scheme_class",
    "is_python_scheme",
    "probe_rows",
    "register_scheme",
    "scheme_params",
    "unregister_scheme",
]

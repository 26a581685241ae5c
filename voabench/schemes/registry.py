"""The schemes known by name, and the compiled dispatch from a scheme's code to its rows.

A scheme written in Python needs none of this: it subclasses
:class:`~voabench.schemes.plugin.PairScheme` and is registered by
:func:`~voabench.schemes.plugin.register_scheme`. Adding a compiled scheme: its own module (a
:class:`~voabench.schemes.base.Scheme` subclass with a unique ``CODE``, and the compiled
``pair_rows`` / ``pair_rhs``), one entry in ``_CLASSES`` and one branch in each of
:func:`scheme_rows` and :func:`scheme_rhs`. The branches are written out
because a compiled kernel cannot look functions up in a table without a per-call cost (passing
the scheme's function as an argument costs about 4.5 us a call here, half a VOA tick); a code
with no branch raises instead of falling through to another scheme's rows, and
``tests/unit/schemes/test_schemes.py`` runs every registered scheme through both.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench._support.constants import BUILTIN_SCHEMES
from voabench.errors import UnknownName
from voabench.schemes import damper, record, toa, toa1, voa, woa
from voabench.schemes.base import Scheme

_CLASSES: tuple[type[Scheme], ...] = (woa.WOA, toa1.TOA1, toa.TOA, voa.VOA, damper.Damper)

#: the compiled schemes the package ships
BUILTIN: dict[str, type[Scheme]] = {cls.name: cls for cls in _CLASSES}
#: every scheme known by name: the built-in ones, then the Python schemes plugins registered
#: (:func:`voabench.schemes.plugin.register_scheme`)
SCHEMES: dict[str, type[Scheme]] = dict(BUILTIN)
assert len({cls.code for cls in _CLASSES} | {record.CODE}) == len(_CLASSES) + 1, (
    "scheme codes must be unique"
)
assert tuple(BUILTIN) == BUILTIN_SCHEMES, "constants.BUILTIN_SCHEMES must name _CLASSES"


def get_scheme(name: str) -> type[Scheme]:
    """The scheme registered under ``name`` (built-in or plugin)."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise UnknownName("scheme", name, SCHEMES) from None


@njit(cache=True)
def scheme_rows(
    code: int, jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int
) -> int:
    """The ``pair_rows`` of the scheme with this code."""
    if code == woa.CODE:
        return woa.pair_rows(jc, diff, d, G, r0)
    if code == toa1.CODE:
        return toa1.pair_rows(jc, diff, d, G, r0)
    if code == toa.CODE:
        return toa.pair_rows(jc, diff, d, G, r0)
    if code == voa.CODE:
        return voa.pair_rows(jc, diff, d, G, r0)
    if code == damper.CODE:
        return damper.pair_rows(jc, diff, d, G, r0)
    if code == record.CODE:
        return record.pair_rows(jc, diff, d, G, r0)
    raise ValueError("scheme code without a branch in scheme_rows")


@njit(cache=True)
def scheme_rhs(
    code: int,
    rates: np.ndarray,
    S: float,
    d: float,
    d1: float,
    d2: float,
    xi: float,
    h: np.ndarray,
    r0: int,
    k: int,
) -> None:
    """The ``pair_rhs`` of the scheme with this code."""
    if code == woa.CODE:
        woa.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    elif code == toa1.CODE:
        toa1.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    elif code == toa.CODE:
        toa.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    elif code == voa.CODE:
        voa.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    elif code == damper.CODE:
        damper.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    elif code == record.CODE:
        record.pair_rhs(rates, S, d, d1, d2, xi, h, r0, k)
    else:
        raise ValueError("scheme code without a branch in scheme_rhs")

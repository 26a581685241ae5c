"""Random scenes: the ``sample:`` key of a config.

```yaml
sample:
  n: 2000
  seed: 7
  vars:
    obstacles.0.position: {uniform: {low: [0.0, -0.45, 0.75], high: [0.55, 0.10, 0.95]}}
    initial.heading: {uniform: {low: 5.2, high: 5.6}}
    task.radius: {normal: {mean: 0.45, std: 0.03}}
    avoidance.d2: {choice: [0.08, 0.10, 0.12]}
```

Keys are the dotted keys of ``sweep:``. Distributions: ``uniform`` (``low``/``high``, scalars or
equal-length vectors), ``normal`` (``mean``/``std``, scalars or vectors), ``choice`` (a list of
values, equally likely). Every scheme and solver runs on the same scenes (a paired design), and
with a ``sweep:`` (or ``scenarios:``) every point gets the same scenes.

``method`` (default ``random``) says how scene ``i`` is drawn; in every case it is a function
of ``seed`` and ``i`` (and, for ``lhs``, ``n``) alone, whatever the executor, the order the runs
execute in or ``--resume``:

- ``random``: from its own generator, ``numpy.random.default_rng(SeedSequence(seed,
  spawn_key=(i,)))``, the variables in the order listed;
- ``sobol``: point ``i`` of the scrambled Sobol' sequence (``scipy.stats.qmc.Sobol``, seeded
  with ``default_rng(seed)``, one dimension per scalar drawn, the variables in the order
  listed): the engine is fast-forwarded to ``i`` and draws one point, so scene ``i`` does not
  depend on ``n`` and a larger ``n`` extends a study; ``n`` a power of 2 keeps the sequence's
  balance;
- ``lhs``: row ``i`` of one scrambled Latin hypercube design of ``n`` points
  (``scipy.stats.qmc.LatinHypercube``, seeded with ``default_rng(seed)``), generated once: a
  design is not extensible point by point, so changing ``n`` changes every scene.

The quasi-random coordinates ``u`` in [0, 1) map through each distribution: ``uniform`` to
``low + (high - low) u``, ``normal`` to ``mean + std * Phi^-1(u)`` (``u`` kept within
[2^-31, 1 - 2^-31], half of Sobol's 30-bit grid step, so that a coordinate 0 is not -inf),
``choice`` of ``k`` values to value ``floor(k u)``.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from voabench.config.errors import ConfigError, short

#: keys that define the matrix or the run rather than the scene: not drawn
NOT_SAMPLED = (
    "name",
    "schemes",
    "solvers",
    "seeds",
    "repeat",
    "mode",
    "reference",
    "ticks_every",
    "sweep",
    "sample",
    "scenarios",
)

#: prefix of scene names: ``sample-00000``, ...
NAME_PREFIX = "sample-"

#: how scenes are drawn (``sample.method``); the first is the default
METHODS = ("random", "sobol", "lhs")

#: quasi-random coordinates are kept within [U_EDGE, 1 - U_EDGE] before a normal's ppf
U_EDGE = 2.0**-31


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {short(value)}")
    return float(value)


def _vector(value: Any, where: str) -> np.ndarray:
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where}: must not be an empty list")
        return np.array([_number(v, where) for v in value], dtype=float)
    return np.array(_number(value, where), dtype=float)


@dataclass(frozen=True)
class Variable:
    """One drawn config key: its distribution and parameters."""

    key: str
    kind: str  # uniform | normal | choice
    a: np.ndarray | None = None  # low / mean
    b: np.ndarray | None = None  # high / std
    choices: tuple[Any, ...] = ()

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "choice":
            return self.choices[int(rng.integers(len(self.choices)))]
        assert self.a is not None and self.b is not None
        if self.kind == "uniform":
            x = rng.uniform(self.a, self.b)
        else:
            x = rng.normal(self.a, self.b)
        return [float(v) for v in x] if self.a.ndim else float(x)

    @property
    def dims(self) -> int:
        """Quasi-random coordinates the variable takes: one per scalar drawn."""
        return 1 if self.kind == "choice" or self.a is None else max(int(self.a.size), 1)

    def from_unit(self, u: np.ndarray) -> Any:
        """The value at coordinates ``u`` in [0, 1) (``dims`` of them) of the distribution."""
        if self.kind == "choice":
            k = len(self.choices)
            return self.choices[min(int(math.floor(float(u[0]) * k)), k - 1)]
        assert self.a is not None and self.b is not None
        u = u.reshape(self.a.shape)
        if self.kind == "uniform":
            x = self.a + (self.b - self.a) * u
        else:
            from scipy.special import ndtri  # a fifth of a second to import: only when drawn

            x = self.a + self.b * ndtri(np.clip(u, U_EDGE, 1.0 - U_EDGE))
        return [float(v) for v in x] if self.a.ndim else float(x)

    def columns(self, value: Any) -> dict[str, Any]:
        """The drawn value as summary columns: the key, with ``.k`` per vector component."""
        if isinstance(value, list):
            return {f"{self.key}.{k}": v for k, v in enumerate(value)}
        return {self.key: value}

    def describe(self) -> dict[str, Any]:
        if self.kind == "choice":
            return {"choice": list(self.choices)}
        assert self.a is not None and self.b is not None
        names = ("low", "high") if self.kind == "uniform" else ("mean", "std")
        return {self.kind: {names[0]: self.a.tolist(), names[1]: self.b.tolist()}}


def _variable(key: Any, spec: Any) -> Variable:
    where = f"sample.vars.{key}"
    if not isinstance(key, str) or not key:
        raise ConfigError(f"sample.vars: keys must be dotted config keys, got {short(key)}")
    from voabench.config.schema import Scenario

    head = key.split(".")[0]
    if head not in Scenario.model_fields or head in NOT_SAMPLED:
        raise ConfigError(f"{where}: not a key that can be drawn")
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ConfigError(
            f"{where}: must be one of {{uniform: ...}}, {{normal: ...}}, {{choice: [...]}}"
        )
    ((kind, params),) = spec.items()
    if kind == "choice":
        if not isinstance(params, list) or not params:
            raise ConfigError(f"{where}.choice: must be a non-empty list of values")
        return Variable(key, "choice", choices=tuple(params))
    names = {"uniform": ("low", "high"), "normal": ("mean", "std")}.get(kind)
    if names is None:
        raise ConfigError(f"{where}: unknown distribution {short(kind)} (uniform, normal, choice)")
    if not isinstance(params, dict) or set(params) != set(names):
        raise ConfigError(f"{where}.{kind}: must have exactly the keys {names[0]} and {names[1]}")
    a = _vector(params[names[0]], f"{where}.{kind}.{names[0]}")
    b = _vector(params[names[1]], f"{where}.{kind}.{names[1]}")
    if a.shape != b.shape:
        raise ConfigError(f"{where}.{kind}: {names[0]} and {names[1]} must have the same length")
    if kind == "uniform" and not np.all(a < b):
        raise ConfigError(
            f"{where}.uniform: low must be below high, got "
            f"{short(a.tolist())} / {short(b.tolist())}"
        )
    if kind == "uniform":
        with np.errstate(over="ignore"):
            span = b - a
        if not np.all(np.isfinite(span)):
            raise ConfigError(
                f"{where}.uniform: high - low must be a finite number (numpy draws from "
                f"low + (high - low) u), got {short(a.tolist())} / {short(b.tolist())}"
            )
    if kind == "normal" and not np.all(b > 0):
        raise ConfigError(f"{where}.normal.std: must be positive, got {short(b.tolist())}")
    return Variable(key, kind, a, b)


def _key_parts(key: str) -> tuple[str | int, ...]:
    return tuple(int(p) if p.isdigit() else p for p in key.split("."))


def _covers(a: tuple[str | int, ...], b: tuple[str | int, ...]) -> bool:
    """Whether setting key ``a`` or key ``b`` can overwrite the other (one is a prefix)."""
    n = min(len(a), len(b))
    return a[:n] == b[:n]


@functools.lru_cache(maxsize=4)
def _lhs_design(n: int, d: int, seed: int) -> np.ndarray:
    """The ``n`` x ``d`` scrambled Latin hypercube design of a ``sample:`` with ``lhs``."""
    from scipy.stats import qmc

    return qmc.LatinHypercube(d, scramble=True, rng=np.random.default_rng(seed)).random(n)


@functools.lru_cache(maxsize=4)
def _sobol_engine(d: int, seed: int) -> tuple[Any, threading.Lock]:
    """The scrambled Sobol' engine of a ``sample:`` with ``sobol`` (scrambling costs ~1 ms),
    and the lock that keeps two threads from moving it at once."""
    from scipy.stats import qmc

    return qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed)), threading.Lock()


def _sobol_point(i: int, d: int, seed: int) -> np.ndarray:
    """Point ``i`` of the ``d``-dimensional scrambled Sobol' sequence seeded with ``seed``."""
    engine, lock = _sobol_engine(d, seed)
    with lock:
        engine.reset()
        if i:
            engine.fast_forward(i)
        return engine.random(1)[0]


@dataclass(frozen=True)
class Sample:
    """``sample:``: ``n`` scenes drawn from ``vars`` with ``seed`` by ``method``."""

    n: int
    seed: int
    variables: tuple[Variable, ...]
    method: str = METHODS[0]

    @classmethod
    def parse(cls, raw: Any) -> Sample:
        if not isinstance(raw, dict):
            raise ConfigError("sample: must be a mapping with n, seed and vars")
        extra = sorted(set(raw) - {"n", "seed", "vars", "method"})
        if extra:
            raise ConfigError(f"sample.{extra[0]}: unknown key (n, seed, vars, method)")
        method = raw.get("method", METHODS[0])
        if method not in METHODS:
            raise ConfigError(
                f"sample.method: must be one of {', '.join(METHODS)}, got {short(method)}"
            )
        n, seed, vars_ = raw.get("n"), raw.get("seed", 0), raw.get("vars")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"sample.n: must be a whole number >= 1, got {short(n)}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"sample.seed: must be a whole number >= 0, got {short(seed)}")
        if not isinstance(vars_, dict) or not vars_:
            raise ConfigError("sample.vars: must map dotted config keys to distributions")
        return cls(n, seed, tuple(_variable(k, v) for k, v in vars_.items()), method)

    def check_keys(self, swept: Iterable[str]) -> None:
        """A drawn key may not also be swept, nor be (or hold) another drawn or swept key: the
        later assignment would silently overwrite the earlier, and the scene's name or its
        drawn-value columns would describe values it never ran with."""
        seen: list[tuple[str, tuple[str | int, ...]]] = []
        for v in self.variables:
            parts = _key_parts(v.key)
            for other, other_parts in seen:
                if _covers(parts, other_parts):
                    raise ConfigError(
                        f"sample.vars.{v.key}: overlaps sample.vars.{other} (one draw would "
                        "overwrite the other)"
                    )
            seen.append((v.key, parts))
        for key in swept:
            swept_parts = _key_parts(key)
            for v_key, parts in seen:
                if parts == swept_parts:
                    raise ConfigError(f"sample.vars.{v_key}: also swept (sweep.{key})")
                if _covers(parts, swept_parts):
                    raise ConfigError(
                        f"sample.vars.{v_key}: overlaps sweep.{key} (the draw would overwrite "
                        "the swept value)"
                    )

    @property
    def dims(self) -> int:
        """Coordinates of a quasi-random point: one per scalar drawn."""
        return sum(v.dims for v in self.variables)

    def draws(self, i: int) -> dict[str, Any]:
        """The values of scene ``i``: a function of ``(seed, i)`` (with ``lhs``, and ``n``)."""
        if self.method == "random":
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(i,)))
            return {v.key: v.draw(rng) for v in self.variables}
        if self.method == "sobol":
            u = _sobol_point(i, self.dims, self.seed)
        else:
            u = _lhs_design(self.n, self.dims, self.seed)[i]
        out, k = {}, 0
        for v in self.variables:
            out[v.key] = v.from_unit(u[k : k + v.dims])
            k += v.dims
        return out

    def columns(self, i: int) -> dict[str, Any]:
        """Scene ``i``'s drawn values as summary columns (``sample_index`` first)."""
        out: dict[str, Any] = {"sample_index": i}
        draws = self.draws(i)
        for v in self.variables:
            out.update(v.columns(draws[v.key]))
        return out

    def name(self, i: int) -> str:
        width = max(5, len(str(self.n - 1)))
        return f"{NAME_PREFIX}{i:0{width}d}"

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"n": self.n, "seed": self.seed}
        if self.method != METHODS[0]:
            # the default stays out: the resolved config, and so the config hash, of a study
            # written before the key existed is what it was
            out["method"] = self.method
        out["vars"] = {v.key: v.describe() for v in self.variables}
        return out


def _num_text(x: Any) -> str:
    if isinstance(x, bool) or not isinstance(x, int | float):
        return str(x)
    return f"{x:g}"


def _vec_text(x: Any) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(_num_text(v) for v in x) + "]"
    return _num_text(x)


def distribution_text(spec: dict[str, Any], scale: float = 1.0) -> str:
    """A drawn variable's distribution, as :meth:`Variable.describe` records it, in one line:
    ``uniform [0, 0.45] x [-0.45, 0]``, ``normal(mean 0.5, std 0.01)``, ``choice [0.08, 0.1]``
    (numbers times ``scale``, for a table in other units)."""

    def scaled(x: Any) -> Any:
        if isinstance(x, list):
            return [scaled(v) for v in x]
        if isinstance(x, int | float) and not isinstance(x, bool):
            return x * scale
        return x

    ((kind, params),) = spec.items()
    if kind == "choice":
        return "choice [" + ", ".join(_vec_text(scaled(v)) for v in params) + "]"
    if kind == "uniform":
        low, high = scaled(params["low"]), scaled(params["high"])
        if isinstance(low, list):
            box = " x ".join(
                f"[{_num_text(a)}, {_num_text(b)}]" for a, b in zip(low, high, strict=True)
            )
            return f"uniform {box}"
        return f"uniform [{_num_text(low)}, {_num_text(high)}]"
    mean, std = scaled(params["mean"]), scaled(params["std"])
    return f"{kind}(mean {_vec_text(mean)}, std {_vec_text(std)})"

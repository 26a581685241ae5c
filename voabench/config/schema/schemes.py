"""The ``schemes`` entries: every accepted form -> :class:`SchemeSpec`.

A scheme is written as a solver is (:mod:`voabench.config.schema.solvers`): a name, or a name
with its parameters, ``schemes: [voa, damper, {cbf: {gamma: 5.0}}]``; ``scheme:`` among the
parameters names the registered scheme when the entry's own name is a label, so one scheme can
run with two parameter sets: ``{cbf_fast: {scheme: cbf, gamma: 20.0}}``. The names and
parameters are checked against the scheme registry by ``config.expand.check_registries``.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field, SerializerFunctionWrapHandler, model_serializer

from voabench.config.errors import KeyedError, short
from voabench.config.schema._types import Section


class SchemeSpec(Section):
    """One scheme column of the matrix: a registered scheme and its parameters."""

    name: str = Field(description="label in tables and run ids")
    scheme: str = Field(description="registry name of the scheme (see: voabench validate)")
    params: dict[str, Any] = Field(
        {}, description="a Python scheme's parameters, over its defaults (built-in ones take none)"
    )

    @property
    def plain(self) -> bool:
        """Written as the scheme's bare name: no label of its own and no parameters."""
        return self.name == self.scheme and not self.params

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> Any:
        # a bare name stays a bare name in the resolved config, so the hashes and run
        # fingerprints of configs written before parameters existed hold
        return self.name if self.plain else handler(self)


def scheme_entry(item: Any, where: str = "schemes") -> dict[str, Any]:
    """One scheme entry in any accepted form -> the :class:`SchemeSpec` fields.

    Forms: ``name``; ``{name: null}``; ``{name: {param: value, ...}}`` where the parameters may
    hold ``scheme`` (the registered scheme, when ``name`` is a label of its own); and
    ``{name: ..., scheme: ..., params: {...}}`` (the stored form).
    """
    if isinstance(item, str):
        return {"name": item, "scheme": item}
    if isinstance(item, dict) and "name" in item:
        out = dict(item)
        out.setdefault("scheme", out["name"])
        return out
    if isinstance(item, dict) and len(item) == 1:
        ((label, params),) = item.items()
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise KeyedError(f"{where}.{label}: parameters must be a mapping, got {short(params)}")
        params = dict(params)
        scheme = params.pop("scheme", label)
        return {"name": str(label), "scheme": scheme, "params": params}
    raise KeyedError(
        f"{where}: an entry is a scheme name or {{name: {{parameters}}}}, got {short(item)}"
    )


def scheme_entries(v: Any) -> Any:
    """Every accepted form of the schemes key -> a list of :class:`SchemeSpec` field dicts."""
    if isinstance(v, str):
        v = [s for s in v.replace(",", " ").split() if s]
    if isinstance(v, dict):
        v = [{k: params} for k, params in v.items()]
    if isinstance(v, list):
        return [item if isinstance(item, SchemeSpec) else scheme_entry(item) for item in v]
    return v


def select_schemes(raw_schemes: Any, names: list[str]) -> list[Any]:
    """The ``--schemes`` override: keep a listed entry's parameters, else use the bare name."""
    try:
        entries = scheme_entries(raw_schemes) if raw_schemes is not None else []
    except KeyedError:
        entries = []
    by_name = {e["name"]: e for e in entries if isinstance(e, dict) and "name" in e}
    return [by_name.get(n, n) for n in names]

"""Names a module exports without importing where they live until one is used (PEP 562)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_names(module: str, table: Mapping[str, str], namespace: dict[str, Any]) -> Callable:
    """A module ``__getattr__`` for ``module``: a name of ``table`` (name -> the module that
    defines it) is imported on first use and kept in ``namespace`` (the module's globals), so
    that later lookups skip the hook; any other name is an AttributeError."""

    def __getattr__(name: str) -> Any:
        source = table.get(name)
        if source is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(source), name)
        namespace[name] = value
        return value

    return __getattr__

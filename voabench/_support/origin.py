"""Where a registered solver, scheme or path comes from: ``built-in``, a plugin file or module.

The plugin loader records, before it imports a plugin, the name of the module it imports and
what the user calls it (the file's path, the module's name, ``entry point DIST``); a registry
asks :func:`origin_of` for the object it registers, to list it and to name both sides of a clash.
"""

from __future__ import annotations

#: the origin of each plugin module by its name in ``sys.modules``
MODULE_ORIGINS: dict[str, str] = {}

BUILT_IN = "built-in"


def module_origin(module: str) -> str:
    """``built-in`` for voabench's own modules, a plugin module's recorded origin, else the
    module's name (code that registered something without the loader: a script, a test)."""
    if module == "voabench" or module.startswith("voabench."):
        return BUILT_IN
    return MODULE_ORIGINS.get(module, module)


def origin_of(obj: object) -> str:
    """The origin of a class or function, by the module that defines it."""
    return module_origin(getattr(obj, "__module__", None) or "")

"""The shipped example plugins, loaded as a user's module would be."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from repo_paths import REPO_ROOT

import voabench.schemes.plugin as plugin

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

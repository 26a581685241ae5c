"""The shipped example plugins, loaded as a user's module would be."""

from __future__ import annotations

import importlib.util
from types import ModuleType

from repo_paths import REPO_ROOT

EXAMPLES = REPO_ROOT / "examples" / "plugins"


def load_example(name: str) -> ModuleType:
    """Import ``examples/plugins/<name>.py`` (it registers its scheme on import)."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

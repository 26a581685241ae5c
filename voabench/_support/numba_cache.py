"""Keeping numba's disk cache consistent with the compiled sources as a whole.

numba keys a cached function on its own source file only. A kernel that calls a compiled
function of another file, or reads a field index or a constant defined there (frozen into the
machine code when it was compiled), stays cached after that other file changes: it would run
with the old callee or the old indices. So the content of every source file that compiled code
can depend on is hashed at import, and when the digest differs from the one recorded beside the
cache, every cache file of the package is removed before any kernel is loaded. A user's
installed copy never changes, so this costs one hash of a few hundred kilobytes; a developer pays
one recompilation after an edit to compiled code.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]

#: the parts of the package that hold compiled code and everything it imports (a test checks
#: that no compiled module imports from outside them)
COMPILED_SOURCES = (
    "kernel",
    "obstacles",
    "robot",
    "schemes",
    "solvers",
    "sim",
    "tasks",
    "_support/constants.py",
    "_support/checks.py",
    "errors.py",
)

STAMP_NAME = "compiled-sources.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")


def compiled_files(package: Path = PACKAGE, parts: Iterable[str] = COMPILED_SOURCES) -> list[Path]:
    """Every source file under ``parts`` of ``package``, sorted."""
    files: list[Path] = []
    for part in parts:
        path = package / part
        files.extend(
            sorted(path.rglob("*.py")) if path.is_dir() else [path] if path.exists() else []
        )
    return sorted(files)


def source_digest(package: Path = PACKAGE, parts: Iterable[str] = COMPILED_SOURCES) -> str:
    """SHA-256 over the relative path and content of every compiled source file."""
    h = hashlib.sha256()
    for path in compiled_files(package, parts):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def cache_roots(package: Path = PACKAGE) -> list[Path]:
    """Where numba keeps this package's cache: beside the sources, or under NUMBA_CACHE_DIR."""
    roots = [package]
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        roots.append(Path(env))
    return roots


def ensure_fresh(
    package: Path = PACKAGE,
    parts: Iterable[str] = COMPILED_SOURCES,
    roots: Iterable[Path] | None = None,
) -> bool:
    """Remove the package's numba cache when the compiled sources changed; True if removed.

    The digest is kept in ``__pycache__`` beside the package. Without a writable place for it
    (a read-only install) nothing is done: such a copy does not change under its cache.
    """
    parts = tuple(parts)
    digest = source_digest(package, parts)
    stamp = package / "__pycache__" / STAMP_NAME
    try:
        if stamp.read_text(encoding="ascii").strip() == digest:
            return False
    except OSError:
        pass
    name = package.name
    for root in cache_roots(package) if roots is None else roots:
        if not root.is_dir():
            continue
        for path in root.rglob("*"):
            under_package = root == package or name in path.parts
            if path.suffix in CACHE_SUFFIXES and under_package:
                try:
                    path.unlink()
                except OSError:
                    pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{STAMP_NAME}.{os.getpid()}")
        tmp.write_text(digest + "\n", encoding="ascii")
        tmp.replace(stamp)
    except OSError:
        pass
    return True


def is_empty(package: Path = PACKAGE, roots: Iterable[Path] | None = None) -> bool:
    """Whether numba's cache holds no compiled kernel of the package (a first run compiles)."""
    name = package.name
    for root in cache_roots(package) if roots is None else roots:
        if not root.is_dir():
            continue
        for path in root.rglob("*.nbi"):
            if root == package or name in path.parts:
                return False
    return True

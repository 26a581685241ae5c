"""``voabench solvers``: list the solver adapters (plugins' too, with where each comes from),
their variants and accuracy profiles."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from voabench.cli._common import EXIT_OK


def register(sub: Any) -> None:
    """Add the ``solvers`` parser to the subcommands ``sub``."""
    p = sub.add_parser(
        "solvers",
        help="list solver adapters: backend, version, warm start, installed",
        description="List every solver adapter with its backend, version, warm-start "
        "support, whether it is installed and its origin (built-in, or the plugin that "
        "registered it: installed entry points always, plugin files or modules with --plugins).",
    )
    p.add_argument(
        "--plugins",
        nargs="+",
        metavar="PLUGIN",
        help="plugins to load first, as a config's plugins: lists them (a .py file, relative "
        "to the working directory, or a module name)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the adapters' table, those not installed and why, the variants and profiles."""
    from voabench.config import SOLVER_VARIANTS
    from voabench.config.plugins import load_config_plugins
    from voabench.solvers import backend_table
    from voabench.solvers.base import ACCURACY_PROFILES

    load_config_plugins(args.plugins, ".")
    rows = [("name", "backend", "version", "warm start", "persistent", "installed", "origin")]
    for r in backend_table():
        rows.append(
            (
                r["name"],
                r["backend"],
                r["version"] or "-",
                "yes" if r["supports_warm_start"] else "no",
                "yes" if r["persistent"] else "no",
                "yes" if r["installed"] else "no",
                r["origin"],
            )
        )
    widths = [max(len(str(row[i])) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
    print()
    for r in backend_table():
        if not r["installed"] and r["note"]:
            print(f"not installed: {r['name']}: {r['note']}")
    print("variants: " + ", ".join(f"{k} = {a} {o}" for k, (a, o) in SOLVER_VARIANTS.items()))
    print(
        "accuracy profiles: "
        + ", ".join(
            f"{k} ({'solver defaults' if v is None else f'{v:g}'})"
            for k, v in ACCURACY_PROFILES.items()
        )
    )
    return EXIT_OK

"""``manifest.json``: what ran, with what, where — everything a report needs besides the tables.

The manifest holds the config as read and as resolved (every scenario with every default
filled in), its hash, the SHA-256 of every file the config reads (``inputs``), the plugins
loaded for it (``plugins``, when there were any), the command
line, the run list, the versions of Python, of voabench's dependencies and of each solver
backend used, and a description of the machine. The run list is handed in (:class:`ManifestRun`
rows): this module plans nothing.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import os
import platform
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from voabench import __version__
from voabench.config import Experiment, Scenario
from voabench.errors import ViewError

#: packages whose versions every manifest records
CORE_PACKAGES = (
    "numpy",
    "scipy",
    "numba",
    "qpsolvers",
    "pydantic",
    "pandas",
    "pyarrow",
    "matplotlib",
    "pyyaml",
    "tqdm",
)


def package_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def cpu_name() -> str:
    """The CPU model (from /proc/cpuinfo on Linux), else what ``platform`` says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine() -> dict[str, Any]:
    return {
        "cpu": cpu_name(),
        "cpu_count": os.cpu_count(),
        "architecture": platform.machine(),
        "system": platform.system(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
    }


def solver_rows(adapters: set[str]) -> list[dict[str, Any]]:
    """Backend rows (name, backend, version, warm start, persistent) of the adapters used."""
    from voabench.solvers import backend_table

    return [
        {k: row.get(k) for k in ("name", "backend", "version", "supports_warm_start", "persistent")}
        for row in backend_table(adapters)
    ]


@dataclass(frozen=True)
class ManifestRun:
    """One planned run as the manifest lists it."""

    run_id: str
    scenario: str
    scheme: str
    solver: str
    seed: int
    repeat: int
    key: str
    fingerprint: str


def build_manifest(
    experiment: Experiment, command: Sequence[str], runs: Sequence[ManifestRun]
) -> dict[str, Any]:
    """The manifest of ``experiment`` run by ``command`` as ``runs`` (in plan order)."""
    adapters = {s.solver for sc in experiment.templates for s in sc.solvers}
    adapters |= {sc.reference.solver for sc in experiment.templates if sc.mode == "replay"}
    return {
        "voabench": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        "command": list(command),
        "config": {
            "name": experiment.name,
            "description": experiment.description,
            "source": experiment.source,
            "hash": experiment.hash,
            "overrides": experiment.overrides,
            "raw": experiment.raw,
            "resolved": experiment.resolved(),
        },
        "inputs": experiment.inputs(),
        **({"plugins": [p.describe() for p in experiment.plugins]} if experiment.plugins else {}),
        "n_runs": experiment.n_runs,
        "runs": [asdict(r) for r in runs],
        "packages": {name: package_version(name) for name in CORE_PACKAGES},
        "solvers": solver_rows(adapters),
        "machine": machine(),
        "python_executable": sys.executable,
    }


def write_manifest(
    out: Path, experiment: Experiment, command: Sequence[str], runs: Sequence[ManifestRun]
) -> dict[str, Any]:
    data = build_manifest(experiment, command, runs)
    tmp = out / f".manifest.json.tmp-{os.getpid()}"
    tmp.write_text(
        json.dumps(data, indent=2, sort_keys=False, default=str) + "\n", encoding="utf-8"
    )
    os.replace(tmp, out / "manifest.json")
    return data


def read_manifest(out: Path) -> dict[str, Any]:
    return json.loads((out / "manifest.json").read_text(encoding="utf-8"))


def is_study(manifest: dict[str, Any]) -> bool:
    """Whether the output is a study: its resolved config samples scenes (``sample:``)."""
    return "sample" in manifest.get("config", {}).get("resolved", {})


def is_sweep_or_study(manifest: dict[str, Any]) -> bool:
    """Whether the output holds many scenes of one template: its config sweeps or samples."""
    raw = manifest["config"].get("raw") or {}
    return bool(raw.get("sweep") or raw.get("sample"))


def scenario_config(manifest: dict[str, Any], name: str) -> Any:
    """The validated :class:`~voabench.config.Scenario` named ``name`` in the manifest."""
    for s in manifest["config"]["resolved"]["scenarios"]:
        if s["name"] == name:
            try:
                return Scenario.model_validate(s)
            except ValueError as exc:  # pydantic's ValidationError is a ValueError
                first = str(exc).strip().splitlines()
                why = " ".join(first[1:3]) if len(first) > 1 else str(exc)
                raise ViewError(f"scenario {name!r} of the manifest: {why}") from None
    raise ViewError(f"scenario {name!r} is not in the manifest")

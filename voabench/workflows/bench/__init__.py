"""``voabench bench``: what a control tick costs, measured on a closed-loop experiment."""

from __future__ import annotations

from voabench.workflows.bench.case import (
    BenchCase,
    BenchSettings,
    case_from_config,
    default_case,
    run_case,
)
from voabench.workflows.bench.cli import TABLES, build_parser, main
from voabench.workflows.bench.closed_loop import closed_loop_table
from voabench.workflows.bench.compile import compile_table
from voabench.workflows.bench.lvi_pdnn import lvi_pdnn_table
from voabench.workflows.bench.native_vs_generic import (
    BACKEND_TIMING_OPTIONS,
    native_vs_generic_table,
)
from voabench.workflows.bench.obstacle_scaling import (
    LISTED_RADIUS,
    SCALING_CONFIGS,
    SCALING_DURATION,
    SCATTER_RADII,
    obstacle_scaling_table,
    scatter_around_path,
)
from voabench.workflows.bench.startup import startup_table
from voabench.workflows.bench.study import study_table

__all__ = [
    "BACKEND_TIMING_OPTIONS",
    "LISTED_RADIUS",
    "SCALING_CONFIGS",
    "SCALING_DURATION",
    "SCATTER_RADII",
    "TABLES",
    "BenchCase",
    "BenchSettings",
    "build_parser",
    "case_from_config",
    "closed_loop_table",
    "compile_table",
    "default_case",
    "lvi_pdnn_table",
    "main",
    "native_vs_generic_table",
    "obstacle_scaling_table",
    "run_case",
    "scatter_around_path",
    "startup_table",
    "study_table",
]

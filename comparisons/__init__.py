"""Comparison reports: suites of scenes x methods (optplan's planners and solvers, and the peers users would pick
instead), run in worker processes or on a Dask cluster, written to ``results.csv`` and rendered to ``report.md``.

>>> from comparisons import load_suite, run_suite, write_report
>>> summary = run_suite(load_suite("comparisons/suites/paper.yaml"), "out/paper")   # doctest: +SKIP
>>> write_report(summary.results_csv)                                               # doctest: +SKIP

Command line: ``optplan compare SUITE --out DIR [--jobs N] [--resume] [--scheduler ADDRESS]`` and
``optplan compare --report-only DIR``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_suite", "run_suite", "write_report"]

_WHERE = {"load_suite": "comparisons.suite", "run_suite": "comparisons.runner", "write_report": "comparisons.report"}


def __getattr__(name: str) -> Any:   # lazy: the benchmarks import this package without the runner's dependencies
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'comparisons' has no attribute {name!r}")

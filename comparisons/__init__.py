"""Comparison reports: suites of scenes x methods (optplan's planners and solvers, and the peers users would pick
instead), run in worker processes or on a Dask cluster, written to ``results.csv`` and rendered to ``report.md``.

>>> from comparisons import load_suite, run_suite, write_report
>>> summary = run_suite(load_suite("comparisons/suites/paper.yaml"), "out/paper")   # doctest: +SKIP
>>> write_report(summary.results_csv)                                               # doctest: +SKIP

Command line: ``optplan compare SUITE --out DIR [--jobs N] [--resume] [--scheduler ADDRESS]`` and
``optplan compare --report-only DIR``.
"""

from __future__ import annotations

from apf.plugins import lazy_names

__all__ = ["load_suite", "run_suite", "write_report"]

# lazy: the benchmarks import this package without the runner's dependencies
__getattr__, __dir__ = lazy_names(__name__, {"suite": ("load_suite",), "runner": ("run_suite",),
                                             "report": ("write_report",)}, globals())

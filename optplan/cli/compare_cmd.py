"""``optplan compare SUITE [--out DIR]``: run a comparison suite (planners x solvers x scenes, peers beside them)
and write ``results.csv``, ``report.md`` and figures (default folder ``out/compare-<suite name>/``, never the
committed ``comparisons/results/``); ``optplan compare --report-only DIR`` rebuilds the report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("compare", help="run a comparison suite and write results.csv and report.md",
                       description="Run every cell (scene x method) of a suite in worker processes, append each "
                       "result to DIR/results.csv as it finishes, then write DIR/report.md with figures.")
    p.add_argument("suite", nargs="?", help="suite file (YAML), e.g. comparisons/suites/standard.yaml")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/compare-<suite name>/, the name made "
                   "one safe folder name; the committed results were written with --out "
                   "comparisons/results/<suite name>)")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: CPU count)")
    p.add_argument("--resume", action="store_true", help="keep the finished rows of DIR/results.csv that are still "
                   "the suite's, run the rest; rows of cells no longer in the suite (or malformed) are dropped, the "
                   "file as it was kept as DIR/results.previous.csv")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the cells on a Dask distributed scheduler, "
                   "e.g. tcp://10.0.0.5:8786 (needs optplan[cluster])")
    p.add_argument("--report-only", metavar="DIR", help="only rebuild DIR/report.md from DIR/results.csv")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_compare)


def _compare(args: argparse.Namespace) -> int:
    from comparisons.report import write_report
    from comparisons.runner import MAX_JOBS, run_suite
    from comparisons.suite import load_suite
    from optplan._names import safe_component
    from optplan.errors import InputError

    if args.report_only:
        if args.suite:
            raise InputError("command line", "--report-only", args.report_only,
                             "give either a suite to run or --report-only DIR, not both")
        path = write_report(Path(args.report_only) / "results.csv")
        print(f"optplan compare: wrote {path}", file=sys.stderr)
        return 0
    if not args.suite:
        raise InputError("command line", "suite", None, "give a suite file (or --report-only DIR)")
    if args.jobs is not None and not 1 <= args.jobs <= MAX_JOBS:
        raise InputError("command line", "--jobs", args.jobs, f"must be from 1 to {MAX_JOBS}")
    suite = load_suite(args.suite)
    out = Path(args.out) if args.out else Path("out") / safe_component(f"compare-{suite.name}")  # never the tracked
    print(f"optplan compare: suite {suite.name}: {len(suite.scenes)} scenes x {len(suite.methods)} methods, "
          f"budget {suite.time_budget_s:g} s per cell -> {out}", file=sys.stderr)
    summary = run_suite(suite, out, jobs=args.jobs, resume=args.resume, scheduler=args.scheduler,
                        progress=not args.no_progress)
    path = write_report(summary.results_csv)
    kept = f"{summary.resumed} kept from before"
    if args.resume:     # what --resume dropped from results.csv (the warning above says which and why)
        kept += f", {summary.dropped} row{'' if summary.dropped == 1 else 's'} dropped"
    print(f"optplan compare: {summary.ran} cells run ({kept}): {summary.ok} ok, "
          f"{summary.failed} failed, {summary.skipped} skipped (peer not installed), {summary.timeouts} timeouts, "
          f"{summary.errors} errors; wrote {path}",
          file=sys.stderr)
    return 0

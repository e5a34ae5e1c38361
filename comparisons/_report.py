"""Shared helpers of the benchmarks: machine header, medians, CSV and Markdown writers."""

from __future__ import annotations

import csv
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"

__all__ = ["RESULTS", "machine_header", "median_time", "write_table"]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine_header(packages: Sequence[str] = ("casadi", "numpy", "cvxpy", "osqp")) -> str:
    """One Markdown paragraph: optplan version, git commit, Python, library versions, CPU and core count."""
    import os
    from importlib.metadata import PackageNotFoundError, version

    def v(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    libs = ", ".join(f"{p} {v(p)}" for p in packages)
    return (f"optplan {v('optplan')} (commit {_commit()}), Python {platform.python_version()}, {libs}; "
            f"CPU: {_cpu()}, {os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M')}")


def median_time(fn: Callable[..., object], repeats: int = 20, warmup: int = 2) -> float:
    """Median wall-clock seconds of ``fn()`` over ``repeats`` calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def write_table(name: str, rows: list[dict], title: str, notes: str = "", packages: Sequence[str] = ()) -> str:
    """Write ``results/<name>.csv`` and ``results/<name>.md``; return the Markdown."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with open(RESULTS / f"{name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    def fmt(x: object) -> str:
        return f"{x:.4g}" if isinstance(x, float) else str(x)

    lines = [f"# {title}", "", machine_header(tuple(packages) or ("casadi", "numpy", "cvxpy", "osqp")), ""]
    lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    if notes:
        lines += ["", notes]
    md = "\n".join(lines) + "\n"
    (RESULTS / f"{name}.md").write_text(md)
    return md

"""Benchmark: how long the command line takes to start (issue 16).

Each case runs in fresh subprocesses with ``python -X importtime``: ``import optplan.cli``, what
``optplan --help`` imports and what ``optplan check scenes/paper-3d.yaml`` imports. The import time of a run is the
sum of the modules' own times; the median over the repetitions is reported, with what a bare interpreter
(``python -c pass``) imports subtracted too, and the ten top-level packages that cost most. The wall time of each
command run as a user runs it (``time optplan --help``) is measured in further fresh processes. Target: under
0.3 s of import time for ``--help`` and ``check``.

The checkout this file belongs to is the one measured (it is put first on ``PYTHONPATH``). Run:
``python -m comparisons.bench_startup [--repeats N]``; writes ``comparisons/results/startup.csv`` and
``startup.md``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

from comparisons._report import write_table

ROOT = Path(__file__).resolve().parents[1]
SCENE = "scenes/paper-3d.yaml"
BUDGET_S = 0.3
HEAVY = ("cvxpy", "casadi", "matplotlib", "scipy", "pymavlink", "pymap3d", "rotorpy", "osqp", "clarabel")
TOP = 10

# case -> arguments after ``python -X importtime`` (``-m optplan.cli ARGS`` is ``optplan ARGS``)
CASES = {
    "bare interpreter": ["-c", "pass"],
    "import optplan.cli": ["-c", "import optplan.cli"],
    "optplan --help": ["-m", "optplan.cli", "--help"],
    "optplan check": ["-m", "optplan.cli", "check", SCENE],
}


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def parse_importtime(text: str) -> dict[str, float]:
    """Own time in seconds of each module in ``python -X importtime`` output (stderr), by dotted name."""
    own = {}
    for line in text.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, _cumulative, name = line[len("import time:"):].split("|")
        own[name.strip()] = int(self_us) * 1e-6
    return own


def import_run(args: list[str]) -> dict[str, float]:
    """One fresh ``python -X importtime ARGS`` run (cwd: the repository); the modules' own times."""
    out = subprocess.run([sys.executable, "-X", "importtime", *args], cwd=ROOT, env=_env(), capture_output=True,
                         text=True, check=True)
    return parse_importtime(out.stderr)


def wall_time(args: list[str]) -> float:
    """Wall-clock seconds of one fresh ``python ARGS`` run, without ``-X importtime``; ``-m optplan.cli ARGS``
    runs as a user runs it, the installed ``optplan`` script (when there is one)."""
    script = shutil.which("optplan")
    cmd = [script, *args[2:]] if script and args[:2] == ["-m", "optplan.cli"] else [sys.executable, *args]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, check=True)
    return time.perf_counter() - t0


def top_packages(runs: list[dict[str, float]], n: int = TOP) -> list[tuple[str, float]]:
    """The ``n`` top-level packages with the largest median own time (all their submodules summed)."""
    per_run = []
    for own in runs:
        total: dict[str, float] = defaultdict(float)
        for name, t in own.items():
            total[name.split(".")[0]] += t
        per_run.append(total)
    names = set().union(*per_run)
    med = {name: statistics.median(r.get(name, 0.0) for r in per_run) for name in names}
    return sorted(med.items(), key=lambda kv: -kv[1])[:n]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="fresh processes per case (default 7)")
    repeats = parser.parse_args(argv).repeats

    runs: dict[str, list[dict[str, float]]] = {case: [] for case in CASES}
    for _ in range(repeats):                # interleaved, so that machine noise hits every case alike
        for case, args in CASES.items():
            runs[case].append(import_run(args))
    bare = statistics.median(sum(own.values()) for own in runs["bare interpreter"])

    rows = []
    for case, args in CASES.items():
        if case == "bare interpreter":
            continue
        total = statistics.median(sum(own.values()) for own in runs[case])
        loaded = sorted(m for m in HEAVY if any(m in own for own in runs[case]))
        wall = statistics.median(wall_time(args) for _ in range(repeats))
        rows.append({
            "case": case, "import_s": total, "over_bare_s": total - bare, "wall_s": wall,
            "within_budget": total < BUDGET_S, "heavy_loaded": " ".join(loaded) or "none",
            "top_packages_ms": ", ".join(f"{name} {1e3 * t:.0f}" for name, t in top_packages(runs[case])),
        })
    notes = (f"Median of {repeats} fresh processes per case. import_s: sum of the modules' own times from "
             f"`python -X importtime` (the interpreter's own start-up imports included; a bare `python -c pass` "
             f"imports {bare:.3f} s of them); over_bare_s: that minus the bare interpreter's; wall_s: the whole "
             f"run without `-X importtime`, the commands by the installed `optplan` script (`time optplan "
             f"--help`). Budget: {BUDGET_S} s of import time for `--help` and `check`. heavy_loaded: which of "
             f"{', '.join(HEAVY)} the case imports; top_packages_ms: the {TOP} top-level packages with the most "
             f"own import time, ms. Scene: {SCENE}.")
    md = write_table("startup", rows, "Start-up time of the command line", notes,
                     packages=("numpy", "casadi", "pyyaml", "scipy", "cvxpy"))
    print(md)


if __name__ == "__main__":
    main()

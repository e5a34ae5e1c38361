"""Benchmark: point-to-point plans end to end in a warm process, on the standard suite and the shipped box scenes.

Problem measured: the time :func:`optplan.plan` takes from a loaded scene to flight-ready setpoints once a process
has planned it before (imports, the smoother's compiled program and the safe zone's build warm: what a user running
many plans, a comparison suite or a parameter sweep waits per plan), and where it goes: the stages' own timings
(``PlanResult.timings_s``: planner, smoother, minimum snap, setpoints). Each scene is planned once to warm up, then
``REPEATS`` times; the fastest run is kept (the machine's other load only adds). The scenes: the standard suite's
(``comparisons/suites/standard.yaml``) and the shipped point-to-point scenes of boxes (``scenes/paper-*.yaml``,
``trap-*.yaml``, ``rotorpy-*.yaml``); the terrain and cylinder scenes have their own table
(``comparisons/bench_obstacles.py``).

The path length and the flight time of every plan are in the table too: a faster plan must give the same ones.

The peer in the same run is the code of an earlier commit (``--against REV``, a temporary ``git worktree``): the
whole measurement alternates between the two in fresh processes (``--rounds`` times each, REV first), each scene's
fastest plan over the rounds is kept, and ``ratio`` is this code's time over REV's (the machine's load drifts
between runs; two shared cores), with REV's length and flight time beside this code's.

Run: ``python -m comparisons.bench_plan [--against REV]`` (writes ``results/plan.csv`` and ``.md``).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import apf
from comparisons._report import RESULTS, write_table
from comparisons.suite import load_suite
from optplan import plan

log = logging.getLogger(__name__)

REPEATS = 3
"""Timed plans per scene after the warm-up; the fastest is kept."""
SHIPPED = ("paper-2d", "paper-3d", "paper-3d-blocked", "rotorpy-double-pillar", "rotorpy-grid-forest", "trap-2d",
           "trap-3d")
"""The shipped point-to-point scenes of boxes."""
STAGES = ("planner", "smoother", "minsnap", "setpoints")


def scenes() -> list[tuple[str, apf.Scene]]:
    """The standard suite's scenes, then the shipped box scenes it does not hold."""
    suite = load_suite(RESULTS.parent / "suites" / "standard.yaml")
    out = [(name, apf.scene_from_dict(data, source=name)) for name, data, _ in suite.scenes]
    held = {name for name, _ in out}
    return out + [(name, apf.load_scene(RESULTS.parent.parent / "scenes" / f"{name}.yaml")) for name in SHIPPED
                  if name not in held]


def run(repeats: int = REPEATS) -> list[dict[str, Any]]:
    rows = []
    for name, scene in scenes():
        plan(scene)                                     # warm: the smoother's program, the imports, the caches
        best: tuple[float, Any] | None = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = plan(scene)
            dt = time.perf_counter() - t0
            if best is None or dt < best[0]:
                best = (dt, r)
        assert best is not None
        dt, r = best
        row: dict[str, Any] = {"scene": name, "success": r.success, "total_ms": 1000 * dt}
        row.update({f"{k}_ms": 1000 * r.timings_s.get(k, float("nan")) for k in STAGES})
        row["length_m"] = float(apf.geometry.path_length(r.final_path)) if r.final_path is not None else float("nan")
        traj = r.minsnap.trajectory if r.minsnap is not None else None
        row["duration_s"] = traj.duration if traj is not None and r.success else float("nan")
        rows.append(row)
        log.info("%s: %.1f ms", name, row["total_ms"])
    return rows


def summary(rows: list[dict[str, Any]]) -> str:
    """The medians over the scenes: the whole plan and each stage."""
    med = {k: statistics.median(r[f"{k}_ms"] for r in rows) for k in ("total", *STAGES)}
    return (f"Median over {len(rows)} scenes ({sum(r['success'] for r in rows)} succeeded): a plan {med['total']:.1f} "
            f"ms; planner {med['planner']:.1f}, smoother {med['smoother']:.1f}, minimum snap {med['minsnap']:.1f}, "
            f"setpoints {med['setpoints']:.1f} ms (each stage's median over the scenes).")


def _measured(code: Path, out: Path) -> list[dict[str, Any]]:
    """One measurement (:func:`run`) in a fresh process with the package at ``code``: its rows (through ``out``)."""
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(out)], cwd=code,
                   env={**os.environ, "PYTHONPATH": str(code)}, check=True)
    rows: list[dict[str, Any]] = json.loads(out.read_text())
    return rows


def _against(rev: str, rounds: int) -> tuple[list[dict[str, Any]], str]:
    """This code's rows beside ``rev``'s, the measurement alternating between the two (:func:`_measured`)."""
    root = RESULTS.parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(tree), rev], check=True,
                       capture_output=True)
        try:
            runs: dict[str, dict[str, dict[str, Any]]] = {"base": {}, "here": {}}
            for _ in range(rounds):
                for key, code in (("base", tree), ("here", root)):
                    for row in _measured(code, Path(tmp) / f"{key}.json"):
                        kept = runs[key].get(row["scene"])
                        if kept is None or row["total_ms"] < kept["total_ms"]:
                            runs[key][row["scene"]] = row
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(tree)], check=False,
                           capture_output=True)
    rows = []
    for name, row in runs["here"].items():
        base = runs["base"].get(name)
        if base is not None:
            row = {**row, f"{rev}_total_ms": base["total_ms"], "ratio": row["total_ms"] / base["total_ms"],
                   **{f"{rev}_{k}_ms": base[f"{k}_ms"] for k in STAGES},
                   f"{rev}_length_m": base["length_m"], f"{rev}_duration_s": base["duration_s"]}
        rows.append(row)
    based = [r for r in rows if "ratio" in r]
    ratios = [r["ratio"] for r in based]
    base_rows = [{**r, "total_ms": r[f"{rev}_total_ms"], **{f"{k}_ms": r[f"{rev}_{k}_ms"] for k in STAGES}}
                 for r in based]
    note = (f" Against {rev} in the same run ({rounds} rounds each, alternating): median ratio "
            f"{statistics.median(ratios):.3f}, range {min(ratios):.3f}-{max(ratios):.3f}; {rev}: "
            + summary(base_rows).replace("Median over", "median over"))
    return rows, note


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="REV", help="an earlier commit measured in the same run")
    ap.add_argument("--rounds", type=int, default=2, help="alternations with --against (default 2)")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if args.child is not None:                     # one measurement for _measured: rows as JSON
        import optplan

        here = Path(optplan.__file__).resolve()
        if not here.is_relative_to(Path.cwd().resolve()):
            raise SystemExit(f"bench_plan: measuring {here}, not the code in {Path.cwd()}")
        args.child.write_text(json.dumps(run()))
        return
    rows, note = _against(args.against, args.rounds) if args.against else (run(), "")
    md = write_table("plan", rows, "Point-to-point plans end to end, warm process",
                     notes=f"Fastest of {REPEATS} plan() calls after one warm-up per scene (the standard suite and "
                           "the shipped box scenes); stage times from PlanResult.timings_s; length_m the final "
                           "(smoothed) path, duration_s the trajectory. " + summary(rows) + note,
                     packages=("casadi", "numpy", "scipy"))
    print(md)


if __name__ == "__main__":
    main()

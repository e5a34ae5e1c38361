"""Benchmark: plan() among hundreds to thousands of boxes, in bounded memory and time.

Problem measured: how wall time and peak memory of the whole pipeline (``optplan.plan``: safe zone, planner,
smoother, minimum snap, setpoints) grow with the number of boxes in a 100 x 100 x 20 m workspace
(:func:`comparisons.generators.clutter`, seed 0, start and goal in opposite corners at z = 10), with the default
``auto`` planner and with the roadmap search forced (``optplan/planners/search.py``, which ``auto`` runs too). The
peer is OMPL's RRTConnect with exact clearance checks on the same scene (path only, no smoothing or timing), so
``planner / ompl`` compares path-planning times in the same run.

Every run is a fresh subprocess under ``/usr/bin/time -v`` (peak RSS, wall time including Python's start and the
imports); without it the peak comes from ``resource.getrusage(RUSAGE_CHILDREN)``. A run over its budget is killed
and reported as such.

Run: ``python -m comparisons.bench_clutter`` (writes ``results/clutter.csv`` and ``.md``); ``--sizes 100 500``
for fewer sizes; ``--no-ompl`` skips the peer.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

from comparisons._report import write_table

SIZES = (100, 500, 1000, 5000)
PLANNERS = ("auto", "search", "cli")
"""plan() with the default planner, with the roadmap search forced, and the user's whole ``optplan plan`` run."""
TIMEOUT_S = 300.0
OMPL_TIME_S = 30.0


def _scene(boxes: int):
    from apf import scene_from_dict
    from comparisons.generators import clutter

    return scene_from_dict(clutter(boxes=boxes, seed=0))


def _one(boxes: int, planner: str) -> dict:
    """One measured run in this process (the child): the plan's outcome and stage timings."""
    import optplan

    t0 = time.perf_counter()
    scene = _scene(boxes)
    t_scene = time.perf_counter() - t0
    if planner == "ompl":
        from comparisons.cells import run_ompl
        from comparisons.suite import Method

        row = run_ompl(scene, Method("ompl", "ompl", (("planner", "RRTConnect"), ("time_s", OMPL_TIME_S))))
        return {"boxes": len(scene.obstacles), "status": row["status"], "success": bool(row["success"]),
                "scene_s": t_scene, "timings_s": {"planner": row["build_time_s"] + row["solve_time_s"]}}
    t0 = time.perf_counter()
    result = optplan.plan(scene, planner=planner)
    return {"boxes": len(scene.obstacles), "status": result.status.value, "success": result.success,
            "method": result.planner.method, "planner_status": result.planner.status.value,
            "plan_s": time.perf_counter() - t0, "scene_s": t_scene, "timings_s": dict(result.timings_s)}


def _cli(boxes: int, folder: str) -> list[str]:
    """The user's run on the scene written as JSON in ``folder`` (not timed): ``optplan plan scene.json --out
    DIR``, every output file (plot.png, preview.html) included."""
    from comparisons.generators import clutter

    scene = os.path.join(folder, f"clutter-{boxes}.json")
    with open(scene, "w") as f:
        json.dump(clutter(boxes=boxes, seed=0), f)
    exe = shutil.which("optplan")
    head = [exe] if exe else [sys.executable, "-c", "from optplan.cli import main; raise SystemExit(main())"]
    return [*head, "plan", scene, "--out", os.path.join(folder, "out"), "--json"]


def _cli_outcome(stdout: str) -> dict:
    """What ``optplan plan --json`` printed: its status and stage timings, as :func:`_one` returns them."""
    summary = json.loads(stdout)
    return {"status": summary["status"], "success": bool(summary["success"]), "method": summary["planner"],
            "timings_s": summary["timings_s"]}


def _measure(boxes: int, planner: str) -> dict:
    """Run :func:`_one` (or, for ``"cli"``, the user's ``optplan plan``) in a subprocess under ``/usr/bin/time
    -v``; its outcome, wall time and peak RSS."""
    if planner == "cli":
        with tempfile.TemporaryDirectory() as folder:
            return _run(_cli(boxes, folder), _cli_outcome)
    return _run([sys.executable, "-m", "comparisons.bench_clutter", "--one", str(boxes), planner],
                lambda out: json.loads([ln for ln in out.splitlines() if ln.startswith("{")][-1]))


def _run(cmd: list[str], outcome: Callable[[str], dict]) -> dict:
    timer = os.access("/usr/bin/time", os.X_OK)
    if timer:
        cmd = ["/usr/bin/time", "-v", *cmd]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S,
                              cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    except subprocess.TimeoutExpired:
        return {"status": f"killed after {TIMEOUT_S:.0f} s", "success": False, "wall_s": TIMEOUT_S, "rss_mb": ""}
    wall = time.perf_counter() - t0
    if timer:
        found = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
        rss_mb = int(found.group(1)) / 1024 if found else float("nan")
    else:
        rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024   # the largest child so far
    try:
        found_out = outcome(proc.stdout) if proc.returncode == 0 else None
    except (ValueError, IndexError, KeyError):
        found_out = None
    if found_out is None:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1][:120]
        return {"status": f"exit {proc.returncode}: {tail}", "success": False, "wall_s": wall, "rss_mb": rss_mb}
    return {**found_out, "wall_s": wall, "rss_mb": rss_mb}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--no-ompl", action="store_true")
    ap.add_argument("--one", nargs=2, metavar=("BOXES", "PLANNER"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_one(int(args.one[0]), args.one[1])))
        return 0
    rows = []
    for n in args.sizes:
        peer = None if args.no_ompl else _measure(n, "ompl")
        for planner in PLANNERS:
            r = _measure(n, planner)
            t = r.get("timings_s", {})
            row = {"boxes": r.get("boxes", n), "planner": planner, "status": r["status"],
                   "success": r["success"], "method": r.get("method", ""), "wall_s": round(r["wall_s"], 2),
                   "plan_s": round(t.get("total", float("nan")), 3), "peak_rss_mb": round(r["rss_mb"], 0)
                   if isinstance(r["rss_mb"], float) else r["rss_mb"]}
            for stage in ("planner", "smoother", "minsnap", "setpoints", "other"):
                row[f"{stage}_s"] = round(t[stage], 3) if stage in t else ""
            if peer is not None:
                pt = peer.get("timings_s", {}).get("planner")
                row["ompl_status"] = peer["status"]
                row["ompl_planner_s"] = round(pt, 3) if pt is not None else ""
                row["ompl_peak_rss_mb"] = round(peer["rss_mb"], 0) if isinstance(peer["rss_mb"], float) else ""
                row["planner_vs_ompl"] = round(t["planner"] / pt, 3) if pt and "planner" in t else ""
            rows.append(row)
            print(json.dumps(row), flush=True)
    notes = ("Scenes: comparisons.generators.clutter(boxes=N, seed=0): boxes with sides uniform in 1-3 m, not "
             "overlapping, in 100 x 100 x 20 m; start (2, 2, 10), goal (98, 98, 10), clearance 0.3 m. Each row is "
             "one fresh process under /usr/bin/time -v: wall_s and peak_rss_mb include Python's start and the "
             "imports (about 2 s); plan_s is plan()'s own total, the sum of the stage columns. The cli rows: "
             "the user's run, `optplan plan scene.json --out DIR` on the scene written as JSON beforehand "
             "(default planner; wall_s includes reading the scene and writing every file, plot.png and "
             "preview.html with every box drawn). planner_vs_ompl: "
             "optplan's planner stage (safe zone, planner, its exact judge) over OMPL RRTConnect's setup and "
             f"solve with exact clearance checks (path only, {OMPL_TIME_S:.0f} s budget), same scene, same run.")
    print(write_table("clutter", rows, "plan() among many boxes: wall time and peak memory", notes,
                      packages=("casadi", "numpy", "scipy", "ompl")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

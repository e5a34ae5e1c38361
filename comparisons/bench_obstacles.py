"""Benchmark: plans among obstacles beyond boxes, end to end (issue 14's acceptance).

Problem measured: the time from a scene file to flight-ready setpoints on the shipped scenes of each new type:
``scenes/pylons.yaml`` (30 cylinders and a box), ``scenes/sea-cliff.yaml`` (a 1 m DEM, 260 x 220 cells, UTM) and
``scenes/hills-3arcsec.yaml`` (a 3 arc-second DEM in EPSG:4326, a 1.8 km hop). Each run is a fresh process:

- ``import_s``: importing what a plan needs (timed apart: about 2 s of CasADi, SciPy, rasterio, pyproj ...);
- ``load_s``: reading and validating the scene (the DEM's window read, placed in ENU, its spline built);
- ``plan_s``: :func:`optplan.plan` (safe zone, planner, smoother, minimum snap, setpoints, the judge of each);
- ``load_plus_plan_s``: the scene file to flight-ready setpoints in a process that has its imports (the
  acceptance figure);
- ``wall_s``: the whole ``optplan plan SCENE --out DIR`` command, Python's start, the imports and ``plot.png``
  included.

The peer in the same run is OMPL RRTConnect on the same scene with our exact distance as its validity checker
(path only: no smoothing, no timing, no setpoints), so ``planner_vs_ompl`` compares path-planning times.

Run: ``python -m comparisons.bench_obstacles`` (writes ``results/obstacles.csv`` and ``.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from comparisons._report import write_table

SCENES = ("pylons", "sea-cliff", "hills-3arcsec")
ROOT = Path(__file__).resolve().parent.parent
OMPL_TIME_S = 10.0


def _one(name: str) -> dict:
    """One measured run in this process (the child): the imports a plan needs, then the scene and the plan."""
    t0 = time.perf_counter()
    import apf
    import optplan
    from apf.obstacles import obstacle_type
    from comparisons.cells import run_ompl
    from comparisons.suite import Method
    from optplan.minsnap import solve  # noqa: F401  (the stages' modules and what they import)
    from optplan.smoother import smoother  # noqa: F401

    for kind in ("box", "cylinder", "terrain"):
        obstacle_type(kind)
    import_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    scene = apf.load_scene(ROOT / "scenes" / f"{name}.yaml")
    load_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = optplan.plan(scene)
    plan_s = time.perf_counter() - t0
    summary = result.summary()
    peer = run_ompl(scene, Method("ompl", "ompl", (("planner", "RRTConnect"), ("time_s", OMPL_TIME_S))))
    return {"scene": name, "obstacles": len(scene.obstacles), "status": result.status.value, "import_s": import_s,
            "success": result.success, "planner": result.planner.method, "load_s": load_s, "plan_s": plan_s,
            "timings_s": dict(result.timings_s), "duration_s": summary["trajectory"]["duration_s"],
            "min_clearance_m": summary["trajectory"]["min_clearance_m"], "clearance_m": scene.clearance,
            "ompl_status": peer["status"], "ompl_s": peer["build_time_s"] + peer["solve_time_s"]}


def _fresh(args: list[str]) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, env={**os.environ, "MPLBACKEND": "Agg"})
    return proc, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_one(args.one)))
        return 0
    rows = []
    for name in args.scenes:
        proc, _ = _fresh([sys.executable, "-m", "comparisons.bench_obstacles", "--one", name])
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        if proc.returncode != 0 or not lines:
            raise RuntimeError(f"{name}: {proc.stderr.strip()[-400:]}")
        r = json.loads(lines[-1])
        with tempfile.TemporaryDirectory() as out:
            cli, wall = _fresh([sys.executable, "-m", "optplan.cli", "plan", f"scenes/{name}.yaml", "--out", out])
        t = r["timings_s"]
        row = {"scene": name, "obstacles": r["obstacles"], "status": r["status"], "planner": r["planner"],
               "import_s": round(r["import_s"], 3), "load_s": round(r["load_s"], 3), "plan_s": round(r["plan_s"], 3),
               "load_plus_plan_s": round(r["load_s"] + r["plan_s"], 3), "wall_s": round(wall, 2),
               "cli_exit": cli.returncode}
        for stage in ("planner", "smoother", "minsnap", "setpoints"):
            row[f"{stage}_s"] = round(t.get(stage, float("nan")), 3)
        row.update(duration_s=round(r["duration_s"], 1), min_clearance_m=round(r["min_clearance_m"], 3),
                   clearance_m=r["clearance_m"], ompl_status=r["ompl_status"], ompl_planner_s=round(r["ompl_s"], 3),
                   planner_vs_ompl=round(t["planner"] / r["ompl_s"], 2) if r["ompl_s"] > 0 else "")
        rows.append(row)
        print(json.dumps(row), flush=True)
    notes = ("Each scene in fresh processes on this machine (2 shared cores). import_s: the modules a plan needs "
             "(CasADi, SciPy, rasterio, pyproj, pymap3d, ...), imported first and timed apart; load_s: the scene "
             "file read and validated (terrain: the DEM window read, every vertex placed in ENU, the field's spline "
             "built); plan_s: optplan.plan() with the defaults; wall_s: `optplan plan SCENE --out DIR` as a command "
             "(Python's start, the imports and plot.png included). min_clearance_m: the exact least distance of "
             "the trajectory (to the triangulated terrain: Euclidean). planner_vs_ompl: the planner stage over "
             f"OMPL RRTConnect's setup and solve ({OMPL_TIME_S:.0f} s budget, our exact distance as its validity "
             "checker), same scene, same run.")
    print(write_table("obstacles", rows, "Plans among cylinders and terrain, end to end", notes,
                      packages=("casadi", "numpy", "scipy", "rasterio", "pyproj", "pymap3d", "ompl")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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

Run: ``python -m comparisons.bench_plan`` (writes ``results/plan.csv`` and ``.md``).
"""

from __future__ import annotations

import logging
import statistics
import time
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


def main() -> None:
    logging.basicConfig(level=logging.WARNING)
    rows = run()
    md = write_table("plan", rows, "Point-to-point plans end to end, warm process",
                     notes=f"Fastest of {REPEATS} plan() calls after one warm-up per scene (the standard suite and "
                           "the shipped box scenes); stage times from PlanResult.timings_s; length_m the final "
                           "(smoothed) path, duration_s the trajectory. " + summary(rows),
                     packages=("casadi", "numpy", "scipy"))
    print(md)


if __name__ == "__main__":
    main()

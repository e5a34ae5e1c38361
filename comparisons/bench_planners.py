"""Benchmark of the planners on the shipped scenes, and the check of the paper's conclusions.

Run: ``python -m comparisons.bench_planners [--repeats N]``. Writes ``comparisons/results/planners.csv`` and
``planners.md`` and prints the table. Times are medians over the repeats (one process, same machine, so ratios
compare within one run); the safe zone is built once per scene (``build_time_s``) and reused. Besides the
planners with their default settings, ``sz-paper`` and ``mip-paper`` are the paper's plain algorithms
(:data:`comparisons.suite.PAPER_METHODS`). ``points_length_m`` is MIP's length before its final shortcut pass (its
moved points).
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import apf
from comparisons._report import machine_header
from comparisons.report import PAPER_MATLAB_S
from comparisons.suite import PAPER_METHODS
from optplan.planners import plan_path, planner_names

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "comparisons" / "results"
PAPER = ("paper-2d", "paper-3d", "paper-3d-blocked")
COLUMNS = ["scene", "planner", "method", "success", "status", "length_m", "points_length_m", "min_clearance_m",
           "clearance_m", "iterations", "field_evaluations", "build_time_ms", "solve_time_ms"]


def run(repeats: int) -> list[dict]:
    rows = []
    for path in sorted((ROOT / "scenes").glob("*.yaml")):
        scene = apf.load_scene(path)
        if scene.survey is not None:        # a survey (optplan survey), not a hop
            continue
        t0 = time.perf_counter()
        sz = apf.SafeZone.from_scene(scene)
        build = time.perf_counter() - t0
        cases = [(p, p, None) for p in planner_names()] + [(k, *v) for k, v in PAPER_METHODS.items()]
        for label, planner, settings in cases:
            raw_path = label in PAPER_METHODS          # the paper's algorithms: their own paths, not shortened
            results = [plan_path(scene, planner, settings, safe_zone=sz, **({"shorten": None} if raw_path else {}))
                       for _ in range(repeats)]
            r = results[-1]
            raw = r.points_length_m
            rows.append({"scene": scene.name, "planner": label, "method": r.method, "success": r.success,
                         "status": r.status.value, "length_m": round(r.length_m, 3),
                         "points_length_m": "" if raw is None else round(raw, 3),
                         "min_clearance_m": round(r.min_clearance_m, 4), "clearance_m": scene.clearance,
                         "iterations": r.iterations, "field_evaluations": r.field_evaluations,
                         "build_time_ms": round(1e3 * build, 3),
                         "solve_time_ms": round(1e3 * statistics.median(x.solve_time_s for x in results), 3)})
    return rows


CROSSING_GRID_M = 0.05
"""Spacing of the columns over a box's top in :func:`safe_crossing`, m."""


def safe_crossing(scene: apf.Scene, box: int, safe_zone: apf.SafeZone | None = None) -> tuple[bool, float]:
    """Whether the safe zone lets a walk over obstacle ``box``'s top below the ceiling, and the lowest safe height
    over the top (``nan``: none).

    Over the box's top (its footprint), a column of the :data:`CROSSING_GRID_M` grid is open when a point of it
    between the top plus the clearance and the bounds' ceiling lies in the safe zone (``U <= u_safe``, the
    zone a safe-zone walk keeps to, at every 2 cm of height). A walk over the box from the start's side to the goal's
    must cross the footprint: it can only where open columns join (side by side) a footprint edge facing the start
    to one facing the goal.
    """
    from scipy import ndimage

    sz = safe_zone or apf.SafeZone.from_scene(scene)
    lo, hi = (np.asarray(v, dtype=float) for v in scene.obstacles[box].bounding_box)
    ceiling = float(scene.bounds_max[2])
    z = np.arange(hi[2] + scene.clearance, ceiling + 1e-9, 0.02)
    xs = np.arange(lo[0], hi[0] + 1e-9, CROSSING_GRID_M)
    ys = np.arange(lo[1], hi[1] + 1e-9, CROSSING_GRID_M)
    if z.size == 0:
        return False, float("nan")
    X, Y, Z = np.meshgrid(xs, ys, z, indexing="ij")
    safe = sz.contains(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])).reshape(X.shape)
    open_ = safe.any(axis=2)
    lowest = float(np.where(safe, Z, np.inf).min()) if safe.any() else float("nan")
    labels, _ = ndimage.label(open_)
    d = scene.goal[:2] - scene.start[:2]
    near = [labels[0, :] if d[0] > 0 else labels[-1, :], labels[:, 0] if d[1] > 0 else labels[:, -1]]
    far = [labels[-1, :] if d[0] > 0 else labels[0, :], labels[:, -1] if d[1] > 0 else labels[:, 0]]
    joined = (set(np.concatenate(near).tolist()) & set(np.concatenate(far).tolist())) - {0}
    return bool(joined), lowest


def conclusions(rows: list[dict]) -> list[str]:
    by = {(r["scene"], r["planner"]): r for r in rows}
    lines = ["| scene | variant | both converge | SZ length / MIP length | SZ length / MIP points' length | "
             "SZ time / MIP time | SZ shorter | SZ faster |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name in PAPER:
        for variant, (a, b) in {"default": ("sz", "mip"), "paper": ("sz-paper", "mip-paper")}.items():
            s, m = by[(name, a)], by[(name, b)]
            lr = s["length_m"] / m["length_m"]
            raw = s["length_m"] / (m["points_length_m"] or m["length_m"])
            tr = s["solve_time_ms"] / m["solve_time_ms"]
            if not (s["success"] and m["success"]):       # ratios of failed runs compare nothing
                lines.append(f"| {name} | {variant} | False (sz {s['success']}, mip {m['success']}) | n/a | n/a | n/a "
                             "| n/a | n/a |")
                continue
            lines.append(f"| {name} | {variant} | True | {lr:.2f} | {raw:.2f} | {tr:.2f} | {lr < 1} | {tr < 1} |")
    b = "paper-3d-blocked"
    lines += ["", f"Paper (MATLAB, its 3-D case): SZ {PAPER_MATLAB_S['sz']} s, MIP {PAPER_MATLAB_S['mip']} s "
              f"(ratio {PAPER_MATLAB_S['sz'] / PAPER_MATLAB_S['mip']:.2f}). Here on {b}: SZ "
              f"{by[(b, 'sz')]['solve_time_ms']:.1f} ms (target <= 10 ms), MIP "
              f"{by[(b, 'mip')]['solve_time_ms']:.1f} ms "
              f"(target <= 30 ms); on paper-3d: SZ {by[('paper-3d', 'sz')]['solve_time_ms']:.1f} ms, MIP "
              f"{by[('paper-3d', 'mip')]['solve_time_ms']:.1f} ms."]
    return lines + [""] + crossings()


def crossings() -> list[str]:
    """Where the safe zone lets a walk over an obstacle lower than the ceiling (:func:`safe_crossing`), on the
    paper's scenes in 3-D: why a walk that keeps to the safe zone may go round where moving points (judged by exact
    geometry) go over."""
    out = []
    for name in PAPER:
        scene = apf.load_scene(ROOT / "scenes" / f"{name}.yaml")
        if scene.dimension != 3:
            continue
        sz = apf.SafeZone.from_scene(scene)
        for k, ob in enumerate(scene.obstacles):
            top = float(ob.bounding_box[1][2])
            if top + scene.clearance >= float(scene.bounds_max[2]):
                continue
            ok, lowest = safe_crossing(scene, k, sz)
            where = "no safe point over it" if math.isnan(lowest) else f"its lowest safe point {lowest:.2f} m up"
            out.append(f"- {name}, obstacle {k + 1} (top {top:g} m, ceiling {float(scene.bounds_max[2]):g} m, "
                       f"clearance {scene.clearance:g} m): the safe zone {'lets' if ok else 'does not let'} a walk "
                       f"over it from the start's side to the goal's ({where}).")
    if out:
        out.insert(0, "The safe-zone walk keeps to the safe zone (the field below `u_safe`, beyond every grown box by "
                      "its sigmoid's margin), moving points and the search to the exact clearance; over each "
                      "obstacle lower than the ceiling (columns of a 5 cm grid over its top, safe points sought every "
                      "2 cm up to the ceiling: `safe_crossing`):")
    return out


def table(rows: list[dict]) -> list[str]:
    out = ["| " + " | ".join(COLUMNS) + " |", "|" + " --- |" * len(COLUMNS)]
    out += ["| " + " | ".join(str(r[c]) for c in COLUMNS) + " |" for r in rows]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="runs per scene and planner (median time)")
    args = ap.parse_args(argv)
    rows = run(args.repeats)
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "planners.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    header = [f"# Planners on the shipped scenes ({args.repeats} repeats, median solve time)", "",
              machine_header(("casadi", "numpy", "scipy")), "",
              "Success is judged by exact geometry (apf.judge_path: bounds and ground, then every segment >= the "
              "clearance within 1e-6 m).", ""]
    notes = ["", "`sz-paper`: `SZSettings(follow_boundary=False)`; `mip-paper`: `MIPSettings(normal_moves=False, "
             "line_search_steps=1, shortcut=False)` (the paper's fixed step, no shortcut). `points_length_m`: MIP's "
             "moved points before the final exact-geometry shortcut."]
    text = header + table(rows) + notes + ["", "## The paper's conclusions", ""] + conclusions(rows)
    (OUT / "planners.md").write_text("\n".join(text) + "\n")
    sys.stdout.write("\n".join(text) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

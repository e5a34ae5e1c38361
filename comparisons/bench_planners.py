"""Benchmark of the planners on the shipped scenes, and the check of the paper's conclusions.

Run: ``python -m comparisons.bench_planners [--repeats N]``. Writes ``comparisons/results/planners.csv`` and
``planners.md`` and prints the table. Times are medians over the repeats (one process, same machine, so ratios
compare within one run); the safe zone is built once per scene (``build_time_s``) and reused. Besides the
planners with their default settings, ``sz-paper`` and ``mip-paper`` are the paper's plain algorithms
(:data:`VARIANTS`). ``points_length_m`` is MIP's length before its final shortcut pass (its moved points).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import apf
from comparisons._report import machine_header
from optplan.planners import MIPSettings, SZSettings, plan_path, planner_names

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "comparisons" / "results"
PAPER = ("paper-2d", "paper-3d", "paper-3d-blocked")
PAPER_MATLAB_S = {"sz": 0.82, "mip": 2.17}      # the paper's conclusions, its 3-D case, MATLAB
COLUMNS = ["scene", "planner", "method", "success", "status", "length_m", "points_length_m", "min_clearance_m",
           "clearance_m", "iterations", "field_evaluations", "build_time_ms", "solve_time_ms"]
VARIANTS = {
    # the paper's plain algorithms, without this project's additions (nor the shortening of every path)
    "sz-paper": ("sz", SZSettings(follow_boundary=False)),
    "mip-paper": ("mip", MIPSettings(normal_moves=False, line_search_steps=1, shortcut=False)),
}
"""Rows beside :func:`~optplan.planners.planner_names` with default settings: name -> (planner, settings)."""


def run(repeats: int) -> list[dict]:
    rows = []
    for path in sorted((ROOT / "scenes").glob("*.yaml")):
        scene = apf.load_scene(path)
        if scene.survey is not None:        # a survey (optplan survey), not a hop
            continue
        t0 = time.perf_counter()
        sz = apf.SafeZone.from_scene(scene)
        build = time.perf_counter() - t0
        cases = [(p, p, None) for p in planner_names()] + [(k, *v) for k, v in VARIANTS.items()]
        for label, planner, settings in cases:
            raw_path = label in VARIANTS          # the paper's algorithms: their own paths, not shortened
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
    return lines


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

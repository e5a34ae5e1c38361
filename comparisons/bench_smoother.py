"""Benchmark of the smoothing stage: each solver at N = 50, 100, 200, 400 on paper-3d-blocked, and IPOPT on
rotorpy-grid-forest (12 pillars).

Run: ``MPLBACKEND=Agg python -m comparisons.bench_smoother [--repeat R] [--points 50,100] [--solvers ipopt,...]``.
The initial path is the ``auto`` planner's. Writes ``comparisons/results/smoother.csv``, ``smoother.md`` and the
log-log plot ``smoother_scaling.png`` (paper-3d-blocked), and prints the table. Build time is the one-off
construction of the program and solver (``reuse=False``: nothing from the cache); ``rebuild_s`` is what a second
smoother of the same scene and settings costs (from the module's cache, as ``optplan.plan`` pays it); solve time is
the median over the repeats of re-solving with the built smoother.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from pathlib import Path

import apf
from comparisons._report import machine_header
from optplan.planners import plan_path
from optplan.smoother import Smoother, SmootherSettings, available_solvers

OUT = Path(__file__).resolve().parent / "results"
SCENES = Path(__file__).resolve().parents[1] / "scenes"
FIELDS = ["scene", "solver", "points", "status", "build_s", "rebuild_s", "solve_median_s", "iterations", "objective",
          "min_clearance_m",
          "smoothness_before", "smoothness_after", "length_before_m", "length_after_m"]


def run(points: list[int], solvers: list[str], repeat: int, max_solve_s: float, scene_name: str) -> list[dict]:
    scene = apf.load_scene(SCENES / f"{scene_name}.yaml")
    path = plan_path(scene, "auto").path
    rows = []
    for name in solvers:
        slow = False
        for n in points:
            if slow:
                rows.append({"scene": scene_name, "solver": name, "points": n,
                             "status": f"skipped: a smaller N took over {max_solve_s} s"})
                continue
            t0 = time.perf_counter()
            sm = Smoother(scene, SmootherSettings(points=n, solver=name), reuse=False)
            build = time.perf_counter() - t0
            Smoother(scene, SmootherSettings(points=n, solver=name))          # fills the cache
            t0 = time.perf_counter()
            Smoother(scene, SmootherSettings(points=n, solver=name))
            rebuild = time.perf_counter() - t0
            results = [sm.solve(path)]
            if results[0].solve_time_s < max_solve_s:
                results += [sm.solve(path) for _ in range(repeat - 1)]
            r = results[-1]
            rows.append({"scene": scene_name, "solver": name, "points": n, "status": r.message[:60],
                         "build_s": build, "rebuild_s": rebuild,
                         "solve_median_s": statistics.median(x.solve_time_s for x in results),
                         "iterations": r.iterations, "objective": r.objective,
                         "min_clearance_m": r.min_clearance_m, "smoothness_before": r.smoothness_before,
                         "smoothness_after": r.smoothness_after, "length_before_m": r.length_before_m,
                         "length_after_m": r.length_after_m})
            slow = results[0].solve_time_s > max_solve_s
    return rows


def fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def write(rows: list[dict], repeat: int) -> str:
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "smoother.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in FIELDS})
    header = (f"# Smoother benchmark: paper-3d-blocked (all solvers) and rotorpy-grid-forest (IPOPT), initial path "
              f"from the auto planner\n\n{machine_header(('casadi', 'numpy'))}\n\n"
              f"Median of {repeat} solves; clearance required 0.4 m "
              f"(paper-3d-blocked), 0.3 m (grid forest). build_s: a fresh build; rebuild_s: the same program again, "
              f"from the cache.\n\n")
    table = "| " + " | ".join(FIELDS) + " |\n|" + "---|" * len(FIELDS) + "\n"
    table += "".join("| " + " | ".join(fmt(r.get(k, "")) for k in FIELDS) + " |\n" for r in rows)
    (OUT / "smoother.md").write_text(header + table + "\n![scaling](smoother_scaling.png)\n")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name in dict.fromkeys(r["solver"] for r in rows):
        mine = [r for r in rows if r["solver"] == name and "build_s" in r and r["scene"] == "paper-3d-blocked"]
        ok = [r for r in mine if r["status"] == "ok"]
        if mine:
            axes[0].loglog([r["points"] for r in mine], [r["build_s"] for r in mine], "o-", label=name)
        if ok:
            axes[1].loglog([r["points"] for r in ok], [r["solve_median_s"] for r in ok], "o-", label=name)
    for ax, what in zip(axes, ("build time (s)", "solve time, converged runs (s)"), strict=True):
        ax.set_xlabel("points N")
        ax.set_ylabel(what)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "smoother_scaling.png", dpi=100)
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", default="50,100,200,400")
    ap.add_argument("--solvers", default=",".join(available_solvers(experimental=True)))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-solve-s", type=float, default=5.0, help="skip larger N for a solver slower than this")
    ap.add_argument("--no-grid-forest", dest="grid_forest", action="store_false",
                    help="skip the IPOPT rows on rotorpy-grid-forest")
    a = ap.parse_args()
    rows = run([int(v) for v in a.points.split(",")], a.solvers.split(","), a.repeat, a.max_solve_s,
               "paper-3d-blocked")
    if a.grid_forest and "ipopt" in a.solvers.split(","):
        rows += run([int(v) for v in a.points.split(",")], ["ipopt"], a.repeat, a.max_solve_s, "rotorpy-grid-forest")
    print(write(rows, a.repeat))


if __name__ == "__main__":
    main()

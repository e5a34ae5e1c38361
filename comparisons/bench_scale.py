"""Benchmark: planning at scale, 100 to 1,000 boxes over 200 x 200 x 40 m, beside OMPL in the same run (issue 13).

Problem measured: on the city blocks and forests of ``suites/clutter.yaml`` (100, 300 and 1,000 boxes, two seeds
each), how long ``optplan.plan(scene)``'s planner stage takes (default settings, the ``auto`` planner) against
OMPL's RRTConnect (simplified, stops at its first path) and BIT* (1 s), and how long the paths are against the
shortest reference (:mod:`comparisons.reference`). The measurement is :func:`comparisons.bench_paths.measure`.

Acceptance: the planner stage on 1,000 boxes within 1 s (rows over it say so in ``over_limits``). The references
are found as on the small scenes (BIT* for 5 s, the visibility graph, sparse where the boxes are many, shortening
in exact geometry), with budgets that keep each under a minute; they are feasible paths, upper bounds of the
shortest length (a ratio below 1 means optplan's path is shorter).

Run: ``python -m comparisons.bench_scale`` (writes ``results/scale.csv`` and ``.md``); ``--scene NAME ...`` for some
scenes, ``--refresh`` recomputes the references, ``--jobs 2`` computes missing references in two processes first.
"""

from __future__ import annotations

from comparisons import bench_paths
from comparisons._report import write_table

__all__ = ["LIMIT_S", "main"]

LIMIT_S = 1.0
"""Acceptance: the planner stage on 1,000 boxes, seconds."""
RRTCONNECT_S = 30.0
REFERENCE = {"time_s": 5.0, "runs": 1, "shorten_s": 20.0, "graph_s": 30.0}


def _kind(suite: str, prov: dict) -> str:
    return str(prov.get("family", suite))


def _limit(kind: str, scene) -> float | None:
    return LIMIT_S if len(scene.obstacles) >= 1000 else None


def main(argv: list[str] | None = None) -> int:
    ap = bench_paths.parser(__doc__.splitlines()[0], ("clutter",), "scale")
    args = ap.parse_args(argv)
    items = bench_paths.entries(args.suite, args.scene, kind=_kind, limit=_limit)
    if not items:
        ap.error("no scene selected")
    refs = bench_paths.references([e.scene for e in items], cache=args.cache, refresh=args.refresh, jobs=args.jobs,
                                  options=REFERENCE)
    rows = bench_paths.run(items, refs, rrtconnect_s=RRTCONNECT_S, ratio_limit=None)
    notes = (f"Acceptance (issue 13): stage_s <= {LIMIT_S:g} s on 1,000 boxes over 200 x 200 x 40 m. "
             + bench_paths.summary(rows, ("planner_vs_rrtconnect", "smoothed_ratio"))
             + " Scenes: comparisons.generators.city (buildings on a street grid, 10 m streets, 15 % of them as "
             "tall as the bounds; start and goal at the outer street crossings, 5 m up) and big_forest (full-height "
             "square pillars 1-4 m wide); clearance 0.5 m. One plan() per scene in one process, after one "
             "unmeasured plan; the peers plan the same scene in the same run (RRTConnect up to "
             f"{RRTCONNECT_S:g} s), OMPL seeded with 1, exact point clearance checks every 2 cm. References: the "
             f"shorter of BIT* ({REFERENCE['time_s']:g} s) and the visibility graph (sparse among many boxes), "
             "shortened in exact geometry: feasible, so an upper bound of the shortest length.\n\nColumns:\n\n"
             + bench_paths.legend(rows[0]))
    print(write_table(args.table, rows, "Planning at scale: planner time and path length, OMPL beside", notes,
                      packages=("casadi", "numpy", "scipy", "ompl")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

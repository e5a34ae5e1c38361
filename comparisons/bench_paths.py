"""Benchmark: how long optplan's paths are against the shortest reference, and how fast the planner is, beside OMPL.

Problem measured (issue 13, "Planning in clutter"): on every scene of the standard suite and of the path kinds
(``suites/paths.yaml``: the forest of 48 full-height pillars, the cliff with an overhang, the cup, the blocked
scene), ``optplan.plan(scene)`` with its default settings (the ``auto`` planner, the smoother, minimum snap) is run
once (the planner stage :data:`TIMED_RUNS` times on a row with a time limit, the median reported) and its planner's
and smoother's paths are measured against the shortest reference path
(:mod:`comparisons.reference`, cached in ``results/reference_lengths.csv``). OMPL's RRTConnect (simplified, stops at
its first path) and BIT* (1 s, simplified) plan the same scene in the same run with exact point clearance checks
(:func:`comparisons.cells.run_ompl`), so their times and ratios compare.

Acceptance: smoothed / reference <= 1.05 on every scene; the forest kind's planner stage <= 100 ms. Rows over a
limit say so in ``over_limits``.

Run: ``python -m comparisons.bench_paths`` (writes ``results/paths.csv`` and ``.md``); ``--scene NAME ...`` for
some scenes only, ``--refresh`` recomputes the references, ``--jobs 2`` computes missing references in two
processes first. :mod:`comparisons.bench_scale` runs the same measurement on the 100- to 1,000-box scenes.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apf import Scene, path_length, scene_from_dict
from comparisons._report import write_table
from comparisons.reference import CACHE, Reference, cached, load_cache, scene_hash, shortest_reference, store

__all__ = ["Entry", "entries", "measure", "parser", "references", "run", "main", "RATIO_LIMIT", "FOREST_LIMIT_S"]

SUITES = Path(__file__).resolve().parent / "suites"
RATIO_LIMIT = 1.05
"""Acceptance: smoothed path / shortest reference."""
FOREST_LIMIT_S = 0.100
"""Acceptance: the planner stage on the 48-pillar forest kind, seconds."""
BITSTAR_S = 1.0
RRTCONNECT_S = 10.0
TIMED_RUNS = 5
"""On a row with a planner-time limit, optplan's planner stage and RRTConnect's time are each the median of this
many runs in the same process (one run is at the mercy of a shared machine's neighbours)."""
REFERENCE = {"time_s": 5.0, "runs": 1}
"""How the references are computed when missing (:func:`comparisons.reference.shortest_reference`)."""
_KINDS = {"forest": "forest", "cliff": "cliff", "u_trap": "cup", "file": "blocked"}


@dataclass(frozen=True)
class Entry:
    """One scene of the benchmark: which suite and kind it comes from and the planner-time limit that applies."""

    suite: str
    kind: str
    scene: Scene
    limit_s: float | None = None


def entries(suites: Sequence[str] = ("standard", "paths"), names: Iterable[str] | None = None,
            kind: Callable[[str, dict], str] | None = None,
            limit: Callable[[str, Scene], float | None] | None = None) -> list[Entry]:
    """The scenes of the suites (``suites/<name>.yaml`` or a file), in order, as entries.

    ``kind(suite, provenance)`` names a scene's kind (default: the suite's name for the standard suite, else
    forest, cliff, cup or blocked by the generator family); ``limit(kind, scene)`` its planner-time limit (default:
    :data:`FOREST_LIMIT_S` for the forest kind of the paths suite).
    """
    from comparisons.suite import load_suite

    wanted = set(names) if names else None
    out = []
    for name in suites:
        path = Path(name) if name.endswith((".yaml", ".yml")) else SUITES / f"{name}.yaml"
        suite = load_suite(path)
        for scene_name, data, prov in suite.scenes:
            if wanted is not None and scene_name not in wanted:
                continue
            k = kind(suite.name, prov) if kind else (
                suite.name if suite.name == "standard" else _KINDS.get(prov.get("family", ""), suite.name))
            scene = scene_from_dict(data, source=str(path))
            lim = limit(k, scene) if limit else (FOREST_LIMIT_S if suite.name == "paths" and k == "forest" else None)
            out.append(Entry(suite.name, k, scene, lim))
    return out


# ---------------------------------------------------------------------------------------------------- references
def _compute(data: dict, options: dict) -> Reference:
    return shortest_reference(scene_from_dict(data), **options)


def references(scenes: Sequence[Scene], *, cache: str | Path | None = CACHE, refresh: bool = False, jobs: int = 1,
               options: dict | None = None) -> dict[tuple[str, str], Reference]:
    """The reference of every scene by name and :func:`~comparisons.reference.scene_hash` (two suites may each have a
    scene of one name): from the cache, else computed (in ``jobs`` processes) and stored.

    A cached path is judged again, as :func:`comparisons.reference.reference_for` does."""
    options = dict(REFERENCE if options is None else options)
    stored = load_cache(cache) if cache is not None and not refresh else {}
    out: dict[tuple[str, str], Reference] = {}
    todo: list[Scene] = []
    for scene in scenes:
        hit = cached(scene, stored)
        if hit is not None:
            out[(scene.name, scene_hash(scene))] = hit
        elif all(s.name != scene.name or scene_hash(s) != scene_hash(scene) for s in todo):
            todo.append(scene)
    if todo:
        print(f"computing {len(todo)} reference(s) ({options}, {jobs} process(es)) ...", flush=True)
        if jobs > 1 and len(todo) > 1:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                done = list(pool.map(_compute, [s.to_dict() for s in todo], [options] * len(todo)))
        else:
            done = [shortest_reference(s, **options) for s in todo]
        for scene, ref in zip(todo, done, strict=True):
            print(f"  {scene.name}: {ref.length_m:.4f} m, {ref.time_s:.1f} s, {ref.method}", flush=True)
            out[(scene.name, scene_hash(scene))] = ref
        if cache is not None:
            store(done, cache)
    return out


# ---------------------------------------------------------------------------------------------------- one scene
def _r(x: float | None, digits: int = 4) -> float | str:
    return "" if x is None or not math.isfinite(x) else round(float(x), digits)


def _ompl(scene: Scene, planner: str, time_s: float, seed: int = 1) -> dict[str, Any]:
    from comparisons.cells import run_ompl
    from comparisons.suite import Method

    try:
        row = run_ompl(scene, Method("ompl", f"ompl {planner}", (("planner", planner), ("time_s", float(time_s)))),
                        seed=seed)
    except Exception as e:   # a peer that raises is a row, not a crash of the benchmark
        return {"status": f"raised {type(e).__name__}: {e}", "success": False, "time_s": None, "length_m": None}
    return {"status": row["status"], "success": bool(row["success"]),
            "time_s": float(row["build_time_s"]) + float(row["solve_time_s"]),
            "length_m": float(row["path_length_m"]) if row.get("success") else None}


def _stage_s(scene: Scene) -> float:
    """The planner stage of one more ``optplan.plan(scene)``, path only (the later stages do not change it)."""
    import optplan

    return float(optplan.plan(scene, optplan.PlanSettings(smoother=None, minsnap=None)).timings_s["planner"])


def _reference_label(ref: Reference) -> str:
    if not ref.ok:
        return "none" if not ref.judge_ok and not math.isfinite(ref.length_m) else "rejected by the judge"
    return ref.method.split(" + ")[0].split(" (")[0]


def measure(scene: Scene, ref: Reference, *, bitstar_s: float = BITSTAR_S, rrtconnect_s: float = RRTCONNECT_S,
            limit_s: float | None = None, ratio_limit: float | None = RATIO_LIMIT) -> dict[str, Any]:
    """One row: ``optplan.plan(scene)`` (default settings) and the two OMPL peers on ``scene``, their times and
    their path lengths over the reference ``ref`` (see the module docstring and :data:`COLUMNS`)."""
    import optplan

    row: dict[str, Any] = {"scene": scene.name, "obstacles": len(scene.obstacles)}
    over: list[str] = []
    planner_m = smoothed_m = planner_s = stage_s = smoother_s = plan_s = None
    try:
        res = optplan.plan(scene)
        status = res.status.value if res.success else f"{res.status.value} ({res.reason})"
        method = res.planner.method
        planner_s = float(res.planner.build_time_s) + float(res.planner.solve_time_s)
        stage_s = float(res.timings_s.get("planner", float("nan")))
        if limit_s is not None:         # a timed row: the median of TIMED_RUNS planner stages
            stage_s = float(np.median([stage_s] + [_stage_s(scene) for _ in range(TIMED_RUNS - 1)]))
        smoother_s = res.timings_s.get("smoother")
        plan_s = res.timings_s.get("total")
        if res.planner.success:
            planner_m = path_length(res.planner.path)
        if res.smoother is not None and res.smoother.success:
            smoothed_m = path_length(res.smoother.path)
        elif res.planner.success:
            status += "; smoother failed" if res.smoother is not None else "; not smoothed"
    except Exception as e:   # a crash is a row's status
        status, method = f"raised {type(e).__name__}: {e}"[:200], ""
    row.update(status=status, planner=method, planner_s=_r(planner_s), stage_s=_r(stage_s),
               smoother_s=_r(smoother_s), plan_s=_r(plan_s), planner_m=_r(planner_m), smoothed_m=_r(smoothed_m),
               reference_m=_r(ref.length_m), straight_m=_r(ref.straight_m))

    def ratio(m: float | None) -> float | None:
        return ref.ratio(m) if m is not None else None

    row.update(planner_ratio=_r(ratio(planner_m)), smoothed_ratio=_r(ratio(smoothed_m)))
    rrt, bit = _ompl(scene, "RRTConnect", rrtconnect_s), _ompl(scene, "BITstar", bitstar_s)
    if limit_s is not None and rrt["success"]:      # its time as a median of as many runs (seeds 1, 2, ...)
        more = [_ompl(scene, "RRTConnect", rrtconnect_s, seed) for seed in range(2, TIMED_RUNS + 1)]
        rrt["time_s"] = float(np.median([rrt["time_s"]] + [m["time_s"] for m in more if m["success"]]))
    row.update(rrtconnect_s=_r(rrt["time_s"]), rrtconnect_ratio=_r(ratio(rrt["length_m"])),
               bitstar_s=_r(bit["time_s"]), bitstar_ratio=_r(ratio(bit["length_m"])))
    row["planner_vs_rrtconnect"] = (_r(stage_s / rrt["time_s"], 3) if stage_s is not None and rrt["success"]
                                    and rrt["time_s"] else "")
    if smoothed_m is None:
        over.append("no path" if planner_m is None else "not smoothed (the smoother failed)")
    s_ratio = ratio(smoothed_m)
    if ratio_limit is not None and s_ratio is not None and math.isfinite(s_ratio) and s_ratio > ratio_limit:
        over.append(f"smoothed/reference {s_ratio:.3f} > {ratio_limit:g}")
    if limit_s is not None and stage_s is not None and stage_s > limit_s:
        over.append(f"planner {stage_s * 1000:.0f} ms > {limit_s * 1000:.0f} ms")
    if not ref.ok:
        over.append("no usable reference: " + (ref.judge_detail or ref.method))
    row["over_limits"] = "; ".join(over)
    row["reference"] = _reference_label(ref)
    row["peers"] = "; ".join(f"{n}: {p['status']}" for n, p in (("RRTConnect", rrt), ("BIT*", bit))
                             if not p["success"])
    return row


COLUMNS = {
    "suite": "the suite the scene comes from", "kind": "the scene's kind (standard suite, forest, cliff, cup, "
    "blocked; or family and size)", "scene": "the scene's name", "obstacles": "how many obstacles",
    "status": "optplan.plan(scene)'s outcome (default settings)", "planner": "the method auto's path came from",
    "planner_s": "the planner's own build + solve time (PlannerResult.build_time_s + solve_time_s), seconds",
    "stage_s": "the pipeline's planner stage, wall (safe zone, planner, its exact judge: plan()'s "
    f"timings_s['planner']), seconds; the time limits apply to it (on their rows the median of {TIMED_RUNS} runs)",
    "smoother_s": "the smoother stage, wall, seconds", "plan_s": "the whole plan() (with minimum snap and "
    "setpoints), seconds",
    "planner_m": "length of the planner's path, metres", "smoothed_m": "length of the smoother's path, metres",
    "reference_m": "length of the shortest reference path (comparisons.reference), metres",
    "straight_m": "|goal - start|, metres (no path is shorter)",
    "planner_ratio": "planner_m / reference_m", "smoothed_ratio": "smoothed_m / reference_m (limit "
    f"{RATIO_LIMIT:g})", "rrtconnect_s": "OMPL RRTConnect's setup + solve + simplification, seconds (it stops at "
    f"its first path; on rows with a time limit the median of {TIMED_RUNS} runs)",
    "rrtconnect_ratio": "RRTConnect's simplified path / reference_m",
    "bitstar_s": f"OMPL BIT*'s setup + solve ({BITSTAR_S:g} s) + simplification, seconds",
    "bitstar_ratio": "BIT*'s simplified path / reference_m",
    "planner_vs_rrtconnect": "stage_s / rrtconnect_s (below 1: optplan's planner is faster)",
    "over_limits": "which acceptance limit the row breaks (empty: none)",
    "reference": "how the reference was found (visibility graph, ompl-BITstar, straight line; 'none' when no path)",
    "peers": "why a peer found no path, when it did not",
}
"""What each column of the tables means (written under the tables)."""


def run(items: Sequence[Entry], refs: dict[tuple[str, str], Reference], *, bitstar_s: float = BITSTAR_S,
        rrtconnect_s: float = RRTCONNECT_S, ratio_limit: float | None = RATIO_LIMIT,
        warmup: bool = True) -> list[dict[str, Any]]:
    """The rows of :func:`measure` for the entries, after one unmeasured plan (imports and one-off setup)."""
    import optplan

    if warmup and items:
        try:
            optplan.plan(items[0].scene)
        except Exception:
            pass
    rows = []
    for e in items:
        t0 = time.perf_counter()
        row = {"suite": e.suite, "kind": e.kind,
               **measure(e.scene, refs[(e.scene.name, scene_hash(e.scene))], bitstar_s=bitstar_s,
                         rrtconnect_s=rrtconnect_s, limit_s=e.limit_s, ratio_limit=ratio_limit)}
        rows.append(row)
        print(json.dumps(row | {"row_s": round(time.perf_counter() - t0, 1)}), flush=True)
    return rows


def legend(columns: Iterable[str]) -> str:
    """The Markdown list saying what each of ``columns`` means."""
    return "\n".join(f"- `{c}`: {COLUMNS[c]}" for c in columns if c in COLUMNS)


def summary(rows: Sequence[dict[str, Any]], keys: Sequence[str] = ("smoothed_ratio",)) -> str:
    """One sentence: how many rows break a limit, and the median and worst of each column in ``keys``."""
    over = [r["scene"] for r in rows if r["over_limits"]]
    text = f"{len(over)} of {len(rows)} rows over a limit" + (f" ({', '.join(over)})" if over else "")
    for key in keys:
        vals = [r[key] for r in rows if isinstance(r.get(key), float)]
        if vals:
            text += f"; {key}: median {np.median(vals):.3f}, worst {max(vals):.3f}"
    return text + "."


def parser(description: str, suites: Sequence[str], table: str) -> argparse.ArgumentParser:
    """The command line of this benchmark and of :mod:`comparisons.bench_scale` (their default suites and table)."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--suite", nargs="+", default=list(suites),
                    help=f"suite names or files (default {' '.join(suites)})")
    ap.add_argument("--scene", nargs="*", default=None, help="only these scene names")
    ap.add_argument("--refresh", action="store_true", help="recompute the references")
    ap.add_argument("--jobs", type=int, default=1, help="processes computing missing references (default 1)")
    ap.add_argument("--cache", default=str(CACHE), help="the reference cache (default results/reference_lengths.csv)")
    ap.add_argument("--table", default=table, help=f"results/<table>.csv and .md (default {table})")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = parser(__doc__.splitlines()[0], ("standard", "paths"), "paths")
    args = ap.parse_args(argv)
    items = entries(args.suite, args.scene)
    if not items:
        ap.error("no scene selected")
    refs = references([e.scene for e in items], cache=args.cache, refresh=args.refresh, jobs=args.jobs)
    rows = run(items, refs)
    notes = (f"Acceptance (issue 13): smoothed_ratio <= {RATIO_LIMIT:g} on every scene; stage_s <= "
             f"{FOREST_LIMIT_S * 1000:.0f} ms on the forest kind (48 full-height pillars, "
             "forest(3, pillars=48, size=20, height=5, clearance=0.4)). "
             + summary(rows, ("smoothed_ratio", "planner_ratio", "planner_vs_rrtconnect")) + " One plan() per scene in "
             "one process, after one unmeasured plan (on a row with a time limit, optplan's planner stage and "
             f"RRTConnect's time are medians of {TIMED_RUNS} runs, RRTConnect seeded 1, 2, ...); the peers plan the "
             "same scene in the same run, OMPL seeded with 1, exact point clearance checks every 2 cm (or a tenth "
             "of the clearance). The reference is a feasible path, so a ratio below 1 means the measured path "
             "beat it.\n\nColumns:\n\n"
             + legend(rows[0]))
    print(write_table(args.table, rows, "Path length against the shortest reference, planner time, OMPL beside",
                      notes, packages=("casadi", "numpy", "scipy", "ompl")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

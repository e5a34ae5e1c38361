"""Benchmark of the minimum-snap stage: direct KKT scaling, the constrained QP, and RotorPy's MinSnap side by side.

Run: ``python -m comparisons.bench_minsnap`` (writes ``comparisons/results/minsnap.csv`` and ``minsnap.md``).
"""

from __future__ import annotations

import logging
import math
import statistics
import time
from dataclasses import replace
from typing import Any

import numpy as np

import apf
from comparisons._report import RESULTS, median_time, write_table
from comparisons.fly_shipped import NOT_FLOWN
from comparisons.report import shifted_geometric_mean
from optplan.fly import FlightSettings
from optplan.minsnap import MinsnapSettings, minimum_snap, solve_unconstrained
from optplan.minsnap.backends import BackendSet, QPSolution
from optplan.minsnap.qp import SnapQP, SnapShape
from optplan.minsnap.solve import stop_and_go_durations
from optplan.minsnap.waypoints import allocate_times
from optplan.vehicle import load_vehicle

log = logging.getLogger(__name__)


def _walk(n: int, seed: int = 0, step: float = 2.0) -> np.ndarray:
    """A random walk of ``n`` points in a 40 m cube, no two points closer than 1 m."""
    rng = np.random.default_rng(seed)
    p = [np.array([20.0, 20.0, 10.0])]
    while len(p) < n:
        q = p[-1] + rng.normal(size=3) * step
        q[2] = np.clip(q[2], 2.0, 18.0)
        if np.linalg.norm(q - p[-1]) > 1.0:
            p.append(np.clip(q, 1.0, 39.0))
    return np.array(p)


def bench_direct(rows: list[dict]) -> None:
    for S in (10, 100, 1000, 10000):
        w = _walk(S + 1, seed=S)
        T = np.linalg.norm(np.diff(w, axis=0), axis=1) / 2.0 + 0.5
        t = median_time(lambda w=w, T=T: solve_unconstrained(w, T), repeats=3 if S >= 10000 else 11, warmup=1)
        rows.append({"case": "equality-only (banded KKT)", "segments": S, "method": "optplan direct",
                     "median_s": t, "us_per_segment": t / S * 1e6, "solver_s": t, "note": "build + solve"})


def _box_corridor(w: np.ndarray, margin: float = 0.5) -> list:
    """A box ``margin`` around each segment's bounding box: 6 half-spaces per segment."""
    out = []
    for a, b in zip(w[:-1], w[1:], strict=True):
        lo, hi = np.minimum(a, b) - margin, np.maximum(a, b) + margin
        out.append((np.vstack([np.eye(3), -np.eye(3)]), np.concatenate([hi, -lo])))
    return out


def _time_solves(solvers: BackendSet, T: np.ndarray, solver: str, repeats: int,
                 cold: bool) -> tuple[list, QPSolution]:
    """Seconds of ``repeats`` solves with ``solver`` (``cold``: each without the last solve's warm start), and the
    last solve."""
    times = []
    for _ in range(repeats):
        if cold:
            solvers.reset()
        t0 = time.perf_counter()
        sol = solvers.solve(T, solver)
        times.append(time.perf_counter() - t0)
    return times, sol


QP_SOLVERS = {"ACTIVE-SET": "optplan active set (banded KKT)", "PIQP": "optplan PIQP direct",
              "OSQP": "optplan OSQP direct (cold setup)", "CLARABEL": "optplan cvxpy CLARABEL"}
"""The QP backends benchmarked, with their row names."""


def bench_qp(rows: list[dict], S: int = 100) -> None:
    """The constrained QP of ``S`` segments: corridor + speed + acceleration rows at 6 samples a segment."""
    vehicle = load_vehicle("px4-default")
    w = _walk(S + 1, seed=7)
    allocations = {"stage allocation (trapezoid, 0.6 v / 0.5 a)": allocate_times(w, vehicle, 0.6, 0.5, 0.1),
                   "tight allocation (0.7 x stop-and-go)":
                       stop_and_go_durations(w, vehicle, MinsnapSettings(), 3) * 0.7}
    for label, T in allocations.items():
        qp = SnapQP(w, T, _box_corridor(w), (np.zeros(3), np.full(3, 40.0)), 3, vehicle, SnapShape(limit_jerk=False))
        for solver in QP_SOLVERS:
            solvers = BackendSet(qp)
            build = qp.build_time_s + solvers.prepare(solver)
            repeats = 3 if solver == "OSQP" else 7
            cold, sol = _time_solves(solvers, T, solver, repeats, cold=True)
            warm, wsol = _time_solves(solvers, T * 1.05, solver, repeats, cold=False)
            h = qp.rhs(T)
            note = (f"{sol}; {sol.iterations or '-'} iterations cold, {wsol.iterations or '-'} warm "
                    f"after a 1.05 time scaling (median {statistics.median(warm):.4f} s); build {build:.3f} s "
                    f"once; {qp.n_rows} inequality rows")
            if sol.x is not None:
                note += f"; max row violation {max(float((qp.G @ sol.x - h).max()), 0.0):.1e}"
            name = QP_SOLVERS[solver]
            rows.append({"case": f"QP corridor + speed + accel, {label}", "segments": S, "method": name,
                         "median_s": statistics.median(cold), "us_per_segment": statistics.median(cold) / S * 1e6,
                         "solver_s": statistics.median(cold), "note": note})


def bench_peer(rows: list[dict], n: int = 50) -> None:
    """The same ``n`` waypoints: optplan's QP solve (speed and acceleration bounded at every sample), the full
    minimum_snap loop, and RotorPy's MinSnap (speed bounded at segment midpoints only), in one run."""
    vehicle = load_vehicle("px4-default")
    w = _walk(n, seed=3)
    scene = apf.scene_from_dict({"name": "open-cube", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [40, 40, 20]},
                                 "start": w[0].tolist(), "goal": w[-1].tolist(), "clearance": 0.3, "obstacles": []})
    settings = MinsnapSettings(waypoint_tolerance_m=1e-9)
    res = minimum_snap(scene, w, vehicle, settings)
    t_loop = median_time(lambda: minimum_snap(scene, w, vehicle, settings), repeats=7, warmup=1)
    before = replace(settings, allocation="trapezoid")        # the allocation before the retiming (issue 12)
    res_before = minimum_snap(scene, w, vehicle, before)
    t_before = median_time(lambda: minimum_snap(scene, w, vehicle, before), repeats=7, warmup=1)
    # the QP alone, as the loop solves it: stage allocation, speed + acceleration + jerk + bounds rows
    T = allocate_times(w, vehicle, settings.speed_fraction, settings.accel_fraction, settings.min_segment_s)
    empty = [(np.zeros((0, 3)), np.zeros(0))] * (n - 1)
    qp = SnapQP(w, T, empty, (scene.bounds_min + settings.bounds_margin_m, scene.bounds_max - settings.bounds_margin_m),
                3, vehicle, settings.shape())
    qp_times, sol = _time_solves(BackendSet(qp), T, "ACTIVE-SET", 11, cold=True)
    t_qp = statistics.median(qp_times)
    assert res.feasibility is not None and res_before.feasibility is not None   # both loops ran their dense check
    acc_ours = res.feasibility.max_accel_xy_mps2
    rows.append({"case": f"{n} waypoints, open scene", "segments": n - 1, "method": "optplan QP solve (active set)",
                 "median_s": t_qp, "us_per_segment": t_qp / (n - 1) * 1e6, "solver_s": t_qp,
                 "note": f"{sol}, {sol.iterations} iterations, cold; {qp.n_rows} rows (speed, accel, jerk, "
                         f"bounds at {settings.samples_per_segment} samples a segment)"})
    rows.append({"case": f"{n} waypoints, open scene", "segments": res.segments,
                 "method": "optplan minimum_snap (full loop)", "median_s": t_loop,
                 "us_per_segment": t_loop / (n - 1) * 1e6, "solver_s": res.solve_time_s,
                 "note": f"{res.status.value}; waypoints, allocation, build, QP, dense check at 10 ms; "
                         f"{res.iterations} iterations; max accel xy {acc_ours:.2f} <= {vehicle.max_accel_xy} m/s^2; "
                         f"duration {res.feasibility.duration_s:.1f} s; {t_loop / t_before:.2f}x the time of the "
                         f"trapezoid allocation's loop below (same run)"})
    rows.append({"case": f"{n} waypoints, open scene", "segments": res_before.segments,
                 "method": "optplan minimum_snap (full loop, trapezoid allocation)", "median_s": t_before,
                 "us_per_segment": t_before / (n - 1) * 1e6, "solver_s": res_before.solve_time_s,
                 "note": f"{res_before.status.value}; the allocation before the retiming; duration "
                         f"{res_before.feasibility.duration_s:.1f} s"})
    try:
        from rotorpy.trajectories.minsnap import MinSnap
    except ImportError:
        log.warning("rotorpy not installed (pip install optplan[peers]): peer skipped")
        return
    t_peer = median_time(lambda: MinSnap(w, v_max=vehicle.max_speed_xy, v_avg=2.0, verbose=False), repeats=5,
                         warmup=1)
    peer = MinSnap(w, v_max=vehicle.max_speed_xy, v_avg=2.0, verbose=False)
    tt = np.linspace(0, float(np.sum(peer.delta_t)), 4000)
    acc = np.array([peer.update(t)["x_ddot"] for t in tt])
    rows.append({"case": f"{n} waypoints, open scene", "segments": n - 1, "method": "rotorpy MinSnap (cvxopt)",
                 "median_s": t_peer, "us_per_segment": t_peer / (n - 1) * 1e6, "solver_s": float("nan"),
                 "note": f"speed bounded at midpoints only, no accel bound; max accel xy "
                         f"{np.linalg.norm(acc[:, :2], axis=1).max():.2f} m/s^2; optplan QP solve {t_peer / t_qp:.1f}x "
                         f"faster, full loop {t_peer / t_loop:.1f}x"})


def _duration_scenes() -> list[tuple[str, apf.Scene]]:
    """The standard suite's scenes and the shipped scenes the suite does not hold."""
    from comparisons.suite import load_suite

    suite = load_suite(RESULTS.parent / "suites" / "standard.yaml")
    scenes = [(name, apf.scene_from_dict(data, source=name)) for name, data, _ in suite.scenes]
    shipped = sorted(p for p in (RESULTS.parent.parent / "scenes").glob("*.yaml")
                     if p.stem not in {n for n, _ in scenes})
    return scenes + [(p.stem, sc) for p in shipped if (sc := apf.load_scene(p)).survey is None]


def bench_toppra(vehicles: tuple[str, ...] = ("px4-default", "intel-aero")) -> tuple[list[dict], str]:
    """optplan's duration over TOPP-RA's on the same smoothed path, every scene, each vehicle, beside the scene's
    jerk bound (:func:`~comparisons.toppra_peer.jerk_bound`: no flight of the scene within the jerk limit is
    shorter); each plan flown in RotorPy (``optplan.plan(..., flight=FlightSettings())``, the user's path). Returns
    the rows and a summary sentence."""
    from comparisons.toppra_peer import jerk_bound, jerk_limited_line_duration, line_duration, toppra_duration
    from optplan import plan

    rows, summary = [], []
    for vname in vehicles:
        vehicle = load_vehicle(vname)
        ratios, bounds, lines = [], [], []
        V, A, J = vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk
        for name, scene in _duration_scenes():
            r = plan(scene, vehicle=vehicle, flight=None if name in NOT_FLOWN else FlightSettings())
            start, goal = scene.lift(np.array([scene.start, scene.goal]))
            row: dict[str, Any] = {"scene": name, "vehicle": vname, "status": r.status.name.lower(),
                                   "duration_s": math.nan, "toppra_s": math.nan, "ratio": math.nan,
                                   "jerk_bound_s": jerk_bound(start, goal, vehicle),
                                   "bound_ratio": math.nan, "line_ratio": math.nan, "feasible": False,
                                   "flown": "not flown", "tracking_max_m": math.nan,
                                   "minsnap_s": r.timings_s.get("minsnap", math.nan)}
            if r.minsnap is not None and r.minsnap.trajectory is not None:
                row["duration_s"] = r.minsnap.trajectory.duration
                row["toppra_s"] = toppra_duration(scene.lift(r.final_path), vehicle)
                row["ratio"] = row["duration_s"] / row["toppra_s"]
                row["bound_ratio"] = row["jerk_bound_s"] / row["toppra_s"]
                length = float(apf.path_length(scene.lift(r.final_path)))
                row["line_ratio"] = jerk_limited_line_duration(length, V, A, J) / line_duration(length, V, A)
                assert r.minsnap.feasibility is not None   # a trajectory comes with its dense check
                row["feasible"] = bool(r.minsnap.feasibility.feasible)
            if r.flight is not None:
                row["flown"] = r.flight.status.value
                row["tracking_max_m"] = r.flight.tracking_error_max_m
            if math.isfinite(row["ratio"]):
                ratios.append(row["ratio"])
                bounds.append(row["bound_ratio"])
                lines.append(row["line_ratio"])
            rows.append(row)
            log.info("%s %s: %s", vname, name, row)
        flown = [r for r in rows if r["vehicle"] == vname and r["flown"] != "not flown"]
        gm, gm_bound = shifted_geometric_mean(ratios, 0.0), shifted_geometric_mean(bounds, 0.0)
        summary.append(f"{vname}: geometric mean {gm:.3f}, worst {max(ratios):.3f} over {len(ratios)} "
                       f"scenes (the jerk bound over TOPP-RA: geometric mean {gm_bound:.3f}, at most "
                       f"{max(bounds):.3f}; the line ratio: geometric mean "
                       f"{shifted_geometric_mean(lines, 0.0):.3f}, at most {max(lines):.3f}); "
                       f"{sum(r['feasible'] for r in rows if r['vehicle'] == vname)} "
                       f"feasible; {sum(r['flown'] == 'ok' for r in flown)}/{len(flown)} flown within the tracking "
                       "bound")
    return rows, "; ".join(summary) + "."


KNOTS = (1, 2, 4)
"""Pieces a segment of the free-knots table (``MinsnapSettings.free_knots``; 1: the default, none)."""


def bench_knots(vehicles: tuple[str, ...] = ("px4-default", "intel-aero")) -> list[dict]:
    """Flight time and minimum snap's time with free knots (:data:`KNOTS` pieces a segment) on the scenes of the
    TOPP-RA table, each plan flown as there: per vehicle and piece count, the duration over TOPP-RA's on the same
    smoothed path (the path does not depend on the pieces: checked), the change against one piece, feasibility,
    the flights and minimum snap's stage time."""
    from comparisons.toppra_peer import toppra_duration
    from optplan import PlanSettings, plan

    rows = []
    for vname in vehicles:
        vehicle = load_vehicle(vname)
        per: dict[int, list[dict]] = {m: [] for m in KNOTS}
        for name, scene in _duration_scenes():
            flight = None if name in NOT_FLOWN else FlightSettings()
            first: Any = None
            for m in KNOTS:
                r = plan(scene, PlanSettings(minsnap=MinsnapSettings(free_knots=m), flight=flight), vehicle=vehicle)
                if first is None:
                    first = r
                    toppra = toppra_duration(scene.lift(r.final_path), vehicle) if r.success else math.nan
                assert np.array_equal(r.final_path, first.final_path)     # the pieces change minimum snap only
                traj = r.minsnap.trajectory if r.success and r.minsnap is not None else None
                report = r.minsnap.feasibility if r.minsnap is not None else None
                per[m].append({"duration": traj.duration if traj is not None else math.nan, "toppra": toppra,
                               "feasible": bool(traj is not None and report is not None and report.feasible),
                               "flown": r.flight.status.value if r.flight is not None else "not flown",
                               "minsnap_s": r.timings_s.get("minsnap", math.nan)})
            log.info("knots %s %s: %s", vname, name, [per[m][-1]["duration"] for m in KNOTS])
        for m in KNOTS:
            d = np.array([x["duration"] for x in per[m]])
            base = np.array([x["duration"] for x in per[KNOTS[0]]])
            ratio = d / np.array([x["toppra"] for x in per[m]])
            flown = [x["flown"] for x in per[m] if x["flown"] != "not flown"]
            t = np.array([x["minsnap_s"] for x in per[m]])
            ok = np.isfinite(ratio) & np.isfinite(base)       # a failed plan counts in "feasible", not the ratios
            rows.append({"vehicle": vname, "pieces": m, "scenes": len(d),
                         "ratio_gmean": shifted_geometric_mean(list(ratio[ok]), 0.0),
                         "ratio_worst": float(np.max(ratio[ok])),
                         "duration_change_median": float(np.median(d[ok] / base[ok])),
                         "duration_change_max": float(np.max(d[ok] / base[ok])),
                         "feasible": sum(x["feasible"] for x in per[m]), "flown_ok": sum(f == "ok" for f in flown),
                         "flown": len(flown), "minsnap_median_ms": 1e3 * float(np.median(t)),
                         "minsnap_max_ms": 1e3 * float(np.max(t))})
    return rows


LINES = ((8.0, 0.0), (8.0, 45.0), (15.0, 0.0), (15.0, 45.0), (40.0, 0.0), (40.0, 45.0))
"""Straight hops of the jerk limit's table: length (m) and heading from the x axis (degrees)."""


def _snap_floor(length: float, vehicle: Any, pieces: tuple[int, ...] = (4, 8, 16)) -> float:
    """The shortest minimum-snap trajectory of a straight hop given the best allocation there is: through points of the
    jerk-limited optimum at its own times (``pieces`` segments, the best kept), scaled in time until its peaks (64
    samples a segment, the exact disc and ball) meet the limits, s."""
    from comparisons.toppra_peer import jerk_limited_line_duration, jerk_limited_line_position
    from optplan.minsnap.allocation import Limits, segment_time_factors
    from optplan.minsnap.basis import SnapKKT

    bounds = (vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk)
    T = jerk_limited_line_duration(length, *bounds)
    limits = Limits.of(vehicle, 64, 2, 1.0)
    best = math.inf
    for S in pieces:
        t = np.linspace(0.0, T, S + 1)
        w = np.column_stack([jerk_limited_line_position(t, length, *bounds), np.zeros(S + 1), np.zeros(S + 1)])
        traj = SnapKKT(w).solve(np.diff(t))
        best = min(best, T * float(segment_time_factors(traj, limits, samples=64).max()))
    return best


def bench_lines(vehicles: tuple[str, ...] = ("px4-default", "intel-aero")) -> list[dict]:
    """optplan's duration on straight hops in an empty scene beside TOPP-RA's on the same path, the exact
    jerk-limited optimum of the hop (:func:`~comparisons.toppra_peer.jerk_limited_line_duration`: what the jerk
    limit alone costs against TOPP-RA, which does not limit jerk) and the minimum-snap trajectory through that
    optimum (:func:`_snap_floor`: what the polynomial family costs with the best allocation)."""
    from comparisons.toppra_peer import jerk_limited_line_duration, toppra_duration
    from optplan import plan

    rows = []
    for vname in vehicles:
        vehicle = load_vehicle(vname)
        for length, heading in LINES:
            goal = [1.0 + length * math.cos(math.radians(heading)), 1.0 + length * math.sin(math.radians(heading))]
            scene = apf.scene_from_dict({"name": "line", "dimension": 2, "bounds": {"min": [0, 0], "max": [45, 45]},
                                         "start": [1.0, 1.0], "goal": goal, "clearance": 0.3, "altitude": 1.5,
                                         "obstacles": []})
            r = plan(scene, vehicle=vehicle)
            assert r.minsnap is not None and r.minsnap.trajectory is not None   # an empty scene always plans
            duration = r.minsnap.trajectory.duration
            toppra = toppra_duration(scene.lift(r.final_path), vehicle)
            jerk = jerk_limited_line_duration(length, vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk)
            floor = _snap_floor(length, vehicle)
            rows.append({"vehicle": vname, "length_m": length, "heading_deg": heading, "duration_s": duration,
                         "toppra_s": toppra, "jerk_limited_s": jerk, "snap_floor_s": floor,
                         "ratio": duration / toppra, "jerk_limited_ratio": jerk / toppra,
                         "over_jerk_limited": duration / jerk, "floor_over_jerk_limited": floor / jerk})
            log.info("line %s: %s", vname, rows[-1])
    return rows


def main() -> None:
    rows: list[dict] = []
    bench_direct(rows)
    bench_qp(rows)
    bench_peer(rows)
    toppra_rows, toppra_summary = bench_toppra()
    line_rows = bench_lines()
    knot_rows = bench_knots()
    md = write_table("minsnap", rows, "Minimum snap: direct solve, constrained QP, RotorPy MinSnap",
                     notes="Targets: QP 100 segments <= 20 ms median solve; equality-only 1,000 segments <= 20 ms, "
                           "linear in segments; >= 10x faster than RotorPy MinSnap on the same 50 waypoints. "
                           "median_s of the QP rows is a cold solve (no working set, no OSQP iterate; the OSQP "
                           "row includes its setup and factorisation), problem matrices built once; the CLARABEL "
                           "row is cvxpy's re-solve with canonicalisation cached; the PIQP row is the sparse "
                           "interior-point solver on the matrices directly (optplan/minsnap/backends/piqp_direct.py, "
                           "set up once; it starts every solve from its own point). The 50-waypoint QP row times "
                           "the QP solve alone, the full-loop row everything minimum_snap does.",
                     packages=("numpy", "scipy", "cvxpy", "osqp", "clarabel", "piqp", "rotorpy"))
    extra = write_table("minsnap_toppra", toppra_rows, "Duration against TOPP-RA",
                        notes="duration_s: optplan.plan() with the defaults; toppra_s: TOPP-RA's time-optimal "
                              "retiming of the same smoothed path under the same speed and acceleration limits (PX4's "
                              "horizontal discs, jerk not limited: comparisons/toppra_peer.py); ratio = duration_s / "
                              "toppra_s; jerk_bound_s: the jerk-limited optimum of a straight hop over the scene's "
                              "horizontal distance from start to goal, which no flight of the scene within the "
                              "speed, acceleration and jerk limits beats, whatever its path (jerk_bound in "
                              "comparisons/toppra_peer.py); bound_ratio = jerk_bound_s / toppra_s; line_ratio: on a "
                              "straight hop as long as the smoothed path, the jerk-limited optimum over the "
                              "jerk-free one (TOPP-RA's time on that hop): what the jerk limit alone costs at that "
                              "length (not a bound on a curved path); feasible: "
                              "check_feasibility; flown: plan(..., flight=FlightSettings()): RotorPy's model and "
                              f"SE3Control, simulated by the default CasADi rollout. {toppra_summary}",
                        packages=("numpy", "scipy", "toppra", "rotorpy"))
    lines = write_table("minsnap_lines", line_rows, "The jerk limit's share on straight hops",
                        notes="A straight hop in an empty 2-D scene, heading 0 (along x) or 45 degrees: duration_s "
                              "optplan.plan() with the defaults, toppra_s TOPP-RA on the same path as above, "
                              "jerk_limited_s the least time of the hop from rest to rest under the vehicle's "
                              "horizontal speed, acceleration and jerk bounds (closed form, bang-bang jerk: "
                              "comparisons/toppra_peer.py, checked against a linear program in "
                              "tests/comparisons/test_toppra_peer.py); ratio = duration_s / toppra_s, "
                              "jerk_limited_ratio = jerk_limited_s / toppra_s (what no trajectory within the jerk "
                              "limit can beat), over_jerk_limited = duration_s / jerk_limited_s; snap_floor_s: the "
                              "minimum-snap trajectory (degree 7, snap continuous) through 5, 9 or 17 points of that "
                              "optimum at its own times, the best, scaled until its peaks meet the limits (64 "
                              "samples a segment): what the polynomial family costs even with the best allocation "
                              "(floor_over_jerk_limited).",
                        packages=("numpy", "scipy", "toppra"))
    knots = write_table("minsnap_knots", knot_rows, "Free knots: faster flights through the same waypoints",
                        notes="optplan.plan() with MinsnapSettings(free_knots=pieces) (optplan plan --free-knots N) on "
                              "the scenes of the TOPP-RA table, each flown as there: every segment of the feasible "
                              "trajectory cut into that many pieces of equal time whose joins are free, the QP "
                              "solved at the least time scale it solves at (bisection), checked densely and scaled "
                              "to the limit usage, kept when faster (optplan/minsnap/solve.py, _free_knots). "
                              "ratio: duration over TOPP-RA's on the same smoothed path (geometric mean, worst); "
                              "duration_change: over one piece's duration on the same scene (median, max); "
                              "feasible: check_feasibility; flown_ok of flown: within the tracking bound; minsnap_ms: "
                              "the stage's time (median, max over the scenes).",
                        packages=("numpy", "scipy", "toppra", "rotorpy"))
    for name in ("minsnap_toppra", "minsnap_lines", "minsnap_knots"):
        (RESULTS / f"{name}.md").unlink()
    md += "\n" + extra.replace("# Duration against TOPP-RA", "## Duration against TOPP-RA", 1)
    md += "\n" + lines.replace("# The jerk limit's", "## The jerk limit's", 1)
    md += "\n" + knots.replace("# Free knots", "## Free knots", 1)
    (RESULTS / "minsnap.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()

"""Benchmark of the minimum-snap stage: direct KKT scaling, the constrained QP, and RotorPy's MinSnap side by side.

Run: ``python -m comparisons.bench_minsnap`` (writes ``comparisons/results/minsnap.csv`` and ``minsnap.md``).
"""

from __future__ import annotations

import logging
import statistics
import time

import numpy as np

import apf
from comparisons._report import median_time, write_table
from optplan.minsnap import MinsnapSettings, minimum_snap, solve_unconstrained
from optplan.minsnap.qp import SnapQP
from optplan.minsnap.solve import _safe_durations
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


def bench_qp(rows: list[dict], S: int = 100) -> None:
    vehicle = load_vehicle("px4-default")
    w = _walk(S + 1, seed=7)
    T = _safe_durations(w, vehicle, 7, 3) * 0.7
    corridor = []
    for a, b in zip(w[:-1], w[1:], strict=True):      # a box 0.5 m around each segment: 6 half-spaces
        lo, hi = np.minimum(a, b) - 0.5, np.maximum(a, b) + 0.5
        corridor.append((np.vstack([np.eye(3), -np.eye(3)]), np.concatenate([hi, -lo])))
    for solver in ("OSQP", "CLARABEL"):
        t0 = time.perf_counter()
        qp = SnapQP(w, T, corridor, np.zeros(3), np.full(3, 40.0), 3, vehicle, degree=7, continuity=4,
                    boundary_order=3, samples=6, polygon_sides=8, limit_jerk=False)
        qp.canonicalise(solver)
        build = time.perf_counter() - t0
        opts = {"eps_abs": 1e-6, "eps_rel": 1e-6, "polishing": True, "warm_start": False} if solver == "OSQP" else {}
        times, inner, st = [], [], ""
        for _ in range(7):
            t0 = time.perf_counter()
            st, _x = qp.solve(T, solver, opts)
            times.append(time.perf_counter() - t0)
            inner.append(qp.problem.solver_stats.solve_time or float("nan"))
        rows.append({"case": "QP corridor + speed + accel", "segments": S, "method": f"optplan cvxpy {solver}",
                     "median_s": statistics.median(times), "us_per_segment": statistics.median(times) / S * 1e6,
                     "solver_s": statistics.median(inner),
                     "note": f"{st}; build {build:.3f} s once; {qp.n_rows} inequality rows"})


def bench_peer(rows: list[dict], n: int = 50) -> None:
    vehicle = load_vehicle("px4-default")
    w = _walk(n, seed=3)
    scene = apf.scene_from_dict({"name": "open-cube", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [40, 40, 20]},
                                 "start": w[0].tolist(), "goal": w[-1].tolist(), "clearance": 0.3, "obstacles": []})
    settings = MinsnapSettings(waypoint_tolerance_m=1e-9)
    res = minimum_snap(scene, w, vehicle, settings)
    t_ours = median_time(lambda: minimum_snap(scene, w, vehicle, settings), repeats=7, warmup=1)
    rows.append({"case": f"{n} waypoints, open scene", "segments": res.extras["segments"],
                 "method": "optplan minimum_snap (OSQP, full loop)", "median_s": t_ours,
                 "us_per_segment": t_ours / (n - 1) * 1e6, "solver_s": res.solve_time_s,
                 "note": f"{res.status.value}; max accel xy {res.feasibility.max_accel_xy_mps2:.2f} <= "
                         f"{vehicle.max_accel_xy} m/s^2; duration {res.feasibility.duration_s:.1f} s"})
    try:
        from rotorpy.trajectories.minsnap import MinSnap
    except ImportError:
        log.warning("rotorpy not installed (pip install optplan[peers]): peer skipped")
        return
    t_peer = median_time(lambda: MinSnap(w, v_max=vehicle.max_speed_xy, v_avg=2.0, verbose=False), repeats=3,
                         warmup=1)
    peer = MinSnap(w, v_max=vehicle.max_speed_xy, v_avg=2.0, verbose=False)
    tt = np.linspace(0, float(np.sum(peer.delta_t)), 4000)
    acc = np.array([peer.update(t)["x_ddot"] for t in tt])
    rows.append({"case": f"{n} waypoints, open scene", "segments": n - 1, "method": "rotorpy MinSnap (cvxopt)",
                 "median_s": t_peer, "us_per_segment": t_peer / (n - 1) * 1e6, "solver_s": float("nan"),
                 "note": f"speed bounded at midpoints only, no accel bound; max accel xy "
                         f"{np.linalg.norm(acc[:, :2], axis=1).max():.2f} m/s^2; speed-up {t_peer / t_ours:.1f}x"})


def main() -> None:
    rows: list[dict] = []
    bench_direct(rows)
    bench_qp(rows)
    bench_peer(rows)
    md = write_table("minsnap", rows, "Minimum snap: direct solve, constrained QP, RotorPy MinSnap",
                     notes="Targets: QP 100 segments <= 20 ms median solve; equality-only 1,000 segments <= 20 ms, "
                           "linear in segments; >= 10x faster than RotorPy MinSnap on the same 50 waypoints. "
                           "median_s of the QP rows is cvxpy's re-solve (parameters only, canonicalisation "
                           "cached at build); solver_s is the solver's own time.",
                     packages=("numpy", "scipy", "cvxpy", "osqp", "clarabel", "rotorpy"))
    print(md)


if __name__ == "__main__":
    main()

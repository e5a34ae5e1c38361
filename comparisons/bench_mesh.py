"""Benchmark: exact distance from points and segments to a terrain TIN, against the libraries made for it.

The surface: a synthetic sea cliff, ``z = 45 / (1 + exp(-(x - 130) / 8)) + waves``, on 260 x 220 vertices (1 m
cells, two triangles each: 113,442 triangles). Queries: 1,000 random points within 20 m of the surface (over the
footprint, up to 20 m above or below it) and 1,000 random segments from them, of random direction and length up to
5 m. Compared, in one run with the rounds interleaved so that machine noise hits them alike:

- **optplan**: :class:`apf.obstacles.triangles.TriangleSurface` (vectorised numpy, k-d tree over centroids);
- **coal** (the maintained fork of hpp-fcl): ``BVHModelOBBRSS``, ``coal.distance`` to a sphere of radius 0 (a
  point) and a capsule of radius 0 (a segment), one call per query from Python;
- **python-fcl**: ``fcl.BVHModel``, ``fcl.distance`` likewise;
- **trimesh**: ``trimesh.proximity.closest_point`` (points only; build includes its r-tree of triangles).

Times are medians of 5 rounds (build: 5 builds). Every library's distances are compared with optplan's (a segment
that crosses the surface counts as 0: coal reports a negative penetration depth there).

Run: ``python -m comparisons.bench_mesh``; writes ``comparisons/results/mesh_distance.md``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from apf.obstacles.triangles import TriangleSurface
from comparisons._report import RESULTS, machine_header

NX, NY = 260, 220
N_POINTS = N_SEGMENTS = 1000
MAX_OFFSET = 20.0      # m, points within this of the surface
MAX_LENGTH = 5.0       # m, segment lengths up to this
ROUNDS = 5
AGREE = 1e-6           # m


def cliff_tin(nx: int = NX, ny: int = NY) -> tuple[np.ndarray, np.ndarray]:
    """The cliff's vertices ``(nx * ny, 3)`` and triangles ``(2 (nx - 1) (ny - 1), 3)``."""
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float), indexing="ij")
    z = 45.0 / (1.0 + np.exp(-(x - 130.0) / 8.0)) + 0.8 * np.sin(x / 7.0) * np.cos(y / 9.0) + 0.3 * np.sin(y / 3.0)
    V = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    k = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[1:, 1:].ravel(), k[:-1, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def queries(surface: TriangleSurface, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points within :data:`MAX_OFFSET` of the surface, and segment ends ``a`` (the points) and ``b``."""
    lo, hi = surface.bounding_box
    xy = rng.uniform(lo[:2], hi[:2], (N_POINTS, 2))
    P = np.column_stack([xy, surface.height(xy) + rng.uniform(-MAX_OFFSET, MAX_OFFSET, N_POINTS)])
    u = rng.normal(size=(N_SEGMENTS, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    B = P[:N_SEGMENTS] + u * rng.uniform(0.0, MAX_LENGTH, (N_SEGMENTS, 1))
    return P, P[:N_SEGMENTS], B


def _frame(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, rotation (its z axis along ``b - a``) and length of a segment: the pose of a capsule."""
    v = b - a
    L = float(np.linalg.norm(v))
    z = v / L if L > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return 0.5 * (a + b), np.column_stack([x, np.cross(z, x), z]), L


class Optplan:
    name = "optplan TriangleSurface"

    def build(self, V, F):
        return TriangleSurface(V, F, kind="height_field")

    def points(self, model, P):
        return model.distance(P)

    def segments(self, model, A, B):
        return model.segment_distance(A, B)


class Coal:
    name = "coal BVHModelOBBRSS"

    def __init__(self):
        import coal

        self.coal = coal

    def build(self, V, F):
        m = self.coal.BVHModelOBBRSS()
        m.beginModel(len(F), len(V))
        m.addVertices(V)
        m.addTriangles(F.astype(np.int64))
        m.endModel()
        return m

    def points(self, model, P):
        coal = self.coal
        req, res, eye, ball = coal.DistanceRequest(), coal.DistanceResult(), coal.Transform3s(), coal.Sphere(0.0)
        out = np.empty(len(P))
        for k, p in enumerate(P):
            tf = coal.Transform3s()
            tf.setTranslation(p)
            res.clear()                                  # a result keeps the least distance it has seen
            out[k] = coal.distance(model, eye, ball, tf, req, res)
        return out

    def segments(self, model, A, B):
        coal = self.coal
        req, res, eye = coal.DistanceRequest(), coal.DistanceResult(), coal.Transform3s()
        out = np.empty(len(A))
        for k in range(len(A)):
            c, R, L = _frame(A[k], B[k])
            res.clear()
            out[k] = coal.distance(model, eye, coal.Capsule(0.0, L), coal.Transform3s(R, c), req, res)
        return np.maximum(out, 0.0)                      # negative: penetration depth of a crossing segment


class Fcl:
    name = "python-fcl BVHModel"

    def __init__(self):
        import fcl

        self.fcl = fcl

    def build(self, V, F):
        fcl = self.fcl
        m = fcl.BVHModel()
        m.beginModel(len(V), len(F))
        m.addSubModel(V, F)
        m.endModel()
        return fcl.CollisionObject(m, fcl.Transform())

    def points(self, model, P):
        fcl = self.fcl
        req, out = fcl.DistanceRequest(), np.empty(len(P))
        for k, p in enumerate(P):
            out[k] = fcl.distance(model, fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform(p)), req,
                                  fcl.DistanceResult())
        return out

    def segments(self, model, A, B):
        fcl = self.fcl
        req, out = fcl.DistanceRequest(), np.empty(len(A))
        for k in range(len(A)):
            c, R, L = _frame(A[k], B[k])
            out[k] = fcl.distance(model, fcl.CollisionObject(fcl.Capsule(0.0, L), fcl.Transform(R, c)), req,
                                  fcl.DistanceResult())
        return np.maximum(out, 0.0)


class Trimesh:
    name = "trimesh closest_point"

    def __init__(self):
        import trimesh

        self.trimesh = trimesh

    def build(self, V, F):
        m = self.trimesh.Trimesh(V, F, process=False)
        _ = m.triangles_tree                             # the r-tree closest_point needs (else built on first use)
        return m

    def points(self, model, P):
        return self.trimesh.proximity.closest_point(model, P)[1]

    segments = None


def _seconds(fn: Callable[..., Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def run() -> tuple[list[dict], dict]:
    V, F = cliff_tin()
    rng = np.random.default_rng(0)
    P, A, B = queries(TriangleSurface(V, F, kind="height_field"), rng)
    libs: list[Any] = [Optplan(), Coal(), Fcl(), Trimesh()]  # four unrelated classes of one shape
    models = {lib.name: lib.build(V, F) for lib in libs}
    for lib in libs:                                     # warm-up: imports, lazy structures, caches
        lib.points(models[lib.name], P[:20])
        if lib.segments:
            lib.segments(models[lib.name], A[:20], B[:20])
    times: dict[str, dict[str, list[float]]] = {lib.name: {"build": [], "points": [], "segments": []} for lib in libs}
    results: dict[str, dict[str, np.ndarray]] = {lib.name: {} for lib in libs}
    for _ in range(ROUNDS):
        for lib in libs:
            t, _model = _seconds(lambda lib=lib: lib.build(V, F))
            times[lib.name]["build"].append(t)
            t, d = _seconds(lambda lib=lib: lib.points(models[lib.name], P))
            times[lib.name]["points"].append(t)
            results[lib.name]["points"] = d
            if lib.segments:
                t, s = _seconds(lambda lib=lib: lib.segments(models[lib.name], A, B))
                times[lib.name]["segments"].append(t)
                results[lib.name]["segments"] = s
    ref = results[Optplan.name]
    med = {n: {k: statistics.median(v) if v else float("nan") for k, v in t.items()} for n, t in times.items()}
    fastest = {k: min(m[k] for m in med.values() if np.isfinite(m[k])) for k in ("build", "points", "segments")}
    rows = []
    for lib in libs:
        m, r = med[lib.name], results[lib.name]
        dp = float(np.max(np.abs(r["points"] - ref["points"])))
        ds = float(np.max(np.abs(r["segments"] - ref["segments"]))) if "segments" in r else float("nan")
        rows.append({"method": lib.name, "build_ms": m["build"] * 1e3, "build_ratio": m["build"] / fastest["build"],
                     "points_ms": m["points"] * 1e3, "points_ratio": m["points"] / fastest["points"],
                     "segments_ms": m["segments"] * 1e3, "segments_ratio": m["segments"] / fastest["segments"],
                     "max_point_diff_m": dp, "max_segment_diff_m": ds,
                     "agrees": "yes" if dp <= AGREE and (np.isnan(ds) or ds <= AGREE) else "NO"})
    facts = {"faces": len(F), "vertices": len(V), "crossing": int(np.sum(ref["segments"] == 0.0)),
             "below": int(np.sum(P[:, 2] < TriangleSurface(V, F, kind="height_field").height(P[:, :2])))}
    return rows, facts


def _fmt(x: object) -> str:
    if isinstance(x, float):
        if np.isnan(x):
            return "-"
        return f"{x:.2e}" if 0 < abs(x) < 1e-3 else f"{x:.4g}"
    return str(x)


def main() -> None:
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows, facts = run()
    keys = list(rows[0])
    lines = ["# Exact distance to a triangle surface (TIN)", "",
             machine_header(("numpy", "scipy", "coal", "python-fcl", "trimesh", "rtree")), ""]
    lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |" for r in rows]
    fast_pts = min(rows, key=lambda r: r["points_ms"])["method"]
    fast_seg = min((r for r in rows if np.isfinite(r["segments_ms"])), key=lambda r: r["segments_ms"])["method"]
    mine = rows[0]
    worst = {r["method"]: max(r["max_point_diff_m"], float(np.nan_to_num(r["max_segment_diff_m"]))) for r in rows}
    inexact = [f"{name} is off by up to {w:.1e} m" for name, w in worst.items() if w > 1e-9]
    approx = ("Beyond float rounding (1e-9 m): " + "; ".join(inexact) + " (coal's and fcl's shape-to-triangle "
              "distances run GJK to a tolerance, 1e-6 by default: approximate at that level). ") if inexact else ""
    lines += ["", f"Surface: a synthetic sea cliff on {NX} x {NY} vertices, 1 m cells, {facts['faces']:,} triangles. "
              f"{N_POINTS:,} random points within {MAX_OFFSET:g} m of it ({facts['below']} of them below it) and "
              f"{N_SEGMENTS:,} random segments from them up to {MAX_LENGTH:g} m long ({facts['crossing']} cross "
              f"it). Medians of {ROUNDS} interleaved rounds; ratios against the fastest of the column in this run. "
              f"Differences are against optplan's distances (the reference: exact, tested against brute force); "
              f"a segment crossing the surface counts as 0 (coal reports a negative penetration depth there). "
              f"\"agrees\": every distance within {AGREE:g} m. {approx}".rstrip(),
              "",
              f"Fastest for points: {fast_pts}; for segments: {fast_seg}. optplan takes "
              f"{mine['points_ratio']:.1f}x the fastest time for points and {mine['segments_ratio']:.1f}x for "
              "segments. coal and python-fcl are called once per query from Python (neither has a batch call), "
              "so their times include that overhead; optplan's are one batch call each (its compiled best-first "
              "scans, apf/obstacles/_kernels.py, loaded from Numba's cache before timing), and its segment time "
              "includes the ends' nearest-centroid bounds (a k-d tree). trimesh gives points only. "
              f"Machine load average when the run began: {load:.2f} (on {os.cpu_count()} cores)."]
    md = "\n".join(lines) + "\n"
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "mesh_distance.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()

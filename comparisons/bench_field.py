"""Benchmark: batched gradient of a 20-box 3-D sigmoid field at 10,000 points.

CasADi ``Function.map`` (plain), the same map as generated C (``Field.compiled``), and a plain vectorised numpy
evaluation of the same formula, measured in one run. Target: compiled <= 15 ms median and at least as fast as
numpy. Run: ``python -m comparisons.bench_field``; writes ``comparisons/results/field.csv`` and ``field.md``.
"""

from __future__ import annotations

import time

import numpy as np

from apf import Box, Field
from comparisons._report import median_time, write_table

N_BOXES, N_POINTS, DIM = 20, 10_000, 3


def numpy_gradient(lo: np.ndarray, hi: np.ndarray, beta: np.ndarray, gamma: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Gradient of the same field (same one-exponential-per-axis form), vectorised numpy; X (n, d) -> (n, d)."""
    c, h = (lo + hi) / 2, (hi - lo) / 2                      # (M, d)
    g = gamma[:, None]
    lim = g * h + 40.0
    zr = g[None] * (X[:, None, :] - c[None])                 # (n, M, d)
    z = np.clip(zr, -lim, lim)
    e = np.exp(z)
    a = np.exp(-g * h)[None]
    D = 1 + np.exp(-2 * g * h)[None] + a * (e + 1 / e)
    dD = a * g[None] * (e - 1 / e) * (np.abs(zr) < lim)
    Ub = beta[None] / np.prod(D, axis=-1)                     # (n, M)
    return -np.einsum("nm,nmd->nd", Ub, dD / D)


def main() -> None:
    rng = np.random.default_rng(0)
    lo = rng.uniform(0, 9, (N_BOXES, DIM))
    hi = lo + rng.uniform(0.3, 2.0, (N_BOXES, DIM))
    beta = rng.uniform(0.5, 2.0, N_BOXES)
    gamma = rng.uniform(4.0, 10.0, N_BOXES)
    field = Field([Box(lo[i], hi[i], beta[i], gamma[i]) for i in range(N_BOXES)], DIM)
    X = rng.uniform(0, 10, (N_POINTS, DIM))
    XT = np.ascontiguousarray(X.T)

    t0 = time.perf_counter()
    compiled = field.compiled("gradU", N_POINTS)
    build = time.perf_counter() - t0
    plain = field.mapped("gradU", N_POINTS)
    ref = numpy_gradient(lo, hi, beta, gamma, X)
    assert np.allclose(np.asarray(compiled(XT)).T, ref, rtol=1e-9, atol=1e-14)
    assert np.allclose(np.asarray(plain(XT)).T, ref, rtol=1e-9, atol=1e-14)

    # interleave the three so that machine noise hits them alike
    times: dict[str, list[float]] = {"casadi map": [], "casadi generated C": [], "numpy": []}
    fns = {"casadi map": lambda: plain(XT), "casadi generated C": lambda: compiled(XT),
           "numpy": lambda: numpy_gradient(lo, hi, beta, gamma, X)}
    for _ in range(5):
        for name, fn in fns.items():
            times[name].append(median_time(fn, repeats=6, warmup=1))
    med = {k: float(np.median(v)) for k, v in times.items()}
    rows = [{"method": k, "median_ms": v * 1e3, "ratio_to_numpy": v / med["numpy"]} for k, v in med.items()]
    notes = (f"Gradient of a {N_BOXES}-box {DIM}-D field at {N_POINTS:,} points; medians of 5 interleaved rounds of "
             f"6 calls. Generated C: one-off build (codegen + compile) {build:.2f} s, cached afterwards. "
             f"Target: generated C <= 15 ms and no slower than numpy.")
    print(write_table("field", rows, "Batched field gradient", notes, packages=("casadi", "numpy")))


if __name__ == "__main__":
    main()

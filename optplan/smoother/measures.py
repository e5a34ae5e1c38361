"""Measures of a polyline shared by the smoother's cost, its report and the benchmark."""

from __future__ import annotations

import numpy as np

from apf import path_length

__all__ = ["bending_energy", "path_length", "resample"]


def bending_energy(path: np.ndarray) -> float:
    """Discrete bending energy ``sum_i |p_{i+1} - 2 p_i + p_{i-1}|^2 / h^3`` of a polyline, 1/m.

    ``h`` is the mean segment length; for evenly spaced points it approximates the integral of the squared
    curvature over arc length (a corner of angle ``theta`` between two points costs about ``theta^2 / h``).
    """
    path = np.asarray(path, dtype=float)
    if len(path) < 3:
        return 0.0
    h = path_length(path) / (len(path) - 1)
    if h <= 0:
        return 0.0
    return float(np.sum(np.diff(path, n=2, axis=0) ** 2) / h ** 3)


def resample(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced by arc length along a polyline ``(m, d)`` (linear interpolation), endpoints kept."""
    path = np.asarray(path, dtype=float)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(path[:1], n, axis=0)
    keep = np.concatenate([[True], seg > 0])      # drop repeated points (zero-length segments)
    t = np.linspace(0.0, s[-1], n)
    out = np.column_stack([np.interp(t, s[keep], path[keep, k]) for k in range(path.shape[1])])
    out[0], out[-1] = path[0], path[-1]
    return out

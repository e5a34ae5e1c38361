"""Compiled (Numba): which target points each photo views, and at what GSD on the rock.

Problem
-------
Every (point, photo) pair with the point in the photo's frame (pinhole, no roll), within the incidence limit of its
normal and at the asked GSD or finer on the rock (:func:`optplan.photogrammetry.coverage.rock_gsd_m`, the module
docstring of :mod:`optplan.photogrammetry.coverage`): the views that coverage, overlaps, the lanes' speed bound and
the ground-control markers count. A survey asks it about 10 times for hundreds of photos over thousands of points
(the 300 m face: 690 x 3,395); in numpy each photo is a dozen calls over every point, 0.19 s a time.

Method
------
One loop over photos and points, the tests in the order of their cost: the depth along the axis first, then the
frame's two half-widths, then the incidence and the GSD on the rock (the Jacobian's largest singular value written
out as the numpy function computes it). Each dot product is summed in coordinate order, so a value may differ from
numpy's (whose ``@`` is BLAS's, with fused multiply-adds in another order) in its last bit; the tests compare the two.
The pairs come out by photo, then by point, as the numpy loop gave them.
"""

from __future__ import annotations

import math

import numpy as np

from apf._jit import compiled

__all__ = ["views", "Cameras", "Limits"]

Cameras = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""The photos' positions, unit optical axes, image right and image up, each ``(k, 3)`` float64 (writable: Numba
compiles read-only arrays apart)."""
Limits = tuple[float, float, float, float, float, float]
"""The frame's half tangents (across, along the image's up), the cosine of the incidence limit, the GSD asked (m/px),
the focal length (m) and the pixel pitch (mm)."""


@compiled()
def views(P: np.ndarray, N: np.ndarray, cameras: Cameras, limits: Limits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The views of the points ``P`` ``(n, 3)`` (unit outward normals ``N``) from ``cameras`` (:data:`Cameras`) within
    ``limits`` (:data:`Limits`): point index, photo index and GSD on the rock (m/px) of every pair in frame, within
    the incidence limit and at the GSD or finer."""
    C, axis, right, up = cameras
    th, tv, cos_max, gsd_m, focal_m, pitch_mm = limits
    cap = max(1024, 4 * len(C))
    pi, ki, g = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
    m = 0
    for k in range(len(C)):
        c0, c1, c2 = C[k, 0], C[k, 1], C[k, 2]
        a0, a1, a2 = axis[k, 0], axis[k, 1], axis[k, 2]
        r0, r1, r2 = right[k, 0], right[k, 1], right[k, 2]
        u0, u1, u2 = up[k, 0], up[k, 1], up[k, 2]
        for i in range(len(P)):
            v0, v1, v2 = P[i, 0] - c0, P[i, 1] - c1, P[i, 2] - c2
            z = v0 * a0 + v1 * a1 + v2 * a2
            if not z > 0:
                continue
            if abs(v0 * r0 + v1 * r1 + v2 * r2) > z * th or abs(v0 * u0 + v1 * u1 + v2 * u2) > z * tv:
                continue
            n0, n1, n2 = N[i, 0], N[i, 1], N[i, 2]
            h = -(v0 * n0 + v1 * n1 + v2 * n2)  # the camera's height over the tangent plane
            if not h >= cos_max * math.sqrt(v0 * v0 + v1 * v1 + v2 * v2):
                continue
            d0, d1, d2 = focal_m * v0 / z, focal_m * v1 / z, focal_m * v2 / z  # the ray, scaled to depth f
            s = -(d0 * n0 + d1 * n1 + d2 * n2)
            if not (s > 0 and h > 0):
                continue
            lam = h / s
            wr, wu = (n0 * r0 + n1 * r1 + n2 * r2) / s, (n0 * u0 + n1 * u1 + n2 * u2) / s
            x0, x1, x2 = lam * (r0 + d0 * wr), lam * (r1 + d1 * wr), lam * (r2 + d2 * wr)
            y0, y1, y2 = lam * (u0 + d0 * wu), lam * (u1 + d1 * wu), lam * (u2 + d2 * wu)
            a, b, c = x0 * x0 + x1 * x1 + x2 * x2, x0 * y0 + x1 * y1 + x2 * y2, y0 * y0 + y1 * y1 + y2 * y2
            gsd = math.sqrt((a + c) / 2 + math.sqrt(((a - c) / 2) ** 2 + b * b)) * pitch_mm / 1000.0
            if not gsd <= gsd_m:  # nan and inf included
                continue
            if m == cap:
                cap *= 2
                pi, ki, g = _grown(pi, cap), _grown(ki, cap), _grown(g, cap)
            pi[m], ki[m], g[m] = i, k, gsd
            m += 1
    return pi[:m].copy(), ki[:m].copy(), g[:m].copy()


@compiled(inline=True)
def _grown(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, a.dtype)
    out[: len(a)] = a
    return out

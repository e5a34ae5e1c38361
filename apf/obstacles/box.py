"""Axis-aligned boxes: the paper's obstacle.

Field (the paper's equation 1, unchanged): for a box with faces ``lo_k, hi_k``

    U_box(p) = beta * prod_k sigma(gamma (p_k - lo_k)) * sigma(gamma (hi_k - p_k)),   sigma(s) = 1 / (1 + e^-s).

With centre ``c_k`` and half-width ``h_k`` one axis' factor is, exactly,
``1 / (1 + e^(-2 gamma h_k) + 2 e^(-gamma h_k) cosh(gamma (p_k - c_k)))``: one exponential per axis instead of two,
and no ``inf / inf`` in the derivatives far from the box (the argument of ``cosh`` is clamped where the factor is
below 1e-17, where the clamp changes nothing that a float can hold).

Safe zone: ``box.inflated(c)`` is the box grown by ``c`` on every side (it holds every point within ``c`` of the
box). Inside a grown box each axis factor is at least ``sigma(0) sigma(gamma w_k) = sigma(gamma w_k) / 2`` (``w_k``
the grown width), so its term is at least the corner value ``beta prod_k sigma(gamma w_k) / 2``
(:meth:`Box.least_inside_level`; the proof in full is in ``apf/clearance.py``).

Geometry: exact signed point and segment distances (:mod:`apf.geometry`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from apf import geometry
from apf._types import FloatArray
from apf._validate import check_ordered, frozen_vector, number, positive, vector
from apf.errors import SceneError
from apf.obstacles.base import Obstacle, ParseContext

__all__ = ["Box", "box_slots", "corners", "slot_field", "slot_values", "far_bound"]

DEFAULT_BETA = 1.0
DEFAULT_GAMMA = 6.0
_CLAMP = 40.0  # beyond gamma*h + 40 an axis factor is below 2 e^-40: clamping there changes nothing visible


@dataclass(frozen=True)
class Box(Obstacle):
    """An axis-aligned box obstacle with its own field parameters.

    Attributes
    ----------
    lo, hi : numpy.ndarray
        Lower and upper corner, metres, shape ``(d,)``, ``lo < hi`` on every axis.
    beta : float
        Peak height of the sigmoid field of this box (dimensionless, > 0).
    gamma : float
        Steepness of the sigmoid field, 1/m (> 0).
    """

    lo: np.ndarray
    hi: np.ndarray
    beta: float = DEFAULT_BETA
    gamma: float = DEFAULT_GAMMA

    kind: ClassVar[str] = "box"
    prism: ClassVar[bool] = True
    keys: ClassVar[frozenset[str]] = frozenset({"type", "min", "max", "center", "size", "beta", "gamma", "name"})

    def __post_init__(self) -> None:
        """Validate, and keep read-only copies of the corners (an edit in place raises ``ValueError``).

        Raises
        ------
        SceneError
            With source ``"<box>"`` and key ``min``, ``max``, ``beta`` or ``gamma``.
        """
        lo = frozen_vector(self.lo, None, "<box>", "min")
        hi = frozen_vector(self.hi, lo.size, "<box>", "max")
        check_ordered(lo, hi, "<box>", "min", "max")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "beta", positive(self.beta, "<box>", "beta"))
        object.__setattr__(self, "gamma", positive(self.gamma, "<box>", "gamma"))

    def __hash__(self) -> int:
        return hash((self.lo.tobytes(), self.hi.tobytes(), self.beta, self.gamma))

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Box) and np.array_equal(self.lo, other.lo) and np.array_equal(self.hi, other.hi)
                and self.beta == other.beta and self.gamma == other.gamma)

    @property
    def center(self) -> np.ndarray:
        c: FloatArray = (self.lo + self.hi) / 2
        return c

    @property
    def size(self) -> np.ndarray:
        s: FloatArray = self.hi - self.lo
        return s

    # -- scene file ---------------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], ctx: ParseContext) -> Box:
        """``{type: box, min, max}`` or ``{type: box, center, size}``, with optional ``beta``/``gamma``."""
        key, d, source = ctx.key, ctx.dimension, ctx.source
        if {"min", "max"} <= set(raw) and not {"center", "size"} & set(raw):
            lo = vector(raw["min"], d, source, f"{key}.min")
            hi = vector(raw["max"], d, source, f"{key}.max")
        elif {"center", "size"} <= set(raw) and not {"min", "max"} & set(raw):
            center = vector(raw["center"], d, source, f"{key}.center")
            size = vector(raw["size"], d, source, f"{key}.size")
            if np.any(size <= 0):
                raise SceneError(source, f"{key}.size", size.tolist(), "every size must be > 0 metres")
            lo, hi = center - size / 2, center + size / 2
        else:
            raise SceneError(source, key, dict(raw), "give either min and max, or center and size")
        try:
            return cls(lo, hi, number(raw.get("beta", ctx.beta), source, f"{key}.beta"),
                       number(raw.get("gamma", ctx.gamma), source, f"{key}.gamma"))
        except SceneError as e:  # the box's own checks, named in the file's terms
            problem = e.problem.replace("than min", f"than {key}.min")
            raise SceneError(source, f"{key}.{e.key}", e.value, problem) from e

    def to_dict(self) -> dict[str, Any]:
        return {"type": "box", "min": self.lo.tolist(), "max": self.hi.tolist(), "beta": self.beta,
                "gamma": self.gamma}

    # -- geometry -------------------------------------------------------------------------------------------------
    @property
    def dimension(self) -> int:
        return int(self.lo.size)

    @property
    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo, self.hi

    @classmethod
    def distance(cls, items: Sequence[Box], points: np.ndarray) -> np.ndarray:
        lo, hi = corners(items)
        return geometry.nearest_box_distance(points, lo, hi)

    @classmethod
    def segment_distance(cls, items: Sequence[Box], a: np.ndarray, b: np.ndarray) -> np.ndarray:
        lo, hi = corners(items)
        return geometry.nearest_segment_box_distance(a, b, lo, hi)

    @classmethod
    def paired_segment_distance(cls, items: Sequence[Box], which: np.ndarray, a: np.ndarray,
                                b: np.ndarray) -> np.ndarray:
        lo, hi = corners(items)
        return geometry.paired_segment_box_gap(a, b, lo[which], hi[which])

    # -- field --------------------------------------------------------------------------------------------------
    @classmethod
    def field_terms(cls, items: Sequence[Box], p: Any) -> Any:
        import casadi as ca

        if not items:
            return ca.SX(0)
        lo, hi = (a.T for a in corners(items))                 # (d, M)
        d, M = lo.shape
        gamma = np.tile([b.gamma for b in items], (d, 1))      # (d, M)
        beta = np.array([b.beta for b in items])
        c, h = (lo + hi) / 2, (hi - lo) / 2
        gh = gamma * h
        lim = gh + _CLAMP
        z = ca.fmin(ca.fmax(ca.DM(gamma) * (ca.repmat(p, 1, M) - c), -lim), lim)
        e = ca.exp(z)
        denom = 1 + ca.DM(np.exp(-2 * gh)) + ca.DM(np.exp(-gh)) * (e + 1 / e)   # (d, M): 1 / (one axis' two sigmoids)
        prod = denom[0, :]
        for k in range(1, d):
            prod = prod * denom[k, :]
        return ca.sum2(ca.DM(beta).T / prod)

    def inflated(self, margin: float) -> Box:
        """The box grown by ``margin`` metres on every side (same field parameters)."""
        return Box(self.lo - margin, self.hi + margin, self.beta, self.gamma)

    def least_inside_level(self) -> float:
        """The least value of the box's field term over the closed box: its value at a corner,
        ``beta * prod_k sigma(gamma w_k) / 2``."""
        s = 0.5 * (1.0 + np.tanh(0.5 * self.gamma * self.size))
        return float(self.beta * np.prod(0.5 * s))

    @classmethod
    def planes(cls, items: Sequence[Box], a: np.ndarray, b: np.ndarray, clearance: float, max_planes: int,
               reach: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """Half-spaces ``n . p >= e`` around each segment ``a_i b_i`` that keep ``clearance`` from the boxes.

        For each box within ``clearance + reach`` of the segment (the nearest ``max_planes``), with ``q`` the point
        of the segment closest to the box (convex one-dimensional search) and ``r`` its projection onto the box,
        the plane ``n . p >= n . r + clearance``, ``n = (q - r)/|q - r|``, contains the segment when the segment
        keeps the clearance, and every point on its side is at least ``clearance`` from the box (the box lies in
        ``n . p <= n . r``).
        """
        S, d = a.shape
        lo, hi = corners(items)
        if lo.shape[0] and S:     # only a box within clearance + reach of some segment's bounding box can be near it
            gap_lo = np.maximum(lo[None] - np.maximum(a, b)[:, None], np.minimum(a, b)[:, None] - hi[None])
            keep = np.any(np.sum(np.maximum(gap_lo, 0.0) ** 2, axis=-1) < (clearance + reach) ** 2, axis=0)
            lo, hi = lo[keep], hi[keep]
        if lo.shape[0] == 0:
            return [(np.zeros((0, d)), np.zeros(0)) for _ in range(S)]
        A, V = a[:, None, :], (b - a)[:, None, :]
        L, H = lo[None], hi[None]

        def dist(t: FloatArray) -> FloatArray:  # (S, M): distance from a + t v to each box, convex in t outside the box
            p = A + t[..., None] * V
            gaps: FloatArray = np.linalg.norm(p - np.clip(p, L, H), axis=-1)
            return gaps

        t0, t1 = np.zeros((S, len(lo))), np.ones((S, len(lo)))
        gr = (math.sqrt(5) - 1) / 2
        for _ in range(60):   # golden-section search, interval shrinks to 0.618^60 ~ 3e-13
            m1, m2 = t1 - gr * (t1 - t0), t0 + gr * (t1 - t0)
            left = dist(m1) < dist(m2)
            t1 = np.where(left, m2, t1)
            t0 = np.where(left, t0, m1)
        t = 0.5 * (t0 + t1)
        q = A + t[..., None] * V
        r = np.clip(q, L, H)
        gap = np.linalg.norm(q - r, axis=-1)
        out = []
        for i in range(S):
            near = np.nonzero(gap[i] < clearance + reach)[0]
            near = near[np.argsort(gap[i, near])][:max_planes]
            near = near[gap[i, near] > 1e-9]
            nrm = (q[i, near] - r[i, near]) / gap[i, near, None]
            out.append((nrm, np.sum(nrm * r[i, near], axis=1) + clearance))
        return out

    # -- pictures, RotorPy, check ---------------------------------------------------------------------------------
    def outlines(self, axes: tuple[int, int]) -> list[np.ndarray]:
        (x0, y0), (x1, y1) = self.lo[list(axes)], self.hi[list(axes)]
        return [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]

    def faces(self) -> list[np.ndarray]:
        if self.dimension == 2:
            return [np.column_stack([self.outlines((0, 1))[0], np.zeros(4)])]
        (x0, y0, z0), (x1, y1, z1) = self.lo, self.hi
        c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                      [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
        idx = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
        return [c[i] for i in idx]

    def blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(self.lo, self.hi)]

    def describe(self) -> dict[str, Any]:
        return {"type": "box", "min": self.lo.tolist(), "max": self.hi.tolist()}


_CORNERS: dict[int, tuple[Sequence[Box], np.ndarray, np.ndarray]] = {}


def corners(items: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    """The boxes' corners stacked, ``(M, d)`` each (kept for the last few groups asked for)."""
    hit = _CORNERS.get(id(items))
    if hit is not None and hit[0] is items:
        return hit[1], hit[2]
    d = items[0].dimension if items else 0
    lo = np.array([b.lo for b in items], dtype=float).reshape(len(items), d)
    hi = np.array([b.hi for b in items], dtype=float).reshape(len(items), d)
    lo.setflags(write=False)
    hi.setflags(write=False)
    if isinstance(items, tuple):
        if len(_CORNERS) >= 16:
            _CORNERS.pop(next(iter(_CORNERS)))
        _CORNERS[id(items)] = (items, lo, hi)
    return lo, hi


def box_slots(items: Sequence[Box], dimension: int, count: int) -> np.ndarray:
    """The boxes as ``count`` columns of :func:`slot_field`'s parameters, ``(3 d + 2, count)``: per box its centre
    ``c`` (d), ``gamma``, the clamp ``gamma h + 40`` (d, ``h`` the half sizes), ``exp(-gamma h)`` (d) and
    ``beta``; the columns beyond the boxes are empty slots (``beta = 0``: no field)."""
    d = dimension
    out = np.zeros((3 * d + 2, count))
    out[d, :] = 1.0
    out[d + 1:2 * d + 1, :] = 1.0
    if items:
        lo, hi = corners(items)
        gamma = np.array([b.gamma for b in items])
        gh = gamma[:, None] * (hi - lo) / 2
        n = len(items)
        out[:d, :n] = ((lo + hi) / 2).T
        out[d, :n] = gamma
        out[d + 1:2 * d + 1, :n] = (gh + _CLAMP).T
        out[2 * d + 1:3 * d + 1, :n] = np.exp(-gh).T
        out[3 * d + 1, :n] = [b.beta for b in items]
    return out


def slot_field(p: Any, slots: Any) -> Any:
    """The field at ``p`` (``d``) of the boxes given as parameters (:func:`box_slots`' ``(3 d + 2, K)``): the
    same expression as :meth:`Box.field_terms`, its box numbers symbolic, so one program serves any boxes."""
    import casadi as ca

    d = p.shape[0]
    K = slots.shape[1]
    c, gamma, lim, a, beta = (slots[:d, :], slots[d, :], slots[d + 1:2 * d + 1, :], slots[2 * d + 1:3 * d + 1, :],
                              slots[3 * d + 1, :])
    z = ca.fmin(ca.fmax(ca.repmat(gamma, d, 1) * (ca.repmat(p, 1, K) - c), -lim), lim)
    e = ca.exp(z)
    denom = 1 + a * a + a * (e + 1 / e)
    prod = denom[0, :]
    for k in range(1, d):
        prod = prod * denom[k, :]
    return ca.sum2(beta / prod)


def slot_values(points: np.ndarray, columns: np.ndarray, pairs: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """:func:`slot_field` in numpy for pairs: the field term of box ``j[k]`` (a column of :func:`box_slots`'
    ``columns``) at point ``i[k]``, ``(len(i),)``."""
    i, j = pairs
    P = np.atleast_2d(np.asarray(points, dtype=float))
    d = P.shape[1]
    c, gamma, lim = columns[:d, j].T, columns[d, j], columns[d + 1:2 * d + 1, j].T
    a, beta = columns[2 * d + 1:3 * d + 1, j].T, columns[3 * d + 1, j]
    z = np.clip(gamma[:, None] * (P[i] - c), -lim, lim)
    e = np.exp(z)
    denom = 1 + a * a + a * (e + 1 / e)
    values: np.ndarray = beta / np.prod(denom, axis=1)
    return values


def far_bound(items: Sequence[Box], points: np.ndarray, reach: float,
              pairs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """For each of ``points`` (``(n, d)``), an upper bound of each box's field term anywhere within ``reach``
    (max norm) of the point, ``(n, len(items))``; with ``pairs = (i, j)`` (index arrays) only of box ``j[k]`` at
    point ``i[k]``, ``(len(i),)``. The bound is ``beta sigma(-gamma (delta - reach))``, ``delta`` the point's largest
    overshoot of the box along an axis (the term is a product of sigmoids each at most 1, one of them
    ``sigma(-gamma delta)``, its argument clamped as the field clamps it); ``beta`` where the reach meets the
    box."""
    lo, hi = corners(items)
    P = np.atleast_2d(np.asarray(points, dtype=float))
    gamma = np.array([b.gamma for b in items])
    beta = np.array([b.beta for b in items])
    if pairs is None:
        over = np.maximum(lo[None] - P[:, None], P[:, None] - hi[None]).max(axis=2) - reach      # (n, M)
    else:
        i, j = pairs
        over = np.maximum(lo[j] - P[i], P[i] - hi[j]).max(axis=1) - reach
        gamma, beta = gamma[j], beta[j]
    # the field clamps each axis' argument at gamma h + 40 (Box.field_terms): no term falls below about e^-40 beta
    bound: np.ndarray = beta / (1.0 + np.exp(np.minimum(gamma * np.maximum(over, 0.0), _CLAMP)))
    return np.where(over <= 0, beta, bound)

"""Vertical cylinders: pylons, masts, trees (in 2-D scenes: discs).

Scene file: ``{type: cylinder, center: [x, y], radius: r, z: [z0, z1]}`` (``z`` only in 3-D), optional ``beta``,
``gamma``.

Field: a sigmoid of the radial distance in a form that is smooth on the axis, times the box's axis factor in z:

    U_cyl(p) = beta * sigma(gamma (R^2 - rho^2) / (2 R)) * sigma(gamma (z - z0)) * sigma(gamma (z1 - z)),

with ``rho`` the horizontal distance from the axis. ``(R^2 - rho^2) / (2 R) = (R - rho) (R + rho) / (2 R)`` equals
``R - rho`` at the surface to first order and is a polynomial, so the term has exact derivatives everywhere (no
square root at the axis). The sigmoid's argument is clamped below at -40 (the term is then below 5e-18).

Safe zone: ``cyl.inflated(c)`` is the cylinder of radius ``R + c`` over ``[z0 - c, z1 + c]``; it holds every point
within ``c`` of the cylinder (the Minkowski sum of the cylinder and a ball of radius ``c`` lies inside it). Inside
it ``rho <= R + c`` makes the radial factor at least ``sigma(0) = 1/2``, and the z factor is at least
``sigma(gamma w) / 2`` (``w`` the inflated height, as for a box's axis), so the term is at least
``beta sigma(gamma w) / 4`` (``beta / 2`` for a disc): :meth:`Cylinder.least_inside_level`. With ``u_safe`` below
that, ``U(p) <= u_safe`` puts ``p`` outside the inflated cylinder: farther than ``c`` from the cylinder.

Geometry: the signed distance to a capped cylinder is exact in closed form (radial excess ``r = rho - R`` and axial
excess ``a = max(z0 - z, z - z1)``: ``sqrt(max(r, 0)^2 + max(a, 0)^2)`` outside, ``max(r, a)`` inside). It is convex
along a segment (the cylinder is convex), so the least value along a segment is found by golden-section search;
the returned value is the least of the evaluated values less ``L * w`` (``L`` the segment's length, ``w`` the final
bracket width, the distance being 1-Lipschitz), a certified lower bound within 1e-9 m of the exact one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from apf import geometry
from apf._types import FloatArray, IntArray
from apf._validate import number, positive, vector
from apf.errors import SceneError
from apf.obstacles.base import Obstacle, ParseContext

__all__ = ["Cylinder"]

_GOLDEN_STEPS = 48   # bracket 0.618^48 ~ 1e-10 of the segment
_SIDES = 48          # polygon sides of the pictures
_DENSE_PAIRS = 4096  # up to this many (point, cylinder) pairs, distances are taken densely


@dataclass(frozen=True)
class Cylinder(Obstacle):
    """A vertical cylinder (a disc in 2-D).

    Attributes
    ----------
    center : numpy.ndarray
        The axis' ``(x, y)``, metres.
    radius : float
        Metres, > 0.
    z : tuple of float or None
        ``(z0, z1)``, bottom and top, metres (``None`` in 2-D).
    beta, gamma : float
        Field peak (> 0) and steepness (1/m, > 0).
    """

    center: np.ndarray
    radius: float
    z: tuple[float, float] | None = None
    beta: float = 1.0
    gamma: float = 6.0

    kind: ClassVar[str] = "cylinder"
    prism: ClassVar[bool] = True
    keys: ClassVar[frozenset[str]] = frozenset({"type", "center", "radius", "z", "beta", "gamma", "name"})

    def __post_init__(self) -> None:
        c = np.array(self.center, dtype=float).reshape(-1)
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise SceneError("<cylinder>", "center", self.center, "expected [x, y], finite metres")
        c.setflags(write=False)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", positive(self.radius, "<cylinder>", "radius"))
        if self.z is not None:
            z0, z1 = (number(v, "<cylinder>", "z") for v in self.z)
            if not z0 < z1:
                raise SceneError("<cylinder>", "z", list(self.z), "expected [bottom, top] with bottom < top")
            object.__setattr__(self, "z", (z0, z1))
        object.__setattr__(self, "beta", positive(self.beta, "<cylinder>", "beta"))
        object.__setattr__(self, "gamma", positive(self.gamma, "<cylinder>", "gamma"))

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Cylinder) and np.array_equal(self.center, other.center)
                and (self.radius, self.z, self.beta, self.gamma) == (other.radius, other.z, other.beta, other.gamma))

    def __hash__(self) -> int:
        return hash((self.center.tobytes(), self.radius, self.z, self.beta, self.gamma))

    # -- scene file ---------------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], ctx: ParseContext) -> Cylinder:
        key, source = ctx.key, ctx.source
        for k in ("center", "radius"):
            if k not in raw:
                raise SceneError(source, f"{key}.{k}", None, "is required for a cylinder")
        center = vector(raw["center"], 2, source, f"{key}.center")
        radius = number(raw["radius"], source, f"{key}.radius")
        if radius <= 0:
            raise SceneError(source, f"{key}.radius", raw["radius"], "must be > 0 metres")
        z = None
        if ctx.dimension == 3:
            if "z" not in raw:
                raise SceneError(source, f"{key}.z", None, "is required in 3-D: [bottom, top] in metres")
            z0, z1 = vector(raw["z"], 2, source, f"{key}.z")
            if not z0 < z1:
                raise SceneError(source, f"{key}.z", raw["z"], "expected [bottom, top] with bottom < top")
            z = (float(z0), float(z1))
        elif "z" in raw:
            raise SceneError(source, f"{key}.z", raw["z"], "a 2-D scene's cylinder is a disc: leave z out")
        beta = positive(raw.get("beta", ctx.beta), source, f"{key}.beta")
        gamma = positive(raw.get("gamma", ctx.gamma), source, f"{key}.gamma")
        return cls(center, radius, z, beta, gamma)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "cylinder", "center": self.center.tolist(), "radius": self.radius}
        if self.z is not None:
            out["z"] = list(self.z)
        return {**out, "beta": self.beta, "gamma": self.gamma}

    # -- geometry -------------------------------------------------------------------------------------------------
    @property
    def dimension(self) -> int:
        return 2 if self.z is None else 3

    @property
    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.center - self.radius, self.center + self.radius
        if self.z is not None:
            lo, hi = np.append(lo, self.z[0]), np.append(hi, self.z[1])
        return lo, hi

    @classmethod
    def distance(cls, items: Sequence[Cylinder], points: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(np.asarray(points, dtype=float))
        C, R, Z0, Z1, lo, hi = _pack(items)
        if len(P) * len(items) <= _DENSE_PAIRS:          # a few points: every pair at once
            least: FloatArray = _signed(P[:, None], C[None], R[None], Z0[None], Z1[None]).min(axis=1, initial=np.inf)
            return least
        return geometry._nearest(P, np.zeros(len(P)), lo, hi,
                                 lambda i, j: _signed(P[i], C[j], R[j], Z0[j], Z1[j]), 4 * P.shape[1])

    @classmethod
    def segment_distance(cls, items: Sequence[Cylinder], a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
        C, R, Z0, Z1, lo, hi = _pack(items)

        def pairs(i: IntArray, j: IntArray) -> FloatArray:
            A, V = a[i], b[i] - a[i]                                   # (.., 1, d) against (.., k) cylinders

            def f(t: FloatArray) -> FloatArray:
                return _signed(A + t[..., None] * V, C[j], R[j], Z0[j], Z1[j])

            shape = np.broadcast_shapes(i.shape, j.shape)
            return _golden_min(f, shape, np.linalg.norm(V, axis=-1))

        return geometry._nearest(0.5 * (a + b), 0.5 * np.linalg.norm(b - a, axis=1), lo, hi, pairs,
                                 24 * _GOLDEN_STEPS * a.shape[1])

    # -- field --------------------------------------------------------------------------------------------------
    @classmethod
    def field_terms(cls, items: Sequence[Cylinder], p: Any) -> Any:
        import casadi as ca

        total = ca.SX(0)
        for o in items:
            dx, dy = p[0] - float(o.center[0]), p[1] - float(o.center[1])
            R = o.radius
            s = ca.fmax(o.gamma * (R * R - dx * dx - dy * dy) / (2 * R), -40.0)
            term = o.beta / (1 + ca.exp(-s))
            if o.z is not None:
                c, h = 0.5 * (o.z[0] + o.z[1]), 0.5 * (o.z[1] - o.z[0])
                gh = o.gamma * h
                zz = ca.fmin(ca.fmax(o.gamma * (p[2] - c), -(gh + 40.0)), gh + 40.0)
                e = ca.exp(zz)
                term = term / (1 + np.exp(-2 * gh) + np.exp(-gh) * (e + 1 / e))
            total = total + term
        return total

    def inflated(self, margin: float) -> Cylinder:
        z = None if self.z is None else (self.z[0] - margin, self.z[1] + margin)
        return Cylinder(self.center, self.radius + margin, z, self.beta, self.gamma)

    def least_inside_level(self) -> float:
        if self.z is None:
            return 0.5 * self.beta
        w = self.z[1] - self.z[0]
        return float(0.25 * self.beta * (0.5 * (1.0 + np.tanh(0.5 * self.gamma * w))))

    # -- pictures, RotorPy, check ---------------------------------------------------------------------------------
    def outlines(self, axes: tuple[int, int]) -> list[np.ndarray]:
        if tuple(axes) == (0, 1):
            t = np.linspace(0.0, 2 * np.pi, _SIDES, endpoint=False)
            return [self.center + self.radius * np.column_stack([np.cos(t), np.sin(t)])]
        lo, hi = self.bounding_box
        (x0, y0), (x1, y1) = lo[list(axes)], hi[list(axes)]
        return [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]

    def faces(self) -> list[np.ndarray]:
        z0, z1 = self.z if self.z is not None else (0.0, 0.0)
        ring = self.outlines((0, 1))[0]
        nxt = np.roll(ring, -1, axis=0)
        sides = [np.array([[*p, z0], [*q, z0], [*q, z1], [*p, z1]]) for p, q in zip(ring, nxt, strict=True)]
        caps = [np.column_stack([ring, np.full(len(ring), z)]) for z in (z0, z1)]
        return (sides if self.z is not None else []) + caps

    def blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The square inscribed in the disc, over the cylinder's height (inside the cylinder)."""
        half = self.radius / np.sqrt(2.0)
        lo, hi = self.center - half, self.center + half
        if self.z is not None:
            lo, hi = np.append(lo, self.z[0]), np.append(hi, self.z[1])
        return [(lo, hi)]

    def describe(self) -> dict[str, Any]:
        out = {"type": "cylinder", "center": self.center.tolist(), "radius": self.radius}
        return {**out, "z": list(self.z)} if self.z is not None else out


_PACKED: dict[int, tuple[Sequence[Cylinder], tuple[np.ndarray, ...]]] = {}


def _pack(items: Sequence[Cylinder]) -> tuple[np.ndarray, ...]:
    """Centres ``(M, 2)``, radii, bottoms and tops ``(M,)`` (a disc spans all z) and bounding boxes ``(M, d)`` (kept
    for the last few groups asked for)."""
    hit = _PACKED.get(id(items))
    if hit is not None and hit[0] is items:
        return hit[1]
    packed = _packed(items)
    if isinstance(items, tuple):
        if len(_PACKED) >= 16:
            _PACKED.pop(next(iter(_PACKED)))
        _PACKED[id(items)] = (items, packed)
    return packed


def _packed(items: Sequence[Cylinder]) -> tuple[np.ndarray, ...]:
    C = np.array([o.center for o in items], dtype=float).reshape(-1, 2)
    R = np.array([o.radius for o in items], dtype=float)
    Z0 = np.array([o.z[0] if o.z else -np.inf for o in items], dtype=float)
    Z1 = np.array([o.z[1] if o.z else np.inf for o in items], dtype=float)
    boxes = [o.bounding_box for o in items]
    d = boxes[0][0].size if boxes else 2
    lo = np.array([b[0] for b in boxes], dtype=float).reshape(-1, d)
    hi = np.array([b[1] for b in boxes], dtype=float).reshape(-1, d)
    return C, R, Z0, Z1, lo, hi


def _signed(P: np.ndarray, c: np.ndarray, r: np.ndarray, z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """Signed distance of points ``P (..., d)`` to cylinders (arrays broadcast over the leading axes)."""
    radial: FloatArray = np.hypot(P[..., 0] - c[..., 0], P[..., 1] - c[..., 1]) - r
    if P.shape[-1] == 2:
        return radial
    with np.errstate(invalid="ignore"):
        axial = np.maximum(z0 - P[..., 2], P[..., 2] - z1)
    outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
    signed: FloatArray = np.where((radial > 0) | (axial > 0), outside, np.maximum(radial, axial))
    return signed


def _golden_min(f: Callable[[FloatArray], FloatArray], shape: tuple[int, ...], length: np.ndarray) -> np.ndarray:
    """A certified lower bound (within ``length * 0.618^steps``) of the least value over ``t in [0, 1]`` of the
    convex, ``length``-Lipschitz functions ``f(t)`` (``t`` of ``shape``), by golden-section search."""
    gr = (np.sqrt(5.0) - 1.0) / 2.0
    t0, t1 = np.zeros(shape), np.ones(shape)
    m1, m2 = t1 - gr * (t1 - t0), t0 + gr * (t1 - t0)
    f1, f2 = f(m1), f(m2)
    best = np.minimum(np.minimum(f(t0), f(t1)), np.minimum(f1, f2))
    for _ in range(_GOLDEN_STEPS):
        left = f1 < f2                     # the least value lies in [t0, m2]: keep m1 as the new m2
        t1, t0 = np.where(left, m2, t1), np.where(left, t0, m1)
        new = np.where(left, t1 - gr * (t1 - t0), t0 + gr * (t1 - t0))
        fn = f(new)
        m1, m2 = np.where(left, new, m2), np.where(left, m1, new)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        best = np.minimum(best, fn)
    bound: FloatArray = best - np.broadcast_to(length, shape) * (t1 - t0)
    return bound

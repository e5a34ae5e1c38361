"""The obstacle protocol: what every obstacle type gives, in one place.

A type is a subclass of :class:`Obstacle` in its own module of :mod:`apf.obstacles`, registered in
``apf/obstacles/__init__.py`` (``TYPES``). Everything else (the scene file, the field, the safe zone, the exact
geometry that judges every stage, the plots, the RotorPy world, ``optplan check``) reaches the type only through
this protocol, so a new type touches ``apf/obstacles/`` alone.

What a type gives
-----------------
- **Its field** (:meth:`Obstacle.field_terms`): a CasADi SX expression of a symbolic point, the sum of the terms of
  several obstacles of the type (boxes: the paper's sigmoid; other types: a sigmoid of a smooth distance), so that
  every stage takes exact derivatives of the same expression.
- **Its safe-zone inflation with the proof** (:meth:`Obstacle.inflated`, :meth:`Obstacle.least_inside_level`):
  ``o.inflated(c)`` is an obstacle whose field term is at least ``o.inflated(c).least_inside_level()`` at every
  point within ``c`` metres of ``o`` (inside it included). The field is a sum of non-negative terms, so with
  ``u_safe < min least_inside_level`` over the scene, ``U(p) <= u_safe`` puts ``p`` farther than ``c`` from every
  obstacle (:mod:`apf.clearance`). Each type's module docstring proves its bound.
- **Exact geometry** (:meth:`Obstacle.distance`, :meth:`Obstacle.segment_distance`): the signed Euclidean distance
  from points to the nearest obstacle of a group (negative inside, where the type has an inside), and the least
  signed distance along segments. The segment distance is exact wherever it is >= 0; where a segment reaches
  the obstacle it is <= 0 (a type may then return any certified value <= 0).
- **A bounding box** (:attr:`Obstacle.bounding_box`), used to certify quickly what is far from the obstacle.
- **Its pictures and its RotorPy blocks** (:meth:`Obstacle.outlines`, :meth:`Obstacle.faces`,
  :meth:`Obstacle.blocks`) and **its summary** for ``optplan check`` (:meth:`Obstacle.describe`).
- **Its scene-file form** (:meth:`Obstacle.from_dict`, :meth:`Obstacle.to_dict`), errors as
  :class:`~apf.errors.SceneError` naming the file, the key and the value.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from apf._types import FloatArray

__all__ = ["Obstacle", "ParseContext", "key_name"]


def key_name(key: object) -> str:
    """A scene file's key as a message shows it: itself when it is printable text, else its ``repr`` (a key
    holding a line break or a control character must not break the one-line message)."""
    return key if isinstance(key, str) and key.isprintable() else repr(key)

_PLANE_STEPS = 24
"""Golden-section steps of the generic :meth:`Obstacle.planes` (the nearest point to 0.618^24 ~ 1e-5 of the
segment: the plane goes through the surface point nearest to it, so this only moves the plane's footing)."""


@dataclass(frozen=True)
class ParseContext:
    """What an obstacle entry of a scene file is read with.

    Attributes
    ----------
    source : str
        The scene file (for messages).
    key : str
        The entry's key in the file, e.g. ``"obstacles[3]"``.
    dimension : int
        The scene's dimension, 2 or 3.
    beta, gamma : float
        The scene's field defaults.
    base_dir : Path or None
        The folder that relative file names are read from (the scene file's folder).
    origin : apf.Origin or None
        The scene's geodetic origin.
    bounds_min, bounds_max : numpy.ndarray
        The scene's workspace corners (ENU metres).
    """

    source: str
    key: str
    dimension: int
    beta: float
    gamma: float
    base_dir: Path | None = None
    origin: Any = None
    bounds_min: np.ndarray | None = None
    bounds_max: np.ndarray | None = None


class Obstacle(ABC):
    """One obstacle of a scene (see the module docstring for the protocol).

    Subclasses are frozen dataclasses with ``beta`` (the peak of the field term, > 0) and ``gamma`` (its
    steepness, 1/m, > 0) among their fields.
    """

    kind: ClassVar[str]
    """The scene file's ``type`` of this obstacle."""
    keys: ClassVar[frozenset[str]]
    """The keys its scene-file entry accepts."""
    beta: float
    gamma: float

    # -- scene file ---------------------------------------------------------------------------------------------
    @classmethod
    @abstractmethod
    def from_dict(cls, raw: Mapping[str, Any], ctx: ParseContext) -> Obstacle:
        """The obstacle of a scene-file entry (unknown keys were refused before)."""

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The scene-file entry (round-trips through :meth:`from_dict` with the same context)."""

    # -- geometry -------------------------------------------------------------------------------------------------
    @property
    @abstractmethod
    def dimension(self) -> int:
        """2 or 3."""

    @property
    @abstractmethod
    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Corners ``(lo, hi)``, each ``(d,)``, of an axis-aligned box holding the obstacle."""

    @classmethod
    @abstractmethod
    def distance(cls, items: Sequence[Self], points: np.ndarray) -> np.ndarray:
        """Signed distance from each point ``(n, d)`` to the nearest of ``items``, ``(n,)``."""

    @classmethod
    @abstractmethod
    def segment_distance(cls, items: Sequence[Self], a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Least signed distance along each segment ``a_i b_i`` to the nearest of ``items``, ``(S,)`` (exact where
        >= 0)."""

    @classmethod
    def paired_segment_distance(cls, items: Sequence[Self], which: np.ndarray, a: np.ndarray,
                                b: np.ndarray) -> np.ndarray:
        """Distance along each segment ``a_k b_k`` to the one obstacle ``items[which_k]``, ``(P,)``: exact where > 0,
        at most 0 where the segment meets the obstacle (a type may return 0 there rather than the signed depth).
        Default: :meth:`segment_distance` once per obstacle met; a type overrides it when it can pair obstacles and
        segments in one vectorised call."""
        out = np.empty(len(which))
        for j in np.unique(which):
            k = np.flatnonzero(which == j)
            out[k] = cls.segment_distance((items[int(j)],), a[k], b[k])
        return out

    # -- field --------------------------------------------------------------------------------------------------
    @classmethod
    @abstractmethod
    def field_terms(cls, items: Sequence[Self], p: Any) -> Any:
        """The sum of the field terms of ``items`` at the symbolic point ``p`` (``casadi.SX``, d x 1)."""

    @abstractmethod
    def inflated(self, margin: float) -> Obstacle:
        """The obstacle for the safe zone of clearance ``margin`` (see the module docstring)."""

    @abstractmethod
    def least_inside_level(self) -> float:
        """A lower bound of this obstacle's field term over the points it stands for (for an inflated obstacle: the
        points within the margin of the original)."""

    # -- pictures, RotorPy, check ---------------------------------------------------------------------------------
    @abstractmethod
    def outlines(self, axes: tuple[int, int]) -> list[np.ndarray]:
        """Closed polygons ``(k, 2)`` of the obstacle seen along the axis not in ``axes`` (its shadow on the plane of
        ``axes``; an empty list for a type drawn otherwise, like terrain's hillshade)."""

    @abstractmethod
    def faces(self) -> list[np.ndarray]:
        """Polygons ``(k, 3)`` that draw the obstacle in a 3-D view (a few hundred at most)."""

    def blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Axis-aligned boxes ``(lo, hi)`` inside the obstacle, for RotorPy's world: touching one means touching
        the obstacle, so RotorPy's own collision check never fires where our exact judge would not (the judge of
        the flown track is ours). Default: none."""
        return []

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """A summary for ``optplan check`` (``{"type": kind, ...}``, JSON-ready)."""

    # -- optional, with generic defaults ------------------------------------------------------------------------
    ground: ClassVar[bool] = False
    """True for a type that is the ground (terrain): the judge holds it to the scene's ``ground_clearance`` too, and
    it gives its :meth:`height`."""

    def height(self, xy: np.ndarray) -> np.ndarray:
        """The ground's height at each horizontal point ``xy`` ``(n, 2)``, metres ``(n,)``: a :attr:`ground` type's
        (where a take-off or landing starts); the others have none."""
        raise NotImplementedError(f"a {self.kind} is not the ground: it has no height (ground is False)")
    prism: ClassVar[bool] = False
    """True for a type that is a vertical prism in 3-D (the same cross-section at every height of its bounding
    box): within those heights a point's distance to it depends on x and y only."""

    @classmethod
    def planes(cls, items: Sequence[Self], a: np.ndarray, b: np.ndarray, clearance: float, max_planes: int,
               reach: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """Half-spaces ``n . p >= e`` per segment ``a_i b_i`` that keep ``clearance`` from the items near it.

        Generic method (any type, one item at a time): ``q``, the point of the segment nearest to the item
        (golden-section search on the exact distance, which is convex along a segment for a convex item), its
        distance ``s`` and the normal ``n`` (central differences of the exact distance, its gradient outside);
        the plane is ``n . p >= n . q - s + clearance``: through the point ``clearance`` out from the surface point
        nearest to ``q``. For a convex item every point on the plane's side keeps the clearance; for a surface that
        is not convex (terrain, meshes) the plane is local, and the trajectory's own check is the judge.

        Returns, per segment, ``(N, e)`` with ``N`` of shape ``(m, d)``: the half-spaces ``N p >= e``.
        """
        S, d = a.shape
        found: list[list[tuple[float, np.ndarray, float]]] = [[] for _ in range(S)]
        V = b - a
        gr = (np.sqrt(5.0) - 1.0) / 2.0
        for item in items:
            lo, hi = item.bounding_box
            near = np.flatnonzero(_box_gap(a, b, lo, hi) <= clearance + reach)
            if near.size == 0:
                continue
            A, W = a[near], V[near]

            def dist(t: FloatArray, A: FloatArray = A, W: FloatArray = W, item: Self = item) -> FloatArray:
                return cls.distance((item,), A + t[:, None] * W)

            t0, t1 = np.zeros(near.size), np.ones(near.size)
            m1, m2 = t1 - gr * (t1 - t0), t0 + gr * (t1 - t0)
            f1, f2 = np.split(cls.distance((item,), np.vstack([A + m1[:, None] * W, A + m2[:, None] * W])), 2)
            for _ in range(_PLANE_STEPS):    # golden-section search, one new distance per step
                left = f1 < f2
                t1, t0 = np.where(left, m2, t1), np.where(left, t0, m1)
                new = np.where(left, t1 - gr * (t1 - t0), t0 + gr * (t1 - t0))
                fn = dist(new)
                m1, m2 = np.where(left, new, m2), np.where(left, m1, new)
                f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
            q = A + (0.5 * (t0 + t1))[:, None] * W
            s = dist(0.5 * (t0 + t1))
            h = 1e-6
            probes = np.vstack([q + sign * h * e for e in np.eye(d) for sign in (1.0, -1.0)])   # one batch
            fd = cls.distance((item,), probes).reshape(2 * d, near.size)
            grad = ((fd[0::2] - fd[1::2]) / (2 * h)).T
            norm = np.linalg.norm(grad, axis=1)
            for k, i in enumerate(near):
                if s[k] < clearance + reach and s[k] > 1e-9 and norm[k] > 0.5:
                    n = grad[k] / norm[k]
                    found[i].append((float(s[k]), n, float(n @ q[k] - s[k] + clearance)))
        out = []
        for planes in found:
            planes = sorted(planes, key=lambda x: x[0])[:max_planes]
            out.append((np.array([p[1] for p in planes]).reshape(-1, d), np.array([p[2] for p in planes])))
        return out


def _box_gap(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A lower bound of the distance from each segment ``a_i b_i`` to the box ``[lo, hi]``: the gap between the
    segment's own bounding box and it."""
    gap = np.maximum(np.maximum(lo - np.maximum(a, b), np.minimum(a, b) - hi), 0.0)
    out: FloatArray = np.linalg.norm(gap, axis=1)
    return out

"""Triangle meshes: rock outcrops, buildings, structures scanned or modelled (PLY, OBJ or STL).

Scene file: ``{type: mesh, file: outcrop.ply}``, optional ``beta``, ``gamma``, ``name``, ``solid``. The file is
read with trimesh (a regular file; relative names from the scene file's folder; repeated vertices merged); its
coordinates are the scene's ENU metres; 3-D scenes only, at most :data:`MAX_FACES` triangles.

Inside
------
The mesh is cut into pieces, faces joined by shared edges. Each piece's faces are turned to agree with their
neighbours and to point out of it (:func:`~apf.obstacles.triangles.outward`), a triangle repeated counts once, and
its boundary (the edges whose uses do not cancel: a hole) is closed by flat fans from the mean of each hole's
vertices (:func:`~apf.obstacles.triangles.closing_fans`). A piece's *holes* are the fans' area over the piece's
(:func:`~apf.obstacles.triangles.hole_fractions`), and the rule is:

- holes at most :data:`SOLID_HOLES` (25 %; none for a watertight piece): a **solid**, its fans part of its surface
  (a box with a triangle or a whole face missing, a duplicated, flipped or double-sided face, any number of
  shells, overlapping or nested, whatever their winding);
- holes at least :data:`OPEN_HOLES` (50 %): a **surface**, without an inside (a sheet, a terrain patch, a
  hemisphere);
- in between (a cup as deep as it is wide): refused with a :class:`~apf.errors.SceneError` saying how large the
  holes are, since it cannot be told whether it is a solid with holes or a curved sheet. ``solid: true`` makes
  every piece a solid, closed up by its fans; ``solid: false`` makes the whole mesh a surface.

A point is inside when the winding number of the solid pieces closed by their fans is not zero. Without holes that
is the generalised winding number of the faces (Jacobson et al. 2013: the sum of their signed solid angles over
``4 pi``; 1 inside, 2 where two shells overlap or one is nested in another), and with small flat holes it is
inside exactly where that number is at least 1/2 (:meth:`TriangleSurface.winding_number` computes it). The
surface distances are measured to are the faces and the fans, so the signed distance is 1-Lipschitz and changes
sign only on them: the judge (segments included: one through a hole meets its fan), the field, the scene's start and
goal check and RotorPy's blocks all read the same inside. Inside, the distance is to the nearest face or fan, the
inner faces of overlapping or nested shells included: it may be less than the depth below the outer surface, never
more, which only makes the field and the judge more cautious. Not checked: a solid whose pieces are cut apart by
seams that share no vertices (each piece is then a sheet, or refused), and the inside near a hole whose edges are far
from flat, which is the fan's (the generalised winding number may differ there, within the hole's size of it).

Geometry: exact, through :class:`~apf.obstacles.triangles.TriangleSurface` (kind ``closed`` when some piece is a
solid, else ``open``): the signed distance (negative inside a solid) and the least signed distance along segments
(exact where >= 0).

Field
-----
The term of a mesh is a sigmoid of a smooth lower bound ``S`` of the signed distance ``s`` (the unsigned one for
an open mesh):

    U_mesh(p) = beta * sigma(gamma * (margin - S(p))),   sigma(x) = 1 / (1 + e^-x),

with ``margin`` the inflation (0 for the plain obstacle). ``S`` is a tensor-product uniform cubic B-spline over a
regular grid of nodes ``v`` of spacing ``h``, with control values ``c_v = s(v) - h``.

**The bound S <= s.** Inside the spline's domain (where its weights form a partition of unity) the weights
``w_v(p)`` of a uniform cubic B-spline are non-negative, sum to 1, reproduce linear functions
(``sum_v w_v v = p``: control point ``i`` sits at the centre of its support, its Greville abscissa) and have
variance ``h^2 / 3`` per axis (the cubic B-spline is the convolution of four unit boxes, each of variance 1/12; for
degree >= 2 the spline reproduces quadratics, so ``sum_i w_i (x - v_i)^2 = h^2 / 3`` at every ``x``). In 3-D,
``sum_v w_v |p - v|^2 = 3 h^2 / 3 = h^2``, and by Jensen ``sum_v w_v |p - v| <= h``. ``s`` is 1-Lipschitz, so

    S(p) = sum_v w_v (s(v) - h) <= sum_v w_v (s(p) + |p - v|) - h <= s(p) + h - h = s(p).

Any lower bound of ``s(v)`` may stand for ``s(v)`` in ``c_v`` (the chain only uses ``c_v <= s(v) - h``). The nodes
that may lie within ``band = margin + 4.6 / gamma + 3h`` of the surface take the distance within ``h / 4``
(:meth:`TriangleSurface.distance` with ``tol``, returning ``u`` with ``d <= u <= d + h/4``: outside ``u - h/4 <= s``,
inside ``-u <= s``), so there ``S >= s - 2h - h/4``. The others, where the term is below about ``beta / 100``
anyway, take a certified bracket ``lo <= d <= up`` from a Euclidean distance transform of the grid (``lo`` outside,
``-up`` inside; see :func:`_bracket`), which costs no search.

**Safe zone.** ``mesh.inflated(c)`` is the same mesh with ``margin = c``. A point within ``c`` of the mesh (or inside
it) has ``S(p) <= s(p) <= c``, so its term is at least ``beta * sigma(0) = beta / 2``
(:meth:`Mesh.least_inside_level`). With ``u_safe`` below that, ``U(p) <= u_safe`` puts ``p`` farther than ``c``
from the mesh.

**The grid.** Nodes cover the mesh's bounding box grown by ``G = margin + 3h + 4.6 / gamma`` on every side;
``h`` is the smallest spacing (found by a few fixed-point steps) with at most :data:`MAX_NODES` nodes,
``h ~ (volume of the grown box / MAX_NODES)^(1/3)``, so small meshes get a fine grid and large ones a coarser one
(``S`` is then more conservative: ``s - S <= 2.25 h`` in the band). For ``n`` control points on an axis the knots are
``n + 4`` uniform ones, ``t_j = x_0 + (j - 2) h``, so node ``i`` (at ``x_0 + i h``) is the centre of basis ``i``'s
support ``[t_i, t_{i+4}]``; the weights form a partition of unity on ``[t_3, t_n] = [x_1, x_{n-2}]``, the domain.
The point is clamped into the domain (``fmin``/``fmax``) before the spline; outside the domain a point is farther
than ``G - h > margin`` from the mesh, so the bound is not needed there, and ``S`` grows on with the distance to
the domain, ``sqrt(|p - p_clamped|^2 + h^2) - h``, so that the term keeps decaying (the ``4.6 / gamma`` of ``G``
keeps it near ``beta / 100`` or below where the clamp starts).

The spline is ``casadi.bspline`` of an ``MX`` point wrapped in a ``casadi.Function`` with ``never_inline``: it can be
called with ``SX`` symbols, and its gradient and Hessian are exact. It is built once per margin (and gamma), when the
field first asks for it, and shared by the copies of the mesh. The signs of the nodes of a solid are found by
components: nodes farther than ``h / 2`` from the surface (faces and fans), joined along grid edges, are on one
side (a grid edge between them cannot cross the surface); a component reaching the grid's boundary is outside, the
others take the inside test of one node; the nodes near the surface take it each.

Pictures: the outline is the convex hull of the vertices seen along an axis (grown by the margin); the 3-D view
draws at most :data:`MAX_DRAWN` triangles (a regular subsample of larger meshes). RotorPy's blocks are boxes
inside a solid (cells of a coarse grid deeper than their half diagonal); an open mesh gives none.
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import math
import os
import stat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from apf._types import FloatArray
from apf._validate import check_name, number, positive
from apf.errors import SceneError
from apf.obstacles.base import Obstacle, ParseContext
from apf.obstacles.triangles import SurfaceDistances, TriangleSurface, hole_fractions, outward

__all__ = ["Mesh", "MAX_FACES", "MAX_NODES", "MAX_DRAWN", "BLOCK_CELLS", "SOLID_HOLES", "OPEN_HOLES"]

MAX_FACES = 200_000
"""Most triangles a mesh file may hold."""
MAX_NODES = 30_000
"""Most nodes (control points) of a mesh's field spline."""
MAX_DRAWN = 400
"""Most triangles :meth:`Mesh.faces` gives for a 3-D view."""
BLOCK_CELLS = 12
"""Cells along the longest side of the grid that :meth:`Mesh.blocks` fills a solid with."""
SOLID_HOLES = 0.25
"""A piece whose holes are at most this fraction of its area is a solid, closed up (see the module docstring)."""
OPEN_HOLES = 0.5
"""A piece whose holes are at least this fraction of its area is a surface; in between it is refused."""

_DECAY = 4.6        # ln(99): sigma(-4.6) ~ 1/100, the term's size at the edge of the spline's domain
_CLAMP = 40.0       # the sigmoid's exponent is clamped there (the term is then below 5e-18 beta)
_TOL = 0.25         # the nodes' distances are taken within _TOL * h,
_RELATIVE = 0.25    # or within _RELATIVE of the way past the margin, if more
_NAMES = itertools.count()
logger = logging.getLogger(__name__)


class _MeshData:
    """What the copies of a mesh share: the surface, its file facts (trimesh's ``is_watertight``, the largest holes
    of a solid piece) and the field splines, per margin and gamma."""

    def __init__(self, surface: TriangleSurface, watertight: bool, holes: float = 0.0, option: bool | None = None):
        self.surface = surface
        self.watertight = watertight
        self.holes = holes
        self.option = option                          # the scene's ``solid``, None when not given
        h = hashlib.sha256(surface.vertices.tobytes())
        h.update(surface.faces.tobytes())
        h.update(surface.solid.tobytes())
        self.digest = h.hexdigest()
        self.splines: dict[tuple[float, float], _Spline] = {}

    def spline(self, margin: float, gamma: float) -> _Spline:
        key = (margin, gamma)
        if key not in self.splines:
            self.splines[key] = _Spline(self.surface, self.surface.kind == "closed", margin, gamma)
        return self.splines[key]


class _Spline:
    """The field's smooth lower bound ``S`` of the signed distance (see the module docstring)."""

    def __init__(self, surface: TriangleSurface, solid: bool, margin: float, gamma: float):
        lo, hi = surface.bounding_box
        self.h = h = _spacing(hi - lo, margin + _DECAY / gamma)
        grow = margin + _DECAY / gamma + 3 * h
        self.n = n = np.ceil((hi - lo + 2 * grow) / h).astype(int) + 1
        self.origin = x0 = 0.5 * (lo + hi) - 0.5 * (n - 1) * h
        axes = [x0[k] + h * np.arange(n[k]) for k in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3, order="F")
        band = margin + _DECAY / gamma + 3 * h                        # beyond it the term is below ~beta / 100
        self.values = _node_values(surface, solid, nodes, n, h, band, margin)  # c_v = lower bound of s(v), minus h
        self.lo = x0 + h                                             # the domain [x_1, x_{n-2}]
        self.hi = x0 + (n - 2) * h
        self._function: Any = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_function": None}       # the CasADi function is rebuilt on first use

    @property
    def function(self) -> Any:
        """``casadi.Function`` ``p (3 x 1) -> S(p)``, SX- and MX-callable, built on first use."""
        if self._function is None:
            import casadi as ca

            X = ca.MX.sym("p", 3)
            Xc = ca.fmin(ca.fmax(X, ca.DM(self.lo)), ca.DM(self.hi))
            knots = [list(self.origin[k] + self.h * (np.arange(self.n[k] + 4) - 2)) for k in range(3)]
            S = ca.bspline(Xc, ca.DM(self.values), knots, [3, 3, 3], 1, {})
            beyond = ca.sqrt(ca.sumsqr(X - Xc) + self.h ** 2) - self.h
            self._function = ca.Function(f"mesh_distance_bound_{next(_NAMES)}", [X], [S + beyond],
                                         {"never_inline": True})
        return self._function


def _spacing(extent: np.ndarray, pad: float) -> float:
    """The grid spacing: the smallest ``h`` (to 1 %) with at most :data:`MAX_NODES` nodes over the box ``extent``
    grown by ``pad + 3 h`` on every side."""
    h = max(float(np.prod(extent + 2 * pad)) ** (1 / 3) / MAX_NODES ** (1 / 3), 1e-6)
    for _ in range(20):                   # fixed point of h = (volume(h) / MAX_NODES)^(1/3)
        h = max(float(np.prod(extent + 2 * (pad + 3 * h))) ** (1 / 3) / MAX_NODES ** (1 / 3), 1e-6)
    while np.prod(np.ceil((extent + 2 * (pad + 3 * h)) / h) + 1) > MAX_NODES:
        h *= 1.01
    return h


def _node_values(surface: TriangleSurface, solid: bool, nodes: np.ndarray, n: np.ndarray, h: float,
                 band: float, margin: float) -> np.ndarray:
    """Control values ``c_v <= s(v) - h`` at the nodes (Fortran order over the grid of shape ``n``): the distance
    within ``h / 4`` for the nodes that may lie within ``band`` of the surface, the distance transform's bracket
    for the others (see :func:`_bracket`)."""
    from scipy import ndimage

    shape = tuple(int(k) for k in n)
    lo_d, up_d = _bracket(surface, nodes[0], n, h)
    near_band = np.flatnonzero(lo_d <= band)
    tol = np.maximum(_TOL * h, _RELATIVE * (lo_d[near_band] - margin))   # h/4, or a quarter of the way past margin
    u = np.zeros(len(nodes))
    u[near_band] = surface.distance(nodes[near_band], tol=tol)     # d <= u <= d + tol there
    low: FloatArray = lo_d.copy()                                   # a lower bound of the unsigned distance
    low[near_band] = u[near_band] - tol
    if not solid:
        return low - h
    high = up_d.copy()                                              # an upper bound
    high[near_band] = u[near_band]
    far = low > 0.5 * h                                 # no grid edge between two far nodes meets the surface
    labels, count = ndimage.label(far.reshape(shape, order="F"))
    lab = labels.ravel(order="F")
    neg = np.zeros(len(nodes), dtype=bool)
    near = np.flatnonzero(~far)
    if near.size:
        neg[near] = surface.negative_side(nodes[near])
    if count:
        rim = np.zeros(shape, dtype=bool)
        rim[[0, -1], :, :] = rim[:, [0, -1], :] = rim[:, :, [0, -1]] = True
        outside = np.zeros(count + 1, dtype=bool)
        outside[lab[rim.ravel(order="F") & far]] = True   # the grid's rim lies outside the bounding box
        values, first = np.unique(lab, return_index=True)
        rest = values[(values > 0) & ~outside[values]]
        if rest.size:
            side = np.zeros(count + 1, dtype=bool)
            side[rest] = surface.negative_side(nodes[first[np.searchsorted(values, rest)]])
            neg |= far & side[lab]
    return np.where(neg, -high, low) - h


def _bracket(surface: TriangleSurface, x0: np.ndarray, n: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Certified bounds ``lo <= d(v) <= up`` of the unsigned distance at every node, from a Euclidean distance
    transform: the triangles (faces and fans) are sampled with gaps at most ``g <= h`` (their vertices, or a
    barycentric lattice for triangles longer than ``h``), each sample marks its nearest node (at most
    ``h sqrt(3) / 2`` away), and ``e(v)`` is the distance from ``v`` to the nearest marked node. A surface point is
    within ``g + h sqrt(3) / 2`` of a marked node, and a marked node within ``h sqrt(3) / 2`` of the surface, so
    ``e - g - h sqrt(3) / 2 <= d <= e + h sqrt(3) / 2``."""
    from scipy import ndimage

    tri = surface.triangles                          # the faces and the fans that close a solid's holes
    longest = np.max(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    m = np.maximum(np.ceil(longest / h).astype(int), 1)
    samples = [tri[m == 1].reshape(-1, 3)]
    for k in np.unique(m[m > 1]):
        i, j = np.array([(i, j) for i in range(k + 1) for j in range(k + 1 - i)]).T / k
        t = tri[m == k]
        samples.append((t[:, None, 0] + i[None, :, None] * (t[:, None, 1] - t[:, None, 0])
                        + j[None, :, None] * (t[:, None, 2] - t[:, None, 0])).reshape(-1, 3))
    g = float(np.max(longest / m))
    shape = tuple(int(k) for k in n)
    idx = np.clip(np.rint((np.concatenate(samples) - x0) / h).astype(int), 0, np.asarray(shape) - 1)
    free = np.ones(shape, dtype=bool)
    free[idx[:, 0], idx[:, 1], idx[:, 2]] = False
    e = ndimage.distance_transform_edt(free, sampling=h).ravel(order="F")
    half = 0.5 * math.sqrt(3.0) * h
    return np.maximum(e - g - half, 0.0), e + half


@dataclass(frozen=True, eq=False)
class Mesh(SurfaceDistances, Obstacle):
    """A triangle mesh obstacle (see the module docstring).

    Attributes
    ----------
    file : str
        The file name as the scene gives it.
    data : object
        The shared surface and field splines (build with :meth:`from_dict`, :meth:`load` or :meth:`from_arrays`).
    beta, gamma : float
        Field peak (> 0) and steepness (1/m, > 0).
    name : str or None
    margin : float
        The inflation, metres (0 for the obstacle itself; :meth:`inflated` sets it).
    """

    file: str
    data: _MeshData = field(repr=False)
    beta: float = 1.0
    gamma: float = 6.0
    name: str | None = None
    margin: float = 0.0

    kind: ClassVar[str] = "mesh"
    keys: ClassVar[frozenset[str]] = frozenset({"type", "file", "beta", "gamma", "name", "solid"})

    def __post_init__(self) -> None:
        if not isinstance(self.data, _MeshData):
            raise TypeError("Mesh.data must come from Mesh.load, Mesh.from_arrays or Mesh.from_dict")
        object.__setattr__(self, "beta", positive(self.beta, "<mesh>", "beta"))
        object.__setattr__(self, "gamma", positive(self.gamma, "<mesh>", "gamma"))
        margin = number(self.margin, "<mesh>", "margin")
        if margin < 0:
            raise SceneError("<mesh>", "margin", margin, "must be >= 0")
        object.__setattr__(self, "margin", margin)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mesh) and self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(self._identity())

    def _identity(self) -> tuple[str, str, float, float, str | None, float]:
        return (self.file, self.data.digest, self.beta, self.gamma, self.name, self.margin)

    @property
    def surface(self) -> TriangleSurface:
        """The exact geometry (shared with the inflated copies)."""
        return self.data.surface

    @property
    def watertight(self) -> bool:
        """Whether trimesh finds the file's mesh watertight (every edge in two faces); see :attr:`solid`."""
        return self.data.watertight

    @property
    def solid(self) -> bool:
        """Whether the mesh has an inside (some piece is a solid: see the module docstring)."""
        return self.surface.kind == "closed"

    # -- construction -------------------------------------------------------------------------------------------
    @classmethod
    def from_arrays(cls, vertices: np.ndarray, faces: np.ndarray, *, file: str = "<arrays>",
                    solid: bool | None = None, beta: float = 1.0, gamma: float = 6.0,
                    name: str | None = None) -> Mesh:
        """A mesh from vertex and face arrays (``solid``: as the scene key; None: the module's rule)."""
        return cls(file, _classify(vertices, faces, solid, "<arrays>", "faces", file), beta, gamma, name)

    @classmethod
    def load(cls, path: str | Path, *, beta: float = 1.0, gamma: float = 6.0, name: str | None = None,
             source: str = "<mesh>", solid: bool | None = None) -> Mesh:
        """A mesh from a PLY, OBJ or STL file (``solid`` as the scene key; errors as
        :class:`~apf.errors.SceneError` naming ``source`` and the key ``file``)."""
        return cls(str(path), _read(Path(path), source, "file", str(path), solid), beta, gamma, name)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], ctx: ParseContext) -> Mesh:
        """``{type: mesh, file: outcrop.ply}``, optional ``beta``, ``gamma``, ``name``, ``solid`` (true or false)."""
        key, source = ctx.key, ctx.source
        fkey = f"{key}.file"
        if "file" not in raw:
            raise SceneError(source, fkey, None, "is required for a mesh: a PLY, OBJ or STL file")
        value = raw["file"]
        if ctx.dimension != 3:
            raise SceneError(source, fkey, value, "a mesh obstacle needs a 3-D scene (this one is 2-D)")
        if not isinstance(value, str) or not value.strip():
            raise SceneError(source, fkey, value, "expected a file name (PLY, OBJ or STL)")
        path = Path(value).expanduser()
        if not path.is_absolute() and ctx.base_dir is not None:
            path = Path(ctx.base_dir) / path
        beta = positive(raw.get("beta", ctx.beta), source, f"{key}.beta")
        gamma = positive(raw.get("gamma", ctx.gamma), source, f"{key}.gamma")
        name = raw.get("name")
        if name is not None:
            check_name(name, source, f"{key}.name")
        solid = raw.get("solid")
        if "solid" in raw and not isinstance(solid, bool):
            raise SceneError(source, f"{key}.solid", solid, "expected true (every piece a solid, its holes closed) "
                                                            "or false (a surface, no inside)")
        return cls(value, _read(path, source, fkey, value, solid), beta, gamma, name)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "mesh", "file": self.file, "beta": self.beta, "gamma": self.gamma}
        if self.name is not None:
            out["name"] = self.name
        if self.data.option is not None:
            out["solid"] = self.data.option
        return out

    # -- geometry -------------------------------------------------------------------------------------------------
    @property
    def dimension(self) -> int:
        return 3

    @property
    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.surface.bounding_box
        return lo - self.margin, hi + self.margin

    # -- field --------------------------------------------------------------------------------------------------
    def spline(self) -> Any:
        """The ``casadi.Function`` ``p -> S(p)`` of this mesh's margin (the smooth lower bound of the distance)."""
        return self.data.spline(self.margin, self.gamma).function

    @classmethod
    def field_terms(cls, items: Sequence[Mesh], p: Any) -> Any:
        import casadi as ca

        total: ca.SX | float = ca.SX(0) if isinstance(p, ca.SX) else 0
        for o in items:
            z = ca.fmin(o.gamma * (o.spline()(p) - o.margin), _CLAMP)
            total = total + o.beta / (1 + ca.exp(z))
        return total

    def inflated(self, margin: float) -> Mesh:
        """The same mesh with its margin grown by ``margin`` metres (same surface, shared)."""
        return Mesh(self.file, self.data, self.beta, self.gamma, self.name, self.margin + float(margin))

    def least_inside_level(self) -> float:
        """``beta / 2``: within the margin ``S <= s <= margin``, so the sigmoid is at least ``sigma(0)``."""
        return 0.5 * self.beta

    # -- pictures, RotorPy, check ---------------------------------------------------------------------------------
    def outlines(self, axes: tuple[int, int]) -> list[np.ndarray]:
        """The convex hull of the vertices seen along the third axis (grown by the margin): one polygon."""
        from scipy.spatial import ConvexHull, QhullError

        xy = self.surface.vertices[np.unique(self.surface.faces)][:, list(axes)]
        if self.margin > 0:
            t = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
            ring = self.margin / np.cos(np.pi / 16) * np.column_stack([np.cos(t), np.sin(t)])
            xy = (xy[:, None, :] + ring[None]).reshape(-1, 2)
        try:
            hull = ConvexHull(xy)
            return [xy[hull.vertices]]
        except (QhullError, ValueError):      # all on a line seen edge-on: its bounding rectangle
            (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
            return [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]

    def faces(self) -> list[np.ndarray]:
        """At most :data:`MAX_DRAWN` triangles ``(3, 3)`` (a regular subsample of a larger mesh)."""
        F = self.surface.faces
        keep = np.unique(np.linspace(0, len(F) - 1, min(len(F), MAX_DRAWN)).astype(int))
        return list(self.surface.vertices[F[keep]])

    def blocks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Boxes inside a solid mesh (grown by its margin) for RotorPy's world: the cells of a grid of
        :data:`BLOCK_CELLS` cubes along the longest side whose centre is deeper than the cell's half diagonal
        (the ball of that radius around it lies inside), runs along x merged. None for an open mesh (a surface
        holds no box)."""
        if not self.solid:
            return []
        lo, hi = self.surface.bounding_box
        side = float(np.max(hi - lo)) / BLOCK_CELLS
        if not side > 0:
            return []
        n = np.maximum(np.ceil((hi - lo) / side - 1e-9).astype(int), 1)
        ijk = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), axis=-1).reshape(-1, 3)
        deep = (self.surface.signed_distance(lo + (ijk + 0.5) * side) - self.margin
                <= -0.5 * math.sqrt(3.0) * side).reshape(tuple(n))
        out = []
        for j, k in itertools.product(range(n[1]), range(n[2])):
            run = np.flatnonzero(np.diff(np.concatenate([[0], deep[:, j, k].astype(int), [0]])))
            for i0, i1 in zip(run[::2], run[1::2], strict=True):      # cells i0 .. i1 - 1 are inside
                out.append((lo + np.array([i0, j, k]) * side, lo + np.array([i1, j + 1, k + 1]) * side))
        return out

    def describe(self) -> dict[str, Any]:
        lo, hi = self.surface.bounding_box
        out = {"type": "mesh", "file": self.file, "faces": int(len(self.surface.faces)),
               "vertices": int(len(self.surface.vertices)), "watertight": self.watertight, "solid": self.solid,
               "holes_closed": round(self.data.holes, 4), "extent_m": (hi - lo).tolist()}
        return {**out, "name": self.name} if self.name is not None else out


def _read(path: Path, source: str, key: str, value: str, solid: bool | None = None) -> _MeshData:
    """Load, check and wrap a mesh file (errors name ``source``, ``key`` and ``value``)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise SceneError(source, key, value, f"no such file ({path})") from None
    except OSError as e:
        raise SceneError(source, key, value, f"cannot be read ({e.strerror or e})") from None
    if not stat.S_ISREG(info.st_mode):
        raise SceneError(source, key, value, f"is not a regular file (a folder, FIFO or device: {path}): give a "
                                             "PLY, OBJ or STL file")
    import trimesh

    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:   # trimesh raises many kinds on a bad file
        raise SceneError(source, key, value, f"could not be read as a mesh ({type(e).__name__}: {e})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0 or len(m.vertices) == 0:
        raise SceneError(source, key, value, "is not a triangle mesh, or holds no triangles (PLY, OBJ or STL)")
    if len(m.faces) > MAX_FACES:
        raise SceneError(source, key, value, f"{len(m.faces):,} triangles: at most {MAX_FACES:,} accepted "
                                             "(simplify the mesh)")
    V = np.asarray(m.vertices, dtype=float)
    if not np.all(np.isfinite(V)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(V), axis=1))[0])
        raise SceneError(source, key, value, f"every vertex must be finite (vertex {bad} is {V[bad].tolist()})")
    return _classify(V, np.asarray(m.faces), solid, source, key, value)


def _classify(vertices: np.ndarray, faces: np.ndarray, solid: bool | None, source: str, key: str,
              value: Any) -> _MeshData:
    """The surface of a mesh, its pieces solid or not by the module's rule (``solid`` True or False: all, none),
    repeated vertices merged first (STL repeats them)."""
    import trimesh

    m = trimesh.Trimesh(vertices, faces, process=True)
    V, F = np.asarray(m.vertices, dtype=float), np.asarray(m.faces)
    if len(F) == 0:
        raise SceneError(source, key, value, "holds no triangles")
    F = outward(V, F)
    piece, holes = hole_fractions(V, F)
    if solid is None:
        between = np.flatnonzero((holes > SOLID_HOLES) & (holes < OPEN_HOLES))
        if between.size:
            k = int(between[np.argmax(holes[between])])
            where = V[np.unique(F[piece == k])].mean(axis=0)
            raise SceneError(source, key, value,
                             f"has a piece ({int(np.sum(piece == k))} triangles about {np.round(where, 2).tolist()}) "
                             f"whose holes are {holes[k]:.0%} of its area: more than the {SOLID_HOLES:.0%} closed up "
                             f"as a solid, less than the {OPEN_HOLES:.0%} of an open surface, so its inside cannot be "
                             "told. Close the holes, or say solid: true (closed up by flat fans) or solid: false "
                             "(a surface, no inside) in the scene's entry")
        keep = holes <= SOLID_HOLES
    else:
        keep = np.full(len(holes), bool(solid))
    mask = keep[piece]
    kind = "closed" if mask.any() else "open"
    surface = TriangleSurface(V, F, kind=kind, solid=mask if kind == "closed" else None, oriented=kind == "closed")
    largest = float(holes[keep].max()) if keep.any() else 0.0
    if largest > 0:
        logger.info("%s: %s: holes of up to %.1f%% of a piece's area closed by flat fans (a solid)", source, value,
                    100 * largest)
    if (~keep).any():
        logger.info("%s: %s: %d piece(s) without an inside (open surfaces)", source, value, int((~keep).sum()))
    return _MeshData(surface, bool(m.is_watertight), largest, solid)

"""Generated scene families for the comparison suites: pillar forests, mazes, U-traps, windows in walls, clutter,
city blocks, large forests and a cliff with an overhang.

Every generator is a pure function of its arguments (``numpy.random.default_rng(seed)``), returns a scene mapping in
the scene-file format, and the suite loader validates it through :func:`apf.scene_from_dict`. Start and goal are
placed so that they keep at least twice the clearance from every box.

A generator takes ``dimension``, ``seed`` and its options: keywords named like the fields of its layout (a frozen
dataclass stating their units and defaults, :data:`LAYOUTS`), or a whole ``layout=`` of that class, whose fields
keywords then override (``forest(3, seed=1, pillars=16)`` is ``forest(3, seed=1, layout=ForestLayout(pillars=16))``).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["FAMILIES", "generate", "LAYOUTS", "option_defaults", "Layout", "ForestLayout", "MazeLayout",
           "UTrapLayout", "WindowLayout", "ClutterLayout", "CityLayout", "BigForestLayout", "CliffLayout"]


@dataclass(frozen=True, kw_only=True)
class Layout:
    """The options every family has."""

    clearance: float = 0.3
    """The scene's clearance, m."""
    gamma: float = 8.0
    """The field's ``gamma``, the steepness of the boxes' sigmoids, 1/m (``beta`` is 1)."""


@dataclass(frozen=True, kw_only=True)
class _Square(Layout):
    """A square workspace."""

    size: float = 10.0
    """Its side, m."""
    height: float = 4.0
    """Its height in 3-D (and the obstacles' where they are full height), m."""


@dataclass(frozen=True, kw_only=True)
class _Area(Layout):
    """A large workspace with many boxes."""

    boxes: int = 300
    """Boxes to place (fewer when 50 tries a box find no room)."""
    size: tuple[float, float, float] = (200.0, 200.0, 40.0)
    """Its extent along x, y and z, m (2-D uses the first two)."""


@dataclass(frozen=True, kw_only=True)
class ForestLayout(_Square):
    """The options of :func:`forest`: ``pillars`` (fewer when 200 tries a pillar find no room) of nominal side
    ``width`` (m; each 0.7 to 1.4 times it)."""

    pillars: int = 12
    width: float = 0.5


@dataclass(frozen=True, kw_only=True)
class MazeLayout(Layout):
    """The options of :func:`maze`: ``rows`` x ``cols`` cells of side ``cell`` (m), walls ``wall`` thick and
    ``height`` high in 3-D (m)."""

    rows: int = 4
    cols: int = 4
    cell: float = 2.0
    wall: float = 0.2
    height: float = 3.0
    gamma: float = 10.0


@dataclass(frozen=True, kw_only=True)
class UTrapLayout(_Square):
    """The options of :func:`u_trap`: a cup of nominal ``depth`` and inner width ``mouth`` (m; each 0.8 to 1.2 times
    it), walls ``wall`` thick (m), three quarters of the workspace high in 3-D."""

    depth: float = 3.0
    mouth: float = 3.0
    wall: float = 0.4
    gamma: float = 6.0


@dataclass(frozen=True, kw_only=True)
class WindowLayout(_Square):
    """The options of :func:`window`: a wall ``wall`` thick (m) with a window of nominal side ``opening`` (m; 0.9 to
    1.3 times it)."""

    height: float = 5.0
    opening: float = 1.4
    wall: float = 0.3


@dataclass(frozen=True, kw_only=True)
class ClutterLayout(_Area):
    """The options of :func:`clutter`: box sides drawn from the range ``side`` (m)."""

    boxes: int = 1000
    size: tuple[float, float, float] = (100.0, 100.0, 20.0)
    side: tuple[float, float] = (1.0, 3.0)


@dataclass(frozen=True, kw_only=True)
class CityLayout(_Area):
    """The options of :func:`city`: buildings between streets ``street`` and alleys ``alley`` wide (m), each as tall
    as the workspace with probability ``tall``."""

    street: float = 10.0
    alley: float = 2.0
    tall: float = 0.15
    clearance: float = 0.5


@dataclass(frozen=True, kw_only=True)
class BigForestLayout(_Area):
    """The options of :func:`big_forest`: pillar sides drawn from the range ``width`` (m)."""

    width: tuple[float, float] = (1.0, 4.0)
    clearance: float = 0.5


@dataclass(frozen=True, kw_only=True)
class CliffLayout(Layout):
    """The options of :func:`cliff`: a workspace of length, width and height ``size`` (m), a cliff of nominal
    ``height`` (m, shifted by up to 1 m either way) with a shelf jutting ``overhang`` out of it, ``shelf`` thick
    (m; each 0.85 to 1.15 times it)."""

    size: tuple[float, float, float] = (24.0, 10.0, 16.0)
    height: float = 10.0
    overhang: float = 3.0
    shelf: float = 1.0
    clearance: float = 0.4


def _layout(generator: str, cls: type[Layout], layout: Layout | None, options: Mapping[str, Any]) -> Any:
    """The layout a generator works with: ``layout`` (``cls()`` when None) with the fields named in ``options``
    replaced; a name that is not a field raises the ``TypeError`` of a call with an unknown keyword."""
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = next((name for name in options if name not in fields), None)
    if unknown is not None:
        raise TypeError(f"{generator}() got an unexpected keyword argument '{unknown}'")
    return dataclasses.replace(cls() if layout is None else layout, **options)


def _box(lo, hi) -> dict[str, Any]:
    return {"type": "box", "min": [round(float(v), 4) for v in lo], "max": [round(float(v), 4) for v in hi]}


def _scene(name: str, dimension: int, size: list[float], start, goal, boxes: list[dict],
           layout: Layout) -> dict[str, Any]:
    """The scene mapping: bounds from the origin to ``size``, the clearance and ``gamma`` of ``layout``."""
    data: dict[str, Any] = {
        "name": name, "dimension": dimension, "bounds": {"min": [0.0] * dimension, "max": list(map(float, size))},
        "start": [round(float(v), 4) for v in start], "goal": [round(float(v), 4) for v in goal],
        "clearance": float(layout.clearance), "field": {"beta": 1.0, "gamma": float(layout.gamma)},
        "obstacles": boxes,
    }
    if dimension == 2:
        data["altitude"] = 1.5
    return data


def _point_box_gap(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - p, p - hi))))


def forest(dimension: int = 3, seed: int = 0, *, layout: ForestLayout | None = None,
           **options: Any) -> dict[str, Any]:
    """Random square pillars (full height in 3-D) between a start at one side and a goal at the other.

    The options are the fields of :class:`ForestLayout` (see the module docstring).
    """
    spec = _layout("forest", ForestLayout, layout, options)
    pillars, size, height, width, clearance = spec.pillars, spec.size, spec.height, spec.width, spec.clearance
    rng = np.random.default_rng(seed)
    dims = [size, size] + ([height] if dimension == 3 else [])
    z = [1.5] if dimension == 3 else []
    start = np.array([0.6, size / 2 + rng.uniform(-1, 1)] + z)
    goal = np.array([size - 0.6, size / 2 + rng.uniform(-1, 1)] + z)
    boxes: list[dict] = []
    los: list[tuple[np.ndarray, np.ndarray]] = []
    tries = 0
    while len(boxes) < pillars and tries < 200 * pillars:
        tries += 1
        w = width * rng.uniform(0.7, 1.4)
        c = rng.uniform([1.5, 0.5], [size - 1.5, size - 0.5])
        lo2, hi2 = c - w / 2, c + w / 2
        lo = np.array(list(lo2) + ([0.0] if dimension == 3 else []))
        hi = np.array(list(hi2) + ([height] if dimension == 3 else []))
        if min(_point_box_gap(start, lo, hi), _point_box_gap(goal, lo, hi)) < 3 * clearance:
            continue
        # keep a gap of at least 2.5 clearances between pillars so the forest stays passable
        if any(np.all(np.maximum(lo2 - h[:2], l_[:2] - hi2) < 2.5 * clearance) for l_, h in los):
            continue
        los.append((lo, hi))
        boxes.append(_box(lo, hi))
    return _scene(f"forest-{dimension}d-s{seed}", dimension, dims, start, goal, boxes, spec)


def maze(dimension: int = 2, seed: int = 0, *, layout: MazeLayout | None = None, **options: Any) -> dict[str, Any]:
    """A perfect maze (randomised depth-first carving) of ``rows x cols`` cells; start and goal in opposite corners.

    Walls are thin boxes (full height in 3-D, where the ceiling is the workspace bound); the outer wall is the
    workspace boundary itself. The options are the fields of :class:`MazeLayout` (see the module docstring).
    """
    spec = _layout("maze", MazeLayout, layout, options)
    rows, cols, cell, wall, height = spec.rows, spec.cols, spec.cell, spec.wall, spec.height
    rng = np.random.default_rng(seed)
    # walls[r][c] = [east open, north open]
    east = np.zeros((rows, cols), bool)
    north = np.zeros((rows, cols), bool)
    seen = np.zeros((rows, cols), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    while stack:
        r, c = stack[-1]
        nbrs = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols and not seen[r + dr, c + dc]]
        if not nbrs:
            stack.pop()
            continue
        nr, nc = nbrs[int(rng.integers(len(nbrs)))]
        if nr == r:
            east[r, min(c, nc)] = True
        else:
            north[min(r, nr), c] = True
        seen[nr, nc] = True
        stack.append((nr, nc))
    zl = [0.0] if dimension == 3 else []
    zh = [height] if dimension == 3 else []
    boxes = []
    half = wall / 2
    for r in range(rows):
        for c in range(cols):
            x1, y0, y1 = (c + 1) * cell, r * cell, (r + 1) * cell
            if c < cols - 1 and not east[r, c]:
                boxes.append(_box([x1 - half, max(y0 - half, 0.0)] + zl, [x1 + half, min(y1 + half, rows * cell)] + zh))
            x0, x1, y1 = c * cell, (c + 1) * cell, (r + 1) * cell
            if r < rows - 1 and not north[r, c]:
                boxes.append(_box([max(x0 - half, 0.0), y1 - half] + zl, [min(x1 + half, cols * cell), y1 + half] + zh))
    z = [height / 2] if dimension == 3 else []
    start = [cell / 2, cell / 2] + z
    goal = [(cols - 0.5) * cell, (rows - 0.5) * cell] + z
    dims = [cols * cell, rows * cell] + zh
    return _scene(f"maze-{dimension}d-s{seed}", dimension, dims, start, goal, boxes, spec)


def u_trap(dimension: int = 2, seed: int = 0, *, layout: UTrapLayout | None = None,
           **options: Any) -> dict[str, Any]:
    """A U-shaped cup opening towards the start, with the goal straight behind it: the gradient walks into it.

    The options are the fields of :class:`UTrapLayout` (see the module docstring).
    """
    spec = _layout("u_trap", UTrapLayout, layout, options)
    size, height, depth, mouth, wall = spec.size, spec.height, spec.depth, spec.mouth, spec.wall
    rng = np.random.default_rng(seed)
    depth *= rng.uniform(0.8, 1.2)
    mouth *= rng.uniform(0.8, 1.2)
    yc = size / 2 + rng.uniform(-0.8, 0.8)
    xb = size / 2 + rng.uniform(-0.5, 0.5) + depth / 2       # the bottom of the cup, facing the goal
    xo = xb - depth                                          # the open side, facing the start
    zl = [0.0] if dimension == 3 else []
    zh = [height * 0.75] if dimension == 3 else []
    boxes = [_box([xb, yc - mouth / 2 - wall] + zl, [xb + wall, yc + mouth / 2 + wall] + zh),
             _box([xo, yc + mouth / 2] + zl, [xb, yc + mouth / 2 + wall] + zh),
             _box([xo, yc - mouth / 2 - wall] + zl, [xb, yc - mouth / 2] + zh)]
    z = [1.5] if dimension == 3 else []
    start = [max(0.6, xo - 2.5), yc] + z
    goal = [min(size - 0.6, xb + 2.5), yc] + z
    dims = [size, size] + ([height] if dimension == 3 else [])
    return _scene(f"utrap-{dimension}d-s{seed}", dimension, dims, start, goal, boxes, spec)


def window(dimension: int = 3, seed: int = 0, *, layout: WindowLayout | None = None,
           **options: Any) -> dict[str, Any]:
    """A wall across the whole workspace with one window (a gap in 2-D, a rectangular hole in 3-D) off the line.

    The options are the fields of :class:`WindowLayout` (see the module docstring).
    """
    spec = _layout("window", WindowLayout, layout, options)
    size, height, opening, wall = spec.size, spec.height, spec.opening, spec.wall
    rng = np.random.default_rng(seed)
    xw = size / 2 + rng.uniform(-1.0, 1.0)
    opening *= rng.uniform(0.9, 1.3)
    wy = rng.choice([-1, 1]) * rng.uniform(1.5, size / 2 - opening)   # window centre, off the straight line
    cy = size / 2 + wy
    x0, x1 = xw - wall / 2, xw + wall / 2
    y0, y1 = cy - opening / 2, cy + opening / 2
    if dimension == 2:
        boxes = [_box([x0, 0.0], [x1, y0]), _box([x0, y1], [x1, size])]
        start, goal, dims = [1.0, size / 2], [size - 1.0, size / 2], [size, size]
    else:
        cz = rng.uniform(1.2, height - 1.2)
        z0, z1 = cz - opening / 2, cz + opening / 2
        boxes = [_box([x0, 0.0, 0.0], [x1, y0, height]), _box([x0, y1, 0.0], [x1, size, height]),
                 _box([x0, y0, 0.0], [x1, y1, z0]), _box([x0, y0, z1], [x1, y1, height])]
        start, goal, dims = [1.0, size / 2, 1.5], [size - 1.0, size / 2, 1.5], [size, size, height]
    return _scene(f"window-{dimension}d-s{seed}", dimension, dims, start, goal, boxes, spec)


class _Placed:
    """Boxes placed so far, hashed on a grid of cells as wide as the largest side: a box overlapping ``[lo, hi]``
    has its ``lo`` in a cell from ``lo - side`` to ``hi``, so only those cells' boxes are tested (the same answer as
    testing every box: the clutter generator's rejection test, kept fast at thousands of boxes)."""

    def __init__(self, capacity: int, dimension: int, side: float):
        self.side = side
        self.los, self.his = np.empty((capacity, dimension)), np.empty((capacity, dimension))
        self.count = 0
        self.cells: dict[tuple[int, ...], list[int]] = {}

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        return zip(self.los[:self.count], self.his[:self.count], strict=True)

    def _cell(self, x: np.ndarray) -> list[int]:
        return np.floor(x / self.side).astype(int).tolist()

    def overlaps(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        ranges = [range(a, b + 1) for a, b in zip(self._cell(lo - self.side), self._cell(hi), strict=True)]
        near = [k for cell in itertools.product(*ranges) for k in self.cells.get(cell, ())]
        return bool(near) and bool(np.any(np.all((lo < self.his[near]) & (hi > self.los[near]), axis=1)))

    def add(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.cells.setdefault(tuple(self._cell(lo)), []).append(self.count)
        self.los[self.count], self.his[self.count] = lo, hi
        self.count += 1


def clutter(dimension: int = 3, seed: int = 0, *, layout: ClutterLayout | None = None,
            **options: Any) -> dict[str, Any]:
    """``boxes`` random small axis-aligned boxes (sides uniform in ``side`` metres) in a ``size`` workspace, start and
    goal in opposite corners at mid height (or the middle in 2-D): the clutter of the planners' memory benchmark.

    Boxes are drawn until ``boxes`` are placed (at most 50 tries each); a box is rejected when it overlaps an earlier
    one or comes within three clearances of the start or the goal, so the scene is "non-overlapping". The options
    are the fields of :class:`ClutterLayout` (see the module docstring).
    """
    spec = _layout("clutter", ClutterLayout, layout, options)
    boxes, size, side, clearance = spec.boxes, spec.size, spec.side, spec.clearance
    rng = np.random.default_rng(seed)
    dims = np.array(size[:dimension], dtype=float)
    z = [dims[2] / 2] if dimension == 3 else []
    start = np.array([2.0, 2.0, *z])
    goal = np.array([dims[0] - 2.0, dims[1] - 2.0, *z])
    placed = _Placed(boxes, dimension, float(side[1]))
    tries = 0
    while len(placed) < boxes and tries < 50 * boxes:
        tries += 1
        w = rng.uniform(side[0], side[1], dimension)
        lo = rng.uniform(0.0, dims - w)
        hi = lo + w
        if min(_point_box_gap(start, lo, hi), _point_box_gap(goal, lo, hi)) < 3 * clearance:
            continue
        if placed.overlaps(lo, hi):
            continue
        placed.add(lo, hi)
    out = [_box(lo, hi) for lo, hi in placed]
    return _scene(f"clutter-{dimension}d-{len(out)}-s{seed}", dimension, list(dims), start, goal, out, spec)


def _z(dims: np.ndarray, z: float) -> list[float]:
    """The start's and goal's height in a 3-D workspace (``z``, at most half its height); nothing in 2-D."""
    return [min(z, dims[2] / 2)] if len(dims) == 3 else []


def city(dimension: int = 3, seed: int = 0, *, layout: CityLayout | None = None, **options: Any) -> dict[str, Any]:
    """City blocks: ``boxes`` buildings on a street grid, start and goal at street level in opposite corners.

    The workspace is cut by streets ``street`` metres wide (one along each side of the bounds too) into ``B x B``
    blocks, each block into ``p x p`` lots separated by alleys ``alley`` metres wide; ``B`` and ``p`` are the
    smallest grid with at least ``boxes`` lots of at least 1 m, and the spare lots are left empty (squares, at
    random). A building fills its lot less a random setback (up to 15 % of the lot on each side). Its height is
    uniform in 15-75 % of the workspace's height, or, with probability ``tall``, the full height (its top is the
    bounds' top: the planner must go around it, not over). Start and goal are at the crossings of the outer
    streets, ``(street / 2, street / 2)`` and the opposite corner, 5 m above the ground (3-D; a 2-D scene keeps the
    footprints). ``seed`` draws the empty lots, the setbacks and the heights. The options are the fields of
    :class:`CityLayout` (see the module docstring).

    Raises
    ------
    ValueError
        When ``boxes`` lots of at least 1 m do not fit in the workspace with these streets and alleys.
    """
    spec = _layout("city", CityLayout, layout, options)
    boxes, size, street, alley, tall = spec.boxes, spec.size, spec.street, spec.alley, spec.tall
    rng = np.random.default_rng(seed)
    dims = np.array(size[:dimension], dtype=float)
    span = float(min(dims[0], dims[1])) - street
    best = None
    for blocks in range(1, 101):
        block = span / blocks - street
        for per in range(1, 21):
            lots = (blocks * per) ** 2
            if lots < boxes or (block - (per - 1) * alley) / per < 1.0:
                continue
            if best is None or lots < best[0]:
                best = (lots, blocks, per)
    if best is None:
        raise ValueError(f"{boxes} buildings of at least 1 m do not fit in {dims[:2].tolist()} m with streets "
                         f"{street} m and alleys {alley} m wide")
    lots, blocks, per = best
    pitch = (dims[:2] - street) / blocks               # block plus one street, per axis
    lot = (pitch - street - (per - 1) * alley) / per
    i = np.arange(blocks * per)
    lot_lo = street + (i // per)[:, None] * pitch + (i % per)[:, None] * (lot + alley)   # (blocks*per, 2)
    gx, gy = np.meshgrid(np.arange(blocks * per), np.arange(blocks * per), indexing="ij")
    keep = np.sort(rng.choice(lots, size=boxes, replace=False))
    lo2 = np.column_stack([lot_lo[gx.ravel()[keep], 0], lot_lo[gy.ravel()[keep], 1]])
    setback = rng.uniform(0.0, 0.15, (boxes, 4)) * np.concatenate([lot, lot])
    lo2, hi2 = lo2 + setback[:, :2], lo2 + lot - setback[:, 2:]
    out = []
    if dimension == 3:
        top = dims[2]
        heights = np.where(rng.uniform(size=boxes) < tall, top, rng.uniform(0.15 * top, 0.75 * top, boxes))
        out = [_box([*lo, 0.0], [*hi, h]) for lo, hi, h in zip(lo2, hi2, heights, strict=True)]
    else:
        out = [_box(lo, hi) for lo, hi in zip(lo2, hi2, strict=True)]
    start = [street / 2, street / 2, *_z(dims, 5.0)]
    goal = [dims[0] - street / 2, dims[1] - street / 2, *_z(dims, 5.0)]
    return _scene(f"city-{dimension}d-{boxes}-s{seed}", dimension, list(dims), start, goal, out, spec)


def big_forest(dimension: int = 3, seed: int = 0, *, layout: BigForestLayout | None = None,
               **options: Any) -> dict[str, Any]:
    """A large forest: ``boxes`` full-height square pillars (sides uniform in ``width`` metres) in a ``size``
    workspace, start and goal on opposite sides (x = 2 m and x = size - 2 m, y near the middle, 5 m high in 3-D).

    :func:`forest` at scale: pillars are drawn until ``boxes`` are placed (at most 50 tries each); a pillar is
    rejected when it comes within 2.5 clearances of another (so every gap is passable) or within 3 clearances of
    the start or the goal. The name holds the count placed. The options are the fields of :class:`BigForestLayout`
    (see the module docstring).
    """
    spec = _layout("big_forest", BigForestLayout, layout, options)
    boxes, size, width, clearance = spec.boxes, spec.size, spec.width, spec.clearance
    rng = np.random.default_rng(seed)
    dims = np.array(size[:dimension], dtype=float)
    mid = dims[1] / 2
    start = np.array([2.0, mid + rng.uniform(-5.0, 5.0), *_z(dims, 5.0)])
    goal = np.array([dims[0] - 2.0, mid + rng.uniform(-5.0, 5.0), *_z(dims, 5.0)])
    los, his = np.empty((boxes, 2)), np.empty((boxes, 2))
    placed, tries = 0, 0
    gap = 2.5 * clearance
    while placed < boxes and tries < 50 * boxes:
        tries += 1
        w = rng.uniform(width[0], width[1])
        c = rng.uniform(w / 2, dims[:2] - w / 2)
        lo, hi = c - w / 2, c + w / 2
        if min(_point_box_gap(start[:2], lo, hi), _point_box_gap(goal[:2], lo, hi)) < 3 * clearance:
            continue
        if np.any(np.all(np.maximum(lo - his[:placed], los[:placed] - hi) < gap, axis=1)):
            continue
        los[placed], his[placed] = lo, hi
        placed += 1
    z0, z1 = ([0.0], [float(dims[2])]) if dimension == 3 else ([], [])
    out = [_box([*lo, *z0], [*hi, *z1]) for lo, hi in zip(los[:placed], his[:placed], strict=True)]
    return _scene(f"bigforest-{dimension}d-{placed}-s{seed}", dimension, list(dims), start, goal, out, spec)


def cliff(dimension: int = 3, seed: int = 0, *, layout: CliffLayout | None = None,
          **options: Any) -> dict[str, Any]:
    """A cliff with an overhang: a vertical wall whose top juts out as a shelf, start at the wall's foot under the
    shelf, goal on the plateau behind the edge, so that the shortest path goes out around the shelf's lip.

    In 3-D the cliff spans the whole width (y) of the workspace: its body is the box ``x >= xw`` (``xw`` half the
    length), ``z <= height``, the shelf the box ``xw - overhang <= x <= xw``, ``height - shelf <= z <= height``.
    The start is 1.2 m in front of the wall, 1.5 m high; the goal 3 m behind the edge, 2 m above the plateau. The
    seed scales the overhang and the shelf (x 0.85-1.15), shifts the height (+-1 m) and the endpoints' y. A 2-D
    scene is the same side view laid flat (x, z becomes x, y; size's third value is its y extent). The options are
    the fields of :class:`CliffLayout` (see the module docstring).
    """
    spec = _layout("cliff", CliffLayout, layout, options)
    size, height, overhang, shelf, clearance = spec.size, spec.height, spec.overhang, spec.shelf, spec.clearance
    rng = np.random.default_rng(seed)
    overhang *= rng.uniform(0.85, 1.15)
    shelf *= rng.uniform(0.85, 1.15)
    height += rng.uniform(-1.0, 1.0)
    length, width, top = map(float, size)
    xw = length / 2
    if not (0 < shelf < height and height + 2.0 + 2 * clearance < top and 2 * clearance < overhang < xw - 2.0):
        raise ValueError(f"a cliff of height {height:.3g} m, overhang {overhang:.3g} m and shelf {shelf:.3g} m does "
                         f"not fit in {list(size)} m")
    ys = width / 2 + rng.uniform(-0.3, 0.3) * width
    yg = width / 2 + rng.uniform(-0.3, 0.3) * width
    if dimension == 3:
        boxes = [_box([xw, 0.0, 0.0], [length, width, height]),
                 _box([xw - overhang, 0.0, height - shelf], [xw, width, height])]
        start, goal, dims = [xw - 1.2, ys, 1.5], [xw + 3.0, yg, height + 2.0], [length, width, top]
    else:
        boxes = [_box([xw, 0.0], [length, height]), _box([xw - overhang, height - shelf], [xw, height])]
        start, goal, dims = [xw - 1.2, 1.5], [xw + 3.0, height + 2.0], [length, top]
    return _scene(f"cliff-{dimension}d-s{seed}", dimension, dims, start, goal, boxes, spec)


FAMILIES: dict[str, Callable[..., dict[str, Any]]] = {"forest": forest, "maze": maze, "u_trap": u_trap,
                                                       "window": window, "clutter": clutter, "city": city,
                                                       "big_forest": big_forest, "cliff": cliff}
"""The generated families by the name a suite file uses."""

LAYOUTS: dict[str, type[Layout]] = {"forest": ForestLayout, "maze": MazeLayout, "u_trap": UTrapLayout,
                                    "window": WindowLayout, "clutter": ClutterLayout, "city": CityLayout,
                                    "big_forest": BigForestLayout, "cliff": CliffLayout}
"""The layout (the options and their defaults) of each family of :data:`FAMILIES`."""


def option_defaults(family: str) -> dict[str, Any]:
    """The options of a family (the fields of its layout, :data:`LAYOUTS`) and their defaults."""
    return {f.name: f.default for f in dataclasses.fields(LAYOUTS[family])}


def generate(family: str, dimension: int, seed: int, **options: Any) -> dict[str, Any]:
    """The scene mapping of one member of a family (unvalidated; the suite loader validates it)."""
    return FAMILIES[family](dimension=dimension, seed=seed, **options)

"""Compiled (Numba) scans of :class:`apf.obstacles.triangles._Tree`: one query at a time down the box hierarchy.

Problem
-------
The least distance from each point (or segment) to a set of triangles, and the triangles whose plan view holds a
point, over a bounding-box hierarchy: the scans of :mod:`apf.obstacles.triangles`, whose numpy form walks all
queries of a batch level by level and so pays numpy's per-call overhead at every level of every batch.

Method
------
The same hierarchy (a flat array of the nodes' boxes, root first, children of node ``i`` of a level at
``B i .. B i + B - 1`` of the next; leaf ``i`` holds the triangles ``L i .. L i + L - 1`` of the tree's order),
walked for one query **best first** (a binary heap of nodes by lower bound: the node of least bound next), until the
least bound left is not below the least value found: every node that could hold a lower value is opened, and no
other (on the points a survey asks, 6 against 8.6 us a point depth first; numpy's batched descent 33.6 us). A
triangle's own bounds are its box's (grown by 1e-12 of the largest coordinate, more than the rounding of its
vertices) and its plane's, which is trusted only beyond 1e-12 of the largest coordinate of query and triangles
(:func:`_slack`: its rounding is below that), so no triangle whose value is below the least is ever skipped: the
result is the least value over every triangle, whatever the order of the walk. The per-triangle values are the
numpy kernels' (:func:`_point_triangle`, :func:`_segment_triangle`, the plan view's barycentric test) written out per
coordinate **with the same operations in the same order**, so each value is the same float (IEEE arithmetic, no
contraction, no fast-math): the results equal the least numpy value over every triangle bit for bit (tested).
A plan view's heights (a height field's surface over a point) are read from the point's cell of a uniform grid,
which lists every triangle whose box meets the cell (so every one holding the point: the least over them is the
tree walk's, 0.3 against 1.4 us a point); its crossings (closed meshes: a sum of weights, whose order is kept) are
walked depth first down the tree, every node holding the point opened. The small steps of the best-first walk (the
heap, a leaf, a triangle) are inlined into it: 1.9 against 3.4 us a point 0.5 m from a DEM cliff, 3.9 against 7.2 at
10 m (the arithmetic unchanged).

Compiled once per machine on first use (``cache=True``: Numba keeps the machine code beside this file or in its
cache folder); imported lazily, so importing :mod:`apf` does not import Numba.
"""

from __future__ import annotations

import math

import numpy as np

from apf._jit import compiled as _compiled

__all__ = ["point_distances", "segment_distances", "plan_heights", "plan_crossings", "morton_codes"]

_STACK = 256      # the plan views' depth-first stack: at most depth * (branch - 1) + 1 entries are held


_jit = _compiled()
_inline = _compiled(inline=True)
Query = tuple[float, float, float, float, float, float, float]
"""A query of a scan: ``(a, b, reach)`` flattened, a point ``a = b`` with ``reach = 0``, or the segment ``a b`` with
``reach`` half its length (at least the least positive float: a segment of length 0 is measured as a segment)."""
Tree = tuple[np.ndarray, np.ndarray, np.ndarray, int, int, float]
"""A box tree as the scans read it (:attr:`apf.obstacles.triangles._Tree.compiled`): every level's node boxes in
one array (root first), where each level starts in it, the triangles' boxes (in the tree's order), the triangles a
leaf holds, the children a node has, and the largest coordinate of the triangles (at least 1)."""
Grid = tuple[float, float, float, int, int, np.ndarray, np.ndarray]
"""A uniform grid over the plan-view triangles' boxes (:meth:`apf.obstacles.triangles._Tree.grid`): its corner,
the inverse of its cell's side, its cells along x and y, and per cell ``c = ix ny + iy`` the triangles whose boxes
meet it, ``items[start[c]:start[c + 1]]``."""
Heap = tuple[np.ndarray, np.ndarray, np.ndarray]
"""A binary heap of tree nodes by lower bound: the bounds, the nodes' numbers in their level, their levels."""


@_inline
def _dot3(x0: float, x1: float, x2: float, y0: float, y1: float, y2: float) -> float:
    """``x . y`` summed as numpy's ``einsum("...k,...k->...")`` sums three terms here (first and last, then the
    middle: measured on arrays of 5 to 100,000 rows), so that the values are the numpy kernels' bit for bit."""
    return (x0 * y0 + x2 * y2) + x1 * y1


@_inline
def _point_segment0(r0: float, r1: float, r2: float, d0: float, d1: float, d2: float, dd: float) -> float:
    t = _dot3(r0, r1, r2, d0, d1, d2) / (dd if dd > 0 else 1.0)
    t = min(max(t, 0.0), 1.0)
    x0, x1, x2 = r0 - t * d0, r1 - t * d1, r2 - t * d2
    return math.sqrt(_dot3(x0, x1, x2, x0, x1, x2))


@_inline
def _point_triangle(p0: float, p1: float, p2: float, T: np.ndarray, j: int) -> float:
    a0, a1, a2 = p0 - T[j, 0], p1 - T[j, 1], p2 - T[j, 2]
    if (_dot3(T[j, 12], T[j, 13], T[j, 14], a0, a1, a2) >= 0 and _dot3(T[j, 15], T[j, 16], T[j, 17], a0, a1, a2)
            >= T[j, 24] and _dot3(T[j, 18], T[j, 19], T[j, 20], a0, a1, a2) >= T[j, 25]):
        return abs(_dot3(T[j, 9], T[j, 10], T[j, 11], a0, a1, a2))
    ab0, ab1, ab2, ac0, ac1, ac2 = T[j, 3], T[j, 4], T[j, 5], T[j, 6], T[j, 7], T[j, 8]
    e_ab = _point_segment0(a0, a1, a2, ab0, ab1, ab2, T[j, 21])
    e_ac = _point_segment0(a0, a1, a2, ac0, ac1, ac2, T[j, 22])
    e_bc = _point_segment0(a0 - ab0, a1 - ab1, a2 - ab2, ac0 - ab0, ac1 - ab1, ac2 - ab2, T[j, 23])
    return min(min(e_ab, e_ac), e_bc)


@_inline
def _unit(x: float) -> float:
    """``clip(nan_to_num(x, nan=0, posinf=0, neginf=0), 0, 1)``."""
    if not math.isfinite(x):
        return 0.0
    return min(max(x, 0.0), 1.0)


@_jit
def _segment_triangle(q: Query, T: np.ndarray, j: int) -> float:
    a0, a1, a2, b0, b1, b2, _ = q
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    dd = _dot3(d0, d1, d2, d0, d1, d2)
    out = min(_point_triangle(a0, a1, a2, T, j), _point_triangle(b0, b1, b2, T, j))
    A0, A1, A2 = T[j, 0], T[j, 1], T[j, 2]
    ab0, ab1, ab2, ac0, ac1, ac2 = T[j, 3], T[j, 4], T[j, 5], T[j, 6], T[j, 7], T[j, 8]
    B0, B1, B2 = A0 + ab0, A1 + ab1, A2 + ab2
    for V0, V1, V2 in ((A0, A1, A2), (B0, B1, B2), (A0 + ac0, A1 + ac1, A2 + ac2)):
        out = min(out, _point_segment0(V0 - a0, V1 - a1, V2 - a2, d0, d1, d2, dd))
    for P0, P1, P2, E0, E1, E2 in ((A0, A1, A2, ab0, ab1, ab2), (A0, A1, A2, ac0, ac1, ac2),
                                   (B0, B1, B2, ac0 - ab0, ac1 - ab1, ac2 - ab2)):
        r0, r1, r2 = a0 - P0, a1 - P1, a2 - P2
        ee, bb = _dot3(E0, E1, E2, E0, E1, E2), _dot3(d0, d1, d2, E0, E1, E2)
        c, f = _dot3(d0, d1, d2, r0, r1, r2), _dot3(E0, E1, E2, r0, r1, r2)
        den = dd * ee - bb * bb
        s, t = _unit((bb * f - c * ee) / den), _unit((dd * f - bb * c) / den)
        x0, x1, x2 = r0 + s * d0 - t * E0, r1 + s * d1 - t * E1, r2 + s * d2 - t * E2
        out = min(out, math.sqrt(_dot3(x0, x1, x2, x0, x1, x2)))
    n0, n1, n2 = T[j, 9], T[j, 10], T[j, 11]
    da = _dot3(n0, n1, n2, a0 - A0, a1 - A1, a2 - A2)
    db = _dot3(n0, n1, n2, b0 - A0, b1 - A1, b2 - A2)
    if (da > 0 and db < 0) or (da < 0 and db > 0):
        k = da / (da - db)
        x0, x1, x2 = a0 + k * d0 - A0, a1 + k * d1 - A1, a2 + k * d2 - A2
        if (_dot3(T[j, 12], T[j, 13], T[j, 14], x0, x1, x2) >= 0
                and _dot3(T[j, 15], T[j, 16], T[j, 17], x0, x1, x2) >= T[j, 24]
                and _dot3(T[j, 18], T[j, 19], T[j, 20], x0, x1, x2) >= T[j, 25]):
            out = 0.0
    return out


@_inline
def _box_gap(c0: float, c1: float, c2: float, box: np.ndarray, i: int) -> float:
    """Distance from the point ``c`` to the box ``box[i]`` (rows ``lo, hi``)."""
    g0 = max(max(box[i, 0] - c0, c0 - box[i, 3]), 0.0)
    g1 = max(max(box[i, 1] - c1, c1 - box[i, 4]), 0.0)
    g2 = max(max(box[i, 2] - c2, c2 - box[i, 5]), 0.0)
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@_inline
def _lower(q: Query, box: np.ndarray, i: int) -> float:
    """A lower bound of the distance from the query ``q`` (:data:`Query`) to anything in the box ``box[i]``: from
    its centre less its reach, and for a segment from its own box."""
    a0, a1, a2, b0, b1, b2, reach = q
    if reach == 0:
        return _box_gap(a0, a1, a2, box, i)
    lb = _box_gap(0.5 * (a0 + b0), 0.5 * (a1 + b1), 0.5 * (a2 + b2), box, i) - reach
    g0 = max(max(box[i, 0] - max(a0, b0), min(a0, b0) - box[i, 3]), 0.0)
    g1 = max(max(box[i, 1] - max(a1, b1), min(a1, b1) - box[i, 4]), 0.0)
    g2 = max(max(box[i, 2] - max(a2, b2), min(a2, b2) - box[i, 5]), 0.0)
    return max(lb, math.sqrt(g0 * g0 + g1 * g1 + g2 * g2))


@_inline
def _plane_gap(q: Query, plane: np.ndarray, j: int) -> float:
    """A lower bound of the distance from the query to the triangle ``j``: to its plane (0 if a segment crosses
    it)."""
    a0, a1, a2, b0, b1, b2, reach = q
    ha = _dot3(plane[j, 0], plane[j, 1], plane[j, 2], a0, a1, a2) - plane[j, 3]
    if reach == 0:
        return float(abs(ha))
    hb = _dot3(plane[j, 0], plane[j, 1], plane[j, 2], b0, b1, b2) - plane[j, 3]
    return 0.0 if ha * hb <= 0 else min(abs(ha), abs(hb))


@_inline
def _leaf(q: Query, node: int, best: float, slack: float, tree: Tree,
          surface: tuple[np.ndarray, np.ndarray]) -> float:
    """``best`` lowered to the least value over the triangles of the leaf ``node`` whose bounds are below it (the
    plane's by more than ``slack``, its rounding: :func:`_slack`)."""
    T, plane = surface
    boxes, leaf = tree[2], tree[3]
    for j in range(node * leaf, min((node + 1) * leaf, len(boxes))):
        if _lower(q, boxes, j) < best and _plane_gap(q, plane, j) < best + slack:
            v = _point_triangle(q[0], q[1], q[2], T, j) if q[6] == 0 else _segment_triangle(q, T, j)
            best = min(best, v)
    return best


@_inline
def _slack(q: Query, tree: Tree) -> float:
    """More than the rounding of a plane bound ``n . p - n . a`` (1e-12 of the largest coordinate of the query and
    the triangles): a triangle is skipped only where its bound is certainly not below the least value."""
    big = max(tree[5], abs(q[0]), abs(q[1]), abs(q[2]), abs(q[3]), abs(q[4]), abs(q[5]))
    return 1e-12 * big


@_inline
def _pop(heap: Heap, size: int) -> tuple[float, int, int]:
    """The entry of least bound of the binary heap of ``size`` entries, removed (``size - 1`` are left)."""
    key, node_of, level_of = heap
    top = (key[0], node_of[0], level_of[0])
    size -= 1
    k, n, lv = key[size], node_of[size], level_of[size]
    i = 0
    while 2 * i + 1 < size:
        c = 2 * i + 1
        if c + 1 < size and key[c + 1] < key[c]:
            c += 1
        if not key[c] < k:
            break
        key[i], node_of[i], level_of[i] = key[c], node_of[c], level_of[c]
        i = c
    key[i], node_of[i], level_of[i] = k, n, lv
    return top


@_inline
def _push(heap: Heap, size: int, k: float, node: int, level: int) -> None:
    """Add an entry to the binary heap of ``size`` entries."""
    key, node_of, level_of = heap
    i = size
    while i > 0 and key[(i - 1) // 2] > k:
        p = (i - 1) // 2
        key[i], node_of[i], level_of[i] = key[p], node_of[p], level_of[p]
        i = p
    key[i], node_of[i], level_of[i] = k, node, level


@_jit
def _scan(q: Query, best: float, tree: Tree, surface: tuple[np.ndarray, np.ndarray], heap: Heap) -> float:
    """The least value over every triangle that could be below ``best``, from ``best``: best first (the node of
    least bound next), until the least bound left is not below the least value found."""
    nodes, starts, _, _, branch, _ = tree
    last = len(starts) - 2                              # the leaves' level
    slack = _slack(q, tree)                             # the plane bound's rounding, once a query
    heap[0][0], heap[1][0], heap[2][0] = 0.0, 0, 0
    size = 1
    while size > 0:
        bound, node, level = _pop(heap, size)
        size -= 1
        if not bound < best:
            break
        if level == last:
            best = _leaf(q, node, best, slack, tree, surface)
            continue
        for c in range(branch):
            lb = _lower(q, nodes, starts[level + 1] + node * branch + c)
            if lb < best:
                _push(heap, size, lb, node * branch + c, level + 1)
                size += 1
    return best


@_jit
def _heap(tree: Tree) -> Heap:
    n = len(tree[0])                                    # every node at most once
    return np.empty(n), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)


@_jit
def _stack() -> tuple[np.ndarray, np.ndarray]:
    return np.empty(_STACK, dtype=np.int64), np.empty(_STACK, dtype=np.int64)


@_jit
def point_distances(P: np.ndarray, tree: Tree, surface: tuple[np.ndarray, np.ndarray], out: np.ndarray) -> None:
    """``out[i] = min(out[i], least point-triangle distance of P[i])``."""
    heap = _heap(tree)
    for i in range(len(P)):
        p0, p1, p2 = P[i, 0], P[i, 1], P[i, 2]
        out[i] = _scan((p0, p1, p2, p0, p1, p2, 0.0), out[i], tree, surface, heap)


@_jit
def segment_distances(A: np.ndarray, B: np.ndarray, tree: Tree,
                      surface: tuple[np.ndarray, np.ndarray], out: np.ndarray) -> None:
    """``out[i] = min(out[i], least segment-triangle distance of A[i] B[i])``."""
    heap = _heap(tree)
    for i in range(len(A)):
        d0, d1, d2 = B[i, 0] - A[i, 0], B[i, 1] - A[i, 1], B[i, 2] - A[i, 2]
        reach = max(0.5 * math.sqrt(_dot3(d0, d1, d2, d0, d1, d2)), 5e-324)   # > 0: a segment, even of length 0
        out[i] = _scan((A[i, 0], A[i, 1], A[i, 2], B[i, 0], B[i, 1], B[i, 2], reach), out[i], tree, surface, heap)


@_inline
def _holds(box: np.ndarray, i: int, q0: float, q1: float) -> bool:
    return bool(box[i, 0] <= q0 and box[i, 1] <= q1 and q0 <= box[i, 2] and q1 <= box[i, 3])


@_inline
def _barycentric(q0: float, q1: float, j: int, D: np.ndarray) -> tuple[float, float, float]:
    """The barycentric coordinates ``v, w`` of the point in the plan-view triangle ``j`` (a row of ``D``) and the
    triangle's height there."""
    x0, x1 = q0 - D[j, 0], q1 - D[j, 1]
    v = D[j, 2] * x0 + D[j, 3] * x1
    w = D[j, 4] * x0 + D[j, 5] * x1
    return v, w, D[j, 6] + v * (D[j, 7] - D[j, 6]) + w * (D[j, 8] - D[j, 6])


@_jit
def _crossed_leaf(q: tuple[float, float, float], node: int, out: float, tree: Tree, D: np.ndarray) -> float:
    """``out`` plus the signed weights of the plan-view triangles of the leaf ``node`` whose boxes hold the point
    ``q = (q0, q1, hp)``, that it is strictly inside and below (``hp``)."""
    boxes, leaf = tree[2], tree[3]
    for j in range(node * leaf, min((node + 1) * leaf, len(boxes))):
        if _holds(boxes, j, q[0], q[1]):
            v, w, h = _barycentric(q[0], q[1], j, D)
            if v > 0 and w > 0 and v + w < 1 and h > q[2]:
                out += D[j, 9]
    return out


@_jit
def _crossings(q: tuple[float, float, float], tree: Tree, D: np.ndarray, stack: tuple[np.ndarray, np.ndarray]) -> float:
    """The sum of the signed weights of the plan-view triangles the point ``q = (q0, q1, hp)`` is strictly inside and
    below, over those whose boxes hold ``(q0, q1)``: depth first, every node holding the point opened (in the tree's
    order, so that the sum is always added up in one order)."""
    nodes, starts, _, _, branch, _ = tree
    last = len(starts) - 2
    node_of, level_of = stack
    out = 0.0
    node_of[0], level_of[0] = 0, 0
    top = 1
    while top > 0:
        top -= 1
        node, level = node_of[top], level_of[top]
        if not _holds(nodes, starts[level] + node, q[0], q[1]):
            continue
        if level == last:
            out = _crossed_leaf(q, node, out, tree, D)
            continue
        for c in range(branch):
            node_of[top], level_of[top] = node * branch + c, level + 1
            top += 1
    return out


@_jit
def plan_heights(Q: np.ndarray, grid: Grid, boxes: np.ndarray, D: np.ndarray, tol: float, out: np.ndarray) -> None:
    """``out[i]``: the least height over the plan-view triangles holding ``Q[i]`` within the barycentric tolerance
    ``tol`` (``inf`` over none), the triangles whose boxes ``boxes`` hold the point found in its cell of ``grid``
    (:data:`Grid`): every one of them is listed there, so the least is over all of them, as the tree's walk gives."""
    x0, y0, inv, nx, ny, start, items = grid
    for i in range(len(Q)):
        q0, q1 = Q[i, 0], Q[i, 1]
        c = _cell((q0 - x0) * inv, nx) * ny + _cell((q1 - y0) * inv, ny)
        h = math.inf
        for k in range(start[c], start[c + 1]):
            j = items[k]
            if _holds(boxes, j, q0, q1):
                v, w, z = _barycentric(q0, q1, j, D)
                if v >= -tol and w >= -tol and v + w <= 1 + tol:
                    h = min(h, z)
        out[i] = h


@_inline
def _cell(x: float, n: int) -> int:
    """The cell ``floor(x)`` clipped to ``0 .. n - 1`` (non-decreasing in ``x``: a box's cells hold its points')."""
    if not x > 0:               # nan included
        return 0
    if not x < n:               # before the conversion: inf and beyond int64 included
        return n - 1
    return int(x)


@_jit
def plan_crossings(Q: np.ndarray, hp: np.ndarray, tree: Tree, D: np.ndarray,
                   out: np.ndarray) -> None:
    """``out[i]``: the signed crossings of the ray up from ``(Q[i], hp[i])`` (weights of the triangles crossed)."""
    stack = _stack()
    for i in range(len(Q)):
        out[i] = _crossings((Q[i, 0], Q[i, 1], hp[i]), tree, D, stack)


@_jit
def morton_codes(x: np.ndarray, c0: np.ndarray, scale: float) -> np.ndarray:
    """The Morton codes of the points ``x`` ``(n, d)`` on the grid of ``scale`` cells a metre from ``c0`` (clamped to
    its ``2**21`` cells a side): ``apf.obstacles.triangles._Tree._morton``'s codes, the same integers."""
    out = np.zeros(len(x), dtype=np.uint64)
    top = float(2 ** 21 - 1)
    for i in range(len(x)):
        code = np.uint64(0)
        for axis in range(x.shape[1]):
            v = np.uint64(min(max((x[i, axis] - c0[axis]) * scale, 0.0), top)) & np.uint64(0x1FFFFF)
            v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
            v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
            v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
            v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
            v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
            code |= v << np.uint64(axis)
        out[i] = code
    return out

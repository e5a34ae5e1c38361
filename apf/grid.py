"""The field and the exact clearances on a regular grid, in memory and time that grow with nodes plus obstacles.

The grid search of ``optplan/planners/search.py`` needs, at every node of a grid, the safe-zone test and the exact
clearance. Boxes are laid onto the grid one by one, each only onto the block of nodes near it; other obstacle types
are evaluated through their own field terms and exact distances (``apf/obstacles/``) on the nodes near their
bounding boxes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from apf.clearance import SafeZone
from apf.field import Field
from apf.geometry import _point_pairs
from apf.obstacles import ObstacleSet

__all__ = ["grid_field", "grid_clearance"]

def _blocks(lo: np.ndarray, hi: np.ndarray, reach: np.ndarray, axes: list[np.ndarray]) -> list[tuple[slice, ...]]:
    """For each box ``[lo_j, hi_j]`` the block of grid nodes (``axes``: sorted node coordinates per axis) within
    ``reach_j`` of it along every axis, as slices of the grid."""
    out = []
    for j in range(len(lo)):
        out.append(tuple(slice(int(np.searchsorted(ax, lo[j, k] - reach[j], "left")),
                               int(np.searchsorted(ax, hi[j, k] + reach[j], "right")))
                         for k, ax in enumerate(axes)))
    return out


def grid_field(safe_zone: SafeZone, axes: list[np.ndarray], over: Callable[[], bool] | None = None,
               tail_fraction: float = 1e-3) -> tuple[np.ndarray, float]:
    """The safe zone's field on a grid, box by box: each box's term only on the nodes near it.

    Problem: the safe-zone test ``U <= u_safe`` at every node of a grid, in memory and time that grow with nodes
    plus boxes (a batch of nodes x boxes is out of reach for thousands of boxes).

    One box's term is a product of one factor per axis (:mod:`apf.field`), so on a block of the grid it is an
    outer product of one vector per axis. Box ``j`` is laid onto the nodes within ``R_j`` of it along every axis;
    at a node farther out along some axis that axis' factor is below ``sigma(-gamma_j R_j)`` and the others below
    one, so the terms left out sum to at most ``tail = sum_j beta_j sigma(-gamma_j R_j)``. ``R_j`` is chosen so
    that ``tail <= tail_fraction * u_safe``.

    Parameters
    ----------
    safe_zone : SafeZone
    axes : list of array
        The grid's node coordinates along each axis (sorted).
    over : callable, optional
        Asked between boxes; when it returns True the laying stops (the partial field is then returned).
    tail_fraction : float
        Bound of the left-out terms as a fraction of ``u_safe``.

    Returns
    -------
    u : array, shape ``tuple(len(a) for a in axes)``
        The field's terms of the near boxes (below the field by at most ``tail``).
    tail : float
        The bound of the terms left out: ``u + tail >= U`` at every node, so ``u + tail <= u_safe`` is in the
        safe zone.
    """
    u = np.zeros(tuple(len(a) for a in axes))
    others = [o for o in safe_zone.field.obstacles if o.kind != "box"]
    if others:       # other types: their own terms, at every node
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
        u += Field(others, len(axes)).values(nodes).reshape(u.shape)
    boxes = safe_zone.field.boxes
    if not boxes:
        return u, 0.0
    lo = np.array([b.lo for b in boxes], dtype=float)
    hi = np.array([b.hi for b in boxes], dtype=float)
    beta = np.array([b.beta for b in boxes], dtype=float)
    gamma = np.array([b.gamma for b in boxes], dtype=float)
    reach = np.log(np.maximum(beta * len(boxes) / (tail_fraction * safe_zone.u_safe), 2.0)) / gamma
    tail = float(np.sum(beta / (1.0 + np.exp(gamma * reach))))
    for j, block in enumerate(_blocks(lo, hi, reach, axes)):
        if j % 64 == 0 and over is not None and over():
            break
        if any(b.start >= b.stop for b in block):
            continue
        term = np.array(beta[j])
        for k, (ax, b) in enumerate(zip(axes, block, strict=True)):
            c, h = 0.5 * (lo[j, k] + hi[j, k]), 0.5 * (hi[j, k] - lo[j, k])
            gh = gamma[j] * h
            z = np.clip(gamma[j] * (ax[b] - c), -(gh + 40.0), gh + 40.0)     # the clamp of apf.field
            e = np.exp(z)
            factor = 1.0 / (1.0 + np.exp(-2.0 * gh) + np.exp(-gh) * (e + 1.0 / e))
            term = np.multiply.outer(term, factor)
        u[block] += term
    return u, tail


def _capped_distance(distance: Callable[[np.ndarray], np.ndarray], axes: list[np.ndarray], cap: float,
                     over: Callable[[], bool] | None, floor: float = -np.inf) -> np.ndarray:
    """The exact distance at every node of the grid ``axes`` where it lies in ``[floor, cap)``; ``inf`` where it is
    ``cap`` or more, and some value below ``floor`` where it is below ``floor``.

    Coarse to fine: every node of stride ``S`` is measured; a node of stride ``s < S`` (not of stride ``2 s``) lies
    within ``s |spacing|`` of its parent (its indices rounded down to multiples of ``2 s``), so the parent's value
    plus or minus that reach bounds it (the distance is 1-Lipschitz). Where the lower bound is ``cap`` or more, or
    the upper bound below ``floor``, the node is not measured and keeps that bound, which its children use in turn.
    """
    shape = tuple(len(a) for a in axes)
    step = float(np.linalg.norm([a[1] - a[0] if len(a) > 1 else 0.0 for a in axes]))
    index = np.indices(shape)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    lb = np.full(shape, -np.inf)
    ub = np.full(shape, np.inf)
    top = 1 << max(0, int(np.log2(max(min(shape), 1))) - 1)
    s = top
    while s >= 1:
        on_level = np.all(index % s == 0, axis=0)
        new = on_level & ~np.all(index % (2 * s) == 0, axis=0) if s < top else on_level
        if s < top:
            parent = tuple((index[k] // (2 * s)) * (2 * s) for k in range(len(shape)))
            low, high = lb[parent] - s * step, ub[parent] + s * step
            far, deep = new & (low >= cap), new & (high < floor)
            lb[far], ub[far] = low[far], np.inf
            lb[deep], ub[deep] = -np.inf, high[deep]
            new &= ~(far | deep)
        if new.any():
            lb[new] = ub[new] = distance(nodes[new])
        if over is not None and over():
            break
        s //= 2
    return np.where(ub < floor, ub, np.where(lb < cap, lb, np.inf))


def grid_clearance(geometry: ObstacleSet, axes: list[np.ndarray], cap: float,
                   over: Callable[[], bool] | None = None, floor: float = -np.inf) -> np.ndarray:
    """Exact signed distance from each grid node to the nearest obstacle, where it lies in ``[floor, cap)``.

    Problem: the nodes' clearances for the edge test, in memory and time that grow with nodes plus obstacles. Each
    box is measured only on the nodes within ``cap`` of it along every axis; a node outside that block is farther
    than ``cap`` from the box. Other types are measured coarse to fine (:func:`_capped_distance`). So a value in
    ``[floor, cap)`` is the exact clearance, a larger one (``inf`` far from every obstacle) only says that the
    clearance is at least ``cap``, and a value below ``floor`` only that the clearance is below ``floor`` (the
    edge test needs no more: a node nearer than the clearance joins no edge).

    Returns
    -------
    array, shape ``tuple(len(a) for a in axes)``
    """
    out = np.full(tuple(len(a) for a in axes), np.inf)
    for j, o in enumerate(geometry.obstacles):       # other types: their exact distance on the nodes near them
        if o.kind == "box":
            continue
        block = _blocks(geometry.lo[j:j + 1], geometry.hi[j:j + 1], np.array([cap]), axes)[0]
        if any(b.start >= b.stop for b in block):
            continue
        sub = [ax[b] for ax, b in zip(axes, block, strict=True)]
        out[block] = np.minimum(out[block], _capped_distance(lambda P, o=o: type(o).distance((o,), P), sub, cap,
                                                             over, floor))
        if over is not None and over():
            break
    boxes = [o for o in geometry.obstacles if o.kind == "box"]
    lo = np.array([b.lo for b in boxes], dtype=float).reshape(len(boxes), len(axes))
    hi = np.array([b.hi for b in boxes], dtype=float).reshape(len(boxes), len(axes))
    for j, block in enumerate(_blocks(lo, hi, np.full(len(lo), cap), axes)):
        if j % 64 == 0 and over is not None and over():
            break
        if any(b.start >= b.stop for b in block):
            continue
        pts = np.stack(np.meshgrid(*[ax[b] for ax, b in zip(axes, block, strict=True)], indexing="ij"), axis=-1)
        out[block] = np.minimum(out[block], _point_pairs(pts, lo[j], hi[j]))
    return out

"""Pictures of a scene: the field as a heat map with the safe zone and the clearance band, and views of 3-D scenes.

Three kinds of picture, all with equal scales on their axes:

- :func:`plot_scene`: a 2-D scene with its field, or the perspective view of a 3-D scene (translucent boxes);
- :func:`plot_view`: a 3-D scene projected on a plane (top view x-y, side views x-z and y-z), no field;
- :func:`plot_slice`: a 3-D scene cut by a plane ``x``, ``y`` or ``z`` = value, with the field on that plane.

Two contours are drawn where the field is, and they are not the same thing. The *safe zone* ``U <= u_safe`` is
where the planners keep; it begins up to ``SafeZone.face_excess()`` beyond the clearance, so a smoothed path or a
minimum-snap curve may cross it. The *clearance band* is what is judged: every box grown by the scene's clearance
(the Minkowski sum of the box and a ball of that radius, a rounded rectangle in a plane), drawn as an outline.

Headless-safe: nothing here picks a GUI backend; the CLI selects ``Agg``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from apf.clearance import SafeZone
from apf.scene import Scene

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_scene", "plot_slice", "plot_view", "rounded_rectangle", "side_plane", "densify", "passing",
           "AXIS_NAMES"]

AXIS_NAMES = ("x", "y", "z")
_AXIS_LABELS = ("x east (m)", "y north (m)", "z up (m)")
_BAND_COLOR = "#ff2bd6"   # magenta: seen on the heat map and on white
_BOX_COLOR = "0.45"
_GROUND_COLOR = "sienna"
_PLAIN_GID = "path"
"""``gid`` of a path's line drawn plain: where it is not over, under, in front of or behind an obstacle."""
_PASSING_GID = "path-passing"
"""``gid`` of the parts of a path drawn dashed: its projection falls on an obstacle it does not enter."""
_PASSING_STYLE = (0, (1.2, 1.2))
_MAX_LABELLED = 16
"""Obstacles are labelled with their extent along the hidden axis when a view has at most this many."""
_PASSING_TEXT = {2: "passes above or below an obstacle, not through it",
                 1: "passes in front of or behind an obstacle, not through it",
                 0: "passes in front of or behind an obstacle, not through it"}


def _plane_corners(scene: Scene, axis: str, value: float) -> list[tuple[float, ...]]:
    k = AXIS_NAMES.index(axis)
    i, j = (a for a in range(3) if a != k)
    out: list[tuple[float, ...]] = []
    for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
        p = np.empty(3)
        p[k] = value
        p[i] = (scene.bounds_min, scene.bounds_max)[a][i]
        p[j] = (scene.bounds_min, scene.bounds_max)[b][j]
        out.append(tuple(p))
    return out


def side_plane(start: np.ndarray, goal: np.ndarray) -> str:
    """The side view that shows a start-to-goal move best: ``"xz"`` when it runs more east than north, else ``"yz"``."""
    d = np.abs(np.asarray(goal, dtype=float) - np.asarray(start, dtype=float))
    return "xz" if d[0] >= d[1] else "yz"


def rounded_rectangle(lo: np.ndarray, hi: np.ndarray, radius: float, per_corner: int = 16) -> np.ndarray:
    """Outline of the rectangle ``[lo, hi]`` grown by a disc of ``radius`` (their Minkowski sum), closed, ``(n, 2)``.

    The corner arcs are sampled with ``per_corner`` segments (their points lie on the exact arc).
    """
    (x0, y0), (x1, y1) = lo, hi
    if radius <= 0:
        return np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], dtype=float)
    corners = np.repeat([(x1, y0), (x1, y1), (x0, y1), (x0, y0)], per_corner + 1, axis=0)
    ring = corners + radius * _corner_arcs(per_corner)
    return np.vstack([ring, ring[:1]])


@functools.cache
def _corner_arcs(per_corner: int) -> np.ndarray:
    """The unit circle's four quarter arcs from -90 degrees, each with ``per_corner`` segments, ``(4 (per_corner + 1),
    2)``: the corners of :func:`rounded_rectangle` (read-only, shared)."""
    a = np.concatenate([np.linspace(a0, a0 + np.pi / 2, per_corner + 1) for a0 in (-np.pi / 2, 0.0, np.pi / 2, np.pi)])
    out = np.column_stack([np.cos(a), np.sin(a)])
    out.flags.writeable = False
    return out


def _band_label(scene: Scene) -> str:
    return f"clearance band: obstacles grown by {scene.clearance:g} m (what is judged)"


def _safe_zone_label(sz: SafeZone) -> str:
    return f"safe-zone boundary U = {sz.u_safe:.3f} (where the planners keep; beyond the band)"


def _draw_band(ax: Axes, lo2: np.ndarray, hi2: np.ndarray, radius: float, label: str | None) -> None:
    ring = rounded_rectangle(lo2, hi2, radius)
    ax.plot(ring[:, 0], ring[:, 1], color=_BAND_COLOR, lw=1.2, zorder=4, label=label, gid="clearance-band")


def _draw_obstacles(ax: Axes, scene: Scene, axes: tuple[int, int], *, alpha: float, label: str | None,
                    band: bool = True) -> None:
    """Every obstacle seen along the axis not in ``axes``: its outline polygons (terrain as contour lines of its
    surface in the top view), and the clearance band (boxes: the exact rounded rectangle; other types: the outline
    of the obstacle inflated by the clearance). The outlines and the bands are one collection each (``gid``
    ``"obstacles"`` and ``"clearance-band"``): thousands of boxes draw in a fraction of a second."""
    from matplotlib.collections import LineCollection, PolyCollection

    c = scene.clearance
    rings: list[np.ndarray] = []
    polys: list[np.ndarray] = []
    for o in _shown(scene, axes):
        if band:
            lo, hi = o.bounding_box
            rings += ([rounded_rectangle(lo[list(axes)], hi[list(axes)], c)] if o.kind == "box"
                      else [np.vstack([r, r[:1]]) for r in o.inflated(c).outlines(axes)])
        polys += o.outlines(axes)
        grid = getattr(o, "grid_xy", None)
        if grid is not None and tuple(axes) == (0, 1):
            x, y, z = grid()
            cs = ax.contour(x, y, z, levels=12, colors="0.35", linewidths=0.6, zorder=2)
            ax.clabel(cs, fontsize=6, fmt="%.0f m")
    if rings:
        ax.add_collection(LineCollection(rings, colors=_BAND_COLOR, linewidths=1.2, zorder=4, gid="clearance-band",
                                         label=_band_label(scene)), autolim=False)
    if polys:
        ax.add_collection(PolyCollection(polys, closed=True, facecolors=_BOX_COLOR, edgecolors="0.2", alpha=alpha,
                                         linewidths=0.6, zorder=3, gid="obstacles", label=label), autolim=False)


def densify(path: np.ndarray, step: float) -> np.ndarray:
    """The polyline ``path`` ``(n, d)`` with points added on its segments so that none is longer than ``step``
    (the given points kept, in order)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2 or step <= 0:
        return path
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    k = np.maximum(np.ceil(seg / step).astype(int), 1)
    if np.all(k == 1):
        return path
    frac = np.concatenate([np.arange(n) / n for n in k])
    idx = np.repeat(np.arange(len(seg)), k)
    out = path[idx] + frac[:, None] * (path[idx + 1] - path[idx])
    return np.vstack([out, path[-1:]])


def _shown(scene: Scene, axes: tuple[int, int]) -> list[Any]:
    """The obstacles drawn in the view of ``axes``: all but the ground in a side view (drawn under the track
    instead, :func:`_draw_ground`)."""
    return [o for o in scene.obstacles if not (o.ground and 2 in axes)]


def _silhouettes(scene: Scene, axes: tuple[int, int]) -> list[tuple[Any, list[np.ndarray]]]:
    """Each obstacle drawn in the view of ``axes`` with its outline polygons."""
    return [(o, o.outlines(axes)) for o in _shown(scene, axes)]


def passing(scene: Scene, points: np.ndarray, axes: tuple[int, int]) -> np.ndarray:
    """Which ``points`` ``(n, 3)`` project onto an obstacle's silhouette in the view of ``axes`` without being
    inside that obstacle in 3-D: over or under it (top view), in front of or behind it (side views).

    Returns a boolean mask ``(n,)``; the view draws those points in the dashed style, never plain.
    """
    from matplotlib.path import Path as MplPath

    from apf.obstacles import ObstacleSet

    points = np.asarray(points, dtype=float)
    covered = np.zeros(len(points), dtype=bool)
    flat = points[:, list(axes)]
    shown = _shown(scene, axes)
    if not shown or not len(points):
        return covered
    # a silhouette lies in the projection of its obstacle's bounding box: only those boxes some point falls in
    lo, hi = (np.array([o.bounding_box[k][list(axes)] for o in shown]) for k in (0, 1))
    low, high = flat.min(axis=0), flat.max(axis=0)
    near = np.flatnonzero(np.all((lo <= high) & (hi >= low), axis=1))
    for o in (shown[k] for k in near if np.any(np.all((flat >= lo[k]) & (flat <= hi[k]), axis=1))):
        for poly in o.outlines(axes):
            covered |= MplPath(poly).contains_points(flat)
    # a point inside an obstacle is on that obstacle's silhouette: entering one of them is being inside any
    k = np.flatnonzero(covered)
    covered[k[ObstacleSet(shown, scene.dimension).distance(points[k]) < 0.0]] = False
    return covered


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index of each run of True in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def _label_obstacles(ax: Axes, scene: Scene, axes: tuple[int, int]) -> None:
    """Each obstacle's extent along the axis the view hides (``z 0-3 m`` on a box in the top view), when there are
    few enough to read."""
    k = next(a for a in range(3) if a not in axes)
    shown = [(o, polys) for o, polys in _silhouettes(scene, axes) if polys]
    if not shown or len(shown) > _MAX_LABELLED:
        return
    for o, polys in shown:
        lo, hi = (np.clip(v, scene.bounds_min, scene.bounds_max) for v in o.bounding_box)
        ring = np.vstack(polys)
        top = k == 2                    # the top view: bottom-left corner; a side view: top-left, under the top
        x, y = ring[:, 0].min(), ring[:, 1].min() if top else ring[:, 1].max()
        ax.text(x, y, f" {AXIS_NAMES[k]} {lo[k]:g}–{hi[k]:g} m", fontsize=6, color="0.1", ha="left",
                va="bottom" if top else "top", zorder=4.5, gid="obstacle-extent", clip_on=True)


def _draw_ground(ax: Axes, scene: Scene, paths: Mapping[str, np.ndarray], axes: tuple[int, int]) -> None:
    """A side view of a scene with ground: the ground's height under the last path (the one flown), and the
    ground clearance kept above it, in place of the ground's silhouette (which would hide every track in front of a
    cliff)."""
    grounds = [o for o in scene.obstacles if o.ground]
    if not grounds or 2 not in axes or not paths:
        return
    path = np.asarray(list(paths.values())[-1], dtype=float)
    h = np.max([g.height(path[:, :2]) for g in grounds], axis=0)
    x = path[:, axes[0] if axes[1] == 2 else axes[1]]
    ax.plot(x, h, color=_GROUND_COLOR, lw=1.0, zorder=3, gid="ground-under-track",
            label="the ground under the track (not a silhouette)")
    ax.plot(x, h + scene.ground_clearance, color=_GROUND_COLOR, lw=0.8, ls=":", zorder=3,
            label=f"ground clearance {scene.ground_clearance:g} m above it, clearance {scene.clearance:g} m from "
            "it (what is judged)")


def _draw_paths_and_ends(ax: Axes, scene: Scene, paths: Mapping[str, np.ndarray], axes: tuple[int, int]) -> None:
    i, j = axes
    for label, path in paths.items():
        path = np.asarray(path)
        ax.plot(path[:, i], path[:, j], "-", lw=1.6, label=label, zorder=5, gid=_PLAIN_GID)
    ax.plot(scene.start[i], scene.start[j], "o", color="limegreen", mec="k", ms=8, label="start", zorder=10)
    ax.plot(scene.goal[i], scene.goal[j], "*", color="red", mec="k", ms=13, label="goal", zorder=10)


def _draw_projected_paths(ax: Axes, scene: Scene, paths: Mapping[str, np.ndarray], axes: tuple[int, int]) -> None:
    """Paths in a projection: plain where nothing is hidden, dashed where the projection falls on an obstacle the
    path does not enter (:func:`passing`), the height (or depth) of the last path written at each such passage;
    start and goal on top."""
    i, j = axes
    k = next(a for a in range(3) if a not in axes)
    step = float(np.max(scene.bounds_max - scene.bounds_min)) / 400
    any_passing = False
    for n, (label, raw) in enumerate(paths.items()):
        path = densify(np.asarray(raw, dtype=float), step)
        hidden = passing(scene, path, axes)
        plain = path.copy()
        plain[hidden] = np.nan
        (line,) = ax.plot(plain[:, i], plain[:, j], "-", lw=1.6, label=label, zorder=5, gid=_PLAIN_GID)
        if not hidden.any():
            continue
        any_passing = True
        dashed = np.full_like(path, np.nan)
        near = hidden | np.concatenate([hidden[1:], [False]]) | np.concatenate([[False], hidden[:-1]])
        dashed[near] = path[near]
        ax.plot(dashed[:, i], dashed[:, j], color=line.get_color(), lw=1.6, ls=_PASSING_STYLE, zorder=5,
                gid=_PASSING_GID)
        if n == len(paths) - 1:
            for a, b in _runs(hidden)[:12]:
                m = (a + b) // 2
                ax.annotate(f"{AXIS_NAMES[k]} {path[m, k]:.1f} m", (path[m, i], path[m, j]), fontsize=6,
                            color=line.get_color(), xytext=(3, 3), textcoords="offset points", zorder=6,
                            gid="passing-label")
    if any_passing:
        ax.plot([], [], color="0.3", lw=1.6, ls=_PASSING_STYLE, label=f"dashed: {_PASSING_TEXT[k]}")
    ax.plot(scene.start[i], scene.start[j], "o", color="limegreen", mec="k", ms=8, label="start", zorder=10)
    ax.plot(scene.goal[i], scene.goal[j], "*", color="red", mec="k", ms=13, label="goal", zorder=10)


def _frame(ax: Axes, scene: Scene, axes: tuple[int, int]) -> None:
    i, j = axes
    ax.set_xlim(scene.bounds_min[i], scene.bounds_max[i])
    ax.set_ylim(scene.bounds_min[j], scene.bounds_max[j])
    ax.set_aspect("equal")
    ax.set_xlabel(_AXIS_LABELS[i])
    ax.set_ylabel(_AXIS_LABELS[j])


def _heat_map(ax: Axes, scene: Scene, sz: SafeZone, axes: tuple[int, int], fixed: tuple[int, float] | None,
              resolution: int) -> None:
    """The field over the plane spanned by ``axes`` (the other coordinate ``fixed`` in 3-D), its colourbar as
    tall as the axes, and the safe-zone boundary."""
    import matplotlib.pyplot as plt
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    i, j = axes
    span = scene.bounds_max - scene.bounds_min
    n_i = max(int(resolution * min(1.0, span[i] / max(span[i], span[j]))), 2)
    n_j = max(int(resolution * min(1.0, span[j] / max(span[i], span[j]))), 2)
    xs = np.linspace(scene.bounds_min[i], scene.bounds_max[i], n_i)
    ys = np.linspace(scene.bounds_min[j], scene.bounds_max[j], n_j)
    X, Y = np.meshgrid(xs, ys)
    P = np.zeros((X.size, scene.dimension))
    P[:, i], P[:, j] = X.ravel(), Y.ravel()
    if fixed is not None:
        P[:, fixed[0]] = fixed[1]
    U = sz.field.values(P).reshape(X.shape)
    im = ax.pcolormesh(X, Y, U, shading="auto", cmap="viridis", zorder=0)
    cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.08)
    plt.colorbar(im, cax=cax, label="U (field of the obstacles grown by the clearance)")
    if U.min() < sz.u_safe < U.max():
        ax.contour(X, Y, U, levels=[sz.u_safe], colors="w", linewidths=1.2, linestyles="--", zorder=2)
    from matplotlib.patheffects import withStroke

    ax.plot([], [], "w--", lw=1.2, label=_safe_zone_label(sz), path_effects=[withStroke(linewidth=2.6, foreground="k")])


def _legend(ax: Any, below: bool = False) -> None:
    """The legend, in the upper left corner of the axes (3-D) or below them, where it hides nothing (2-D
    pictures)."""
    if below:   # under the tick labels and the axis label, whatever the height of the axes
        from matplotlib.transforms import offset_copy

        ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=7, frameon=False,
                  bbox_transform=offset_copy(ax.transAxes, ax.figure, y=-30, units="points"))
    else:               # a fixed corner: "best" tests every drawn path, seconds among thousands of boxes
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)


def plot_scene(scene: Scene, paths: Mapping[str, np.ndarray] | None = None, ax: Any = None, *,
               safe_zone: SafeZone | None = None, field: bool = True, resolution: int = 200,
               planes: Sequence[tuple[str, float]] = ()) -> Any:
    """Draw a scene and optional paths; returns the matplotlib axes.

    A 2-D scene is drawn from above with equal scales: the field as a heat map with the safe-zone boundary, the
    clearance band and the boxes. A 3-D scene is drawn in perspective with translucent boxes; start and goal are
    drawn over everything (use :func:`plot_view` for projections with equal scales, :func:`plot_slice` for the
    field).

    Parameters
    ----------
    scene : Scene
    paths : mapping of label to array (n, d), optional
        Polylines to draw (planner, smoother, trajectory ...).
    ax : matplotlib axes, optional
        Where to draw (a 3-D axes for 3-D scenes); a new figure otherwise.
    safe_zone : SafeZone, optional
        Whose field and ``u_safe`` boundary are drawn (default: the scene's own).
    field : bool
        2-D only: draw the field as a heat map with the safe-zone boundary (the clearance band is always drawn).
    resolution : int
        Heat-map samples along the longer axis.
    planes : sequence of (axis, value)
        3-D only: planes to show, translucent (the slices drawn by :func:`plot_slice`).
    """
    import matplotlib.pyplot as plt

    paths = dict(paths or {})
    if scene.dimension == 2:
        if ax is None:
            _, ax = plt.subplots(figsize=(7.5, 6))
        if field:
            _heat_map(ax, scene, safe_zone or SafeZone.from_scene(scene), (0, 1), None, resolution)
        _draw_obstacles(ax, scene, (0, 1), alpha=0.9, label=None)
        _draw_paths_and_ends(ax, scene, paths, (0, 1))
        _frame(ax, scene, (0, 1))
    else:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        if ax is None:
            fig = plt.figure(figsize=(8, 7))
            ax = fig.add_subplot(projection="3d")
        ax.computed_zorder = False      # draw in call order: boxes, then paths, then start and goal on top
        faces = [np.clip(f, scene.bounds_min, scene.bounds_max) for o in scene.obstacles for f in o.faces()]
        if faces:                       # one collection: thousands of boxes draw in a fraction of a second
            ax.add_collection3d(Poly3DCollection(faces, facecolor=_BOX_COLOR, edgecolor="0.2", alpha=0.12,
                                                 linewidths=0.4, zorder=1, gid="obstacles"), autolim=False)
        for k, (axis, value) in enumerate(planes):
            ax.add_collection3d(Poly3DCollection([_plane_corners(scene, axis, value)], facecolor="tab:cyan",
                                                 edgecolor="tab:cyan", alpha=0.2, zorder=2,
                                                 label="slice" if k == 0 else None))
        for label, path in paths.items():
            path = np.asarray(path)
            ax.plot(path[:, 0], path[:, 1], path[:, 2], "-", lw=1.6, label=label, zorder=5)
        ax.scatter(*scene.start, color="limegreen", edgecolors="k", s=50, label="start", depthshade=False, zorder=10)
        ax.scatter(*scene.goal, color="red", edgecolors="k", marker="*", s=110, label="goal", depthshade=False,
                   zorder=10)
        ax.set_xlim(scene.bounds_min[0], scene.bounds_max[0])
        ax.set_ylim(scene.bounds_min[1], scene.bounds_max[1])
        ax.set_zlim(scene.bounds_min[2], scene.bounds_max[2])
        ax.set_box_aspect(tuple(scene.bounds_max - scene.bounds_min))
        for k, set_label in enumerate((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
            set_label(_AXIS_LABELS[k])
    ax.set_title(f"{scene.name}  (clearance {scene.clearance:g} m)")
    _legend(ax, below=scene.dimension == 2)
    return ax


def plot_view(scene: Scene, paths: Mapping[str, np.ndarray] | None = None, ax: Axes | None = None, *,
              plane: str = "xy", legend: bool = True) -> Axes:
    """Draw a 3-D scene projected on a coordinate plane, with equal scales; returns the axes.

    The boxes are translucent (overlaps look darker), the clearance band is the projection of every box grown by
    the clearance (a rounded rectangle: the projection of a Minkowski sum is the sum of the projections), and start
    and goal are drawn over everything. A projection has no field.

    Parameters
    ----------
    scene : Scene
        A 3-D scene.
    paths : mapping of label to array (n, 3), optional
    ax : matplotlib axes, optional
        A 2-D axes (a new figure otherwise).
    plane : str
        ``"xy"`` (top view), ``"xz"`` (side view looking north) or ``"yz"`` (side view looking east).
    legend : bool
        Draw a legend.
    """
    import matplotlib.pyplot as plt

    axes = cast(tuple[int, int], tuple(AXIS_NAMES.index(c) for c in plane))    # the plane names two axes
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 6))
    paths = dict(paths or {})
    _draw_obstacles(ax, scene, axes, alpha=0.3, label="obstacles (translucent)")
    _label_obstacles(ax, scene, axes)
    _draw_ground(ax, scene, paths, axes)
    _draw_projected_paths(ax, scene, paths, axes)
    _frame(ax, scene, axes)
    name = {"xy": "top view", "xz": "side view, looking north", "yz": "side view, looking east"}.get(plane, plane)
    ax.set_title(f"{name} ({plane[0]}-{plane[1]})", fontsize=9)
    if legend:
        _legend(ax, below=True)
    return ax


def plot_slice(scene: Scene, axis: str, value: float, paths: Mapping[str, np.ndarray] | None = None,
               ax: Axes | None = None, *, safe_zone: SafeZone | None = None, resolution: int = 200) -> Axes:
    """Draw a 3-D scene cut by the plane ``axis = value``: the field on it, the safe-zone boundary, the clearance
    band's section and the boxes' sections; returns the axes.

    The band's section is exact: where the plane is ``dz`` away from a box (along ``axis``), the box grown by a ball
    of radius ``c`` cuts it in the box's footprint grown by a disc of radius ``sqrt(c**2 - dz**2)``.

    Parameters
    ----------
    scene : Scene
        A 3-D scene.
    axis : str
        ``"x"``, ``"y"`` or ``"z"``.
    value : float
        Where the plane cuts, metres.
    paths : mapping of label to array (n, 3), optional
        Drawn projected on the plane.
    ax : matplotlib axes, optional
    safe_zone : SafeZone, optional
        Default: the scene's own.
    resolution : int
        Heat-map samples along the longer axis.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    k = AXIS_NAMES.index(axis)
    axes = cast(tuple[int, int], tuple(a for a in range(3) if a != k))     # the two axes other than k
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 6))
    _heat_map(ax, scene, safe_zone or SafeZone.from_scene(scene), axes, (k, float(value)), resolution)
    c = scene.clearance
    first_band = first_box = first_other = True
    for o in scene.obstacles:
        lo3, hi3 = o.bounding_box
        dz = max(lo3[k] - value, value - hi3[k], 0.0)
        lo, hi = lo3[list(axes)], hi3[list(axes)]
        if o.kind != "box":           # other types: their outline when they reach the plane
            if dz < c:
                for poly in o.outlines(axes):
                    ax.add_patch(Polygon(poly, closed=True, facecolor="none", edgecolor="k", lw=0.8, ls="--",
                                         zorder=3, label="obstacles near the plane (outline)" if first_other else None))
                    first_other = False
            continue
        if dz < c:
            _draw_band(ax, lo, hi, float(np.sqrt(c * c - dz * dz)), _band_label(scene) if first_band else None)
            first_band = False
        if dz == 0.0:
            ax.add_patch(Rectangle(tuple(lo), *(hi - lo), facecolor=_BOX_COLOR, edgecolor="k", alpha=0.9, zorder=3,
                                   label="boxes cut by the plane" if first_box else None))
            first_box = False
    _draw_paths_and_ends(ax, scene, dict(paths or {}), axes)
    _frame(ax, scene, axes)
    ax.set_title(f"{scene.name}: slice {axis} = {value:g} m (clearance {c:g} m)", fontsize=10)
    _legend(ax, below=True)
    return ax

"""Pictures of a scene: the 2-D field as a heat map with the safe-zone boundary, 3-D boxes with paths.

Headless-safe: nothing here picks a GUI backend; the CLI selects ``Agg``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from apf.clearance import SafeZone
from apf.scene import Scene

__all__ = ["plot_scene"]


def _box_faces(lo: np.ndarray, hi: np.ndarray) -> list[list[tuple[float, float, float]]]:
    x = [lo[0], hi[0]]
    y = [lo[1], hi[1]]
    z = [lo[2], hi[2]]
    c = [(x[i], y[j], z[k]) for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [[c[i] for i in face] for face in idx]


def plot_scene(scene: Scene, paths: Mapping[str, np.ndarray] | None = None, ax=None, *,
               safe_zone: SafeZone | None = None, field: bool = True, resolution: int = 200):
    """Draw a scene and optional paths; returns the matplotlib axes.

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
        2-D only: draw the field as a heat map with the safe-zone boundary.
    resolution : int
        Heat-map samples along the longer axis.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    paths = dict(paths or {})
    if scene.dimension == 2:
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 6))
        if field:
            sz = safe_zone or SafeZone.from_scene(scene)
            span = scene.bounds_max - scene.bounds_min
            nx = resolution
            ny = max(int(resolution * span[1] / span[0]), 2)
            xs = np.linspace(scene.bounds_min[0], scene.bounds_max[0], nx)
            ys = np.linspace(scene.bounds_min[1], scene.bounds_max[1], ny)
            X, Y = np.meshgrid(xs, ys)
            U = sz.field.values(np.column_stack([X.ravel(), Y.ravel()])).reshape(X.shape)
            im = ax.pcolormesh(X, Y, U, shading="auto", cmap="viridis")
            plt.colorbar(im, ax=ax, label="U (field, grown by the clearance)")
            ax.contour(X, Y, U, levels=[sz.u_safe], colors="w", linewidths=1.2, linestyles="--")
            ax.plot([], [], "w--", label=f"safe-zone boundary U = {sz.u_safe:.3f}")
        for b in scene.obstacles:
            ax.add_patch(Rectangle(tuple(b.lo), *(b.hi - b.lo), facecolor="0.35", edgecolor="k", alpha=0.9))
        for label, path in paths.items():
            path = np.asarray(path)
            ax.plot(path[:, 0], path[:, 1], "-", lw=1.6, label=label)
        ax.plot(*scene.start, "go", ms=8, label="start")
        ax.plot(*scene.goal, "r*", ms=12, label="goal")
        ax.set_xlim(scene.bounds_min[0], scene.bounds_max[0])
        ax.set_ylim(scene.bounds_min[1], scene.bounds_max[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
    else:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        if ax is None:
            fig = plt.figure(figsize=(8, 7))
            ax = fig.add_subplot(projection="3d")
        for b in scene.obstacles:
            lo = np.maximum(b.lo, scene.bounds_min)
            hi = np.minimum(b.hi, scene.bounds_max)
            ax.add_collection3d(Poly3DCollection(_box_faces(lo, hi), facecolor="0.5", edgecolor="k",
                                                 alpha=0.35, linewidths=0.4))
        for label, path in paths.items():
            path = np.asarray(path)
            ax.plot(path[:, 0], path[:, 1], path[:, 2], "-", lw=1.6, label=label)
        ax.scatter(*scene.start, color="g", s=40, label="start")
        ax.scatter(*scene.goal, color="r", marker="*", s=80, label="goal")
        ax.set_xlim(scene.bounds_min[0], scene.bounds_max[0])
        ax.set_ylim(scene.bounds_min[1], scene.bounds_max[1])
        ax.set_zlim(scene.bounds_min[2], scene.bounds_max[2])
        ax.set_box_aspect(tuple(scene.bounds_max - scene.bounds_min))
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.set_zlabel("z up (m)")
    ax.set_title(f"{scene.name}  (clearance {scene.clearance} m)")
    ax.legend(loc="best", fontsize=8)
    return ax

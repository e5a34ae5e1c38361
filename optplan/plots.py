"""``plot.png`` of a plan: the scene with every stage's path, and speed / acceleration against the limits.

A 2-D scene is drawn from above with its field; a 3-D scene as a top view and a side view with equal scales (the
side that faces the start-to-goal direction) beside the perspective view. The speed and acceleration panels are
scaled to the trajectory; a limit far off that scale is named in the legend instead of stretching the panel.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from apf.plot import plot_scene, plot_view, side_plane
from optplan.limits import limit

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from optplan.pipeline import PlanResult
    from optplan.vehicle import VehicleProfile

__all__ = ["plot_plan"]

MAX_PLOT_SAMPLES = 20_000
"""Most trajectory samples drawn (50 a second up to this: a long flight is drawn in bounded time and memory)."""

_NEAR_LIMIT = 1.5
"""A limit is drawn as a line when it lies within this factor of the data's extent; it is noted otherwise."""


def _limits_panel(ax: Axes, t: np.ndarray, q: np.ndarray, name: str, vehicle: VehicleProfile) -> None:
    """Horizontal and vertical curves of ``q`` (``(n, 3)``, against the times ``t``, s) scaled to the data; the
    vehicle's limits of that quantity (``name``: ``"speed"`` or ``"accel"``, the keys ``{name}_xy``, ``_up``, ``_down``
    of :data:`optplan.limits.LIMITS`) as lines when near it, as notes otherwise."""
    from matplotlib.lines import Line2D

    xy_lim, up_lim, down_lim = (limit(f"{name}_{k}") for k in ("xy", "up", "down"))
    xy, up, down = (lim.bound(vehicle) for lim in (xy_lim, up_lim, down_lim))
    unit = xy_lim.unit
    name = {"speed": "speed", "accel": "acceleration"}[name]

    horizontal, vertical = np.linalg.norm(q[:, :2], axis=1), q[:, 2]
    ax.plot(t, horizontal, color="C0", label=f"horizontal {name}")
    ax.plot(t, vertical, color="C1", label=f"vertical {name} (up +)")
    top = max(float(horizontal.max()), float(vertical.max()), 1e-6)
    bottom = min(float(vertical.min()), 0.0)
    extent = top - bottom
    hi, lo = top + 0.1 * extent, bottom - 0.1 * extent
    notes = []
    lines = ((xy, "C0", "--", f"max {xy_lim.label} {xy:g} {unit}"),
             (up, "C1", "--", f"max {up_lim.label} {up:g} {unit}"),
             (-down, "C1", ":", f"max {down_lim.label} {down:g} {unit}"))
    for value, color, ls, label in lines:
        near = bottom - _NEAR_LIMIT * extent <= value <= top + _NEAR_LIMIT * extent
        if near:
            ax.axhline(value, color=color, ls=ls, lw=0.8, label=label)
            hi, lo = max(hi, value + 0.05 * extent), min(lo, value - 0.05 * extent)
        else:
            notes.append(label)
    ax.set_ylim(lo, hi)
    handles, labels = ax.get_legend_handles_labels()
    for note in notes:
        handles.append(Line2D([], [], lw=0))
        labels.append(f"{note}: off the chart")
    ax.legend(handles, labels, fontsize=7, loc="best", framealpha=0.85)
    ax.set_ylabel(f"{name} ({unit})")
    ax.grid(alpha=0.3)


def plot_plan(result: PlanResult, out: str | Path) -> Path:
    """Draw a plan and save it as a PNG; returns the file."""
    import matplotlib.pyplot as plt

    scene, out = result.scene, Path(out)
    traj = result.minsnap.trajectory if result.minsnap is not None else None
    has_traj = traj is not None
    paths = {f"planner ({result.planner.method})": result.planner.path}
    if result.smoother is not None:
        paths[f"smoothed ({result.smoother.solver})"] = result.smoother.path
    if traj is not None:
        t = np.linspace(0.0, traj.duration, int(np.clip(traj.duration * 50, 200, MAX_PLOT_SAMPLES)))
        paths["minimum snap"] = traj.evaluate(t)[:, : scene.dimension]
    title = f"{scene.name}: {result.status.value}"

    if scene.dimension == 2:
        fig = plt.figure(figsize=(16 if has_traj else 8.5, 7))
        grid = fig.add_gridspec(2, 2 if has_traj else 1, width_ratios=[1.25, 1] if has_traj else None)
        ax = fig.add_subplot(grid[:, 0])
        plot_scene(scene, paths, ax=ax)
        ax.set_title(title, fontsize=10)
        panels = grid[:, 1] if has_traj else None
    else:
        span = scene.bounds_max - scene.bounds_min
        side = side_plane(scene.start, scene.goal)
        h = span["xyz".index(side[0])]
        fig = plt.figure(figsize=(20 if has_traj else 14, 9))
        grid = fig.add_gridspec(1, 3 if has_traj else 2, width_ratios=[1, 0.95, 1] if has_traj else [1, 0.95])
        views = grid[0, 0].subgridspec(2, 1, height_ratios=[span[1] / span[0], max(span[2] / h, 0.3)], hspace=0.45)
        ax_top = fig.add_subplot(views[0])
        plot_view(scene, paths, ax=ax_top, plane="xy", legend=False)
        ax_top.set_title(f"{title}\ntop view (x-y)", fontsize=10)
        plot_view(scene, paths, ax=fig.add_subplot(views[1]), plane=side, legend=False)
        ax = fig.add_subplot(grid[0, 1], projection="3d")
        plot_scene(scene, paths, ax=ax)
        ax.legend(*ax_top.get_legend_handles_labels(), loc="upper right", fontsize=7, framealpha=0.85)
        ax.set_title("perspective view", fontsize=10)
        panels = grid[0, 2] if has_traj else None
    if traj is not None:
        assert panels is not None       # set with the trajectory above
        lim = result.vehicle
        rows = panels.subgridspec(2, 1)
        ax_v = fig.add_subplot(rows[0])
        _limits_panel(ax_v, t, traj.evaluate(t, 1), "speed", lim)
        ax_v.set_title(f"vehicle {lim.name}: trajectory {traj.duration:.1f} s", fontsize=10)
        ax_a = fig.add_subplot(rows[1], sharex=ax_v)
        _limits_panel(ax_a, t, traj.evaluate(t, 2), "accel", lim)
        ax_a.set_xlabel("t (s)")
        ax_v.tick_params(labelbottom=False)
    try:
        fig.tight_layout()
        fig.savefig(out, dpi=110, format="png")      # exactly ``out``: no suffix of its own added
    finally:
        plt.close(fig)
    return out

"""``plot.png`` of a plan: the scene with every stage's path, and speed / acceleration against the limits.

A 2-D scene is drawn from above with its field; a 3-D scene as a top view and a side view with equal scales (the
side that faces the start-to-goal direction) beside the perspective view; in those projections a path over, under,
in front of or behind an obstacle is dashed (:func:`apf.plot.passing`), never drawn as if it went through it.
Horizontal and vertical speed and acceleration each have their own panel with their own limits only (a curve is
never drawn against another quantity's limit), scaled to the trajectory; a limit far off that scale is named in
the legend instead of stretching the panel, and the other limits judged (jerk, tilt, thrust, body rate) are named
in the heading with the trajectory's peaks.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from apf.plot import plot_scene, plot_view, side_plane
from optplan.limits import LIMITS, limit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from optplan.pipeline import PlanResult
    from optplan.vehicle import VehicleProfile

__all__ = ["plot_plan", "plan_figure"]

MAX_PLOT_SAMPLES = 20_000
"""Most trajectory samples drawn (50 a second up to this: a long flight is drawn in bounded time and memory)."""

_NEAR_LIMIT = 2.0
"""A limit is drawn as a line when it lies within this factor of the data's extent; it is noted otherwise."""


def _limit_lines(ax: Axes, data: np.ndarray, lines: list[tuple[float, str, str]]) -> None:
    """``data`` against ``lines`` (value, line style, label) on one panel scaled to the data: a limit near the data
    is drawn, one far off is named in the legend (``": off the chart"``), so every limit judged is named."""
    from matplotlib.lines import Line2D

    top = max(float(np.max(data)), 1e-6)
    bottom = min(float(np.min(data)), 0.0)
    extent = top - bottom
    hi, lo = top + 0.12 * extent, bottom - 0.12 * extent
    notes = []
    for value, ls, label in lines:
        if bottom - _NEAR_LIMIT * extent <= value <= top + _NEAR_LIMIT * extent:
            ax.axhline(value, color="C3", ls=ls, lw=1.0, label=label, gid="limit")
            hi, lo = max(hi, value + 0.08 * extent), min(lo, value - 0.08 * extent)
        else:
            notes.append(f"{label}: off the chart ({'above' if value > top else 'below'})")
    ax.set_ylim(lo, hi)
    handles, labels = ax.get_legend_handles_labels()
    for note in notes:
        handles.append(Line2D([], [], lw=0))
        labels.append(note)
    ax.legend(handles, labels, fontsize=7, loc="best", framealpha=0.9)
    ax.grid(alpha=0.3)


def _limits_panels(ax_xy: Axes, ax_z: Axes, t: np.ndarray, q: np.ndarray, name: str,
                   vehicle: VehicleProfile) -> None:
    """The horizontal norm of ``q`` (``(n, 3)``, against the times ``t``, s) on ``ax_xy`` with its limit, its
    vertical component on ``ax_z`` with the climb (upward) and descent (downward) limits: each curve shares its
    panel only with its own limits (``name``: ``"speed"`` or ``"accel"``, the keys ``{name}_xy``, ``_up``,
    ``_down`` of :data:`optplan.limits.LIMITS`)."""
    xy_lim, up_lim, down_lim = (limit(f"{name}_{k}") for k in ("xy", "up", "down"))
    xy, up, down = (lim.bound(vehicle) for lim in (xy_lim, up_lim, down_lim))
    unit = xy_lim.unit
    word = {"speed": "speed", "accel": "acceleration"}[name]
    horizontal, vertical = np.linalg.norm(q[:, :2], axis=1), q[:, 2]
    ax_xy.plot(t, horizontal, color="C0", label=f"horizontal {word}")
    _limit_lines(ax_xy, horizontal, [(xy, "--", f"max {xy_lim.label} {xy:g} {unit}")])
    ax_xy.set_ylabel(f"horizontal {word}\n({unit})", fontsize=8)
    ax_z.plot(t, vertical, color="C1", label=f"vertical {word} (up +)")
    _limit_lines(ax_z, vertical, [(up, "--", f"max {up_lim.label} {up:g} {unit} (up)"),
                                  (-down, ":", f"max {down_lim.label} {down:g} {unit} (down)")])
    ax_z.set_ylabel(f"vertical {word}\n({unit}, up +)", fontsize=8)


def _other_limits(result: PlanResult) -> str:
    """The limits judged beside speed and acceleration, each with the trajectory's peak: ``"jerk 3.1 of 8 m/s^3,
    ..."`` (from minimum snap's feasibility report)."""
    rep = result.minsnap.feasibility if result.minsnap is not None else None
    if rep is None:
        return ""
    parts = []
    for lim in LIMITS:
        if lim.key.startswith(("speed", "accel")) or lim.key not in rep.ratios:
            continue
        bound, ratio = lim.bound(result.vehicle), rep.ratios[lim.key]
        value = bound / ratio if lim.lower else bound * ratio
        word, name = ("min", f"least {lim.label}") if lim.lower else ("max", lim.label)
        parts.append(f"{name} {value:.3g} ({word} {bound:.3g}{' ' + lim.unit if lim.unit else ''})")
    return "also judged: " + ", ".join(parts) if parts else ""


def plot_plan(result: PlanResult, out: str | Path) -> Path:
    """Draw a plan (:func:`plan_figure`) and save it as a PNG; returns the file."""
    import matplotlib.pyplot as plt

    out = Path(out)
    fig = plan_figure(result)
    try:
        fig.savefig(out, dpi=110, format="png")      # exactly ``out``: no suffix of its own added
    finally:
        plt.close(fig)
    return out


def plan_figure(result: PlanResult) -> Figure:
    """The figure of ``plot.png``: the scene with every stage's path (3-D: top, side and perspective views), and
    the trajectory's horizontal and vertical speed and acceleration, each against its own limits; the other limits
    judged are named with the trajectory's peaks. The caller closes it (``matplotlib.pyplot.close``)."""
    import matplotlib.pyplot as plt

    scene = result.scene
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
        grid = fig.add_gridspec(1, 4 if has_traj else 2,         # a spacer: the 3-D view's z label apart
                                width_ratios=[1, 0.95, 0.06, 1] if has_traj else [1, 0.95])
        views = grid[0, 0].subgridspec(2, 1, height_ratios=[span[1] / span[0], max(span[2] / h, 0.3)], hspace=0.45)
        ax_top = fig.add_subplot(views[0])
        plot_view(scene, paths, ax=ax_top, plane="xy", legend=False)
        ax_top.set_title(f"{title}\ntop view (x-y)", fontsize=10)
        ax_side = plot_view(scene, paths, ax=fig.add_subplot(views[1]), plane=side, legend=False)
        ax = fig.add_subplot(grid[0, 1], projection="3d")
        plot_scene(scene, paths, ax=ax)
        legend: dict[str, Any] = {}
        for a in (ax_top, ax_side):
            for handle, text in zip(*a.get_legend_handles_labels(), strict=True):
                legend.setdefault(text, handle)
        ax.legend(list(legend.values()), list(legend), loc="upper right", fontsize=7, framealpha=0.85)
        ax.set_title("perspective view", fontsize=10)
        panels = grid[0, 3] if has_traj else None
    if traj is not None:
        assert panels is not None       # set with the trajectory above
        lim = result.vehicle
        rows = panels.subgridspec(4, 1, hspace=0.12)
        ax_v = fig.add_subplot(rows[0])
        stack = [ax_v] + [fig.add_subplot(rows[k], sharex=ax_v) for k in (1, 2, 3)]
        _limits_panels(stack[0], stack[1], t, traj.evaluate(t, 1), "speed", lim)
        _limits_panels(stack[2], stack[3], t, traj.evaluate(t, 2), "accel", lim)
        other = _other_limits(result)
        ax_v.set_title(f"vehicle {lim.name}: trajectory {traj.duration:.1f} s, each curve against its own limits"
                       + ("\n" + textwrap.fill(other, 80) if other else ""), fontsize=8.5)
        for a in stack[:-1]:
            a.tick_params(labelbottom=False)
        stack[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig

"""Picture of a flight: planned against flown path in the scene, and the tracking error over time.

A 3-D scene is drawn as a top view and a side view with equal scales (as ``plot.png``); long titles are wrapped so
that nothing is cut at the figure's edge.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from apf import Scene
from apf.plot import plot_scene, plot_view, side_plane
from optplan.fly.result import FlightResult

__all__ = ["plot_flight", "margin_text"]


def margin_text(result: FlightResult) -> str:
    """What the flight kept: the least distance flown, the collision threshold it is judged against (the clearance
    less the tracking bound) and the margin left, their difference (negative: a collision)."""
    left = result.min_clearance_m - result.collision_margin_m
    why = (f" (clearance {result.clearance_m:g} − tracking bound {result.tracking_bound_m:g} m)"
           if np.isfinite(result.clearance_m) and np.isfinite(result.tracking_bound_m) else "")
    return (f"least distance flown {result.min_clearance_m:.3f} m\ncollision threshold {result.collision_margin_m:.3f}"
            f" m{why}\nmargin left = least distance − threshold = {left:.3f} m")


def plot_flight(result: FlightResult, scene: Scene, out_png: str | Path) -> Path:
    """Draw the planned and flown paths among the scene's boxes, and the tracking error against its bound.

    Parameters
    ----------
    result : FlightResult
        A flight that ran (``result.t`` not empty).
    scene : apf.Scene
    out_png : str or Path
        Image to write (its folder is created).

    Returns
    -------
    Path
        ``out_png``.
    """
    import matplotlib.pyplot as plt

    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(13, 6))
    grid = fig.add_gridspec(1, 2)
    d = scene.dimension
    paths = {}
    if len(result.planned):
        paths["planned"] = result.planned[:, :d]
    if len(result.flown):
        paths["flown"] = result.flown[:, :d]
    title = textwrap.fill(f"{scene.name}: {result.vehicle} flown in RotorPy", 70)
    if d == 2:
        ax = fig.add_subplot(grid[0, 0])
        plot_scene(scene, paths, ax=ax, field=False)
    else:
        span = scene.bounds_max - scene.bounds_min
        side = side_plane(scene.start, scene.goal)
        views = grid[0, 0].subgridspec(2, 1, height_ratios=[span[1] / span[0],
                                                             max(span[2] / span["xyz".index(side[0])], 0.3)],
                                         hspace=0.45)
        ax = fig.add_subplot(views[0])
        plot_view(scene, paths, ax=ax, plane="xy", legend=False)
        plot_view(scene, paths, ax=fig.add_subplot(views[1]), plane=side)
        title += "\ntop view (x-y)"
    ax.set_title(title, fontsize=10)
    ax2 = fig.add_subplot(grid[0, 1])
    if len(result.t):
        ax2.plot(result.t, result.tracking_error, label="tracking error")
        ax2.axhline(result.tracking_bound_m, color="r", ls="--",
                    label=f"tracking bound {result.tracking_bound_m:g} m (what is judged)")
        if np.isfinite(result.tracking_error_mean_m):
            ax2.axhline(result.tracking_error_mean_m, color="g", ls=":",
                        label=f"mean {result.tracking_error_mean_m:.3f} m")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("|flown - planned| [m]")
    ax2.set_title(textwrap.fill(result.status.value, 80) + "\n" + margin_text(result), fontsize=9)
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    try:                                    # exactly ``out``: no suffix of matplotlib's own added
        fig.savefig(out, dpi=110, format=Path(out).suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return out

"""``plot.png`` of a plan: the scene and field with every stage's path, and speed / acceleration against the limits."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from apf import plot_scene

if TYPE_CHECKING:
    from optplan.pipeline import PlanResult

__all__ = ["plot_plan"]


def plot_plan(result: PlanResult, out: str | Path) -> Path:
    """Draw a plan and save it as a PNG; returns the file."""
    import matplotlib.pyplot as plt

    scene, out = result.scene, Path(out)
    has_traj = result.minsnap is not None and result.minsnap.trajectory is not None
    fig = plt.figure(figsize=(15 if has_traj else 8, 7))
    grid = fig.add_gridspec(2, 2 if has_traj else 1, width_ratios=[1.3, 1] if has_traj else None)
    ax = fig.add_subplot(grid[:, 0], projection="3d" if scene.dimension == 3 else None)
    paths = {f"planner ({result.planner.method})": result.planner.path}
    if result.smoother is not None:
        paths[f"smoothed ({result.smoother.solver})"] = result.smoother.path
    if has_traj:
        traj = result.minsnap.trajectory
        t = np.linspace(0.0, traj.duration, max(200, int(traj.duration * 50)))
        paths["minimum snap"] = traj.evaluate(t)[:, : scene.dimension]
    plot_scene(scene, paths, ax=ax)
    ax.set_title(f"{scene.name}: {result.status.value}", fontsize=10)
    if has_traj:
        lim = result.vehicle
        ax_v = None
        for row, (order, name, unit, key) in enumerate(((1, "speed", "m/s", "speed"),
                                                         (2, "acceleration", "m/s²", "accel"))):
            q = traj.evaluate(t, order)
            ax_q = fig.add_subplot(grid[row, 1], sharex=ax_v)
            ax_q.plot(t, np.linalg.norm(q[:, :2], axis=1), label=f"horizontal {name}")
            ax_q.plot(t, q[:, 2], label=f"vertical {name} (up +)")
            xy, up, down = (getattr(lim, f"max_{key}_{s}") for s in ("xy", "up", "down"))
            ax_q.axhline(xy, color="C0", ls="--", lw=0.8, label=f"max xy {xy} {unit}")
            ax_q.axhline(up, color="C1", ls="--", lw=0.8, label=f"max up {up} {unit}")
            ax_q.axhline(-down, color="C1", ls=":", lw=0.8, label=f"max down {down} {unit}")
            ax_q.set_ylabel(unit)
            ax_q.legend(fontsize=7, loc="best")
            ax_q.grid(alpha=0.3)
            ax_v = ax_v or ax_q
        ax_q.set_xlabel("t (s)")
        ax_v.set_title(f"vehicle {lim.name}: trajectory {traj.duration:.1f} s", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out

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
        v, a = traj.evaluate(t, 1), traj.evaluate(t, 2)
        lim = result.vehicle
        ax_v = fig.add_subplot(grid[0, 1])
        ax_v.plot(t, np.linalg.norm(v[:, :2], axis=1), label="horizontal speed")
        ax_v.plot(t, v[:, 2], label="vertical speed (up +)")
        ax_v.axhline(lim.max_speed_xy, color="C0", ls="--", lw=0.8, label=f"max xy {lim.max_speed_xy} m/s")
        ax_v.axhline(lim.max_speed_up, color="C1", ls="--", lw=0.8, label=f"max up {lim.max_speed_up} m/s")
        ax_v.axhline(-lim.max_speed_down, color="C1", ls=":", lw=0.8, label=f"max down {lim.max_speed_down} m/s")
        ax_v.set_ylabel("m/s")
        ax_v.legend(fontsize=7, loc="best")
        ax_v.grid(alpha=0.3)
        ax_a = fig.add_subplot(grid[1, 1], sharex=ax_v)
        ax_a.plot(t, np.linalg.norm(a[:, :2], axis=1), label="horizontal acceleration")
        ax_a.plot(t, a[:, 2], label="vertical acceleration (up +)")
        ax_a.axhline(lim.max_accel_xy, color="C0", ls="--", lw=0.8, label=f"max xy {lim.max_accel_xy} m/s²")
        ax_a.axhline(lim.max_accel_up, color="C1", ls="--", lw=0.8, label=f"max up {lim.max_accel_up} m/s²")
        ax_a.axhline(-lim.max_accel_down, color="C1", ls=":", lw=0.8, label=f"max down {lim.max_accel_down} m/s²")
        ax_a.set_ylabel("m/s²")
        ax_a.set_xlabel("t (s)")
        ax_a.legend(fontsize=7, loc="best")
        ax_a.grid(alpha=0.3)
        ax_v.set_title(f"vehicle {lim.name}: trajectory {traj.duration:.1f} s", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out

"""Picture of a flight: planned against flown path in the scene, and the tracking error over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apf import Scene, plot_scene
from optplan.fly.result import FlightResult

__all__ = ["plot_flight"]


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
    fig = plt.figure(figsize=(13, 5.5))
    d = scene.dimension
    ax = fig.add_subplot(1, 2, 1, projection="3d" if d == 3 else None)
    paths = {}
    if len(result.planned):
        paths["planned"] = result.planned[:, :d]
    if len(result.flown):
        paths["flown"] = result.flown[:, :d]
    plot_scene(scene, paths, ax=ax, field=False)
    ax.set_title(f"{scene.name}: {result.vehicle} flown in RotorPy")
    ax2 = fig.add_subplot(1, 2, 2)
    if len(result.t):
        ax2.plot(result.t, result.tracking_error, label="tracking error")
        ax2.axhline(result.tracking_bound_m, color="r", ls="--", label=f"bound {result.tracking_bound_m} m")
        if np.isfinite(result.tracking_error_mean_m):
            ax2.axhline(result.tracking_error_mean_m, color="g", ls=":",
                        label=f"mean {result.tracking_error_mean_m:.3f} m")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("|flown - planned| [m]")
    ax2.set_title(f"{result.status.value[:60]}\nclearance as flown {result.min_clearance_m:.3f} m "
                  f"(margin {result.collision_margin_m:.3f} m)", fontsize=9)
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out

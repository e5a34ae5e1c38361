"""``rehearsal.png``: the model's point density and its error over the face, the holes marked."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

import apf
from optplan.photogrammetry.target import Target
from optplan.rehearsal import metrics

if TYPE_CHECKING:
    from optplan.rehearsal.result import RehearsalResult

__all__ = ["plot_rehearsal"]


def plot_rehearsal(result: RehearsalResult, target: Target, scene: apf.Scene, path: Path) -> None:
    """Draw ``result`` over ``target``'s face coordinates (along the face ``s``, up it ``t``) into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, TwoSlopeNorm
    from matplotlib.patches import Circle

    st = target.face_coords(target.points)
    fig, axes = plt.subplots(1, 2, figsize=(14, 5.6), constrained_layout=True)
    ax = axes[0]
    if result.density is not None:
        bounds = [0, *metrics.DENSITIES, max(100.0, float(result.density.max()) + 1)]
        cmap = plt.get_cmap("viridis", len(bounds) - 1)
        sc = ax.scatter(st[:, 0], st[:, 1], c=result.density, cmap=cmap, norm=BoundaryNorm(bounds, cmap.N), s=6)
        fig.colorbar(sc, ax=ax, label=f"model points / m² (within {metrics.RADIUS_M:g} m)", ticks=bounds[:-1])
        for k, h in enumerate(result.holes):
            c = target.face_coords(np.array(h["at"]["enu_m"]))[0]
            r = max(h["size_m"] / 2, 1.0)
            ax.add_patch(Circle(c, r, fill=False, color="red", lw=1.5))
            ax.annotate(f"hole {k + 1}: {h['area_m2']:.1f} m²", c + r, color="red", fontsize=8)
    else:
        ax.text(0.5, 0.5, result.reason, ha="center", va="center", transform=ax.transAxes, wrap=True)
    done = ", ".join(f"{v:.2f} at {d:g}/m²" for d, v in result.completeness.items())
    ax.set_title(f"Completeness: {done or 'no model'}", fontsize=10)
    ax.set_xlabel("s along the face, m")
    ax.set_ylabel("t up the face, m")
    ax.set_aspect("equal")
    ax = axes[1]
    if result.on_target is not None and result.signed_m is not None and len(result.on_target):
        q = target.face_coords(result.on_target)
        cm = 100 * result.signed_m
        lim = max(float(np.percentile(np.abs(cm), 95)), 0.5)
        sc = ax.scatter(q[:, 0], q[:, 1], c=cm, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -lim, lim), s=1)
        fig.colorbar(sc, ax=ax, label="model point to true surface, cm (+ in front of the rock)", extend="both")
        d, dm = result.distance_m, result.doming
        bend = f"; bend {100 * dm.bend_m:.1f} cm over the face" if dm is not None else ""
        ax.set_title(f"Error: median {100 * d['median']:.1f} cm, 95 % {100 * d['p95']:.1f} cm{bend}", fontsize=10)
    else:
        ax.set_title("Error: no point on the target", fontsize=10)
    ax.set_xlim(axes[0].get_xlim())
    ax.set_ylim(axes[0].get_ylim())
    ax.set_xlabel("s along the face, m")
    ax.set_aspect("equal")
    fig.suptitle(f"Rehearsal of {scene.name}: {result.registered}/{result.photos} photos registered, "
                 f"{result.points:,} points ({result.status.value.split(':')[0]}); rendered photos: an upper bound",
                 fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""``survey.png``: the target seen from the face (views and GSD), the photos' footprints, and the track in elevation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from optplan.photogrammetry.camera import camera_axes
from optplan.photogrammetry.result import SurveyResult

__all__ = ["plot_survey", "footprints"]


def footprints(result: SurveyResult, positions: np.ndarray | None = None) -> list[np.ndarray]:
    """Each photo's frame corners projected along their rays onto the target's mean plane, in face coordinates
    ``(4, 2)`` (a photo whose corner ray misses the plane in front is left out)."""
    tg, ph, cam = result.target, result.photos, result.spec.camera
    assert tg is not None and ph is not None        # the footprints of a survey's photos (plot_survey asks then)
    C = ph.position if positions is None else positions
    axis, right, up = camera_axes(ph.yaw, ph.pitch_deg)
    th, tv = cam.half_tangents
    out = []
    for k in range(len(C)):
        rays = np.array([axis[k] + a * th * right[k] + b * tv * up[k] for a, b in ((-1, -1), (1, -1), (1, 1),
                                                                                  (-1, 1))])
        denom = rays @ tg.n
        lam = ((tg.centre - C[k]) @ tg.n) / np.where(np.abs(denom) > 1e-9, denom, np.nan)
        if np.all(lam > 0):
            out.append(tg.face_coords(C[k] + lam[:, None] * rays))
    return out


def plot_survey(result: SurveyResult, path: str | Path) -> Path:
    """Draw ``survey.png``: views per target point with the footprints, the finest GSD per point, and the track
    with the photos in elevation (along the face and up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tg = result.target
    assert tg is not None       # survey.png is drawn for a survey that has its target (write_survey asks then)
    st = tg.face_coords(tg.points)
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.5), constrained_layout=True)
    cov = result.coverage
    ax = axes[0]
    views = cov.views if cov is not None else np.zeros(len(st))
    sc = ax.scatter(st[:, 0], st[:, 1], c=np.minimum(views, 12), cmap="viridis", s=6, vmin=0, vmax=12)
    fig.colorbar(sc, ax=ax, label="views (in frame, at the GSD, within 60 deg; 12+)")
    if cov is not None and (~cov.covered).any():
        ax.scatter(*st[~cov.covered].T, marker="x", c="red", s=12, label="not covered (< 2 unoccluded views)")
    if result.photos is not None:
        colours = {p: f"C{i}" for i, p in enumerate(result.spec.pitches_deg)}
        for k, fp in enumerate(footprints(result)):
            ax.fill(*fp.T, fill=False, lw=0.5, ec=colours[result.photos.pitch_deg[k]], alpha=0.6)
        for p, c in colours.items():
            ax.plot([], [], c=c, lw=1, label=f"footprints, pitch {p:g} deg")
    ax.set(xlabel="along the face s (m)", ylabel="up the face t (m)", aspect="equal",
           title=f"coverage {cov.fraction:.3f}" if cov is not None else "target")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=7)
    ax = axes[1]
    gsd = 100 * (cov.best_gsd_m if cov is not None else np.full(len(st), np.nan))
    sc = ax.scatter(st[:, 0], st[:, 1], c=np.where(np.isfinite(gsd), gsd, np.nan), cmap="magma_r", s=6,
                    vmax=result.spec.gsd_cm)
    fig.colorbar(sc, ax=ax, label="finest GSD of the views (cm/px)")
    ax.set(xlabel="along the face s (m)", ylabel="up the face t (m)", aspect="equal",
           title=f"GSD asked: {result.spec.gsd_cm:g} cm/px")
    ax = axes[2]                                    # elevation seen from the face: along it, and up
    ax.scatter(st[:, 0], tg.points[:, 2], s=2, c="0.6", label="target")
    if result.plan is not None:
        P = result.plan.planner.path
        ax.plot(tg.face_coords(P)[:, 0], P[:, 2], lw=0.8, c="C0", label="survey path")
    if result.photos is not None:
        ax.scatter(tg.face_coords(result.photos.position)[:, 0], result.photos.position[:, 2], s=10, c="C3",
                   zorder=3, label=f"{len(result.photos)} photos")
    start = result.scene.start
    ax.plot(tg.face_coords(start)[0, 0], start[2], "k^", label="start / home")
    ax.set(xlabel="along the face s (m)", ylabel="z up (m)", title=f"{result.scene.name}: "
           f"{result.status.value}"[:90])
    ax.legend(loc="best", fontsize=7)
    try:                                    # exactly ``path``: no suffix of matplotlib's own added
        fig.savefig(path, dpi=110, format=Path(path).suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return Path(path)

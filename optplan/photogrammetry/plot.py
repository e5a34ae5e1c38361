"""``survey.png``: the target seen from the face (views and GSD), the photos' footprints, and the track in elevation."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from optplan.photogrammetry.camera import camera_axes
from optplan.photogrammetry.coverage import MIN_TRIANGULATION_DEG
from optplan.photogrammetry.headings import draw_headings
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


def _lane_paths(result: SurveyResult) -> list[np.ndarray]:
    """The lanes' camera paths: the survey's, else those planned before a refusal in the lanes' step."""
    if result.lanes is not None:
        return [ln.path for ln in result.lanes.lanes]
    return list(result.lanes_so_far)


def _mark_refusal(ax: Any, result: SurveyResult, to_axes: Any) -> None:
    """A red star where the survey was refused (:attr:`SurveyResult.refused_at`), in the panel's coordinates."""
    if result.refused_at is not None:
        x, y = to_axes(np.asarray(result.refused_at)[None])
        ax.plot([x], [y], marker="*", ms=16, c="red", ls="none", zorder=5, label="refused here")


def plot_survey(result: SurveyResult, path: str | Path) -> Path:
    """Draw ``survey.png``: views per target point with the footprints, the finest GSD per point (or, for a survey
    refused before its photos, the lanes planned so far), and the track with the photos in elevation (along the
    face and up); where a refusal says where it happened, a red star marks the place in every panel, and the
    heading gives the status and the whole reason."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    assert result.target is not None    # survey.png is drawn for a survey that has its target (write_survey asks)
    fig, axes = plt.subplots(1, 3, figsize=(18, 6), constrained_layout=True)
    _views_panel(fig, axes[0], result)
    _gsd_panel(fig, axes[1], result)
    _track_panel(axes[2], result)
    flights = f" in {len(result.flights)} flights (flight-1/ ...)" if result.flights else ""
    heading = f"{result.scene.name}: {result.status.value}{flights}" + ("" if result.success else
                                                                          f"\n{result.reason}")
    fig.suptitle("\n".join(textwrap.fill(line, 170) for line in heading.split("\n")), fontsize=9)
    try:                                    # exactly ``path``: no suffix of matplotlib's own added
        fig.savefig(path, dpi=110, format=Path(path).suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return Path(path)


def _face_axes(ax: Any, title: str) -> None:
    ax.set(xlabel="along the face s (m)", ylabel="up the face t (m)", aspect="equal", title=title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=7)


def _views_panel(fig: Any, ax: Any, result: SurveyResult) -> None:
    """Views per target point, the points not covered and the photos' footprints."""
    tg, cov = result.target, result.coverage
    assert tg is not None
    st = tg.face_coords(tg.points)
    if cov is None:
        ax.scatter(st[:, 0], st[:, 1], s=6, c="0.7", label="target (no photo planned)")
    else:
        sc = ax.scatter(st[:, 0], st[:, 1], c=np.minimum(cov.views, 12), cmap="viridis", s=6, vmin=0, vmax=12)
        fig.colorbar(sc, ax=ax, label="views (in frame, at the GSD on the rock, within 60 deg; 12+)")
        if (~cov.covered).any():
            ax.scatter(*st[~cov.covered].T, marker="x", c="red", s=12,
                       label=f"not covered (< {cov.min_views} unoccluded views, or none {MIN_TRIANGULATION_DEG:g} deg "
                       "apart)")
    if result.photos is not None:
        colours = {p: f"C{i}" for i, p in enumerate(result.spec.pitches_deg)}
        for k, fp in enumerate(footprints(result)):
            ax.fill(*fp.T, fill=False, lw=0.5, ec=colours[result.photos.pitch_deg[k]], alpha=0.6)
        for p, c in colours.items():
            ax.plot([], [], c=c, lw=1, label=f"footprints, pitch {p:g} deg")
    _mark_overlaps(ax, result)
    _mark_refusal(ax, result, lambda q: tg.face_coords(q)[0])
    _face_axes(ax, f"coverage {cov.fraction:.3f}" if cov is not None else "target: no photo planned")


def _mark_overlaps(ax: Any, result: SurveyResult) -> None:
    """Where the overlap achieved falls below what was asked: a ring on the centre of what each such photo views
    (forward overlap with the next photo of its lane), a square on the middle of each such lane's photos' views
    (side overlap with the next lane up), in face coordinates."""
    ov, tg, ph = result.overlaps, result.target, result.photos
    if ov is None or tg is None or ph is None:
        return
    low_f, low_s = ov.below()
    low_f &= np.isfinite(ov.centres).all(axis=1)
    if low_f.any():
        worst = float(np.nanmin(ov.forward))
        ax.scatter(*tg.face_coords(ov.centres[low_f]).T, marker="o", s=60, facecolors="none", edgecolors="orange",
                   zorder=4, label=f"forward overlap < {ov.front_asked:g} asked: {int(low_f.sum())} photos "
                   f"(least {worst:.2f})")
    lanes = [j for j in np.flatnonzero(low_s) if np.isfinite(ov.centres[ov.lane == j]).all(axis=1).any()]
    if lanes:
        mids = np.array([np.nanmedian(ov.centres[ov.lane == j], axis=0) for j in lanes])
        ax.scatter(*tg.face_coords(mids).T, marker="s", s=70, facecolors="none", edgecolors="magenta", zorder=4,
                   label=f"side overlap < {ov.side_asked:g} asked: {len(lanes)} lanes (least "
                   f"{float(np.nanmin(ov.side)):.2f})")


def _gsd_panel(fig: Any, ax: Any, result: SurveyResult) -> None:
    """The finest GSD per target point; for a survey refused before its photos, the lanes planned so far."""
    tg, cov = result.target, result.coverage
    assert tg is not None
    st = tg.face_coords(tg.points)
    if cov is not None:
        gsd = 100 * cov.best_gsd_m
        sc = ax.scatter(st[:, 0], st[:, 1], c=np.where(np.isfinite(gsd), gsd, np.nan), cmap="magma_r", s=6,
                        vmax=result.spec.gsd_cm)
        fig.colorbar(sc, ax=ax, label="finest GSD of the views (cm/px)")
        title = f"GSD asked: {result.spec.gsd_cm:g} cm/px"
    else:                   # refused before the photos: the lanes planned so far, projected onto the face
        ax.scatter(st[:, 0], st[:, 1], s=6, c="0.8", label="target")
        lanes = _lane_paths(result)
        for k, lane in enumerate(lanes):
            ax.plot(*tg.face_coords(lane).T, lw=1, c="C0", label="lanes planned (on the face)" if k == 0 else None)
        n = len(lanes)
        title = f"{n} lane{'s' if n != 1 else ''} planned before the refusal (GSD asked {result.spec.gsd_cm:g} cm/px)"
    _mark_refusal(ax, result, lambda q: tg.face_coords(q)[0])
    _face_axes(ax, title)


def _track_panel(ax: Any, result: SurveyResult) -> None:
    """The target, the survey path (or the lanes planned so far) and the photos in elevation."""
    tg = result.target
    assert tg is not None
    ax.scatter(tg.face_coords(tg.points)[:, 0], tg.points[:, 2], s=2, c="0.6", label="target")
    if result.flights:
        limit = result.spec.max_flight_min
        for k, f in enumerate(result.flights):
            assert f.plan is not None       # a flight of a survey has its plan
            P, minutes = f.plan.planner.path, f.extras.get("flight_time_s", np.nan) / 60
            battery = f", {minutes / limit:.0%} of the battery" if limit else ""
            ax.plot(tg.face_coords(P)[:, 0], P[:, 2], lw=0.8, c=f"C{k % 10}",
                    label=f"flight {k + 1}: {minutes:.1f} min{battery}, {len(f.photos or ())} photos")
    elif result.plan is not None:
        P = result.plan.planner.path
        ax.plot(tg.face_coords(P)[:, 0], P[:, 2], lw=0.8, c="C0", label="survey path")
    else:
        for k, lane in enumerate(_lane_paths(result)):
            ax.plot(tg.face_coords(lane)[:, 0], lane[:, 2], lw=1, c="C0", label="lanes planned" if k == 0 else None)
    if result.kept is not None and len(result.kept):
        ax.scatter(tg.face_coords(result.kept.position)[:, 0], result.kept.position[:, 2], s=10, c="0.3",
                   zorder=3, label=f"{len(result.kept)} photos kept (taken before the resume)")
    if result.photos is not None:
        ax.scatter(tg.face_coords(result.photos.position)[:, 0], result.photos.position[:, 2], s=10,
                   c="C3" if not result.flights else "k", marker="o" if not result.flights else ".",
                   zorder=3, label=f"{len(result.photos)} photos")
    start = result.scene.start
    ax.plot(tg.face_coords(start)[0, 0], start[2], "k^", label="start / home")
    if result.gcps:
        g = np.array([m.position for m in result.gcps])
        ax.scatter(tg.face_coords(g)[:, 0], g[:, 2], marker="s", s=40, facecolors="none", edgecolors="m", zorder=4,
                   label=f"{len(g)} ground control markers (gcp.csv)")
        for i, q in enumerate(g):
            ax.annotate(f"GCP{i + 1}", (tg.face_coords(q[None])[0, 0], q[2]), fontsize=6, color="m",
                        xytext=(3, 3), textcoords="offset points")
    draw_headings(ax, result)
    _mark_refusal(ax, result, lambda q: np.array([tg.face_coords(q)[0, 0], q[0, 2]]))
    ax.set(xlabel="along the face s (m)", ylabel="z up (m)", title="the track in elevation (along the face, up)")
    ax.legend(loc="best", fontsize=7)

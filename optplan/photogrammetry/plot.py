"""``survey.png``: the target seen from the face (views and GSD), the photos' footprints, the track in elevation and
on a map.

The face panels use the face's own frame (``s`` along the face, ``t`` up it, both through the target's centre); their
axis labels give its bearing and slope, and the first panel's heading where ``s = t = 0`` lies (ENU and, with the
scene's origin, latitude and longitude). The map is in ENU metres with latitude and longitude on its other axes.
Legends sit under their panels, off the data; the views' colour scale is discrete from 0 to
:data:`VIEWS_SHOWN` (and more), the threshold of a covered point marked on it.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from optplan.photogrammetry.camera import camera_axes
from optplan.photogrammetry.coverage import MIN_TRIANGULATION_DEG
from optplan.photogrammetry.headings import draw_headings
from optplan.photogrammetry.result import SurveyResult

__all__ = ["plot_survey", "survey_figure", "footprints", "VIEWS_SHOWN"]

VIEWS_SHOWN = 6
"""The views colour scale resolves 0 .. this many views, one colour each (more are drawn as this many)."""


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
    """A red cross where the survey was refused (:attr:`SurveyResult.refused_at`), in the panel's coordinates."""
    if result.refused_at is not None:
        x, y = to_axes(np.asarray(result.refused_at)[None])
        ax.plot([x], [y], marker="X", ms=14, c="red", mec="k", ls="none", zorder=11, label="refused here")


def plot_survey(result: SurveyResult, path: str | Path) -> Path:
    """Draw ``survey.png`` (:func:`survey_figure`); returns the file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = survey_figure(result)
    try:                                    # exactly ``path``: no suffix of matplotlib's own added
        fig.savefig(path, dpi=110, format=Path(path).suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return Path(path)


def survey_figure(result: SurveyResult) -> Any:
    """The figure of ``survey.png``: views per target point with the footprints, the finest GSD per point (or, for a
    survey refused before its photos, the lanes planned so far), the track with the photos in elevation (along the
    face and up), and a map (ENU, with latitude and longitude); where a refusal says where it happened, a red cross
    marks the place in every panel, and the heading gives the status and the whole reason. The caller closes it."""
    import matplotlib.pyplot as plt

    assert result.target is not None    # survey.png is drawn for a survey that has its target (write_survey asks)
    fig, axes = plt.subplots(2, 2, figsize=(17, 13), constrained_layout=True)
    _views_panel(fig, axes[0, 0], result)
    _gsd_panel(fig, axes[0, 1], result)
    _track_panel(axes[1, 0], result)
    _map_panel(axes[1, 1], result)
    flights = f" in {len(result.flights)} flights (flight-1/ ...)" if result.flights else ""
    heading = f"{result.scene.name}: {result.status.value}{flights}" + ("" if result.success else
                                                                          f"\n{result.reason}")
    fig.suptitle("\n".join(textwrap.fill(line, 150) for line in heading.split("\n")), fontsize=10)
    return fig


def _legend_below(ax: Any, ncol: int = 2) -> None:
    """The panel's legend under its tick labels and axis label, off the data, whatever the height of the axes."""
    from matplotlib.transforms import offset_copy

    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=ncol, fontsize=7, frameon=False,
                  bbox_transform=offset_copy(ax.transAxes, ax.figure, y=-32, units="points"))


def _bearing_deg(v: np.ndarray) -> float:
    """Compass bearing of the horizontal part of the ENU direction ``v``, degrees from north, clockwise."""
    return float(np.degrees(np.arctan2(v[0], v[1])) % 360.0)


def _s_label(result: SurveyResult) -> str:
    tg = result.target
    assert tg is not None
    return f"s along the face (m), toward bearing {_bearing_deg(tg.u):.0f}°"


def _origin_text(result: SurveyResult) -> str:
    """Where the face frame's ``s = t = 0`` lies: ENU and latitude, longitude."""
    from optplan.photogrammetry.places import where

    tg = result.target
    assert tg is not None
    return f"s = t = 0 at {where(result.scene, tg.centre)}"


def _face_axes(ax: Any, result: SurveyResult, title: str) -> None:
    tg = result.target
    assert tg is not None
    ax.set(xlabel=_s_label(result), ylabel=f"t up the face (m), slope {tg.slope_deg:.0f}°", aspect="equal")
    ax.set_title(title, fontsize=10)
    _legend_below(ax)


def _views_panel(fig: Any, ax: Any, result: SurveyResult) -> None:
    """Views per target point, the points not covered and the photos' footprints."""
    tg, cov = result.target, result.coverage
    assert tg is not None
    st = tg.face_coords(tg.points)
    if cov is None:
        ax.scatter(st[:, 0], st[:, 1], s=6, c="0.7", label="target (no photo planned)")
    else:
        from matplotlib.colors import BoundaryNorm, ListedColormap

        top, need = max(VIEWS_SHOWN, cov.min_views), cov.min_views
        cmap = ListedColormap(plt_colors("Reds_r", need) + plt_colors("viridis", top + 1 - need))
        norm = BoundaryNorm(np.arange(-0.5, top + 1.0), cmap.N)
        sc = ax.scatter(st[:, 0], st[:, 1], c=np.minimum(cov.views, top), cmap=cmap, norm=norm, s=6)
        cbar = fig.colorbar(sc, ax=ax, ticks=range(top + 1),
                            label=f"views (in frame, at the GSD on the rock, within 60 deg); {need}+ needed")
        cbar.ax.set_yticklabels([str(k) for k in range(top)] + [f"{top}+"])
        cbar.ax.set_gid("views-colorbar")
        cbar.ax.axhline(need - 0.5, color="k", lw=2)
        cbar.ax.text(1.0, need - 0.5, f" threshold {need}", transform=cbar.ax.get_yaxis_transform(),
                     fontsize=7, va="center", ha="left", rotation=90)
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
    _face_axes(ax, result, (f"coverage {cov.fraction:.3f}" if cov is not None else "target: no photo planned")
               + "\n" + _origin_text(result))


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
        cbar = fig.colorbar(sc, ax=ax, label=f"finest GSD of the views (cm/px); asked ≤ {result.spec.gsd_cm:g}")
        cbar.ax.axhline(result.spec.gsd_cm, color="k", lw=2)
        title = f"GSD asked: {result.spec.gsd_cm:g} cm/px"
    else:                   # refused before the photos: the lanes planned so far, projected onto the face
        ax.scatter(st[:, 0], st[:, 1], s=6, c="0.8", label="target")
        lanes = _lane_paths(result)
        for k, lane in enumerate(lanes):
            ax.plot(*tg.face_coords(lane).T, lw=1, c="C0", label="lanes planned (on the face)" if k == 0 else None)
        n = len(lanes)
        title = f"{n} lane{'s' if n != 1 else ''} planned before the refusal (GSD asked {result.spec.gsd_cm:g} cm/px)"
    _mark_refusal(ax, result, lambda q: tg.face_coords(q)[0])
    _face_axes(ax, result, title)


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
    ax.set(xlabel=_s_label(result), ylabel="z up (m, ENU)")
    ax.set_title("the track in elevation (along the face, up), seen from in front of the face", fontsize=10)
    _legend_below(ax)


def plt_colors(name: str, n: int) -> list[Any]:
    """``n`` colours spread over the colormap ``name``."""
    import matplotlib

    cmap = matplotlib.colormaps[name]
    return [cmap(x) for x in np.linspace(0.1, 0.9, n)] if n > 1 else [cmap(0.6)] * n


def _map_panel(ax: Any, result: SurveyResult) -> None:
    """The survey on a map: ENU metres (x east, y north) with the scene's obstacles (terrain as contours), the
    target, the track or the lanes planned so far, the photos, the refusal; latitude and longitude on the top and
    right axes where the scene has an origin."""
    from apf.plot import plot_view

    tg, scene = result.target, result.scene
    assert tg is not None
    if result.flights:
        paths = {f"flight {k + 1}": f.plan.planner.path for k, f in enumerate(result.flights) if f.plan is not None}
    elif result.plan is not None:
        paths = {"survey path": result.plan.planner.path}
    else:
        paths = {f"lane {k + 1} planned": lane for k, lane in enumerate(_lane_paths(result))}
    if scene.dimension == 3:
        plot_view(scene, paths, ax=ax, plane="xy", legend=False)
    ax.scatter(tg.points[:, 0], tg.points[:, 1], s=2, c="0.55", zorder=4, label="target")
    if result.photos is not None:
        ax.scatter(result.photos.position[:, 0], result.photos.position[:, 1], s=8, c="C3", zorder=6,
                   label=f"{len(result.photos)} photos")
    _mark_refusal(ax, result, lambda q: q[0, :2])
    pts = np.vstack([tg.points[:, :2]] + [np.asarray(p)[:, :2] for p in paths.values()] + [scene.start[None, :2]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 1.0
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set(xlabel="x east (m, ENU)", ylabel="y north (m, ENU)", aspect="equal")
    title = "map (ENU about the scene's origin)"
    if scene.origin is not None:
        import pymap3d

        o = scene.origin
        lat0, lon0, _ = pymap3d.enu2geodetic(0.0, 0.0, 0.0, o.lat, o.lon, o.alt)
        lat1, _, _ = pymap3d.enu2geodetic(0.0, 1.0, 0.0, o.lat, o.lon, o.alt)
        _, lon1, _ = pymap3d.enu2geodetic(1.0, 0.0, 0.0, o.lat, o.lon, o.alt)
        dlat, dlon = float(lat1 - lat0), float(lon1 - lon0)
        top = ax.secondary_xaxis("top", functions=(lambda x: lon0 + x * dlon, lambda v: (v - lon0) / dlon))
        right = ax.secondary_yaxis("right", functions=(lambda y: lat0 + y * dlat, lambda v: (v - lat0) / dlat))
        top.set_xlabel("longitude (deg, WGS84)", fontsize=8)
        right.set_ylabel("latitude (deg, WGS84)", fontsize=8)
        for sec in (top, right):
            sec.tick_params(labelsize=7)
            sec.gid = "latlon"
        from matplotlib.ticker import FormatStrFormatter

        top.xaxis.set_major_formatter(FormatStrFormatter("%.5f"))
        right.yaxis.set_major_formatter(FormatStrFormatter("%.5f"))
        title += f": origin lat {o.lat:.5f}, lon {o.lon:.5f}"
    ax.set_title(title, fontsize=10)
    _legend_below(ax, ncol=3)

"""The preview's two Plotly figures: the scene in 3-D, and the plan view in latitude/longitude over the ground's
hillshade; and the per-sample data the page's time slider reads.

Distances are the judge's (:func:`apf.judge.judge_path` for the least clearance of each path, the obstacles' exact
signed distance at each slider stop), never the field's.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from optplan.limits import limit

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from apf.scene import Scene
    from optplan.preview.data import Preview, SurveyLayer

__all__ = ["scene_figure", "map_figure", "slider_data", "closest_approaches", "speed_limits", "stopped", "view_box",
           "Geo"]

CYLINDER_SIDES = 32
TERRAIN_NODES = 120
"""Most terrain grid nodes per axis drawn (the DEM is resampled to this: the page stays small and fast)."""
HEADING_ARROWS = 24
"""Heading arrows along the trajectory."""
VIEWS_SHOWN = 6
"""The views colour scale runs 0 to this (a point with more views shows as this many)."""
_PATH_COLOURS = ("#7f7f7f", "#17becf", "#9467bd", "#8c564b", "#e377c2", "#bcbd22")


class Geo:
    """ENU to latitude/longitude about the scene's origin (``None``: the plan view is drawn in ENU metres)."""

    def __init__(self, scene: Scene):
        from optplan.setpoints.mission import Home

        self.home = Home.of_scene(scene)

    def latlon(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude (degrees) of ENU points ``(n, 3)``; east and north (m) without an origin."""
        P = np.atleast_2d(np.asarray(p, dtype=float))
        if len(P) == 0:
            return np.zeros(0), np.zeros(0)
        if self.home is None:
            return P[:, 1].copy(), P[:, 0].copy()
        lat, lon, _ = self.home.geodetic(P)
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)

    @property
    def aspect(self) -> float:
        """Length of a y unit over an x unit on the plan view (1 / cos(latitude) in degrees, so metres are square)."""
        return 1.0 if self.home is None else 1.0 / math.cos(math.radians(self.home.lat))


def view_box(preview: Preview) -> tuple[np.ndarray, np.ndarray]:
    """The part of the scene the views show, ENU ``(3,)`` corners: what is planned (paths, trajectory, target,
    photos, start and goal) with a fifth of its size about it (at least 5 m), within the scene's bounds; the whole
    bounds for a scene of the planner's own size."""
    scene = preview.scene
    lo = np.array([*scene.bounds_min[:2], scene.bounds_min[2] if scene.dimension == 3 else 0.0])
    hi = np.array([*scene.bounds_max[:2], scene.bounds_max[2] if scene.dimension == 3 else 2 * scene.altitude])
    parts = [scene.lift(np.vstack([scene.start, scene.goal])), *preview.paths.values()]
    if preview.track is not None:
        parts.append(preview.track.position)
    if preview.survey is not None:
        parts += [preview.survey.points, preview.survey.photo_position]
    P = np.vstack([p for p in parts if len(p)])
    a, b = P.min(axis=0), P.max(axis=0)
    pad = np.maximum(0.2 * (b - a), 5.0)
    a, b = np.maximum(a - pad, lo), np.minimum(b + pad, hi)
    a[2], b[2] = lo[2], max(b[2], min(hi[2], b[2] + pad[2]))
    return a, b


def speed_limits(preview: Preview) -> list[tuple[str, float, str]]:
    """The speed limits the trajectory is judged against: ``(label, value, unit)``."""
    return [(lim.label, float(lim.bound(preview.vehicle)), lim.unit)
            for lim in (limit(k) for k in ("speed_xy", "speed_up", "speed_down"))]


def closest_approaches(preview: Preview) -> list[tuple[str, float, np.ndarray]]:
    """Each path's least clearance by the judge and where it is: ``(name, metres, point)``."""
    from apf.judge import judge_path

    scene, out = preview.scene, []
    paths = dict(preview.paths)
    if preview.track is not None:
        paths["trajectory"] = preview.track.position
    for name, path in paths.items():
        P = path[:, : scene.dimension]
        if len(P) < 1 or not scene.obstacles:
            continue
        verdict = judge_path(scene, P)
        k = min(verdict.segment, len(P) - 1)
        a, b = path[k], path[min(k + 1, len(P) - 1)]
        s = np.linspace(0.0, 1.0, 21)[:, None]
        pts = a + s * (b - a)
        d = scene.geometry.distance(pts[:, : scene.dimension])
        out.append((name, float(verdict.min_clearance_m), pts[int(np.argmin(d))]))
    return out


def slider_data(preview: Preview, geo: Geo) -> dict[str, Any] | None:
    """What the time slider shows at each stop: time, ENU position, latitude/longitude, speed and the exact distance
    to the nearest obstacle (``None`` without a trajectory)."""
    tr = preview.track
    if tr is None:
        return None
    scene = preview.scene
    lat, lon = geo.latlon(tr.position)
    dist = scene.geometry.distance(tr.position[:, : scene.dimension]) if scene.obstacles else \
        np.full(len(tr.t), np.inf)
    return {"t": _r(tr.t, 2), "x": _r(tr.position[:, 0], 2), "y": _r(tr.position[:, 1], 2),
            "z": _r(tr.position[:, 2], 2), "lat": _r(lat, 7), "lon": _r(lon, 7),
            "speed": _r(np.linalg.norm(tr.velocity, axis=1), 2),
            "dist": [None if not math.isfinite(v) else round(float(v), 3) for v in dist],
            "geodetic": geo.home is not None}


def _r(a: np.ndarray, digits: int) -> list[float]:
    return [round(float(v), digits) for v in np.asarray(a, dtype=float)]


# -- the 3-D view ---------------------------------------------------------------------------------------------------
def scene_figure(preview: Preview) -> go.Figure:
    """The scene in 3-D: obstacles, start and take-off, paths, the trajectory coloured by speed with its heading,
    the least clearances, the survey's target, photos and lanes, and the vehicle marker the slider moves (the last
    trace)."""
    import plotly.graph_objects as go

    scene = preview.scene
    fig = go.Figure()
    for trace in _obstacle_traces(scene, view_box(preview)):
        fig.add_trace(trace)
    for k, (name, path) in enumerate(preview.paths.items()):
        fig.add_trace(go.Scatter3d(x=path[:, 0], y=path[:, 1], z=path[:, 2], mode="lines", name=name,
                                   line={"color": _PATH_COLOURS[k % len(_PATH_COLOURS)], "width": 3, "dash": "dash"}))
    _endpoints(fig, scene)
    if preview.track is not None:
        _trajectory(fig, preview)
    if preview.survey is not None:
        _survey_3d(fig, preview.survey)
    for name, d, p in closest_approaches(preview):
        broken = d < scene.clearance - 1e-9
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers+text", text=[f"{d:.2f} m"],
                                   name=f"least clearance, {name}: {d:.3f} m (required {scene.clearance:g} m)",
                                   marker={"size": 6, "color": "red" if broken else "orange", "symbol": "x"}))
    for name, p in stopped(preview):
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers+text", text=["stopped here"],
                                   name=f"{name} ends short of the goal", marker={"size": 9, "color": "red",
                                                                                  "symbol": "circle-open"}))
    if preview.track is not None:
        p = preview.track.position[0]
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers", name="vehicle (slider)",
                                   marker={"size": 8, "color": "black", "symbol": "diamond"}))
    lo, hi = view_box(preview)
    zmin, zmax = lo[2], hi[2]
    span = hi - lo
    ratio = span / span.max()
    fig.update_layout(
        scene={"xaxis": {"title": {"text": "east x (m)"}, "range": [lo[0], hi[0]]},
               "yaxis": {"title": {"text": "north y (m)"}, "range": [lo[1], hi[1]]},
               "zaxis": {"title": {"text": "up z (m)"}, "range": [zmin, zmax]},
               "domain": {"x": [0.0, 0.78]}, "aspectmode": "manual",
               "aspectratio": {"x": ratio[0], "y": ratio[1], "z": max(ratio[2], 0.15)}},
        margin={"l": 0, "r": 0, "t": 30, "b": 0},
        legend={"orientation": "h", "x": 0, "y": 0, "yanchor": "top", "font": {"size": 10}},
        title={"text": "3-D view (drag to turn, scroll to zoom; click a legend entry to hide it)",
               "font": {"size": 13}})
    fig.update_layout(scene_camera={"eye": _eye(preview)})
    return fig


def _eye(preview: Preview) -> dict[str, float]:
    """Where the 3-D view looks from: a survey's face from the photos' side; a plan from the side of the start to
    goal line (its left), a little above, so that a path over or round an obstacle reads as such."""
    scene = preview.scene
    if preview.survey is not None and len(preview.survey.photo_position):
        look = preview.survey.photo_position.mean(axis=0) - preview.survey.points.mean(axis=0)
        k, z = 1.3, 0.6
    else:
        d = scene.lift(scene.goal[None])[0] - scene.lift(scene.start[None])[0]
        look = np.array([-d[1], d[0], 0.0]) if np.linalg.norm(d[:2]) > 1e-9 else np.array([1.0, 1.0, 0.0])
        k, z = 1.6, 1.0
    look = look / max(float(np.linalg.norm(look[:2])), 1e-9) * k
    return {"x": float(look[0]), "y": float(look[1]), "z": z}


def stopped(preview: Preview) -> list[tuple[str, np.ndarray]]:
    """The paths of a failed plan that end short of the goal (by more than the clearance), and where."""
    if preview.success:
        return []
    goal = preview.scene.lift(preview.scene.goal[None])[0]
    return [(name, path[-1]) for name, path in preview.paths.items()
            if len(path) and np.linalg.norm(path[-1] - goal) > preview.scene.clearance]


def _obstacle_traces(scene: Scene, box: tuple[np.ndarray, np.ndarray]) -> list[Any]:
    import plotly.graph_objects as go

    from apf.obstacles.box import Box
    from apf.obstacles.cylinder import Cylinder

    traces: list[Any] = []
    tris: list[np.ndarray] = []
    for o in scene.obstacles:
        if hasattr(o, "grid_xy"):
            x, y, z = terrain_grid(o, box)
            traces.append(go.Surface(x=x, y=y, z=z, colorscale="earth", showscale=False, name="terrain (DEM)",
                                     showlegend=True, opacity=1.0, hovertemplate="ground %{z:.1f} m<extra></extra>",
                                     lighting={"ambient": 0.55, "diffuse": 0.8, "roughness": 0.9}))
        elif getattr(o, "surface", None) is not None:
            surface = getattr(o, "surface")  # noqa: B009  (a mesh obstacle's triangles; not every obstacle has them)
            v, f = np.asarray(surface.vertices), np.asarray(surface.faces)
            traces.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], color="#a08c78",
                                    flatshading=True, name="mesh", showlegend=True,
                                    hovertemplate="mesh %{z:.1f} m<extra></extra>"))
        elif isinstance(o, Box):
            lo, hi = _box_extent(o, scene)
            tris.append(_box_triangles(lo, hi))
        elif isinstance(o, Cylinder):
            z0, z1 = o.z if o.z is not None else (scene.bounds_min[2], scene.bounds_max[2]) if scene.dimension == 3 \
                else (0.0, 2 * scene.altitude)
            tris.append(_prism(np.asarray(o.center[:2], dtype=float), float(o.radius), float(z0), float(z1)))
    if tris:
        T = np.concatenate(tris)
        v = T.reshape(-1, 3)
        idx = np.arange(len(v)).reshape(-1, 3)
        traces.append(go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=idx[:, 0], j=idx[:, 1], k=idx[:, 2],
                                color="#8a9bb0", opacity=0.55, flatshading=True, name="obstacles (boxes, cylinders)",
                                showlegend=True, hovertemplate="obstacle, z %{z:.1f} m<extra></extra>"))
    return traces


def terrain_grid(terrain: Any, box: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The terrain's heights on a grid of at most :data:`TERRAIN_NODES` nodes a side over the view ``box``."""
    (x0, y0, _), (x1, y1, _) = box
    step = max(float(max(x1 - x0, y1 - y0)) / (TERRAIN_NODES - 1), 1e-3)
    x = np.linspace(x0, x1, max(int(np.ceil((x1 - x0) / step)) + 1, 2))
    y = np.linspace(y0, y1, max(int(np.ceil((y1 - y0) / step)) + 1, 2))
    X, Y = np.meshgrid(x, y)
    return x, y, np.asarray(terrain.height(np.column_stack([X.ravel(), Y.ravel()]))).reshape(X.shape)


def _contour_step(z: np.ndarray) -> float:
    span = float(np.nanmax(z) - np.nanmin(z))
    raw = max(span / 12.0, 0.1)
    mag = 10 ** math.floor(math.log10(raw))
    return float(min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=10 * mag))


def _box_extent(o: Any, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(o.lo, dtype=float), np.asarray(o.hi, dtype=float)
    if scene.dimension == 2:
        lo, hi = np.append(lo, 0.0), np.append(hi, 2 * scene.altitude)
    return lo, hi


def _box_triangles(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    quads = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 3, 7, 4]]
    return np.array([[c[q[0]], c[q[k]], c[q[k + 1]]] for q in quads for k in (1, 2)])


def _prism(centre: np.ndarray, r: float, z0: float, z1: float) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, CYLINDER_SIDES, endpoint=False)
    ring = centre + r * np.column_stack([np.cos(a), np.sin(a)])
    nxt = np.roll(ring, -1, axis=0)

    def at(xy: np.ndarray, z: float) -> np.ndarray:
        return np.column_stack([xy, np.full(len(xy), z)])

    lo, hi, lo2, hi2 = at(ring, z0), at(ring, z1), at(nxt, z0), at(nxt, z1)
    c0, c1 = at(np.repeat(centre[None], len(a), 0), z0), at(np.repeat(centre[None], len(a), 0), z1)
    return np.concatenate([np.stack([lo, lo2, hi2], 1), np.stack([lo, hi2, hi], 1), np.stack([c0, lo2, lo], 1),
                           np.stack([c1, hi, hi2], 1)])


def _endpoints(fig: go.Figure, scene: Scene) -> None:
    import plotly.graph_objects as go

    s, g = scene.lift(scene.start[None])[0], scene.lift(scene.goal[None])[0]
    fig.add_trace(go.Scatter3d(x=[s[0]], y=[s[1]], z=[s[2]], mode="markers",
                               name="home (take-off point) and start", marker={"size": 6, "color": "green"}))
    fig.add_trace(go.Scatter3d(x=[g[0]], y=[g[1]], z=[g[2]], mode="markers", name="goal",
                               marker={"size": 6, "color": "purple"}))
    if scene.dimension == 3:
        for name, leg in (("take-off column", scene.takeoff_leg), ("landing column", scene.landing_leg)):
            if leg.low:
                a, b = np.asarray(leg.base, dtype=float), np.asarray(leg.top, dtype=float)
                fig.add_trace(go.Scatter3d(x=[a[0], b[0]], y=[a[1], b[1]], z=[a[2], b[2]], mode="lines", name=name,
                                           line={"color": "green", "width": 8}))


def _trajectory(fig: go.Figure, preview: Preview) -> None:
    import plotly.graph_objects as go

    tr = preview.track
    assert tr is not None           # drawn only with a trajectory
    speed = np.linalg.norm(tr.velocity, axis=1)
    limits = speed_limits(preview)
    top = max(limits[0][1], float(speed.max()))
    legend = ", ".join(f"{label} {v:g} {unit}" for label, v, unit in limits)
    fig.add_trace(go.Scatter3d(
        x=tr.position[:, 0], y=tr.position[:, 1], z=tr.position[:, 2], mode="lines",
        name=f"trajectory, coloured by speed (max {speed.max():.2f} m/s)",
        line={"color": speed, "colorscale": "Turbo", "cmin": 0.0, "cmax": top, "width": 6,
              "colorbar": {"title": {"text": "speed<br>(m/s)"}, "x": 0.80, "len": 0.55, "y": 0.7}},
        customdata=np.column_stack([tr.t, speed]),
        hovertemplate="t %{customdata[0]:.1f} s, %{customdata[1]:.2f} m/s<extra></extra>"))
    fig.add_trace(go.Scatter3d(x=[None], y=[None], z=[None], mode="lines", name=f"vehicle limits: {legend}",
                               line={"color": "white", "width": 0.1}))
    k = np.unique(np.linspace(0, len(tr.t) - 1, HEADING_ARROWS).round().astype(int))
    fig.add_trace(go.Scatter3d(**_arrows(tr.position[k], tr.yaw[k], _arrow(preview)), mode="lines",
                               name="heading (arrows)", line={"color": "#444", "width": 3}, hoverinfo="skip"))


def _arrows(at: np.ndarray, yaw: np.ndarray, length: float) -> dict[str, list[float | None]]:
    """Horizontal arrows of ``length`` m from each point ``at`` along its heading ``yaw`` (rad, ENU), as line
    segments with a two-stroke head (one line trace: cheap to draw in WebGL)."""
    d = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(len(yaw))])
    side = np.column_stack([-d[:, 1], d[:, 0], np.zeros(len(yaw))])
    tip = at + length * d
    out: dict[str, list[float | None]] = {"x": [], "y": [], "z": []}
    for a, t, dd, s in zip(at, tip, d, side, strict=True):
        for p in (a, t, t - 0.35 * length * (dd - 0.6 * s), None, t, t - 0.35 * length * (dd + 0.6 * s), None):
            for i, axis in enumerate("xyz"):
                out[axis].append(None if p is None else float(p[i]))
    return out


def _arrow(preview: Preview) -> float:
    """The heading arrows' length, m: a sixtieth of the view."""
    lo, hi = view_box(preview)
    return float(max((hi - lo)[:2].max() / 60.0, 0.15))


def _survey_3d(fig: go.Figure, layer: SurveyLayer) -> None:
    import plotly.graph_objects as go

    P = layer.points
    views = np.minimum(layer.views, VIEWS_SHOWN)
    fig.add_trace(go.Scatter3d(
        x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="markers", name=f"target, coloured by views ({layer.min_views} needed)",
        marker={"size": 3, "color": views, "cmin": 0, "cmax": VIEWS_SHOWN, "colorscale": _views_scale(layer.min_views),
                "colorbar": {"title": {"text": "views"}, "x": 0.89, "len": 0.55, "y": 0.7,
                             "tickvals": list(range(VIEWS_SHOWN + 1)),
                             "ticktext": [*map(str, range(VIEWS_SHOWN)), f"{VIEWS_SHOWN}+"]}},
        customdata=np.column_stack([layer.views, layer.gsd_cm]),
        hovertemplate="%{customdata[0]} views, GSD %{customdata[1]:.2f} cm/px<extra></extra>"))
    gsd = np.where(np.isfinite(layer.gsd_cm), layer.gsd_cm, np.nan)
    fig.add_trace(go.Scatter3d(
        x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="markers", visible="legendonly",
        name=f"target, coloured by GSD on the rock ({layer.gsd_cm_required:g} cm/px asked)",
        marker={"size": 3, "color": gsd, "cmin": 0.0, "cmax": 1.5 * layer.gsd_cm_required, "colorscale": "Viridis",
                "colorbar": {"title": {"text": "GSD<br>(cm/px)"}, "x": 0.98, "len": 0.55, "y": 0.7}},
        hovertemplate="GSD %{marker.color:.2f} cm/px<extra></extra>"))
    weak = ~layer.covered
    if weak.any() and len(layer.photo_t):
        fig.add_trace(go.Scatter3d(x=P[weak, 0], y=P[weak, 1], z=P[weak, 2], mode="markers",
                                   name=f"not covered: {int(weak.sum())} of {len(P)} points",
                                   marker={"size": 5, "color": "red", "symbol": "x"}))
    C = layer.photo_position
    if len(C):
        fig.add_trace(go.Scatter3d(
            x=C[:, 0], y=C[:, 1], z=C[:, 2], mode="markers", name=f"photos ({len(C)})",
            marker={"size": 3, "color": "black"}, customdata=np.column_stack([np.arange(1, len(C) + 1), layer.photo_t,
                                                                            layer.photo_pitch_deg]),
            hovertemplate="photo %{customdata[0]}, t %{customdata[1]:.1f} s, pitch %{customdata[2]:.0f}°"
                          "<extra></extra>"))
        fig.add_trace(_frustums(layer))
        lanes = layer.lanes()
        for pitch in dict.fromkeys(p for p, _ in lanes):        # one trace a pass: fewer traces draw faster
            runs = [np.vstack([lane, np.full((1, 3), np.nan)]) for p, lane in lanes if p == pitch]
            L = np.vstack(runs)
            fig.add_trace(go.Scatter3d(x=L[:, 0], y=L[:, 1], z=L[:, 2], mode="lines", connectgaps=False,
                                       name=f"lanes, gimbal pitch {pitch:g}° ({len(runs)})",
                                       line={"color": _pass_colour(pitch), "width": 4}))
    if layer.refused_at is not None:
        r = layer.refused_at
        fig.add_trace(go.Scatter3d(x=[r[0]], y=[r[1]], z=[r[2]], mode="markers+text", text=["blocked here"],
                                   name="where the survey was refused", marker={"size": 10, "color": "red",
                                                                                "symbol": "x"}))


def _pass_colour(pitch: float) -> str:
    return "#1f77b4" if pitch >= -15 else "#d62728" if pitch >= -45 else "#2ca02c"


def _views_scale(min_views: int) -> list[list[Any]]:
    """Red below ``min_views`` views, then light to dark green: the threshold reads at a glance."""
    edge = min_views / VIEWS_SHOWN
    return [[0.0, "#b2182b"], [max(edge - 1e-6, 0.0), "#f4a582"], [edge, "#d9f0d3"], [1.0, "#1b7837"]]


def _frustums(layer: SurveyLayer) -> Any:
    """Lines from each camera to its frame corners on the target's plane, and the footprint's outline."""
    import plotly.graph_objects as go

    xs: list[float | None] = []
    ys: list[float | None] = []
    zs: list[float | None] = []
    for c, corners in zip(layer.photo_position, layer.corners, strict=True):
        if not np.isfinite(corners).all():
            continue
        for q in corners:
            xs += [c[0], q[0], None]
            ys += [c[1], q[1], None]
            zs += [c[2], q[2], None]
        ring = np.vstack([corners, corners[:1]])
        xs += [*ring[:, 0], None]
        ys += [*ring[:, 1], None]
        zs += [*ring[:, 2], None]
    return go.Scatter3d(x=xs, y=ys, z=zs, mode="lines", name="frustums and footprints", visible="legendonly",
                        line={"color": "rgba(0,0,0,0.35)", "width": 1}, hoverinfo="skip")


# -- the plan view --------------------------------------------------------------------------------------------------
def map_figure(preview: Preview, geo: Geo) -> go.Figure:
    """The plan view: latitude/longitude (ENU metres without an origin) over the ground's hillshade with its
    contours, the obstacles with their heights, paths, photos, target and the vehicle marker (the last trace), a
    scale bar and a north arrow."""
    import plotly.graph_objects as go

    scene = preview.scene
    fig = go.Figure()
    box = view_box(preview)
    for o in scene.obstacles:
        if hasattr(o, "grid_xy"):
            _hillshade(fig, o, geo, box)
    _footprints_2d(fig, scene, geo)
    for k, (name, path) in enumerate(preview.paths.items()):
        lat, lon = geo.latlon(path)
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="lines", name=name, line={"color": _PATH_COLOURS[k % 6],
                                                                              "dash": "dash"}))
    if preview.survey is not None:
        lay = preview.survey
        lat, lon = geo.latlon(lay.points)
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers", name="target, by views",
                                 marker={"size": 4, "color": np.minimum(lay.views, VIEWS_SHOWN), "cmin": 0,
                                         "cmax": VIEWS_SHOWN, "colorscale": _views_scale(lay.min_views)}))
        lat, lon = geo.latlon(lay.photo_position)
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers", name="photos", marker={"size": 4, "color": "black"}))
        if lay.refused_at is not None:
            lat, lon = geo.latlon(lay.refused_at[None])
            fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers+text", text=["blocked here"], name="refused at",
                                     marker={"size": 14, "color": "red", "symbol": "x"}))
    if preview.track is not None:
        tr = preview.track
        lat, lon = geo.latlon(tr.position)
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="lines", name="trajectory", line={"color": "#ff7f0e", "width": 3},
                                 customdata=np.column_stack([tr.t, tr.position[:, 2]]),
                                 hovertemplate="t %{customdata[0]:.1f} s, z %{customdata[1]:.1f} m<extra></extra>"))
    s = scene.lift(scene.start[None])
    lat, lon = geo.latlon(s)
    fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers", name="home / start", marker={"size": 10, "color": "green"}))
    for name, p in stopped(preview):
        lat, lon = geo.latlon(p[None])
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers+text", text=["stopped here"], textposition="top center",
                                 name=f"{name} ends short of the goal",
                                 marker={"size": 14, "color": "red", "symbol": "circle-open", "line": {"width": 3}}))
    if preview.track is not None:
        lat, lon = geo.latlon(preview.track.position[:1])
        fig.add_trace(go.Scatter(x=lon, y=lat, mode="markers", name="vehicle (slider)",
                                 marker={"size": 12, "color": "black", "symbol": "diamond"}))
    _scale_and_north(fig, box, geo)
    x_title, y_title = ("longitude (°E)", "latitude (°N)") if geo.home is not None else \
        ("east x (m): the scene has no geodetic origin", "north y (m)")
    fig.update_layout(xaxis={"title": {"text": x_title}, "tickformat": ".5f" if geo.home else None},
                      yaxis={"title": {"text": y_title}, "scaleanchor": "x", "scaleratio": geo.aspect,
                             "tickformat": ".5f" if geo.home else None},
                      margin={"l": 60, "r": 10, "t": 30, "b": 50}, plot_bgcolor="#f4f4f0",
                      legend={"orientation": "h", "y": -0.18, "font": {"size": 10}},
                      title={"text": "plan view (north up)", "font": {"size": 13}})
    return fig


def _hillshade(fig: go.Figure, terrain: Any, geo: Geo, box: tuple[np.ndarray, np.ndarray]) -> None:
    """The DEM's hillshade (sun from the north-west, 45° high) with labelled height contours."""
    import plotly.graph_objects as go

    x, y, z = terrain_grid(terrain, box)
    dzdy, dzdx = np.gradient(z, y, x)
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(-dzdx, dzdy)
    az, alt = math.radians(315.0), math.radians(45.0)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - math.pi / 2 - aspect)
    lat, _ = geo.latlon(np.column_stack([np.zeros_like(y), y, np.zeros_like(y)]))
    _, lon = geo.latlon(np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]))
    fig.add_trace(go.Heatmap(x=lon, y=lat, z=np.clip(shade, 0, 1), colorscale="gray", showscale=False,
                             name="hillshade", hoverinfo="skip", zmin=0, zmax=1))
    xs: list[float | None] = []
    ys: list[float | None] = []
    labels: list[tuple[float, float, str]] = []
    for level, line in _contours(x, y, z):
        la, lo = geo.latlon(np.column_stack([line, np.zeros(len(line))]))
        xs += [*lo, None]
        ys += [*la, None]
        if len(line) > 8:
            labels.append((float(lo[len(lo) // 2]), float(la[len(la) // 2]), f"{level:g}"))
    fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", line={"color": "rgba(90,60,30,0.45)", "width": 0.8},
                             name=f"ground height, contours every {_contour_step(z):g} m", hoverinfo="skip"))
    step = max(len(labels) // 12, 1)
    fig.add_trace(go.Scatter(x=[p[0] for p in labels[::step]], y=[p[1] for p in labels[::step]], mode="text",
                             text=[p[2] for p in labels[::step]], textfont={"size": 9, "color": "#5a3c1e"},
                             showlegend=False, hoverinfo="skip"))


def _contours(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """The height contours of the grid ``z`` over ``x``, ``y`` every :func:`_contour_step` metres, as ``(level,
    (n, 2) ENU)`` lines (drawn as lines: the browser need not trace them)."""
    import contourpy

    gen = contourpy.contour_generator(x, y, z, line_type=contourpy.LineType.Separate)
    step = _contour_step(z)
    out = []
    for level in np.arange(np.ceil(np.nanmin(z) / step) * step, np.nanmax(z), step):
        out += [(float(level), np.asarray(line)) for line in gen.lines(level)]
    return out


def _footprints_2d(fig: go.Figure, scene: Scene, geo: Geo) -> None:
    """Boxes and cylinders from above, each filled and labelled with its height range."""
    import plotly.graph_objects as go

    from apf.obstacles.box import Box
    from apf.obstacles.cylinder import Cylinder

    rings: list[np.ndarray] = []
    heights: list[tuple[float, ...]] = []
    for o in scene.obstacles:
        if isinstance(o, Box):
            lo, hi = _box_extent(o, scene)
            rings.append(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]]]))
            heights.append((float(lo[2]), float(hi[2])))
        elif isinstance(o, Cylinder):
            a = np.linspace(0, 2 * np.pi, CYLINDER_SIDES + 1)
            rings.append(np.asarray(o.center[:2]) + o.radius * np.column_stack([np.cos(a), np.sin(a)]))
            heights.append(tuple(o.z) if o.z is not None else (float(scene.bounds_min[-1]),
                                                               float(scene.bounds_max[-1])))
    xs: list[float | None] = []
    ys: list[float | None] = []
    labels: list[tuple[float, float, str]] = []
    if rings:                           # one conversion for every ring: thousands of boxes in a blink
        flat = np.vstack(rings)
        lat_all, lon_all = geo.latlon(np.column_stack([flat, np.zeros(len(flat))]))
        ends = np.cumsum([len(r) for r in rings])[:-1]
        for lat, lon, z in zip(np.split(lat_all, ends), np.split(lon_all, ends), heights, strict=True):
            xs += [*lon, None]
            ys += [*lat, None]
            labels.append((float(lon[:-1].mean()), float(lat[:-1].mean()), f"z {z[0]:g}–{z[1]:g} m"))
    if xs:
        fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", fill="toself", fillcolor="rgba(138,155,176,0.5)",
                                 line={"color": "#556"}, name="obstacles (height range labelled)", hoverinfo="skip"))
        fig.add_trace(go.Scatter(x=[p[0] for p in labels], y=[p[1] for p in labels], mode="text",
                                 text=[p[2] for p in labels], textfont={"size": 9}, showlegend=False,
                                 hoverinfo="skip"))


def _scale_and_north(fig: go.Figure, box: tuple[np.ndarray, np.ndarray], geo: Geo) -> None:
    """A scale bar (a round length about a fifth of the view) and a north arrow, in the view's lower corners."""
    lo, hi = box
    width = float(hi[0] - lo[0])
    raw = width / 5.0
    mag = 10 ** math.floor(math.log10(raw))
    length = max(m * mag for m in (1, 2, 5) if m * mag <= raw)
    lat, lon = geo.latlon(np.array([[lo[0] + 0.05 * width, lo[1] + 0.05 * (hi[1] - lo[1]), 0.0],
                                    [lo[0] + 0.05 * width + length, lo[1] + 0.05 * (hi[1] - lo[1]), 0.0]]))
    fig.add_shape(type="line", x0=lon[0], y0=lat[0], x1=lon[1], y1=lat[1], line={"color": "black", "width": 4})
    fig.add_annotation(x=(lon[0] + lon[1]) / 2, y=lat[0], text=f"{length:g} m", showarrow=False, yshift=12)
    nl, nn = geo.latlon(np.array([[hi[0] - 0.06 * width, lo[1] + 0.05 * (hi[1] - lo[1]), 0.0],
                                  [hi[0] - 0.06 * width, lo[1] + 0.05 * (hi[1] - lo[1]) + length, 0.0]]))
    fig.add_annotation(x=nn[1], y=nl[1], ax=nn[0], ay=nl[0], axref="x", ayref="y", text="N", showarrow=True,
                       arrowhead=2, arrowwidth=2, font={"size": 14})

"""The comparison report, from ``results.csv`` alone: ``report.md`` and the figures it embeds.

The same ``results.csv`` always gives the same ``report.md`` (nothing in it comes from the machine that writes the
report: the header is the ``machine`` column the runner stored). Summaries are shifted geometric means
``exp(mean(log(x + s))) - s`` with the shift ``s`` given in each table's note.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from comparisons.runner import read_results, row_problem

__all__ = ["write_report", "shifted_geometric_mean", "PAPER_MATLAB_S"]

log = logging.getLogger(__name__)

PAPER_MATLAB_S = {"sz": 0.82, "mip": 2.17}
"""The paper's own run times (MATLAB tic/toc, its 3-D configuration): safe zones 0.82 s, moving points 2.17 s."""

TIME_SHIFT_S = 0.01
LENGTH_SHIFT_M = 1.0
_FIG_DPI = 150
_FIG_MIN_WIDTH_IN = 8.5
"""Every figure is at least this wide (inches): 1275 px at ``_FIG_DPI``."""
MIN_SIZES = 4
"""A scaling panel is drawn when the successful cells have at least this many distinct sizes; a note otherwise."""
_SCALING = (   # x key, y key, x label, y label, one curve per ...
    ("points", "smoother_time_s", "smoothed points N", "smoother time, s", "scene"),
    ("obstacles", "time_s", "boxes in the scene", "cell time, s (what is timed differs by kind)", "method"),
    ("segments", "minsnap_time_s", "minimum-snap segments", "minimum-snap time, s", "method"),
)


def shifted_geometric_mean(values: Sequence[float], shift: float) -> float:
    """``exp(mean(log(x + shift))) - shift`` of the finite values (``nan`` when there are none)."""
    x = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return math.nan
    sgm = float(np.exp(np.mean(np.log(np.maximum(x + shift, 1e-300))))) - shift
    return max(sgm, float(x.min()))   # no rounding below the smallest value (e.g. -0.0 for all-zero times)


def _f(row: dict, key: str) -> float:
    v = row.get(key, "")
    try:
        return float(v) if v not in ("", None) else math.nan
    except ValueError:
        return math.nan


def _ok(row: dict) -> bool:
    return row.get("success") == "true"


def _skipped(row: dict) -> bool:
    return row.get("status", "").startswith("skipped")


def _n(x: float, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    if abs(x) >= 1e4 or (0 < abs(x) < 1e-3):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}" if abs(x) < 1 else f"{x:.{max(digits - len(str(int(abs(x)))), 0)}f}" \
        if abs(x) < 10 ** digits else f"{x:.0f}"


def _ms(x: float) -> str:
    return "–" if math.isnan(x) else f"{x * 1e3:.1f}" if x < 10 else f"{x * 1e3:.0f}"


def _cell_text(s: str, width: int = 70) -> str:
    s = s.replace("|", "/").replace("\n", " ")
    return s if len(s) <= width else s[: width - 1] + "…"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


# ---------------------------------------------------------------------------------------------------- figures
def _scene_def(rows: list[dict], scene: str) -> dict | None:
    for r in rows:
        if r["scene"] == scene and r.get("scene_def"):
            return json.loads(r["scene_def"])
    return None


def _colors(methods: list[str]) -> dict[str, str]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {m: matplotlib.colors.to_hex(cmap(i % 10)) for i, m in enumerate(methods)}


_DASHES = ["-", (0, (5, 1.5)), (0, (8, 2, 1.5, 2)), (0, (3, 1)), (0, (10, 3)), (0, (6, 1.5, 1.5, 1.5, 1.5, 1.5))]
"""One line style per method (cycled), so lines drawn on top of one another stay told apart."""


def _style(methods: list[str], method: str) -> dict:
    """Colour, dash, width and drawing order of a method's line: the suite's first methods (optplan's own, sz first)
    on top and thinnest, so the ones under them show at their sides."""
    k = methods.index(method)
    return {"ls": _DASHES[k % len(_DASHES)], "lw": 1.0 + 0.3 * min(k, 5), "zorder": 10 + len(methods) - k}


def _scene_object(scene: dict):
    """The ``apf.Scene`` of a 3-D ``scene_def`` (to tell where a path passes over a box), ``None`` otherwise."""
    if scene.get("dimension") != 3:
        return None
    try:
        from apf import scene_from_dict

        return scene_from_dict(scene, source=scene.get("name", "scene_def"))
    except Exception as e:          # a scene_def the loader refuses: drawn without the passing segments
        log.info("scene %s: not loaded for its figure (%s)", scene.get("name"), e)
        return None


def _draw_scene(ax, scene: dict, rows: list[dict], colors: dict[str, str], methods: list[str]) -> bool:
    """One scene's panel: its boxes (3-D: labelled with their heights), every method's path in its own style; a
    path over (or under) a box is drawn thin there, so it is not read as going through. Returns whether any did."""
    from matplotlib.patches import Rectangle

    from apf.plot import densify, passing

    lo, hi = scene["bounds"]["min"], scene["bounds"]["max"]
    three_d = scene["dimension"] == 3
    obstacles = scene.get("obstacles", [])
    for b in obstacles:
        ax.add_patch(Rectangle(b["min"][:2], b["max"][0] - b["min"][0], b["max"][1] - b["min"][1],
                               facecolor="0.7", edgecolor="0.3", lw=0.5, zorder=2))
        if three_d and len(obstacles) <= 12:
            z0, z1 = max(b["min"][2], lo[2]), min(b["max"][2], hi[2])
            ax.text(b["min"][0], b["min"][1], f" z {z0:g}–{z1:g} m", fontsize=5, color="0.1", va="bottom",
                    zorder=3, clip_on=True)
    sc = _scene_object(scene)
    step = max(hi[0] - lo[0], hi[1] - lo[1]) / 300
    over = False
    for r in rows:
        key = "trajectory" if r.get("trajectory") else "path"
        if not r.get(key):
            continue
        p = np.array(json.loads(r[key]), dtype=float)
        st = _style(methods, r["method"])
        if not _ok(r):
            st = {**st, "ls": ":", "lw": 0.8}
        hidden = np.zeros(len(p), dtype=bool)
        if sc is not None and p.shape[1] == 3:
            p = densify(p, step)
            hidden = passing(sc, p, (0, 1))
        plain = p.copy()
        plain[hidden] = np.nan
        ax.plot(plain[:, 0], plain[:, 1], color=colors[r["method"]], label=r["method"], gid="path", **st)
        if hidden.any():
            over = True
            thin = np.where(hidden[:, None], p, np.nan)
            ax.plot(thin[:, 0], thin[:, 1], color=colors[r["method"]], lw=1.0, ls=(0, (1, 1.5)),
                    zorder=st["zorder"], gid="path-passing")
    ax.plot(*scene["start"][:2], "o", color="green", ms=4, zorder=30)
    ax.plot(*scene["goal"][:2], "*", color="red", ms=6, zorder=30)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(f"{scene['name']} ({scene['dimension']}-D{', top view' if three_d else ''})", fontsize=8)
    ax.tick_params(labelsize=6)
    return over


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=_FIG_DPI, metadata={"Software": None})


def _figures(rows: list[dict], scenes: list[str], methods: list[str], fig_dir: Path,
             per_sheet: int = 12) -> dict[str, list[str]]:
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig_dir.mkdir(parents=True, exist_ok=True)
    colors = _colors(methods)
    out: dict[str, list[str]] = {"scenes": [], "times": [], "scaling": []}
    by_scene = defaultdict(list)
    for r in rows:
        by_scene[r["scene"]].append(r)
    for k in range(0, len(scenes), per_sheet):
        chunk = scenes[k: k + per_sheet]
        cols = min(4, len(chunk))
        nrow = math.ceil(len(chunk) / cols)
        width = max(3.2 * cols, _FIG_MIN_WIDTH_IN)
        legend_in = math.ceil((len(methods) + 2) / min(3, len(methods) + 2)) * 0.17 + 0.35    # its height, inches
        fig, axes = plt.subplots(nrow, cols, figsize=(width, width / cols * 0.95 * nrow + 0.4 + legend_in),
                                 squeeze=False)
        over = False
        for ax, name in zip(axes.flat, chunk, strict=False):
            d = _scene_def(rows, name)
            if d is not None:
                over |= _draw_scene(ax, d, by_scene[name], colors, methods)
        for ax in list(axes.flat)[len(chunk):]:
            ax.axis("off")
        handles = [Line2D([], [], color=colors[m], **{k: v for k, v in _style(methods, m).items() if k != "zorder"})
                   for m in methods]
        labels = list(methods)
        handles.append(Line2D([], [], color="0.3", lw=0.8, ls=":"))
        labels.append("dotted: failed")
        if over:
            handles.append(Line2D([], [], color="0.3", lw=1.0, ls=(0, (1, 1.5))))
            labels.append("fine dots: over or under a box (heights labelled), not through it")
        ncol = min(3, len(labels))
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
        fig.tight_layout(rect=(0, legend_in / fig.get_size_inches()[1], 1, 1))
        name = f"scenes-{k // per_sheet + 1}.png"
        _save(fig, fig_dir / name)
        plt.close(fig)
        out["scenes"].append(name)

    # time bars: shifted geometric mean of build and solve time per method
    ran = [r for r in rows if not _skipped(r)]
    ms = [m for m in methods if any(r["method"] == m for r in ran)]
    if ms:
        build = [shifted_geometric_mean([_f(r, "build_time_s") for r in ran if r["method"] == m], TIME_SHIFT_S)
                 for m in ms]
        solve = [shifted_geometric_mean([_f(r, "solve_time_s") for r in ran if r["method"] == m], TIME_SHIFT_S)
                 for m in ms]
        fig, ax = plt.subplots(figsize=(_FIG_MIN_WIDTH_IN, 0.4 * len(ms) + 1.4))
        y = np.arange(len(ms))
        b = np.nan_to_num(build)
        s = np.nan_to_num(solve)
        ax.barh(y, b, color="0.6", label="build")
        ax.barh(y, s, left=b, color="tab:blue", label="solve")
        ax.set_yticks(y, ms, fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel(f"seconds (shifted geometric mean over scenes, shift {TIME_SHIFT_S} s)", fontsize=8)
        ax.legend(fontsize=7)
        fig.tight_layout()
        _save(fig, fig_dir / "times.png")
        plt.close(fig)
        out["times"].append("times.png")

    panels, _ = _scaling_plan(rows)
    if panels:
        _scaling_figure(panels, fig_dir / "scaling.png", colors)
        out["scaling"].append("scaling.png")
    return out


def _scaling_plan(rows: list[dict]) -> tuple[list[tuple[tuple, list[dict]]], list[str]]:
    """Which scaling panels the successful cells can draw (each with its cells), and a note for each they cannot."""
    ok = [r for r in rows if not _skipped(r) and _ok(r)]
    panels, notes = [], []
    for spec in _SCALING:
        xk, yk, xl, yl = spec[:4]
        cells = [r for r in ok if _f(r, xk) > 0 and not math.isnan(_f(r, yk))]
        sizes = sorted({int(_f(r, xk)) for r in cells})
        if len(sizes) >= MIN_SIZES:
            panels.append((spec, cells))
        else:
            notes.append(f"{yl.split(',')[0]} against {xl}: not drawn, the successful cells have "
                         f"{len(sizes)} distinct value{'' if len(sizes) == 1 else 's'}"
                         f"{' (' + ', '.join(map(str, sizes)) + ')' if sizes else ''}; a trend needs at least "
                         f"{MIN_SIZES}.")
    return panels, notes


def _scaling_figure(panels: list[tuple[tuple, list[dict]]], path: Path, colors: dict[str, str]) -> None:
    """One log-log panel per size: a curve per scene (points) or per method, through the shifted geometric mean
    at each size, the cells themselves as faint dots; a scene's curve with 3 sizes or more gives its fitted slope
    (within one scene only the size changes; across scenes everything else changes too, so no slope there)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    fig, axes = plt.subplots(1, len(panels), figsize=(max(5.2 * len(panels), _FIG_MIN_WIDTH_IN), 4.4),
                             squeeze=False)
    for ax, ((xk, yk, xl, yl, per), cells) in zip(axes.flat, panels, strict=True):
        groups = defaultdict(list)
        for r in cells:
            label = f"{r['scene']} ({r['obstacles']} boxes)" if per == "scene" else r["method"]
            groups[label].append((_f(r, xk), _f(r, yk)))
        for k, label in enumerate(groups):    # in the order of the suite (rows come sorted by scene, method)
            xy = np.array(groups[label])
            xs = np.array(sorted(set(xy[:, 0])))
            ys = np.array([shifted_geometric_mean(xy[xy[:, 0] == x, 1], TIME_SHIFT_S) for x in xs])
            color = f"C{k % 10}" if per == "scene" else colors[label]   # a method keeps its colour everywhere
            if len(xy) > len(xs):
                ax.plot(xy[:, 0], xy[:, 1], ".", color=color, ms=3, alpha=0.35)
            if per == "scene" and len(xs) >= 3 and np.all(ys > 0):
                label += f", slope {np.polyfit(np.log(xs), np.log(ys), 1)[0]:.2f}"
            ax.plot(xs, ys, "o-", color=color, ms=3, lw=1.0, label=label)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(sorted({x for r in cells for x in [int(_f(r, xk))]}))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(xl, fontsize=8)
        ax.set_ylabel(yl, fontsize=8)
        ax.set_title(f"{yl.split(',')[0]} against {xl}", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------- tables
def _toppra_ratio(rows: list[dict]) -> str:
    """Geometric mean and worst of ``duration_vs_toppra`` over ``rows`` ("–" without any)."""
    r = [x for x in (_f(row, "duration_vs_toppra") for row in rows) if math.isfinite(x) and x > 0]
    return f"{math.exp(sum(map(math.log, r)) / len(r)):.2f}, {max(r):.2f}" if r else "–"


def _headline(rows: list[dict], methods: list[str], scenes: list[str]) -> list[str]:
    ran = [r for r in rows if not _skipped(r)]
    solved_by_all = [s for s in scenes
                     if all(any(r["scene"] == s and r["method"] == m and _ok(r) for r in ran)
                            for m in methods if any(r["method"] == m for r in ran))]
    body = []
    for m in methods:
        mr = [r for r in rows if r["method"] == m]
        if all(_skipped(r) for r in mr):
            body.append([m, str(len(mr)), "skipped", "–", "–", "–", "–", "–", "–", "–", "–", "–"])
            continue
        mr = [r for r in mr if not _skipped(r)]
        ok = [r for r in mr if _ok(r)]
        # failed cells count at their time; timeouts and errors at the budget
        t = [(_f(r, "time_s") if not math.isnan(_f(r, "time_s")) else _f(r, "time_budget_s")) for r in mr]
        common = [r for r in ok if r["scene"] in solved_by_all]
        trajs = [r for r in mr if r.get("feasible") in ("true", "false")]
        body.append([
            m, str(len(mr)), f"{len(ok)}/{len(mr)}",
            str(sum(r["status"] in ("timeout", "error") for r in mr)),
            _ms(shifted_geometric_mean(t, TIME_SHIFT_S)),
            _ms(shifted_geometric_mean([_f(r, "build_time_s") for r in mr], TIME_SHIFT_S)),
            _ms(shifted_geometric_mean([_f(r, "solve_time_s") for r in mr], TIME_SHIFT_S)),
            _n(shifted_geometric_mean([_f(r, "path_length_m") for r in common], LENGTH_SHIFT_M)),
            _n(min([_f(r, "min_clearance_m") for r in ok], default=math.nan)),
            _n(min([_f(r, "traj_min_clearance_m") for r in trajs], default=math.nan)),
            f"{sum(r['feasible'] == 'true' for r in trajs)}/{len(trajs)}" if trajs else "–",
            _n(shifted_geometric_mean([_f(r, "duration_s") for r in ok], 1.0)),
            _toppra_ratio(ok),
        ])
    head = ["method", "cells", "success", "timeouts + errors", "time ms (SGM)", "build ms", "solve ms",
            f"length m (SGM, {len(solved_by_all)} common scenes)", "worst path clearance m (successes)",
            "worst trajectory clearance m",
            "feasible trajectories", "duration s (SGM)", "duration / TOPP-RA (geo. mean, worst)"]
    note = (f"Shifted geometric means (SGM): times with shift {TIME_SHIFT_S} s over every cell that ran (a timeout "
            f"or error counts at the cell budget), lengths with shift {LENGTH_SHIFT_M} m over the scenes every "
            "method solved, durations with shift 1 s over successes. Clearance is the exact distance of the final "
            "geometric path's segments to the boxes; 'feasible' is optplan.minsnap.check_feasibility of the "
            "trajectory (clearance, bounds and every vehicle limit) for methods that make one. What is timed differs "
            "by kind: optplan rows time the whole pipeline (planner + smoother + minimum snap), OMPL rows the path "
            "alone, trajectory peers only their generation from optplan's waypoints (results.csv has the stage times). "
            "Duration / TOPP-RA: the trajectory's duration over TOPP-RA's time-optimal retiming of the same smoothed "
            "path under the same speed and acceleration limits (comparisons/toppra_peer.py; jerk not limited), "
            "geometric mean and worst over the successes.")
    return _table(head, body) + ["", note]


PAPER_PAIRS = {"optplan": ("sz", "mip"), "as published": ("sz-paper", "mip-paper")}
"""The paper table's pairs of safe zone against moving points: optplan's planners, and the paper's methods as
published (:data:`comparisons.suite.PAPER_METHODS`), when the suite runs them."""


def _paper_table(rows: list[dict]) -> list[str]:
    names = {p for pair in PAPER_PAIRS.values() for p in pair}
    paper = [r for r in rows if r["kind"] == "optplan" and r["scene"].startswith("paper") and r["planner"] in names]
    if not paper:
        return []
    first: dict[tuple[str, str], dict] = {}
    for r in sorted(paper, key=lambda r: int(r["method_index"])):
        first.setdefault((r["scene"], r["planner"]), r)
    scenes = sorted({s for s, _ in first}, key=lambda s: min(int(r["scene_index"]) for r in paper
                                                              if r["scene"] == s))
    body = [["paper (MATLAB, its 3-D configuration)", "–", f"{PAPER_MATLAB_S['sz']} s (tic/toc)",
             f"{PAPER_MATLAB_S['mip']} s (tic/toc)", "–", "–", "shorter", "longer", "–", "–", "yes", "yes"]]

    def t(r: dict, key: str) -> str:
        v = _f(r, key)
        return "–" if math.isnan(v) else f"{v * 1e3:.1f} ms" + ("" if _ok(r) else " (failed)")

    for s in scenes:
        for source, (a, b) in PAPER_PAIRS.items():
            sz, mip = first.get((s, a), {}), first.get((s, b), {})
            if not (sz or mip):
                continue
            body.append([f"{source}: {s}", (sz or mip).get("method", "").split(" ", 1)[-1].split("+", 1)[-1],
                         t(sz, "planner_time_s"), t(mip, "planner_time_s"), t(sz, "time_s"), t(mip, "time_s"),
                         _n(_f(sz, "planner_length_m")) + " m", _n(_f(mip, "planner_length_m")) + " m",
                         _n(_f(sz, "path_length_m")) + " m", _n(_f(mip, "path_length_m")) + " m",
                         _verdict(sz, mip, "planner_length_m"), _verdict(sz, mip, "planner_time_s")])
    head = ["source: scene", "stages after the planner", "SZ planner time", "MIP planner time", "SZ pipeline time",
            "MIP pipeline time", "SZ planner length", "MIP planner length", "SZ final length", "MIP final length",
            "SZ shorter", "SZ faster"]
    note = ("The paper's figures are MATLAB run times (tic/toc) on its own machine and its own 3-D scene; it "
            "gives no lengths in numbers, only that safe zones give the shorter route. optplan: this project's "
            "planners (the walk follows boundaries, moving points move along the normal with a line search, every "
            "path shortened); as published: the paper's methods (sz-paper, mip-paper: "
            "comparisons.suite.PAPER_METHODS), their own paths, not shortened; both then smoothed and timed "
            "alike. Times are the planner stage alone (build + solve) and the whole pipeline (planner, smoother, "
            "minimum snap); lengths of the planner's polyline and of the final (smoothed) path. SZ shorter, SZ "
            "faster: the paper's conclusions, row by row (the planner's length, the planner's time; 'no' where "
            "both succeeded and SZ's is not less, '–' where either failed). The paper shows its 2-D and 3-D "
            "scenes in figures (6, 7, 10, 11) without coordinates and describes its case without line of sight "
            "(paper-3d-blocked) in words only (section IV: three obstacles between start and goal); ours are "
            "drawn after them, and in ours the central box stops 0.8 m below the ceiling, so there is a way over "
            "it. Why the safe-zone walk goes round that box (the safe zone closes over it below the ceiling): "
            "comparisons/results/planners.md.")
    return _table(head, body) + ["", note]


def _verdict(sz: dict, mip: dict, key: str) -> str:
    """'yes' when both succeeded and SZ's ``key`` is less than MIP's, 'no' when not, '–' when either failed."""
    if not (sz and mip and _ok(sz) and _ok(mip)):
        return "–"
    return "yes" if _f(sz, key) < _f(mip, key) else "no"


def _scene_tables(rows: list[dict], scenes: list[str], methods: list[str]) -> list[str]:
    out: list[str] = []
    head = ["method", "status", "build ms", "solve ms", "length m", "min clearance m", "smoothness 1/m",
            "snap ∫|s|² dt", "duration s", "feasible"]
    for s in scenes:
        sr = [r for r in rows if r["scene"] == s]
        r0 = sr[0]
        out += [f"### {s}", "",
                f"{r0['dimension']}-D, {r0['obstacles']} boxes, clearance {r0['clearance_m']} m"
                + (f", family {r0['family']}" + (f" seed {r0['seed']}" if r0.get("seed") else "")
                   if r0.get("family") else ""), ""]
        body = []
        for m in methods:
            for r in (x for x in sr if x["method"] == m):
                status = r["status"] if r["status"] not in ("error", "timeout") else r["error"]
                if _ok(r) and status == "ok":
                    status = "ok"
                elif _ok(r):
                    status = "ok: " + status
                else:
                    status = "**" + _cell_text(status) + "**" if not _skipped(r) else _cell_text(status)
                feas = {"true": "yes", "false": "**no**"}.get(r.get("feasible", ""), "–")
                if r.get("violations"):
                    feas += " (" + _cell_text(r["violations"], 50) + ")"
                body.append([m, status, _ms(_f(r, "build_time_s")), _ms(_f(r, "solve_time_s")),
                             _n(_f(r, "path_length_m")), _n(_f(r, "min_clearance_m")), _n(_f(r, "smoothness")),
                             _n(_f(r, "snap_integral")), _n(_f(r, "duration_s")), feas])
        out += _table(head, body) + [""]
    return out


def _check_rows(rows: list[dict], source: str) -> None:
    """Refuse rows this report cannot draw or sort (a hand-edited or foreign ``results.csv``), naming row and key
    (:func:`comparisons.runner.row_problem`)."""
    from optplan.errors import InputError

    for r in rows:
        problem = row_problem(r)
        if problem is not None:
            key, why = problem
            value = r.get(key)
            value = value if value is None or len(value) <= 60 else value[:60] + "..."
            raise InputError(source, f"cell {r['cell']!r}: {key}", value,
                             f"cannot be reported ({why}): not a results.csv written by optplan compare")


_FIGURE_NAME = re.compile(r"scenes-\d+\.png|times\.png|scaling\.png")


def _drop_old_figures(fig_dir: Path, drawn: set[str]) -> None:
    """Remove the figures an earlier report drew that this one does not link (a scene sheet of scenes that left the
    suite); only names the report itself writes are touched."""
    for path in fig_dir.glob("*.png"):
        if _FIGURE_NAME.fullmatch(path.name) and path.name not in drawn:
            path.unlink()
            log.info("removed %s: the report no longer shows it", path)


def write_report(results_csv: str | os.PathLike, out_dir: str | os.PathLike | None = None, *,
                 figures: bool = True) -> Path:
    """Write ``report.md`` (and ``figures/``) from a ``results.csv``; returns the report's path.

    Parameters
    ----------
    results_csv : path
        Written by :func:`comparisons.runner.run_suite`.
    out_dir : path, optional
        Where to write (default: the folder of ``results_csv``).
    figures : bool
        Draw the figures (the Markdown links them either way, so the text does not depend on this switch).
    """
    from optplan.errors import InputError

    results_csv = Path(results_csv)
    out = Path(out_dir) if out_dir is not None else results_csv.parent
    rows = read_results(results_csv)
    if not rows:
        raise InputError(str(results_csv), "<rows>", 0, "no complete rows: run `optplan compare SUITE` first")
    _check_rows(rows, str(results_csv))
    rows.sort(key=lambda r: (int(r["scene_index"]), int(r["method_index"]), r["cell"]))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    methods = [m for _, m in sorted({(int(r["method_index"]), r["method"]) for r in rows})]
    methods = list(dict.fromkeys(methods))
    suite = rows[0]["suite"]
    out.mkdir(parents=True, exist_ok=True)
    figs = {"scenes": [f"scenes-{k + 1}.png" for k in range(math.ceil(len(scenes) / 12))],
            "times": ["times.png"], "scaling": []}
    if figures:
        figs = _figures(rows, scenes, methods, out / "figures")
        _drop_old_figures(out / "figures", {n for names in figs.values() for n in names})
    elif _scaling_plan(rows)[0]:
        figs["scaling"] = ["scaling.png"]

    statuses: defaultdict[str, int] = defaultdict(int)
    for r in rows:
        key = ("ok" if _ok(r) else "skipped" if _skipped(r) else r["status"] if r["status"] in ("timeout", "error")
               else "failed")
        statuses[key] += 1
    lines = [f"# Comparison report: suite `{suite}`", "",
             "Generated from `results.csv` alone (by `optplan compare`, or `optplan compare --report-only` without "
             "re-running); regenerating it gives this file again, byte for byte.", "",
             "**Machine and versions** (as recorded by the run):", ""]
    lines += [f"- {h}" for h in sorted({r["machine"] for r in rows})]
    lines += ["", f"{len(rows)} cells: {len(scenes)} scenes x {len(methods)} methods; "
              + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) + ".", ""]
    lines += ["## Headline: methods over all scenes", ""] + _headline(rows, methods, scenes) + [""]
    if figs["times"]:
        lines += [f"![time per method](figures/{figs['times'][0]})", ""]
    paper = _paper_table(rows)
    if paper:
        lines += ["## The paper's results beside optplan's", ""] + paper + [""]
    skipped = sorted({r["method"] + ": " + r["status"] for r in rows if _skipped(r)})
    if skipped:
        lines += ["## Not run", ""] + [f"- {s}" for s in skipped] + [""]
    scaling_notes = _scaling_plan(rows)[1]
    if figs["scaling"] or scaling_notes:
        lines += ["## Scaling", ""]
    if figs["scaling"]:
        lines += ["Time against the size of the problem over the cells present (log-log, successful cells; each "
                  "point the shifted geometric mean at that size, faint dots the cells). The scenes differ in more "
                  "than the size plotted (dimension, extent, layout): this describes these cells, it is not a "
                  "controlled sweep.", "", f"![scaling](figures/{figs['scaling'][0]})", ""]
    if scaling_notes:
        lines += [f"- {n}" for n in scaling_notes] + [""]
    lines += ["## Scenes", "", "Every method's path (its trajectory where it has one) on every scene, top view for "
              "3-D scenes (box heights labelled, fine dots where a path passes over or under a box); dotted = "
              "failed.", ""]
    lines += [f"![scenes {k + 1}](figures/{name})" for k, name in enumerate(figs["scenes"])] + [""]
    lines += ["## Per scene", "",
              "Smoothness: bending energy of the path resampled to 100 points; snap: integral of the squared snap "
              "norm over the trajectory; bold: failures and limit violations.", ""]
    lines += _scene_tables(rows, scenes, methods)
    path = out / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path

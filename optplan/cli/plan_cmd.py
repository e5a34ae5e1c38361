"""``optplan plan SCENE``: the whole pipeline into an output folder (design contract)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from optplan.cli.common import add_planner_argument, add_scene_arguments, count_noun, scene_from_args, stdout_to_stderr
from optplan.cli.fly_cmd import add_flight_arguments, check_flight_options, flight_settings

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from optplan.planners import PlannerResult

__all__ = ["register"]

_S = TypeVar("_S", bound="DataclassInstance")
"""A settings dataclass."""

PLANNER_HELP = ("path planner, any case: auto (the default: the paper's safe zone first, then a lazy roadmap search, "
                "then moving independent points only where both fail), sz (the paper's safe zone), mip (moving "
                "independent points), search (the lazy roadmap search)")
YAW_HELP = ("yaw mode: velocity (the default: along the path 1 m ahead of the vehicle), fixed (one heading, "
            "--fixed-yaw), look-at (towards a target, --look-at)")


def _smoother_help() -> str:
    """``--smoother-solver``'s help from the solver table (no CasADi loaded: whether a plugin loads is for
    ``optplan solvers``)."""
    from optplan.smoother.settings import SmootherSettings
    from optplan.smoother.solvers import EXPERIMENTAL, SOLVERS

    default = SmootherSettings().solver
    offered = [f"{n} (the default)" if n == default else n for n in SOLVERS if n not in EXPERIMENTAL]
    return (f"NLP solver of the smoother, any case: {', '.join(offered)}; experimental (slow, "
            f"beyond the time cap or not converging on the shipped scenes): {', '.join(EXPERIMENTAL)}; a smoothing "
            f"stops at {SmootherSettings().max_time_s:g} s and keeps the planner's path (`optplan solvers` lists "
            "those that load here, and why the experimental ones are)")


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("plan", help="plan a flight-ready trajectory: planner, smoother, minimum snap, setpoints")
    add_scene_arguments(p)
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<scene name>/)")
    add_planner_argument(p, PLANNER_HELP)
    p.add_argument("--no-smooth", action="store_true", help="skip the smoothing NLP")
    p.add_argument("--smoother-solver", default=None, metavar="NAME", help=_smoother_help())
    p.add_argument("--points", type=int, default=None, metavar="N",
                   help=f"points of the smoothed path, 3..{_max_points()} (default 100)")
    p.add_argument("--no-minsnap", action="store_true", help="skip minimum snap (then no setpoints are written)")
    p.add_argument("--qp-solver", default=None, metavar="NAME",
                   help="QP solver of minimum snap, any case (default ACTIVE-SET; `optplan solvers` lists them)")
    p.add_argument("--limit-usage", type=float, default=None, metavar="F",
                   help="fraction of the vehicle's limits the trajectory may use, 0.1 <= F <= 1: flight time against "
                        "margin (default 0.95)")
    p.add_argument("--free-knots", type=int, default=None, metavar="N",
                   help="cut each segment of the trajectory into N pieces whose joins are free (not waypoints), "
                        "1..8: a faster flight through the same waypoints for a slower plan (default 1: none; "
                        "comparisons/results/minsnap.md measures 2 and 4)")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="vehicle profile: px4-default, intel-aero or a YAML file "
                   "(default: the scene's, else px4-default)")
    p.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="setpoint rate (default 50)")
    p.add_argument("--yaw", default="velocity", choices=("velocity", "fixed", "look-at"), type=str.lower,
                   help=YAW_HELP)
    p.add_argument("--look-at", metavar="X,Y,Z", help="target of --yaw look-at (e.g. a point of the outcrop)")
    p.add_argument("--fixed-yaw", type=float, default=None, metavar="DEG",
                   help="heading for --yaw fixed, degrees from east, counter-clockwise (default 0)")
    p.add_argument("--fly", action="store_true",
                   help="fly the setpoints in the RotorPy simulator (pip install 'optplan[sim]') and add the "
                   "flight to summary.json and flight.png; a failed flight fails the plan")
    add_flight_arguments(p)
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument("--plot", action=argparse.BooleanOptionalAction, default=True,
                   help="draw plot.png (default; --no-plot skips it)")
    p.add_argument("--preview", action=argparse.BooleanOptionalAction, default=True,
                   help="write preview.html, the plan in a browser (default; --no-preview skips it)")
    p.set_defaults(func=_plan)


def _max_points() -> int:
    from optplan.smoother.settings import MAX_POINTS

    return MAX_POINTS


def _plan(args: argparse.Namespace) -> int:
    from optplan._names import safe_component
    from optplan.cli.common import parse_vector
    from optplan.folder import folder_lock
    from optplan.minsnap import MinsnapSettings
    from optplan.outputs import write_outputs
    from optplan.pipeline import PlanSettings, plan
    from optplan.setpoints import YawSettings
    from optplan.smoother import SmootherSettings

    scene = scene_from_args(args)
    _check_options(args)
    smoother = _settings(SmootherSettings(), {"solver": ("--smoother-solver", args.smoother_solver),
                                              "points": ("--points", args.points)})
    minsnap = _settings(MinsnapSettings(), {"qp_solver": ("--qp-solver", args.qp_solver),
                                            "limit_usage": ("--limit-usage", args.limit_usage),
                                            "free_knots": ("--free-knots", args.free_knots)})
    yaw = YawSettings(mode=args.yaw, target=tuple(parse_vector(args.look_at, "--look-at")) if args.look_at else None,
                      fixed_yaw_rad=math.radians(args.fixed_yaw or 0.0))
    settings = PlanSettings(planner=args.planner, smoother=None if args.no_smooth else smoother,
                            minsnap=None if args.no_minsnap else minsnap, rate_hz=args.rate, yaw=yaw,
                            flight=flight_settings(args) if args.fly else None)
    out = Path(args.out) if args.out else Path("out") / safe_component(scene.name)    # a name is never a path
    print(f"optplan plan: {scene.name} ({scene.dimension}-D, {count_noun(len(scene.obstacles), 'obstacle')}) ...",
          file=sys.stderr)
    with folder_lock(out), stdout_to_stderr():  # one writer; stdout carries only --json's summary
        result = plan(scene, settings, vehicle=args.vehicle)
        written = write_outputs(result, out, plot=args.plot, preview=args.preview)
    summary = json.loads((out / "summary.json").read_text())      # what was written, not computed again
    if args.json:
        print(json.dumps(summary, indent=2))
    t = summary["timings_s"]
    stages = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in t.items())
    line = summary["status"] if result.success else f"FAILED: {summary['status']}"   # "ok", "ok: path only ..."
    if not result.success and summary.get("reason") and summary["reason"] != summary["status"]:
        line += f" ({summary['reason']})"
    print(f"optplan plan: {line}; {_planner_words(result.planner)}; times {stages}", file=sys.stderr)
    if result.smoother is not None and not result.smoother.success:     # why the planner's path was kept
        print(f"optplan plan: smoother {result.smoother.solver}: {result.smoother.message}", file=sys.stderr)
    if "trajectory" in summary and summary["trajectory"].get("duration_s"):
        tr = summary["trajectory"]
        clear = tr["min_clearance_m"]
        clear = "no obstacles" if clear is None else f"{clear:.3f} m"
        print(f"optplan plan: trajectory {tr['duration_s']:.1f} s, min clearance {clear} "
              f"(required {scene.clearance} m), feasible: {tr['feasible']}", file=sys.stderr)
    if result.flight is not None:
        fl = summary["flight"]
        print(f"optplan plan: flight {fl['status']}: tracking error mean {fl['tracking_error_mean_m']} m, "
              f"max {fl['tracking_error_max_m']} m, clearance as flown {fl['min_clearance_m']} m", file=sys.stderr)
    print(f"optplan plan: wrote {', '.join(p.name for p in written)} to {out}", file=sys.stderr)
    return 0 if result.success else 1


def _settings(base: _S, options: dict[str, tuple[str, object]]) -> _S:
    """``base`` with the command line's values (field -> (option, value); ``None``/empty: not given), checked by the
    settings class itself; its refusal names the option (``--points = 1000000: expected an integer in 3..1000``)."""
    from dataclasses import replace

    from optplan.errors import InputError

    given = {key: value for key, (_, value) in options.items() if value is not None and value != ""}
    try:
        return replace(base, **given)
    except InputError as e:
        if e.key in given:
            raise InputError("command line", options[e.key][0], e.value, e.problem) from None
        raise


def _planner_words(planner: PlannerResult) -> str:
    """Which planner made the path: ``planner sz``, or for ``auto`` the method it chose and why the methods tried
    before it were passed over (``planner auto -> search (sz: stuck in a local minimum: ...; mip: ...)``)."""
    if planner.planner != "auto":
        return f"planner {planner.method}"
    attempts = planner.attempts
    passed_over = [f"{a['method']}: {a['status']}" for a in attempts[:-1]]
    return f"planner auto -> {planner.method}" + (f" ({'; '.join(passed_over)})" if passed_over else "")


def _check_options(args: argparse.Namespace) -> None:
    """Refuse bad options at the door, before any stage runs."""

    from apf.plugins import canonical
    from optplan.cli.common import check_rate
    from optplan.errors import InputError
    from optplan.minsnap import available_qp_solvers
    from optplan.smoother import available_solvers

    check_rate(args.rate)
    if args.smoother_solver:
        args.smoother_solver = canonical(args.smoother_solver, available_solvers(experimental=True))
    if args.smoother_solver and args.smoother_solver not in available_solvers(experimental=True):
        raise InputError("command line", "--smoother-solver", args.smoother_solver,
                         f"not available here: choose one of {', '.join(available_solvers())}")
    if args.qp_solver:
        qp = available_qp_solvers()
        args.qp_solver = canonical(args.qp_solver, qp)
    if args.qp_solver and args.qp_solver not in qp:
        raise InputError("command line", "--qp-solver", args.qp_solver,
                         f"not available here: choose one of {', '.join(qp)}")
    if args.look_at and args.yaw != "look-at":
        raise InputError("command line", "--look-at", args.look_at, "only used with --yaw look-at")
    if args.yaw == "look-at" and not args.look_at:
        raise InputError("command line", "--yaw", args.yaw, "needs a target: --look-at X,Y,Z")
    if args.fixed_yaw is not None and (args.yaw != "fixed" or not math.isfinite(args.fixed_yaw)):
        raise InputError("command line", "--fixed-yaw", args.fixed_yaw, "only used with --yaw fixed, a finite angle")
    check_flight_options(args)

"""The flight check's two simulators on the same setpoints: speed (the CasADi rollout against RotorPy's own loop, in
the same run) and agreement (verdict, tracking errors, clearance as flown).

Run: ``python -m comparisons.bench_flight_sim`` (needs the ``sim`` extra; about half an hour, most of it RotorPy).
Writes ``results/flight_sim.csv`` and ``results/flight_sim.md``. Cases: every shipped scene planned as ``optplan
plan SCENE`` does (its survey flight for a survey scene, as ``optplan survey``), the standard suite's scenes, each
flown by ``optplan.fly.fly(..., setpoints=...)`` with ``FlightSettings(simulator="casadi")`` and
``simulator="rotorpy"``, drag off (the default check) and, for the shipped point-to-point scenes, on.
"""

from __future__ import annotations

import logging
import math
import statistics
import sys
import time
from collections.abc import Iterator

import apf
from comparisons._report import RESULTS, write_table
from optplan import plan, survey
from optplan.fly import FlightResult, FlightSettings, fly
from optplan.setpoints import Setpoints

log = logging.getLogger(__name__)

SCENES = RESULTS.parent.parent / "scenes"


def _cases() -> Iterator[tuple[str, apf.Scene, bool]]:
    """(name, scene, with drag too) of every case: the shipped scenes, then the standard suite's others."""
    from comparisons.suite import load_suite

    shipped = sorted(SCENES.glob("*.yaml"))
    for path in shipped:
        scene = apf.load_scene(path)
        yield path.stem, scene, scene.survey is None
    suite = load_suite(RESULTS.parent / "suites" / "standard.yaml")
    for name, data, _ in suite.scenes:
        if name not in {p.stem for p in shipped}:
            yield name, apf.scene_from_dict(data, source=name), False


def _setpoints(scene: apf.Scene) -> tuple[Setpoints | None, str]:
    if scene.survey is not None:
        result = survey(scene)
        sp = result.plan.setpoints if result.plan is not None else None
        return sp, result.status.value
    res = plan(scene)
    return res.setpoints, res.status.value


def _fly(sp: Setpoints, scene: apf.Scene, simulator: str, aero: bool) -> tuple[FlightResult, float]:
    t0 = time.perf_counter()
    result = fly(None, scene, settings=FlightSettings(simulator=simulator, aero=aero), setpoints=sp)
    return result, time.perf_counter() - t0


def _r(x: float, digits: int = 4) -> float | str:
    return round(float(x), digits) if math.isfinite(x) else "nan"


def measure() -> list[dict]:
    rows = []
    for name, scene, with_drag in _cases():
        sp, planned = _setpoints(scene)
        if sp is None:
            log.warning("%s: not planned (%s)", name, planned)
            continue
        for aero in (False, True) if with_drag else (False,):
            fast, fast_wall = _fly(sp, scene, "casadi", aero)
            ref, _ = _fly(sp, scene, "rotorpy", aero)
            diff = {k: abs(getattr(fast, k) - getattr(ref, k)) * 1000 for k in
                    ("tracking_error_max_m", "tracking_error_mean_m", "min_clearance_m")}
            same = (fast.status is ref.status and fast.exit == ref.exit and len(fast.t) == len(ref.t)
                    and max(diff.values()) <= 1.0)
            rows.append({
                "case": name + (", drag" if aero else ""), "flight_s": round(sp.duration, 1),
                "verdict": fast.status.name, "rotorpy_verdict": ref.status.name, "agree": same,
                "tracking_max_m": _r(fast.tracking_error_max_m), "d_tracking_max_mm": _r(diff["tracking_error_max_m"]),
                "d_tracking_mean_mm": _r(diff["tracking_error_mean_m"]), "d_clearance_mm": _r(diff["min_clearance_m"]),
                "casadi_sim_s": _r(fast.solve_time_s, 3), "rotorpy_sim_s": _r(ref.solve_time_s, 2),
                "speedup": _r(ref.solve_time_s / fast.solve_time_s, 0),
                "casadi_check_s": _r(fast_wall, 2), "check_x_real_time": _r(sp.duration / fast_wall, 0),
                "rotorpy_x_real_time": _r(sp.duration / ref.solve_time_s, 2),
            })
            log.info("%s", rows[-1])
    return rows


def main() -> None:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(message)s")
    for noisy in ("optplan", "apf"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    rows = measure()
    agree = sum(r["agree"] for r in rows)
    fast = [r for r in rows if r["flight_s"] >= 60]
    notes = (
        f"{agree} of {len(rows)} flights agree (the same verdict and stopping step, tracking errors and clearance "
        f"within 1 mm). Geometric mean speed-up of the simulation "
        f"{statistics.geometric_mean(float(r['speedup']) for r in rows):.0f}x; the whole check (casadi_check_s: "
        f"`fly()` with the judging, the exact clearance of the flown path included) "
        f"{min(float(r['check_x_real_time']) for r in rows):.0f}x to "
        f"{max(float(r['check_x_real_time']) for r in rows):.0f}x real time"
        + (f", {min(float(r['check_x_real_time']) for r in fast):.0f}x or more on the flights of a minute or more"
           if fast else "") + ". "
        "casadi_sim_s and rotorpy_sim_s: the simulation alone (FlightResult.solve_time_s), in the same run; "
        "check_x_real_time: the flight's duration over casadi_check_s; rotorpy_x_real_time: over RotorPy's "
        "simulation alone. Drag off is the default check; ', drag' rows fly the same setpoints with RotorPy's drag "
        "on (both fail as poor tracking: SE3Control has no integrator). Setpoints: `optplan plan SCENE` (a survey "
        "scene: the survey's flight, as `optplan survey`), the hummingbird model scaled to each scene's vehicle, "
        "100 Hz. Run: `python -m comparisons.bench_flight_sim`.")
    print(write_table("flight_sim", rows, "The flight check: the CasADi rollout against RotorPy's loop", notes,
                      packages=("casadi", "numpy", "rotorpy")))


if __name__ == "__main__":
    main()

"""Fly optplan's plan of every shipped scene (RotorPy's model and controller): tracking error, clearance as flown,
the yaw flown.

Run: ``python -m comparisons.fly_shipped`` (needs the ``sim`` extra). Writes ``results/flight.csv`` and
``results/flight.md``. Each scene is planned and flown by ``optplan.pipeline.plan(scene, flight=FlightSettings())``,
exactly what ``optplan plan SCENE --fly`` runs (default options: its setpoints, their yaw included, are flown),
then again with RotorPy's drag on (``FlightSettings(aero=True)``; SE3Control has no integrator to remove the steady
drag lag).
"""

from __future__ import annotations

import logging
import math
import sys

import numpy as np

from apf import load_scene
from comparisons._report import write_table
from optplan.fly import FlightSettings
from optplan.pipeline import plan

log = logging.getLogger(__name__)

SETTINGS = FlightSettings()
_FLIGHT_COLUMNS = ("duration_s", "flight", "collision", "tracking_mean_m", "tracking_max_m", "clearance_flown_m",
                   "judged_at_m", "peak_speed_mps", "peak_tilt_deg", "peak_thrust", "yaw_rate_max_deg_s",
                   "yaw_accel_max_deg_s2", "aero_tracking_mean_m", "aero_tracking_max_m", "aero_clearance_flown_m",
                   "aero_flight")


def _r(x: float, digits: int = 4) -> float | str:
    return round(float(x), digits) if math.isfinite(x) else "nan"


def measure(paths) -> list[dict]:
    rows = []
    for path in paths:
        scene = load_scene(path)
        result = plan(scene, flight=SETTINGS)
        row = {"scene": scene.name, "clearance_m": scene.clearance, "plan": result.status.value[:40]}
        f = result.flight
        if f is None:
            rows.append(row | {"plan": f"{result.status.value}: {result.reason}"[:90]}
                        | dict.fromkeys(_FLIGHT_COLUMNS, ""))
            continue
        aero = plan(scene, flight=FlightSettings(aero=True)).flight
        assert aero is not None   # the same plan as above (it flew), flown with aero effects
        assert result.minsnap is not None and result.minsnap.trajectory is not None   # it flew that trajectory
        sp = result.setpoints
        yaw_rate = np.gradient(np.unwrap(sp.yaw), sp.t) if sp is not None else np.zeros(1)
        yaw_accel = np.gradient(yaw_rate, sp.t) if sp is not None else np.zeros(1)
        row.update(duration_s=round(result.minsnap.trajectory.duration, 2), flight=f.reason[:60],
                   collision=f.collision, tracking_mean_m=_r(f.tracking_error_mean_m),
                   tracking_max_m=_r(f.tracking_error_max_m), clearance_flown_m=_r(f.min_clearance_m),
                   judged_at_m=_r(f.collision_margin_m, 3), peak_speed_mps=_r(f.peak_speed_mps, 2),
                   peak_tilt_deg=_r(f.peak_tilt_deg, 1), peak_thrust=_r(f.peak_thrust, 3),
                   yaw_rate_max_deg_s=_r(np.degrees(np.abs(yaw_rate).max()), 1),
                   yaw_accel_max_deg_s2=_r(np.degrees(np.abs(yaw_accel).max()), 1),
                   aero_tracking_mean_m=_r(aero.tracking_error_mean_m),
                   aero_tracking_max_m=_r(aero.tracking_error_max_m), aero_clearance_flown_m=_r(aero.min_clearance_m),
                   aero_flight=aero.reason[:60])
        rows.append(row)
        log.info("%s: %s", scene.name, row)
    return rows


NOT_FLOWN: tuple[str, ...] = ()
"""Shipped scenes left out of the flight tables (none since the flight check runs hundreds of times faster than
real time)."""


def main() -> int:
    from tests.common import SHIPPED_SCENES

    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    rows = measure([p for p in SHIPPED_SCENES if p.stem not in NOT_FLOWN])
    notes = (f"Vehicle: each scene's profile (px4-default unless the scene names one), RotorPy's hummingbird "
             f"parameters scaled to its mass and thrust range; SE3Control at {SETTINGS.sim_rate_hz:g} Hz, simulated "
             f"by the default `{SETTINGS.simulator}` simulator (agreeing with RotorPy's own loop: flight_sim.md). "
             f"Stated tracking bound {SETTINGS.tracking_bound_m} m: clearance is judged at the scene's clearance "
             f"minus it (judged_at_m), by exact geometry of the flown path (x-y for 2-D scenes). Acceptance: no "
             f"collision at judged_at_m, tracking max <= bound, mean < {SETTINGS.max_mean_tracking_error_m} m. "
             f"Planned and flown by plan(scene, flight=FlightSettings()), as `optplan plan SCENE --fly`: the "
             f"setpoints' own yaw (along the direction of travel; yaw_* columns: its largest rate and acceleration) "
             f"is flown. "
             f"aero_* columns: the same trajectory flown with RotorPy's drag on (not compensated by SE3Control, "
             f"which has no integrator).")
    print(write_table("flight", rows, "Shipped scenes flown (RotorPy's model and SE3Control)", notes,
                      packages=("numpy", "scipy", "rotorpy", "cvxpy", "osqp")))
    return 0


if __name__ == "__main__":
    sys.exit(main())

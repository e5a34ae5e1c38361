"""Fly optplan's trajectory of every shipped scene in RotorPy: tracking error and clearance as flown.

Run: ``python -m comparisons.fly_shipped`` (needs the ``sim`` extra). Writes ``results/flight.csv`` and
``results/flight.md``. Each scene is planned with ``optplan.pipeline.plan`` (defaults), and its trajectory flown
by :func:`optplan.fly.fly` twice: with the defaults (RotorPy drag off, the acceptance of issue 8) and with
RotorPy's drag on (``aero=True``; SE3Control has no integrator to remove the steady drag lag).
"""

from __future__ import annotations

import logging
import math
import sys

from apf import load_scene
from comparisons._report import write_table
from optplan.fly import FlightSettings, fly
from optplan.pipeline import plan

log = logging.getLogger(__name__)

SETTINGS = FlightSettings()


def _r(x: float, digits: int = 4) -> float | str:
    return round(float(x), digits) if math.isfinite(x) else "nan"


def measure(paths) -> list[dict]:
    rows = []
    for path in paths:
        scene = load_scene(path)
        result = plan(scene)
        row = {"scene": scene.name, "clearance_m": scene.clearance, "plan": result.status.value[:40]}
        if not result.success or result.minsnap is None or result.minsnap.trajectory is None:
            row.update(plan=f"{result.status.value}: {result.reason}"[:90])
            rows.append(row | {k: "" for k in ("duration_s", "flight", "collision", "tracking_mean_m",
                                               "tracking_max_m", "clearance_flown_m", "judged_at_m",
                                               "peak_speed_mps", "peak_tilt_deg", "peak_thrust",
                                               "aero_tracking_mean_m", "aero_tracking_max_m",
                                               "aero_clearance_flown_m", "aero_flight")})
            continue
        traj = result.minsnap.trajectory
        f = fly(traj, scene, result.vehicle, SETTINGS)
        a = fly(traj, scene, result.vehicle, FlightSettings(aero=True))
        row.update(duration_s=round(traj.duration, 2), flight=f.reason[:60], collision=f.collision,
                   tracking_mean_m=_r(f.tracking_error_mean_m), tracking_max_m=_r(f.tracking_error_max_m),
                   clearance_flown_m=_r(f.min_clearance_m), judged_at_m=_r(f.collision_margin_m, 3),
                   peak_speed_mps=_r(f.peak_speed_mps, 2), peak_tilt_deg=_r(f.peak_tilt_deg, 1),
                   peak_thrust=_r(f.peak_thrust, 3), aero_tracking_mean_m=_r(a.tracking_error_mean_m),
                   aero_tracking_max_m=_r(a.tracking_error_max_m), aero_clearance_flown_m=_r(a.min_clearance_m),
                   aero_flight=a.reason[:60])
        rows.append(row)
        log.info("%s: %s", scene.name, row)
    return rows


def main() -> int:
    from tests.common import SHIPPED_SCENES

    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    rows = measure(SHIPPED_SCENES)
    notes = (f"Vehicle: each scene's profile (px4-default unless the scene names one), RotorPy's hummingbird "
             f"parameters scaled to its mass and thrust range; SE3Control at {SETTINGS.sim_rate_hz:g} Hz. "
             f"Stated tracking bound {SETTINGS.tracking_bound_m} m: clearance is judged at the scene's clearance "
             f"minus it (judged_at_m), by exact geometry of the flown path (x-y for 2-D scenes). Acceptance: no "
             f"collision at judged_at_m, tracking max <= bound, mean < {SETTINGS.max_mean_tracking_error_m} m. "
             f"aero_* columns: the same trajectory flown with RotorPy's drag on (not compensated by SE3Control, "
             f"which has no integrator).")
    print(write_table("flight", rows, "Shipped scenes flown in RotorPy", notes,
                      packages=("numpy", "scipy", "rotorpy", "cvxpy", "osqp")))
    return 0


if __name__ == "__main__":
    sys.exit(main())

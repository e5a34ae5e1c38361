"""Issue 11's acceptance, driven exactly as the README does: ``optplan plan SCENE --fly`` with default options
on every shipped scene and RotorPy world exits 0, tracks within the bound, and its ``setpoints.csv`` yaw is
continuous, within the yaw-rate limit, with ``yaw_rate`` its derivative."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import read_setpoints_csv
from optplan.vehicle import load_vehicle
from tests.common import ROTORPY_ENDPOINTS, ROTORPY_WORLDS, SCENES, SHIPPED_SCENES

pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra: pip install 'optplan[sim]') is not installed")


def _world_args(path):
    start, goal = ROTORPY_ENDPOINTS[path.stem]
    return ["--start=" + ",".join(map(str, start)), "--goal=" + ",".join(map(str, goal)), "--clearance", "0.3"]


# every shipped scene, hills-3arcsec's 1.8 km hop included (its 268 s flight checked in about a second)
CASES = [(p, []) for p in SHIPPED_SCENES] + [(p, _world_args(p)) for p in ROTORPY_WORLDS]


@pytest.mark.parametrize(("path", "extra"), CASES, ids=[p.stem for p, _ in CASES])
def test_plan_fly_with_defaults(path, extra, tmp_path):
    out = tmp_path / "out"
    assert main(["plan", str(path), *extra, "--out", str(out), "--fly", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    flight, clearance = summary["flight"], summary["clearance_m"]
    assert summary["success"] and flight["status"] == "ok", summary["reason"]
    # the retimed trajectories (near time-optimal, 0.95 of the limits) track with a mean error up to about 0.055 m
    assert flight["tracking_error_mean_m"] < 0.07
    assert flight["tracking_error_max_m"] <= flight["tracking_bound_m"]
    assert flight["min_clearance_m"] >= clearance - flight["tracking_bound_m"] and not flight["collision"]

    sp = read_setpoints_csv(out / "setpoints.csv")
    yaw, dt = np.unwrap(sp.yaw), np.diff(sp.t)
    limit = math.radians(load_vehicle(summary["vehicle"]).max_yaw_rate_deg)
    assert np.all(np.abs(np.diff(yaw)) <= limit * dt * 1.1)
    assert np.max(np.abs(sp.yaw_rate[:-1] - np.diff(yaw) / dt)) <= 0.05
    recorded = summary["setpoints"]["yaw"]
    assert recorded["mode"] == "velocity" and recorded["max_yaw_rate_rad_s"] <= limit


def test_a_rejected_flight_says_why_and_where_and_leaves_nothing_to_fly(tmp_path, capsys):
    out = tmp_path / "out"
    scene = str(SCENES / "paper-3d-blocked.yaml")
    assert main(["plan", scene, "--out", str(out), "--fly", "--tracking-bound", "0.005", "--no-plot"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flight"]["status"].startswith("poor tracking")
    assert "flown at (" in summary["reason"] and "while the setpoints asked" in summary["reason"]
    assert not (out / "setpoints.csv").exists() and not (out / "trajectory.json").exists()
    capsys.readouterr()
    for command in (["fly", str(out)], ["export", str(out), "--out", str(tmp_path / "x.csv")],
                    ["stream", str(out), "--dry-run"]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert "the plan was rejected" in err and "simulated flight" in err and "optplan plan" in err


def test_fly_shipped_measures_a_scene():
    from comparisons.fly_shipped import measure

    (row,) = measure([SCENES / "rotorpy-double-pillar.yaml"])
    assert row["flight"] == "ok" and row["collision"] is False
    assert row["tracking_mean_m"] < 0.05 and row["clearance_flown_m"] >= row["judged_at_m"]
    assert row["yaw_rate_max_deg_s"] <= 45.0 + 1e-6
    assert row["aero_tracking_mean_m"] > row["tracking_mean_m"]  # drag, uncompensated, adds lag

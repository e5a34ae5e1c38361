"""The pipeline's own output, flown: what optplan marks feasible is tracked and keeps its clearance."""

from __future__ import annotations

import pytest

from apf import load_scene
from optplan.fly import fly
from optplan.pipeline import plan as plan_scene
from tests.common import SCENES, SHIPPED_SCENES

pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra: pip install 'optplan[sim]') is not installed")


@pytest.mark.parametrize("path", SHIPPED_SCENES, ids=lambda p: p.stem)
def test_planned_trajectory_flies(path):
    """Every shipped scene: the trajectory optplan marks feasible flies without collision at the clearance minus
    the tracking bound, with a mean tracking error under 10 cm."""
    scene = load_scene(path)
    plan = plan_scene(scene)
    assert plan.success, plan.reason
    r = fly(plan.minsnap.trajectory, scene, plan.vehicle)
    assert r.success, r.reason
    assert not r.collision and r.min_clearance_m >= scene.clearance - r.tracking_bound_m
    assert r.tracking_error_mean_m < 0.10 and r.tracking_error_max_m <= r.tracking_bound_m


def test_fly_shipped_measures_a_scene():
    from comparisons.fly_shipped import measure

    (row,) = measure([SCENES / "rotorpy-double-pillar.yaml"])
    assert row["flight"] == "ok" and row["collision"] is False
    assert row["tracking_mean_m"] < 0.10 and row["clearance_flown_m"] >= row["judged_at_m"]
    assert row["aero_tracking_mean_m"] > row["tracking_mean_m"]  # drag, uncompensated, adds lag

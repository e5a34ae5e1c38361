"""Free knots (MinsnapSettings.free_knots): segments cut into pieces whose joins are not waypoints, for faster
flights through the same waypoints, every trajectory checked as any other."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan import FlightSettings, PlanSettings, plan
from optplan.errors import InputError
from optplan.minsnap import MinsnapSettings, minimum_snap
from optplan.minsnap.basis import equality_rhs, equality_rows, free_knot_rows
from optplan.minsnap.qp import SnapQP
from optplan.vehicle import load_vehicle
from tests.common import seeded_boxes
from tests.optplan.minsnap.helpers import independent_check, jumps


def test_a_free_knot_drops_its_waypoint_and_keeps_the_position_continuous():
    S, n = 3, 8
    A1, m = equality_rows(np.ones(S), n, 4, 3)
    rhs = equality_rhs(np.arange(3.0 * (S + 1)).reshape(S + 1, 3), m)
    A, b = free_knot_rows(A1, rhs, S, np.array([True, False]))
    assert A.shape == (m - 1, S * n) and b.shape == (m - 1, 3)
    row = A[S - 1].toarray()[0]       # the end of segment 0 is now p_0(1) - p_1(0)
    np.testing.assert_allclose(row[:n], 1.0)
    np.testing.assert_allclose(row[n:2 * n], -np.eye(n)[0])
    assert np.all(b[S - 1] == 0)
    A0, b0 = free_knot_rows(A1, rhs, S, np.zeros(S - 1, dtype=bool))
    assert A0 is A1 and b0 is rhs


def test_a_qp_with_free_knots_passes_the_waypoints_only(tmp_path):
    """The pieces join smoothly at the free knots, and the trajectory passes the pinned ones exactly."""
    vehicle = load_vehicle("px4-default")
    w = np.array([[0.0, 0.0, 2.0], [np.nan] * 3, [6.0, 2.0, 2.0], [np.nan] * 3, [12.0, 0.0, 2.0]])
    T = np.array([1.5, 1.5, 1.5, 1.5])
    bounds = (np.array([-5.0, -5.0, 0.0]), np.array([20.0, 20.0, 10.0]))
    qp = SnapQP(w, T, [(np.zeros((0, 3)), np.zeros(0))] * 4, bounds, 3, vehicle)
    from optplan.minsnap.backends import BackendSet, QPStatus
    from optplan.minsnap.basis import project_onto_equalities
    from optplan.trajectory import Trajectory

    sol = BackendSet(qp).solve(T, "ACTIVE-SET")
    assert sol.status is QPStatus.OPTIMAL
    tr = Trajectory(T, project_onto_equalities(sol.x, qp.A, qp.b).reshape(4, 3, qp.n))
    np.testing.assert_allclose(tr.evaluate(tr.times[[0, 2, 4]]), w[[0, 2, 4]], atol=1e-6)
    for r in range(5):
        assert jumps(tr, r) < 1e-6 * max(1.0, np.abs(tr.evaluate(tr.times, r)).max())


@pytest.mark.parametrize("end", [0, -1])
def test_a_start_or_goal_given_as_nan_is_refused(end):
    """Only interior waypoints may be free knots; a NaN start or goal is an error, not a point at the origin."""
    w = np.array([[0.0, 0.0, 2.0], [3.0, 1.0, 2.0], [6.0, 0.0, 2.0]])
    w[end, 1] = np.nan
    bounds = (np.array([-5.0, -5.0, 0.0]), np.array([20.0, 20.0, 10.0]))
    with pytest.raises(InputError, match="first and last waypoints must be finite"):
        SnapQP(w, np.ones(2), [(np.zeros((0, 3)), np.zeros(0))] * 2, bounds, 3, load_vehicle("px4-default"))


def test_free_knot_rows_of_many_pieces_are_those_of_the_definition():
    """Every other knot of 800 pieces free (a long survey cut in pieces): each rewritten row is the segment's end
    position minus the next segment's start, and the dropped rows are gone."""
    S = 800
    A1, m = equality_rows(np.ones(S), 8, 4, 3)
    rhs = equality_rhs(np.zeros((S + 1, 3)), m)
    free = np.arange(S - 1) % 2 == 0
    A, b = free_knot_rows(A1, rhs, S, free)
    j = np.flatnonzero(free) + 1
    assert A.shape[0] == m - j.size
    keep = np.setdiff1d(np.arange(m), j)
    expected = A1.tolil()
    for k in j[:20]:
        expected[S + k - 1] = A1[S + k - 1] - A1[k]
    np.testing.assert_array_equal(A[np.searchsorted(keep, S + j[:20] - 1)].toarray(),
                                  expected.tocsr()[S + j[:20] - 1].toarray())


@pytest.mark.parametrize("vehicle_name", ["px4-default", "intel-aero"])
def test_free_knots_fly_an_open_hop_faster_and_within_the_limits(vehicle_name):
    vehicle = load_vehicle(vehicle_name)
    scene = apf.scene_from_dict({"name": "hop", "dimension": 2, "bounds": {"min": [0, 0], "max": [20, 20]},
                                 "start": [1.0, 1.0], "goal": [9.0, 6.0], "clearance": 0.3, "altitude": 1.5,
                                 "obstacles": []})
    path = np.array([scene.start, scene.goal])
    plain = minimum_snap(scene, path, vehicle)
    durations = []
    for m in (2, 4):
        r = minimum_snap(scene, path, vehicle, MinsnapSettings(free_knots=m))
        assert r.success and r.trajectory.n_segments == m * plain.trajectory.n_segments
        independent_check(scene, r.trajectory, vehicle)
        assert any("free knots" in x for x in r.reasons)
        durations.append(r.trajectory.duration)
    assert durations[0] < 0.98 * plain.trajectory.duration and durations[1] <= durations[0]


@pytest.mark.parametrize(("seed", "dimension"), [(0, 2), (1, 2), (2, 3), (3, 3)])
def test_free_knots_are_never_slower_and_are_flown_within_the_tracking_bound(seed, dimension):
    """On seeded scenes of boxes the plan with free knots keeps its clearance and limits, is never slower, and
    the flight check (RotorPy's model and controller) flies it within the bound."""
    scene = seeded_boxes(seed, dimension)
    base = plan(scene)
    knots = plan(scene, PlanSettings(minsnap=MinsnapSettings(free_knots=2), flight=FlightSettings()))
    assert base.success and knots.success, knots.status
    assert knots.minsnap.trajectory.duration <= base.minsnap.trajectory.duration
    independent_check(scene, knots.minsnap.trajectory, load_vehicle("px4-default"))
    assert knots.flight is not None and knots.flight.success, knots.flight.status


def test_free_knots_settings_are_checked():
    for bad in (0, 9, 2.5, True):
        with pytest.raises(InputError, match="free_knots"):
            MinsnapSettings(free_knots=bad)
    with pytest.raises(InputError, match="knot_bisections"):
        MinsnapSettings(knot_bisections=0)

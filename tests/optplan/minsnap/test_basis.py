"""The direct KKT solve: waypoints, continuity and rest to 1e-6; agreement with the QP when nothing is active."""

from __future__ import annotations

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.minsnap import solve_unconstrained
from optplan.minsnap.backends import BackendSet
from optplan.minsnap.basis import snap_gram
from optplan.minsnap.qp import SnapQP, SnapShape
from optplan.vehicle import load_vehicle
from tests.optplan.minsnap.helpers import check_conditions


@pytest.mark.parametrize("segments", [1, 2, 7, 60])
def test_direct_solve_conditions(segments):
    rng = np.random.default_rng(segments)
    w = np.cumsum(rng.normal(size=(segments + 1, 3)), axis=0)
    T = rng.uniform(0.5, 3.0, segments)
    tr = solve_unconstrained(w, T)
    check_conditions(tr, w)


def test_direct_solve_is_the_minimum():
    """Perturbing the solution inside the null space of the constraints never lowers the snap cost."""
    rng = np.random.default_rng(1)
    w = np.cumsum(rng.normal(size=(4, 3)), axis=0)
    T = np.array([1.0, 2.0, 1.5])
    tr = solve_unconstrained(w, T)
    Q = snap_gram(8)

    def cost(c):
        return sum(c[i, a] @ Q @ c[i, a] / T[i] ** 7 for i in range(3) for a in range(3))

    import scipy.linalg as sla

    from optplan.minsnap.basis import equality_rows
    A1, _ = equality_rows(T, 8, 4, 3)
    N = sla.null_space(A1.toarray())
    base = cost(tr.coeffs)
    for _ in range(5):
        dz = N @ rng.normal(size=N.shape[1]) * 0.1
        c = tr.coeffs.copy()
        c[:, 0, :] += dz.reshape(3, 8)
        assert cost(c) >= base - 1e-9


def test_direct_solve_agrees_with_qp_when_nothing_is_active():
    w = np.array([[0, 0, 1], [3, 1, 1.5], [5, 4, 2], [8, 4, 2]], float)
    T = np.array([6.0, 6.0, 6.0])             # slow: far from every limit
    direct = solve_unconstrained(w, T)
    qp = SnapQP(w, T, [(np.zeros((0, 3)), np.zeros(0))] * 3, (np.full(3, -50.0), np.full(3, 50.0)), 3,
                load_vehicle("px4-default"), SnapShape())
    sol = BackendSet(qp).solve(T, "CLARABEL")
    assert sol.status == "optimal"
    x = sol.x
    t = np.linspace(0, direct.duration, 200)
    from optplan.trajectory import Trajectory
    other = Trajectory(T, x.reshape(3, 3, 8))
    np.testing.assert_allclose(other.evaluate(t), direct.evaluate(t), atol=1e-5)
    np.testing.assert_allclose(other.evaluate(t, 2), direct.evaluate(t, 2), atol=1e-4)


def test_bad_input():
    w = np.zeros((3, 3))
    w[1, 0], w[2, 0] = 1, 2
    with pytest.raises(InputError, match="durations"):
        solve_unconstrained(w, [1.0, -1.0])
    with pytest.raises(InputError, match="waypoints"):
        solve_unconstrained(w[:, :2], [1.0, 1.0])
    with pytest.raises(InputError, match="degree"):
        solve_unconstrained(w, [1.0, 1.0], degree=3)
    with pytest.raises(InputError, match="continuity"):
        solve_unconstrained(w, [1.0, 1.0], continuity=9)

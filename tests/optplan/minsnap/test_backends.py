"""The QP backends (optplan/minsnap/backends/): one protocol, one status enum, one registry line per backend."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from apf.plugins import Line
from optplan.minsnap import MinsnapSettings, available_qp_solvers, minimum_snap
from optplan.minsnap.backends import REGISTRY, BackendSet, QPSolution, QPStatus
from tests.optplan.minsnap.paths import scene_path
from tests.optplan.minsnap.test_solve import _box_corridor_qp


def _objective(qp, x):
    return float(x @ (qp.P @ x))


@pytest.mark.parametrize("name", ["ACTIVE-SET", "PIQP", "OSQP"])
def test_every_registered_backend_reaches_clarabels_optimum(name):
    qp, _w, T = _box_corridor_qp()
    ref = BackendSet(qp).solve(T, "CLARABEL")
    options = {"max_iter": 100000, "time_limit": 60.0, "eps_abs": 1e-8, "eps_rel": 1e-8} if name == "OSQP" else {}
    sol = BackendSet(qp).solve(T, name, options)
    assert ref.status is QPStatus.OPTIMAL and sol.status.solved, str(sol)
    assert sol.solver == name and sol.iterations >= 1
    h = qp.rhs(T)
    assert (qp.G @ sol.x - h).max() <= 1e-5 and np.abs(qp.A @ sol.x - qp.b).max() <= 1e-5
    assert _objective(qp, sol.x) == pytest.approx(_objective(qp, ref.x), rel=1e-4)


def test_piqp_certifies_infeasibility_like_clarabel():
    qp, _w, T = _box_corridor_qp()
    fast = T * 0.05        # far below what the speed and acceleration rows allow
    solvers = BackendSet(qp)
    assert solvers.solve(fast, "CLARABEL").status is QPStatus.INFEASIBLE
    piqp = solvers.solve(fast, "PIQP")
    assert piqp.status is QPStatus.INFEASIBLE and piqp.x is None
    assert str(piqp) == "infeasible (PIQP_PRIMAL_INFEASIBLE)"


def test_a_solution_without_a_finite_point_is_stopped():
    sol = QPSolution(QPStatus.OPTIMAL, np.array([1.0, np.nan]), "X", "solved")
    assert sol.status is QPStatus.STOPPED and sol.x is None and "without a finite solution" in str(sol)
    assert QPSolution(QPStatus.INFEASIBLE, np.ones(2), "X").x is None


def test_a_new_backend_is_one_registry_line():
    """A name registered to a backend module is a valid ``qp_solver`` and answers the stage's solves."""
    REGISTRY.register("MY-QP", Line("optplan.minsnap.backends.piqp_direct:Backend", requires="piqp"))
    try:
        scene = apf.load_scene("scenes/paper-3d.yaml")
        res = minimum_snap(scene, scene_path(scene.name), settings=MinsnapSettings(qp_solver="MY-QP"))
    finally:
        REGISTRY.unregister("MY-QP")
    assert res.success and set(res.extras["solvers_used"]) == {"MY-QP"}


def test_piqp_is_native_and_listed_once():
    names = available_qp_solvers()
    assert names[:3] == ("ACTIVE-SET", "OSQP", "PIQP") and names.count("PIQP") == 1
    scene = apf.load_scene("scenes/rotorpy-double-pillar.yaml")
    res = minimum_snap(scene, scene_path(scene.name), settings=MinsnapSettings(qp_solver="PIQP"))
    assert res.success and set(res.extras["solvers_used"]) == {"PIQP"}

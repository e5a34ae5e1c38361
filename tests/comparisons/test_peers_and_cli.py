"""Peers judged by the same exact-geometry and vehicle-limit checks, and the ``optplan compare`` command line."""

from __future__ import annotations

import numpy as np
import pytest

from apf import load_scene
from comparisons.cells import Cell, run_cell
from comparisons.runner import read_results
from comparisons.suite import Method
from optplan.cli import main
from tests.common import SCENES


def _cell(method: Method) -> Cell:
    scene = load_scene(SCENES / "paper-2d.yaml")
    return Cell(f"paper-2d|{method.label}", "t", "paper-2d", scene.to_dict(), {}, method, 0, 0, 60.0)


def test_ompl_path_is_judged_by_exact_segment_clearance():
    pytest.importorskip("ompl")
    row = run_cell(_cell(Method("ompl", "ompl RRTConnect", (("planner", "RRTConnect"), ("time_s", 0.5)))))
    scene = load_scene(SCENES / "paper-2d.yaml")
    assert row["path"] and row["path_points"] >= 2
    import json

    import numpy as np

    path = np.array(json.loads(row["path"]))
    assert abs(scene.geometry.path_clearance(path) - row["min_clearance_m"]) < 2e-3
    assert row["success"] == (row["min_clearance_m"] >= scene.clearance - 1e-6)
    assert row["status"] == "ok" if row["success"] else "breaks the clearance" in row["status"]


@pytest.mark.parametrize("peer, module", [("minsnap-trajectories", "minsnap_trajectories"),
                                          ("rotorpy-minsnap", "rotorpy")])
def test_trajectory_peer_is_fed_optplans_waypoints_and_checked_for_feasibility(peer, module):
    pytest.importorskip(module)
    opts = {"planner": "sz", "smoother_solver": "ipopt", "points": 30, "qp_solver": "OSQP", "fly": False,
            "peer": peer, "reference": "optplan sz"}
    row = run_cell(_cell(Method("trajectory-peer", peer, tuple(sorted(opts.items())))))
    assert isinstance(row["feasible"], bool)
    assert row["duration_s"] > 0 and row["snap_integral"] > 0 and row["trajectory"]
    assert row["success"] == row["feasible"]
    if row["feasible"]:     # feasible means what check_feasibility measured keeps the clearance and the limits
        assert row["traj_min_clearance_m"] >= load_scene(SCENES / "paper-2d.yaml").clearance and not row["violations"]
        assert row["max_speed_mps"] <= np.hypot(12.0, 3.0) + 1e-6     # px4-default: 12 m/s xy, 3 up
    else:
        assert row["status"].startswith("infeasible: ") and row["violations"]


def test_cli_bad_suite_exits_2_and_names_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: t\nscenes:\n  - {family: window, dimension: 2}\nmatrix: {planners: [astar]}\n")
    assert main(["compare", str(bad), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "matrix.planners" in err and "astar" in err and str(bad) in err
    assert main(["compare", "--report-only", str(tmp_path / "nothing")]) == 2


def test_cli_runs_a_suite_and_rebuilds_the_report(tmp_path):
    suite = tmp_path / "s.yaml"
    suite.write_text("name: s\ntime_budget_s: 20\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n"
                     "methods:\n  - {label: straight, callable: 'tests.comparisons.methods:straight'}\n")
    out = tmp_path / "o"
    assert main(["compare", str(suite), "--out", str(out), "--jobs", "1", "--no-progress"]) == 0
    assert len(read_results(out / "results.csv")) == 1
    text = (out / "report.md").read_text()
    (out / "report.md").unlink()
    assert main(["compare", "--report-only", str(out)]) == 0
    assert (out / "report.md").read_text() == text


def test_ompl_cell_is_seeded_and_gives_the_same_path_twice():
    pytest.importorskip("ompl")
    from comparisons.cells import ompl_seed

    method = Method("ompl", "ompl RRTConnect", (("planner", "RRTConnect"), ("time_s", 0.5)))
    cell = Cell("paper-2d|ompl RRTConnect", "t", "paper-2d", load_scene(SCENES / "paper-2d.yaml").to_dict(),
                {"family": "window", "seed": 7}, method, 0, 0, 60.0)
    first, second = run_cell(cell), run_cell(cell)
    assert first["rng_seed"] == second["rng_seed"] == ompl_seed(cell.provenance) == 8
    assert first["path_length_m"] == second["path_length_m"] and first["path"] == second["path"]
    assert ompl_seed({}) == ompl_seed({"family": "file", "seed": ""}) == 1

"""Issue 28, item 3: ``optplan fly DIR`` flies what ``optplan stream`` would send, the folder's ``setpoints.csv``
(positions, velocity and acceleration feed-forward, yaw, yaw rate), not its ``trajectory.json``; ``plan --fly``
flies the setpoints it writes."""

from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import CSV_COLUMNS, YawSettings, read_setpoints_csv, sample_setpoints
from tests.common import plan_folder
from tests.optplan.fly.trajectories import rest_to_rest

pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra) is not installed")

SCENE = """name: open-room
dimension: 3
bounds: {min: [0, 0, 0], max: [10, 10, 4]}
start: [1, 1, 1.5]
goal: [8, 2, 1.5]
clearance: 0.4
obstacles:
  - {type: box, min: [4, 6, 0], max: [6, 8, 4]}
"""


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    return plan_folder(tmp_path_factory.mktemp("fly-setpoints"), "room", SCENE)


def replace_setpoints(folder, sp) -> None:
    """Hand-edit the folder: its setpoints.csv becomes ``sp`` (summary.json's count, rate, duration in step)."""
    table = np.column_stack([sp.t, sp.position, sp.velocity, sp.acceleration, sp.jerk, sp.yaw, sp.yaw_rate])
    buf = io.StringIO()
    np.savetxt(buf, table, fmt="%.12g", delimiter=",", header=",".join(CSV_COLUMNS), comments="")
    (folder / "setpoints.csv").write_text(buf.getvalue())
    summary = json.loads((folder / "summary.json").read_text())
    summary["setpoints"].update(count=len(sp), rate_hz=sp.rate_hz, duration_s=sp.duration)
    (folder / "summary.json").write_text(json.dumps(summary))


@pytest.fixture
def flights(monkeypatch):
    """Every FlightResult the command produced."""
    import optplan.fly

    seen = []
    real = optplan.fly.fly

    def spy(*args, **kwargs):
        seen.append(real(*args, **kwargs))
        return seen[-1]

    monkeypatch.setattr(optplan.fly, "fly", spy)
    return seen


@pytest.mark.parametrize("seed", range(3))
def test_fly_flies_the_hand_edited_setpoints_not_the_trajectory(planned, tmp_path, flights, capsys, seed):
    """The folder's trajectory.json goes east; its setpoints.csv, edited, goes elsewhere (seeded): the flight
    follows the setpoints, with their yaw."""
    rng = np.random.default_rng(seed)
    folder = shutil.copytree(planned, tmp_path / "plan")
    a = np.array([1.0, 1.0, 1.5])
    b = np.array([rng.uniform(1.5, 3.0), rng.uniform(3.0, 5.0), rng.uniform(1.0, 2.5)])
    edited = sample_setpoints(rest_to_rest(a, b, float(rng.uniform(3.0, 4.0))), float(rng.choice([20.0, 50.0])),
                              YawSettings(mode="fixed", fixed_yaw_rad=float(rng.uniform(-3, 3))))
    replace_setpoints(folder, edited)
    assert main(["fly", str(folder), "--json"]) == 0
    (result,) = flights
    flown_end = result.flown[-1]
    assert np.linalg.norm(flown_end - b) < 0.05                         # where the setpoints go
    trajectory_end = json.loads((folder / "summary.json").read_text())["goal"]
    assert np.linalg.norm(flown_end - np.asarray(trajectory_end)) > 1.0   # not where trajectory.json goes
    during = result.t <= edited.duration
    np.testing.assert_allclose(result.planned[during][::5],
                               np.column_stack([np.interp(result.t[during][::5], edited.t, edited.position[:, k])
                                                for k in range(3)]), atol=2e-3)
    assert result.tracking_error_max_m < 0.1 and json.loads(capsys.readouterr().out)["status"] == "ok"


def test_plan_fly_flies_the_setpoints_it_writes(tmp_path, monkeypatch):
    import optplan.fly.flight

    seen = []
    real = optplan.fly.flight.RotorpyTrajectory

    def spy(setpoints):
        seen.append(setpoints)
        return real(setpoints)

    monkeypatch.setattr(optplan.fly.flight, "RotorpyTrajectory", spy)
    (tmp_path / "room.yaml").write_text(SCENE)
    out = tmp_path / "plan"
    assert main(["plan", str(tmp_path / "room.yaml"), "--out", str(out), "--fly", "--no-plot", "--rate", "25",
                 "--yaw", "look-at", "--look-at", "5,7"]) == 0
    (flown,) = seen
    written = read_setpoints_csv(out / "setpoints.csv")
    for name in ("t", "position", "velocity", "acceleration", "yaw", "yaw_rate"):
        np.testing.assert_allclose(getattr(flown, name), getattr(written, name), rtol=1e-11, atol=1e-11)

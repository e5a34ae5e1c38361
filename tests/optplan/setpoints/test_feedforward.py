"""Issue 28, items 3 and 5: setpoints judged as PX4 flies them. The feed-forward (velocity, acceleration, yaw rate)
must follow from the positions, and a 2-D scene's setpoints stay at its altitude, wherever the setpoints come from
(a hand-edited ``setpoints.csv``, a trajectory file): ``export`` (csv, tlog, plan), ``stream --dry-run`` and ``fly``
refuse them; every genuine plan still passes."""

from __future__ import annotations

import io
import json
import math
import shutil

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import CSV_COLUMNS, YawSettings, check_flyable, read_setpoints_csv, sample_setpoints
from tests.common import SCENES, plan_folder
from tests.optplan.setpoints.helpers import rest_to_rest

SCENE = """name: north-box
dimension: 3
origin: {lat: 47.3977, lon: 8.5456, alt: 488}
bounds: {min: [0, 0, 0], max: [12, 12, 4]}
start: [1, 2, 1.5]
goal: [9, 2, 1.5]
clearance: 0.4
obstacles:
  - {type: box, min: [0, 5, 0], max: [12, 9, 4]}
"""
"""A box 3 m north of the straight way east (y = 5..9): a vehicle 5.3 m north of the start is inside it."""


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A real `optplan plan` folder in :data:`SCENE` (planned once for the module)."""
    return plan_folder(tmp_path_factory.mktemp("feedforward"), "north-box", SCENE)


@pytest.fixture
def folder(planned, tmp_path):
    """A fresh copy of :func:`planned` to hand-edit."""
    return shutil.copytree(planned, tmp_path / "plan")


def write_csv(folder, table: np.ndarray) -> None:
    """Write ``table`` (columns :data:`CSV_COLUMNS`) as the folder's setpoints.csv, as an editor would (12 digits),
    and keep summary.json's count, rate and duration in step with it."""
    buf = io.StringIO()
    np.savetxt(buf, table, fmt="%.12g", delimiter=",", header=",".join(CSV_COLUMNS), comments="")
    (folder / "setpoints.csv").write_text(buf.getvalue())
    summary = json.loads((folder / "summary.json").read_text())
    summary["setpoints"]["count"] = len(table)
    written = np.loadtxt(folder / "setpoints.csv", delimiter=",", skiprows=1, ndmin=2)[:, 0]
    # samples at k / rate, the last one at the end (every table here is at a whole number of Hz)
    summary["setpoints"].update(rate_hz=float(round(1.0 / (written[1] - written[0]))), duration_s=float(written[-1]))
    (folder / "summary.json").write_text(json.dumps(summary))


def table_of(folder) -> np.ndarray:
    return np.loadtxt(folder / "setpoints.csv", delimiter=",", skiprows=1)


# smooth step s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its derivatives (rest to rest, zero acceleration at ends)
def _smooth(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tau = np.clip(tau, 0.0, 1.0)
    inside = (tau > 0) & (tau < 1)
    return (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5, np.where(inside, 30 * tau ** 2 * (1 - tau) ** 2, 0.0),
            np.where(inside, 60 * tau * (1 - tau) * (1 - 2 * tau), 0.0))


def frozen_with_ramp(table: np.ndarray, speed: float, direction, ramp_s: float) -> np.ndarray:
    """The issue's file: every position at the start while the velocity ramps smoothly to ``speed`` (m/s) along
    ``direction`` in ``ramp_s`` s and stays there, its acceleration and jerk consistent with it."""
    out = table.copy()
    t = out[:, 0]
    u = np.asarray(direction, dtype=float)
    u /= np.linalg.norm(u)
    s, ds, dds = _smooth(t / ramp_s)
    out[:, 1:4] = table[0, 1:4]
    out[:, 4:7] = np.outer(speed * s, u)
    out[:, 7:10] = np.outer(speed * ds / ramp_s, u)
    out[:, 10:13] = np.outer(speed * dds / ramp_s ** 2, u)
    return out


def run_all(folder, tmp_path, capsys) -> list[tuple[str, int, str]]:
    """``export`` (csv, tlog, plan), ``stream --dry-run`` on the folder: (what, exit code, stderr) each."""
    results = []
    for fmt in ("csv", "tlog", "plan"):
        out = tmp_path / f"out.{fmt}"
        rc = main(["export", str(folder), "--out", str(out), "--end", "land"])
        results.append((f"export {fmt}", rc, capsys.readouterr().err))
        assert not out.exists() or rc == 0
    rc = main(["stream", str(folder), "--dry-run"])
    results.append(("stream --dry-run", rc, capsys.readouterr().err))
    return results


def test_the_issues_file_is_refused_with_when_what_and_how_much(folder, tmp_path, capsys):
    """Positions held at the start while the velocity ramps smoothly to 5 m/s towards the box: PX4 would settle
    about 5.3 m from the setpoint, inside the box. export (csv, tlog, plan) and stream --dry-run refuse it."""
    write_csv(folder, frozen_with_ramp(table_of(folder), 5.0, [0, 1, 0], 3.0))
    for what, rc, err in run_all(folder, tmp_path, capsys):
        assert rc == 2, what
        assert "unsafe setpoints: the positions do not follow from the velocities and accelerations" in err, what
        assert "between t = " in err and "off by" in err and "the vehicle's jerk limit allows in 0.02 s" in err, what
        assert "disagree with the positions by up to 5 m/s" in err and "about 5.26 m from its setpoint" in err, what


@pytest.mark.parametrize("seed", range(12))
def test_frozen_positions_under_any_ramp_are_refused(folder, tmp_path, capsys, seed):
    rng = np.random.default_rng(seed)
    speed = float(rng.uniform(0.2, 6.0))
    direction = rng.normal(size=3)
    direction[2] = np.clip(direction[2], -0.2, 0.2) * np.linalg.norm(direction[:2])   # within the descent limit
    write_csv(folder, frozen_with_ramp(table_of(folder), speed, direction, float(rng.uniform(2.5, 4.0))))
    out = tmp_path / "x.csv"
    assert main(["export", str(folder), "--out", str(out)]) == 2
    assert "do not follow from the velocities" in capsys.readouterr().err and not out.exists()


def _bump(t: np.ndarray, t0: float, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth bump 0 -> 1 -> 0 (two smooth steps) and its first two derivatives, over ``2 width`` s from t0."""
    up, dup, ddup = _smooth((t - t0) / width)
    down, ddown, dddown = _smooth((t - t0 - width) / width)
    return up - down, (dup - ddown) / width, (ddup - dddown) / width ** 2


def gentle_table() -> np.ndarray:
    """Genuine setpoints (50 Hz) of a gentle 8 s move east past the box, well inside px4-default's limits."""
    sp = sample_setpoints(rest_to_rest([[1.0, 2.0, 1.5], [9.0, 2.5, 1.8]], [8.0]), 50.0)
    return np.column_stack([sp.t, sp.position, sp.velocity, sp.acceleration, sp.jerk, sp.yaw, sp.yaw_rate])


def _lie(kind: str, table: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One hand edit of :func:`gentle_table` that keeps every limit and every step within what the older checks
    allow (the limits, the jumps between samples), but makes the feed-forward lie about the positions."""
    out = table.copy()
    t, n = out[:, 0], len(out)
    if kind == "velocity-bump":            # the velocities (with their derivatives) bulge north or up
        axis = int(rng.integers(1, 3))
        width = float(rng.uniform(0.8, 1.5))
        b, db, ddb = _bump(t, float(rng.uniform(0.0, 0.6 * t[-1])), width)
        amp = float(rng.uniform(0.05, 0.6))
        out[:, 4 + axis] += amp * b
        out[:, 7 + axis] += amp * db
        out[:, 10 + axis] += amp * ddb
    elif kind == "positions-lag":          # the positions cover a part of the way the feed-forward flies
        out[:, 1:4] = table[0, 1:4] + (table[:, 1:4] - table[0, 1:4]) * float(rng.uniform(0.6, 0.97))
    elif kind == "positions-stop":         # the positions stop part-way, the feed-forward flies on
        k = int(rng.integers(n // 4, 3 * n // 4))
        out[k:, 1:4] = out[k, 1:4]
    elif kind == "feedforward-scaled":     # velocity, acceleration and jerk as of a faster flight
        out[:, 4:13] *= float(rng.uniform(1.03, 1.4))
    elif kind == "acceleration-scaled":
        out[:, 7:10] *= float(rng.uniform(1.5, 2.0))
    elif kind == "velocity-axis-flipped":
        out[:, 4] *= -1.0
    elif kind == "time-stretched":         # the same samples sent at a slower rate (the summary says so too)
        out[:, 0] = np.arange(n) / float(rng.choice([25.0, 30.0, 40.0, 45.0]))
    else:                                  # "yaw-rate": the heading is held while its rate says it turns
        k0, k1 = sorted(rng.integers(0, n, size=2))
        out[k0:k1 + 1, 14] += float(rng.uniform(0.1, 0.6)) * rng.choice([-1, 1])
    return out


LIES = ("velocity-bump", "positions-lag", "positions-stop", "feedforward-scaled", "acceleration-scaled",
        "velocity-axis-flipped", "time-stretched", "yaw-rate")


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("kind", LIES)
def test_hand_edited_feedforward_is_refused(folder, tmp_path, capsys, kind, seed):
    """Seeded edits of every kind, within the vehicle's limits: refused, saying what does not follow from what."""
    rng = np.random.default_rng([seed, LIES.index(kind)])
    write_csv(folder, _lie(kind, gentle_table(), rng))
    out = tmp_path / "x.tlog"
    assert main(["export", str(folder), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    which = "yaw do not follow from the yaw rates" if kind == "yaw-rate" else "do not follow from the"
    assert which in err and "more than the" in err and not out.exists(), err


def test_a_genuine_folder_and_its_round_trip_pass(folder, tmp_path, capsys):
    assert main(["export", str(folder), "--out", str(tmp_path / "sp.csv")]) == 0
    assert main(["stream", str(folder), "--dry-run"]) == 0
    write_csv(folder, table_of(folder))          # re-written as an editor would, unchanged
    assert main(["export", str(folder), "--out", str(tmp_path / "sp2.csv")]) == 0
    write_csv(folder, gentle_table())            # another genuine move: what the lies are made of
    assert main(["export", str(folder), "--out", str(tmp_path / "sp3.csv")]) == 0


def test_fly_refuses_the_issues_file(folder, capsys):
    """`fly` checks what it flies (the setpoints): the issue's file is refused before any flight."""
    write_csv(folder, frozen_with_ramp(table_of(folder), 5.0, [0, 1, 0], 3.0))
    assert main(["fly", str(folder)]) == 2
    assert "do not follow from the velocities" in capsys.readouterr().err


# -- every genuine plan passes --------------------------------------------------------------------------------------

YAWS = {"velocity": YawSettings(), "fixed": YawSettings(mode="fixed", fixed_yaw_rad=2.0),
        "look-at": YawSettings(mode="look-at", target=(0.0, 0.0))}


def test_every_shipped_plan_passes_at_every_rate_and_yaw(shipped_scene_path, tmp_path):
    """Every shipped scene through plan() with its defaults, sampled at 10..200 Hz in every yaw mode, written and
    read back as setpoints.csv: the feed-forward check (and every other) passes."""
    from apf import load_scene
    from optplan import plan
    from optplan.setpoints import write_setpoints_csv

    scene = load_scene(shipped_scene_path)
    result = plan(scene)
    assert result.success, result.reason
    trajectory, vehicle = result.minsnap.trajectory, result.setpoints.vehicle
    for rate, yaw in [(10.0, "velocity"), (17.0, "look-at"), (25.0, "fixed"), (50.0, "look-at"),
                      (100.0, "velocity"), (200.0, "fixed")]:
        sp = sample_setpoints(trajectory, rate, YAWS[yaw], vehicle)
        write_setpoints_csv(sp, tmp_path / "sp.csv")
        back = read_setpoints_csv(tmp_path / "sp.csv", rate)
        check_flyable(back, scene, vehicle)


# -- 2-D scenes: at their altitude -----------------------------------------------------------------------------------

SCENE_2D = """name: flat
dimension: 2
bounds: {min: [0, 0], max: [20, 20]}
start: [1, 1]
goal: [19, 19]
clearance: 0.3
altitude: 1.5
obstacles:
  - {type: box, min: [8, 12], max: [10, 14]}
"""


def _level_change(dz: float) -> tuple[object, float]:
    """A trajectory in the 2-D scene that leaves its altitude by ``dz`` (m) and comes back, within px4-default's
    climb and descent limits."""
    a, b = [2.0, 2.0, 1.5], [6.0, 3.0, 1.5 + dz]
    # the degree-7 rest-to-rest profile peaks at 2.1875, 7.51 and 52.5 times dz / T^k (velocity, acceleration, jerk)
    move = max(8.0, abs(dz) * 2.1875 / 1.4, math.sqrt(abs(dz) * 7.52 / 2.5), (abs(dz) * 52.5 / 6.0) ** (1 / 3))
    return rest_to_rest([a, b, [10.0, 6.0, 1.5]], [move, move]), move


@pytest.mark.parametrize("dz", [498.5, 60.0, 5.0, 0.5, 0.01, 0.002, -0.002, -0.3, -1.2, -1.5, -1.6, -3.0])
def test_a_2d_trajectory_off_its_altitude_is_refused(tmp_path, capsys, dz):
    """Climbs (to 500 m), small offsets, dips to and below the ground: only z >= 0 was checked before."""
    (tmp_path / "flat.yaml").write_text(SCENE_2D)
    trajectory, _ = _level_change(dz)
    trajectory.save(tmp_path / "t.json")
    out = tmp_path / "sp.csv"
    rc = main(["export", str(tmp_path / "t.json"), "--scene", str(tmp_path / "flat.yaml"), "--out", str(out),
               "--yaw", "fixed"])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists(), err
    assert "off the altitude 1.5 m of the 2-D scene 'flat'" in err and "unsafe setpoints" in err


def test_a_2d_trajectory_at_its_altitude_passes(tmp_path, capsys):
    (tmp_path / "flat.yaml").write_text(SCENE_2D)
    rest_to_rest([[2, 2, 1.5], [6, 3, 1.5], [10, 6, 1.5]], [4.0, 4.0]).save(tmp_path / "t.json")
    assert main(["export", str(tmp_path / "t.json"), "--scene", str(tmp_path / "flat.yaml"), "--out",
                 str(tmp_path / "sp.csv")]) == 0


@pytest.mark.parametrize("seed", range(6))
def test_a_hand_edited_2d_folder_off_its_altitude_is_refused(tmp_path, capsys, seed):
    """A real 2-D plan folder whose setpoints.csv was replaced by a consistent climb (or dip) of random height."""
    rng = np.random.default_rng(seed)
    folder = tmp_path / "plan"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(folder), "--no-plot"]) == 0
    dz = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-2.5, math.log10(498.5)))
    dz = max(dz, -1.4)
    trajectory, _ = _level_change(dz)
    sp = sample_setpoints(trajectory, 10.0, YAWS["fixed"])
    write_csv(folder, np.column_stack([sp.t, sp.position, sp.velocity, sp.acceleration, sp.jerk, sp.yaw,
                                       sp.yaw_rate]))
    for command in (["export", str(folder), "--out", str(tmp_path / "x.csv")], ["stream", str(folder), "--dry-run"]):
        assert main(command) == 2
        assert "off the altitude 1.5 m of the 2-D scene 'paper-2d'" in capsys.readouterr().err

"""Issue 28: the smoother's work is bounded (settings refused at construction beyond what stays within seconds and
a few hundred MB), every solve stops at its time cap with the solver's own status in the message, and only the
solvers that work on the shipped scenes are offered (the others are experimental, said so)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import apf
import optplan.smoother.smoother as smoother_module
from optplan.errors import InputError
from optplan.smoother import Smoother, SmootherSettings, SmootherStatus, available_solvers, smooth_path
from optplan.smoother.settings import MAX_FIELD_SAMPLES, MAX_ITER, MAX_POINTS, MAX_TIME_S, MAX_WEIGHT
from optplan.smoother.solvers import EXPERIMENTAL, SOLVERS
from tests.common import SCENES

PAPER_2D = SCENES / "paper-2d.yaml"
AROUND_2D = np.array([[1, 5], [3, 8.3], [5, 8.3], [9, 5]], dtype=float)             # over both boxes


# ------------------------------------------------------------------------------------------------- the bounds
@pytest.mark.parametrize(("key", "value"), [
    ("points", 1_000_000), ("points", MAX_POINTS + 1), ("points", 2), ("points", -5), ("points", 100.0),
    ("points", "100"), ("points", True), ("points", None), ("points", 10**40),
    ("samples_per_segment", -1), ("samples_per_segment", 10**9), ("samples_per_segment", 1.5),
    ("max_densify", 11), ("max_densify", -1), ("max_densify", 10**6),
    ("endpoint_segments", -1), ("endpoint_segments", 101),
    ("max_iter", 0), ("max_iter", MAX_ITER + 1), ("max_iter", 10**12),
    ("max_time_s", 0.0), ("max_time_s", -1.0), ("max_time_s", math.inf), ("max_time_s", math.nan),
    ("max_time_s", MAX_TIME_S * 2), ("max_time_s", "30"), ("max_time_s", None),
    ("tolerance", 0.0), ("tolerance", 1.0), ("tolerance", math.nan), ("tolerance", -1e-6),
    ("weight_smoothness", 1e300), ("weight_length", -1.0), ("weight_field", math.inf), ("weight_length", "1"),
    ("spacing_factor", 1.0), ("spacing_factor", 1e300), ("max_spacing_m", 0.0), ("max_spacing_m", math.nan),
])
def test_hostile_settings_are_refused_naming_the_key(key, value):
    with pytest.raises(InputError) as refused:
        SmootherSettings(**{key: value})
    assert refused.value.key == key and refused.value.source == "SmootherSettings"


def test_the_point_bound_says_the_bound_and_a_sensible_value():
    with pytest.raises(InputError, match=rf"in 3\.\.{MAX_POINTS}, e\.g\. 100") as refused:
        SmootherSettings(points=1_000_000)
    assert refused.value.value == 1_000_000
    assert SmootherSettings(points=MAX_POINTS).points == MAX_POINTS         # the defaults fit at the bound


def test_the_last_rounds_field_samples_are_bounded():
    """N x samples per segment x densification rounds: the program's size, refused beyond MAX_FIELD_SAMPLES."""
    for n, k, d in itertools.product((3, 50, 400, 1000), (0, 1, 3, 7, 31), (0, 1, 2, 4)):
        last = (n - 2) + (2 ** d * (k + 1) - 1) * (n - 1)
        if last <= MAX_FIELD_SAMPLES:
            s = SmootherSettings(points=n, samples_per_segment=k, max_densify=d)
            assert s.last_samples == last
        else:
            with pytest.raises(InputError, match="field constraints"):
                SmootherSettings(points=n, samples_per_segment=k, max_densify=d)


def test_random_settings_are_accepted_only_within_every_bound():
    rng = np.random.default_rng(28)
    keys = ("points", "samples_per_segment", "max_densify", "max_iter", "max_time_s", "tolerance",
            "weight_smoothness", "spacing_factor")
    for _ in range(300):
        kwargs = {}
        for key in rng.choice(keys, size=rng.integers(1, 4), replace=False):
            scale = 10.0 ** rng.uniform(-12, 12)
            value = rng.choice([scale, -scale, math.nan, math.inf, 0.0])
            kwargs[str(key)] = int(value) if key in ("points", "samples_per_segment", "max_densify", "max_iter") \
                and math.isfinite(value) and abs(value) < 1e15 else float(value)
        try:
            s = SmootherSettings(**kwargs)
        except InputError as e:
            assert e.key in (*kwargs, "points", "weight_smoothness"), (kwargs, e)
            continue
        assert 3 <= s.points <= MAX_POINTS and s.last_samples <= MAX_FIELD_SAMPLES
        assert 1 <= s.max_iter <= MAX_ITER and 0 < s.max_time_s <= MAX_TIME_S and 0 < s.tolerance <= 0.1
        assert 0 <= s.weight_smoothness <= MAX_WEIGHT and 1 < s.spacing_factor <= MAX_WEIGHT


# ---------------------------------------------------------------------------------------------- the time cap
class _FakeClock:
    """A clock that advances ``step`` seconds each time it is read (no wall-clock time in the test)."""

    def __init__(self, step: float):
        self.now, self.step, self.reads = 0.0, step, 0

    def __call__(self) -> float:
        self.now += self.step
        self.reads += 1
        return self.now


@pytest.mark.parametrize("solver", [n for n in ("ipopt", "sqpmethod-qrqp", "sqpmethod-osqp")
                                    if n in available_solvers(experimental=True)])
def test_every_solve_stops_at_the_time_cap_with_the_solvers_own_status(monkeypatch, solver):
    scene = apf.load_scene(PAPER_2D)
    clock = _FakeClock(1.0)
    monkeypatch.setattr(smoother_module, "_clock", clock)
    settings = SmootherSettings(points=30, solver=solver, max_time_s=3.0, tolerance=1e-12)
    r = Smoother(scene, settings, reuse=False).solve(AROUND_2D)
    assert r.status is SmootherStatus.TIME_CAP and not r.success
    assert r.iterations <= 3 and r.extras["return_status"] == "User_Requested_Stop"
    assert f"{solver} stopped at the time cap of 3 s" in r.message and "User_Requested_Stop" in r.message
    np.testing.assert_array_equal(r.path, AROUND_2D)                    # the planner's path, as it was


def _every_round_loses_the_clearance(monkeypatch, clock):
    """Every round's solution loses the clearance (so more rounds would follow), and the clock jumps past any cap."""
    def lost(self, r, sol):
        r.status = SmootherStatus.CLEARANCE_LOST
        r.extras["detail"] = "0.100 m < 0.3 m"
        clock.now = 1e9
        return smoother_module._Next.DENSER

    monkeypatch.setattr(Smoother, "_after_solution", lost)


@pytest.mark.parametrize("solver", [n for n in ("ipopt", "fatrop") if n in available_solvers(experimental=True)])
def test_the_time_cap_ends_the_rounds_saying_what_the_last_one_found(monkeypatch, solver):
    """FATROP calls no iteration callback (no deadline is given to it): the cap stops it between rounds."""
    scene = apf.load_scene(PAPER_2D)
    clock = _FakeClock(0.0)
    monkeypatch.setattr(smoother_module, "_clock", clock)
    _every_round_loses_the_clearance(monkeypatch, clock)
    sm = Smoother(scene, SmootherSettings(points=20, solver=solver, max_time_s=1.0), reuse=False)
    assert (sm._get(1).deadline is None) == (solver == "fatrop")
    r = sm.solve(AROUND_2D)
    assert r.extras["rounds"] == 1 and r.status is SmootherStatus.TIME_CAP
    assert f"{solver} stopped at the time cap of 1 s" in r.message and "the last round: 0.100 m < 0.3 m" in r.message


def test_without_the_cap_the_same_rounds_go_on(monkeypatch):
    """The control of the test above: with a clock that stands still the rounds go on."""
    scene = apf.load_scene(PAPER_2D)
    monkeypatch.setattr(smoother_module, "_clock", _FakeClock(0.0))

    def lost(self, r, sol):
        r.status = SmootherStatus.CLEARANCE_LOST
        return smoother_module._Next.DENSER if r.rounds < 3 else smoother_module._Next.DONE

    monkeypatch.setattr(Smoother, "_after_solution", lost)
    r = Smoother(scene, SmootherSettings(points=20, max_time_s=1.0), reuse=False).solve(AROUND_2D)
    assert r.extras["rounds"] == 3 and r.status is SmootherStatus.CLEARANCE_LOST


def test_a_failure_says_the_solvers_return_status_and_iterations():
    scene = apf.load_scene(PAPER_2D)
    r = smooth_path(scene, AROUND_2D, SmootherSettings(points=20, max_iter=1))
    assert r.status is SmootherStatus.SOLVER_FAILED
    assert "ipopt returned Maximum_Iterations_Exceeded after 1 iterations" in r.message


def test_ipopt_gets_its_own_wall_time_limit_as_well():
    from optplan.smoother.solvers import SOLVERS

    assert SOLVERS["ipopt"].options(100, 1e-6, 12.5)["ipopt.max_wall_time"] == 12.5


# ------------------------------------------------------------------------------------------- what is offered
def test_only_solvers_that_work_are_offered_and_the_others_are_experimental():
    offered, every = available_solvers(), available_solvers(experimental=True)
    assert "ipopt" in offered and not set(offered) & set(EXPERIMENTAL)
    assert set(offered) <= set(every) <= set(SOLVERS)
    assert {"sqpmethod-qrqp", "sqpmethod-osqp"} <= set(EXPERIMENTAL)
    assert all(len(why) > 40 for why in EXPERIMENTAL.values())          # each says why, measured


def test_an_experimental_solver_still_runs_when_named(caplog):
    scene = apf.load_scene(PAPER_2D)
    name = next(n for n in available_solvers(experimental=True) if n in EXPERIMENTAL)
    with caplog.at_level("WARNING"):
        Smoother(scene, SmootherSettings(points=10, solver=name), reuse=False)
    assert f"{name} is experimental" in caplog.text
    with pytest.raises(InputError, match="not available here"):
        Smoother(scene, SmootherSettings(points=10, solver="blocksqp"))

"""Issue 28: every numeric setting of minimum snap is bounded at construction, so that the work it implies (the
flight's duration and every sampling of it, waypoints, QP rows, loop iterations) stays within seconds and a few
hundred MB; ``limit_usage = 1e-9`` asked for 1.6 TiB."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.minsnap import MinsnapSettings
from optplan.minsnap.settings import MAX_SLOWDOWN, MIN_LIMIT_USAGE

HOSTILE = [
    ("limit_usage", 1e-9), ("limit_usage", 0.0), ("limit_usage", MIN_LIMIT_USAGE / 2), ("limit_usage", 1.0001),
    ("limit_usage", -0.5), ("limit_usage", math.nan), ("limit_usage", math.inf), ("limit_usage", "0.9"),
    ("limit_usage", True), ("limit_usage", None),
    ("speed_fraction", 1e-9), ("accel_fraction", 1e-12), ("speed_fraction", 1e9),
    ("max_chord_m", 1e-9), ("max_chord_m", 0.5), ("max_chord_m", 1e9), ("max_chord_m", math.nan),
    ("check_dt_s", 1e-9), ("check_dt_s", 10.0), ("check_dt_s", 0.0),
    ("min_segment_s", 1e6), ("min_segment_s", 0.0), ("min_segment_s", -1.0),
    ("infeasible_time_scale", 1e300), ("infeasible_time_scale", 1.0), ("time_margin", 1e6), ("time_margin", 0.5),
    ("waypoint_tolerance_m", 0.0), ("waypoint_tolerance_m", 1e9), ("corridor_reach_m", 1e12),
    ("bounds_margin_m", 1e6), ("bounds_margin_m", -0.1),
    ("samples_per_segment", 10**9), ("samples_per_segment", 0), ("polygon_sides", 10**6), ("polygon_sides", 3),
    ("corridor_planes", 10**6), ("max_iterations", 10**6), ("max_iterations", 0), ("retime_iterations", 10**9),
    ("degree", 1000), ("degree", 10**18),
]


@pytest.mark.parametrize(("key", "value"), HOSTILE)
def test_hostile_values_are_refused_naming_the_key(key, value):
    with pytest.raises(InputError) as refused:
        MinsnapSettings(**{key: value})
    assert refused.value.key == key and refused.value.source == "MinsnapSettings"


def test_limit_usage_says_the_bound_and_a_sensible_value():
    with pytest.raises(InputError, match=rf"from {MIN_LIMIT_USAGE:g} to 1, e\.g\. 0\.95") as refused:
        MinsnapSettings(limit_usage=1e-9)
    assert "vehicle with lower limits" in str(refused.value)
    assert MinsnapSettings(limit_usage=MIN_LIMIT_USAGE).limit_usage == MIN_LIMIT_USAGE
    assert MinsnapSettings(limit_usage=1.0).limit_usage == 1.0


def test_the_slow_downs_of_an_infeasible_qp_are_bounded_together():
    for scale in (1.01, 1.5, 2.0, 3.0, 10.0):
        for iterations in (1, 2, 5, 8, 11, 12, 20, 50):
            if scale ** iterations <= MAX_SLOWDOWN:
                assert MinsnapSettings(infeasible_time_scale=scale, max_iterations=iterations)
            else:
                with pytest.raises(InputError, match="stretch the flight"):
                    MinsnapSettings(infeasible_time_scale=scale, max_iterations=iterations)


def test_random_settings_are_accepted_only_within_every_bound():
    rng = np.random.default_rng(2828)
    floats = ("limit_usage", "speed_fraction", "accel_fraction", "max_chord_m", "check_dt_s", "min_segment_s",
              "waypoint_tolerance_m", "corridor_reach_m", "bounds_margin_m", "time_margin")
    ints = ("samples_per_segment", "polygon_sides", "corridor_planes", "max_iterations", "retime_iterations")
    for _ in range(400):
        kwargs = {}
        for key in rng.choice(floats + ints, size=rng.integers(1, 4), replace=False):
            v = float(rng.choice([1.0, -1.0]) * 10.0 ** rng.uniform(-12, 12))
            kwargs[str(key)] = int(v) if key in ints else v
        try:
            s = MinsnapSettings(**kwargs)
        except InputError as e:
            assert e.key in (*kwargs, "infeasible_time_scale"), (kwargs, e)
            continue
        assert MIN_LIMIT_USAGE <= s.limit_usage <= 1 and 0.001 <= s.check_dt_s <= 0.05
        assert s.max_chord_m is None or 2 <= s.max_chord_m <= 1e4
        assert 0 < s.min_segment_s <= 1 and s.samples_per_segment <= 50 and s.polygon_sides <= 64
        assert s.infeasible_time_scale ** s.max_iterations <= MAX_SLOWDOWN

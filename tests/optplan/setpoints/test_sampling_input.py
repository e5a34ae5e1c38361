"""Issue 28: ``Setpoints`` built from strings, ragged lists, ``None``, wrong shapes, NaN or a bad rate raise
``optplan.errors.InputError`` naming the field (they raised numpy's ValueError or a TypeError)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.setpoints import Setpoints
from optplan.setpoints.sampling import MAX_RATE_HZ

N = 3
FIELDS = ("t", "position", "velocity", "acceleration", "jerk", "yaw", "yaw_rate")


def _good() -> dict:
    vec = np.zeros((N, 3))
    return dict(t=[0.0, 0.1, 0.2], position=vec, velocity=vec, acceleration=vec, jerk=vec, yaw=np.zeros(N),
                yaw_rate=np.zeros(N), rate_hz=10.0)


BAD_VALUES = ["a", "0.0", b"abc", None, 5.0, [], {"t": 1}, [["a", "b", "c"]] * N, [[0, 0], [0, 0, 0], [0]],
              [0.0, "x", 0.2], [None, None, None], [1 + 1j] * N, [True, False, True], [[np.nan] * 3] * N,
              [math.inf] * N, np.zeros((N, 3, 1)), np.zeros((N + 1, 3)), np.zeros((N, 2)), np.zeros((N,), dtype=object)]


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("value", BAD_VALUES, ids=lambda v: repr(v)[:25])
def test_bad_arrays_are_input_errors_naming_the_field(field, value):
    with pytest.raises(InputError) as refused:
        Setpoints(**{**_good(), field: value})
    assert refused.value.key == field and refused.value.source == "setpoints"


def test_strings_say_what_was_expected():
    with pytest.raises(InputError, match=r"t = 'a': expected numbers \(SI units\) of shape \(n\)"):
        Setpoints(**{**_good(), "t": "a"})
    with pytest.raises(InputError, match=r"position = .*expected numbers \(SI units\) of shape \(3, 3\)"):
        Setpoints(**{**_good(), "position": [["1", "2", "3"]] * N})


@pytest.mark.parametrize("rate", ["50", None, True, math.nan, math.inf, 0.0, -10.0, MAX_RATE_HZ * 10, 1e300,
                                  [50.0], 1 + 2j])
def test_a_bad_rate_is_an_input_error(rate):
    with pytest.raises(InputError, match="rate_hz"):
        Setpoints(**{**_good(), "rate_hz": rate})


def test_numeric_dtypes_are_read_as_floats_and_frozen():
    sp = Setpoints(**{**_good(), "t": np.array([0, 1, 2], dtype=np.int16), "rate_hz": np.float32(10.0),
                      "position": np.ones((N, 3), dtype=np.float32)})
    assert sp.t.dtype == float and sp.position.dtype == float and isinstance(sp.rate_hz, float)
    assert not sp.t.flags.writeable and not sp.position.flags.writeable


@pytest.mark.parametrize("seed", range(3))
def test_random_fields_are_accepted_or_refused_never_a_raw_error(seed):
    rng = np.random.default_rng(seed)
    for _ in range(80):
        field = str(rng.choice(FIELDS))
        shape = tuple(int(k) for k in rng.integers(0, 5, size=rng.integers(1, 3)))
        a = rng.normal(size=shape)
        if a.size and rng.random() < 0.3:
            a.flat[rng.integers(a.size)] = np.nan
        value = a.astype(str) if rng.random() < 0.3 else a.tolist() if rng.random() < 0.5 else a
        try:
            Setpoints(**{**_good(), field: value})
        except InputError as e:
            assert e.key == field or field == "t", (field, e)      # another length of t: the others' shapes differ

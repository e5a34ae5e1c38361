"""Trajectory: evaluation, derivatives, time scaling, trajectory.json round trip and bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.trajectory import Trajectory


def _random_traj(seed=0, segments=3, degree=7):
    rng = np.random.default_rng(seed)
    return Trajectory(rng.uniform(0.5, 2.0, segments), rng.normal(size=(segments, 3, degree + 1)))


def test_evaluate_matches_polynomial_in_normalised_time():
    tr = Trajectory([2.0], [[[1, 2, 3], [0, 0, 1], [5, 0, 0]]])
    t = np.array([0.0, 1.0, 2.0])
    tau = t / 2
    np.testing.assert_allclose(tr.evaluate(t)[:, 0], 1 + 2 * tau + 3 * tau ** 2)
    np.testing.assert_allclose(tr.evaluate(t, 1)[:, 0], (2 + 6 * tau) / 2)
    np.testing.assert_allclose(tr.evaluate(t, 2)[:, 1], np.full(3, 2 / 4))
    np.testing.assert_allclose(tr.evaluate(t, 3), 0.0)
    np.testing.assert_allclose(tr.evaluate(t)[:, 2], 5.0)


def test_derivatives_agree_with_finite_differences():
    tr = _random_traj()
    t = np.linspace(0.05, tr.duration - 0.05, 40)
    h = 1e-5
    for order in range(4):
        fd = (tr.evaluate(t + h, order) - tr.evaluate(t - h, order)) / (2 * h)
        np.testing.assert_allclose(tr.evaluate(t, order + 1), fd, rtol=1e-4, atol=1e-3)


def test_times_clipping_and_state_names():
    tr = _random_traj(segments=4)
    assert tr.times.shape == (5,) and tr.times[0] == 0 and np.isclose(tr.times[-1], tr.duration)
    np.testing.assert_allclose(tr.evaluate([-1.0]), tr.evaluate([0.0]))
    np.testing.assert_allclose(tr.evaluate([tr.duration + 5]), tr.evaluate([tr.duration]))
    s = tr.state(np.linspace(0, tr.duration, 7))
    assert list(s) == ["x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"]
    assert all(v.shape == (7, 3) for v in s.values())
    t, st = tr.sample(10.0)
    assert np.isclose(t[-1], tr.duration) and st["x"].shape == (len(t), 3)


def test_time_scaling_is_exact():
    tr = _random_traj()
    k = 1.7
    slow = tr.time_scaled(k)
    assert np.isclose(slow.duration, k * tr.duration)
    t = np.linspace(0, tr.duration, 50)
    for order in range(5):
        np.testing.assert_allclose(slow.evaluate(k * t, order), tr.evaluate(t, order) / k ** order, atol=1e-9)


def test_round_trip(tmp_path):
    tr = _random_traj(seed=3)
    path = tr.save(tmp_path / "trajectory.json")
    data = json.loads(path.read_text())
    assert data["format"] == "optplan-trajectory" and data["version"] == 1 and data["degree"] == 7
    assert data["time"] == "normalised" and data["frame"] == "ENU"
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.durations, tr.durations)
    np.testing.assert_array_equal(back.coeffs, tr.coeffs)
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.json"]   # no temporary file left behind


@pytest.mark.parametrize("key, value", [
    ("format", "other"), ("version", 2), ("degree", 5), ("durations", [1.0, -1.0]), ("durations", [1.0]),
    ("coefficients", [[[1, 2]]]), ("frame", "NED"), ("time", "absolute"), ("extra", 1),
])
def test_bad_file_names_key_and_value(tmp_path, key, value):
    data = _random_traj(segments=2).to_dict()
    data[key] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as e:
        Trajectory.load(path)
    assert str(path) in str(e.value)
    assert e.value.key in (key, "coefficients", "durations")


def test_unreadable_and_invalid_json(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        Trajectory.load(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        Trajectory.load(tmp_path / "x.json")
    data = _random_traj().to_dict()
    del data["durations"]
    with pytest.raises(InputError, match="durations"):
        Trajectory.from_dict(data)


def test_bad_evaluate_arguments():
    tr = _random_traj()
    with pytest.raises(InputError):
        tr.evaluate(0.0, order=5)
    with pytest.raises(InputError):
        tr.time_scaled(0.0)


@pytest.mark.parametrize("duration, rate", [(2.05, 10.0), (3.0, 10.0), (0.05, 10.0), (7.3333, 50.0)])
def test_sample_matches_the_setpoint_sampling(duration, rate):
    """floor(duration * rate) + 1 samples (at least the two ends), the last one exactly at the end, as the
    setpoints stage samples."""
    from optplan.setpoints.sampling import sample_times

    c = np.zeros((1, 3, 8))
    c[0, 0, 1] = 1.0
    tr = Trajectory([duration], c)
    t, st = tr.sample(rate)
    assert len(t) == max(int(np.floor(duration * rate + 1e-9)), 1) + 1
    assert t[-1] == tr.duration and t[0] == 0.0
    np.testing.assert_array_equal(t, sample_times(tr.duration, rate))
    np.testing.assert_allclose(st["x"][:, 0], t / duration)
    with pytest.raises(InputError):
        tr.sample(0.0)


def test_save_syncs_before_the_rename(tmp_path, monkeypatch):
    import os

    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real(fd))
    _random_traj().save(tmp_path / "trajectory.json")
    assert len(synced) == 1


def test_derivative_factors_are_shared_with_the_minsnap_basis():
    from optplan.minsnap.basis import basis, snap_gram
    from optplan.trajectory import derivative_factors

    np.testing.assert_array_equal(derivative_factors(8, 3), [0, 0, 0, 6, 24, 60, 120, 210])
    np.testing.assert_array_equal(basis(1.0, 8, 2)[0], derivative_factors(8, 2))
    # the snap Gram matrix from the same factors: int_0^1 (d^4 tau^7 / dtau^4)^2 = 840^2 / 7
    assert snap_gram(8)[7, 7] == pytest.approx(840.0 ** 2 / 7)


def test_segment_at():
    tr = Trajectory([1.0, 2.0, 0.5], np.zeros((3, 3, 8)))
    assert [tr.segment_at(t) for t in (-1.0, 0.0, 0.99, 1.0, 2.5, 3.0, 3.5, 9.0)] == [0, 0, 0, 1, 1, 2, 2, 2]
    with pytest.raises(InputError):
        tr.segment_at(float("nan"))


def test_derivatives_in_one_pass_equal_evaluate_per_order():
    traj = _random_traj(seed=4, segments=5)
    t = np.linspace(-0.5, traj.duration + 0.5, 301)
    for order, got in zip((3, 0, 4, 1), traj.derivatives(t, (3, 0, 4, 1)), strict=True):
        np.testing.assert_allclose(got, np.stack([traj.evaluate([ti], order)[0] for ti in t]), rtol=1e-12,
                                   atol=1e-12)
    with pytest.raises(InputError):
        traj.derivatives(t, (0, 5))


def _reference_derivative(traj, t, order):
    """The ``order``-th time derivative by numpy.polynomial on each sample's own segment (independent code)."""
    t = np.clip(t, 0.0, traj.duration)
    seg = np.clip(np.searchsorted(traj.times, t, side="right") - 1, 0, traj.n_segments - 1)
    out = np.empty((t.size, 3))
    for i, (ti, s) in enumerate(zip(t, seg, strict=True)):
        tau = (ti - traj.times[s]) / traj.durations[s]
        for a in range(3):
            c = np.polynomial.polynomial.polyder(traj.coeffs[s, a], order)
            out[i, a] = np.polynomial.polynomial.polyval(tau, c) / traj.durations[s] ** order
    return out


@pytest.mark.parametrize("layout", ["in order", "shuffled", "few segments hit", "sparse (per sample)"])
def test_segment_by_segment_evaluation_matches_numpy_polynomials(layout):
    traj = _random_traj(seed=9, segments=12)
    rng = np.random.default_rng(2)
    if layout == "sparse (per sample)":     # fewer samples than segments: the per-sample path
        t = rng.uniform(-0.2, traj.duration + 0.2, 7)
    elif layout == "few segments hit":      # dense in segments 3 and 7 only, the ends of both included
        t = np.concatenate([np.linspace(traj.times[3], traj.times[4], 200), np.linspace(traj.times[7],
                                                                                       traj.times[8], 150)])
    else:
        t = np.linspace(-0.3, traj.duration + 0.3, 2001)
        if layout == "shuffled":
            t = rng.permutation(t)
    orders = (0, 1, 2, 3, 4)
    for order, got in zip(orders, traj.derivatives(t, orders), strict=True):
        ref = _reference_derivative(traj, t, order)
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10 * max(1.0, float(np.abs(ref).max())))


def _refused(path, *words):
    with pytest.raises(InputError) as e:
        Trajectory.load(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg and len(msg) < 600, msg
    assert all(w in msg for w in words), msg


def test_unsafe_files_are_refused(tmp_path):
    import os

    text = json.dumps(_random_traj(segments=1).to_dict())
    path = tmp_path / "t.json"
    os.mkfifo(path)
    _refused(path, "not a regular file")   # and returns: a FIFO is never opened
    path.unlink()
    for data, words in [(text.encode("utf-16"), ("not UTF-8", "byte 0")),
                        (text.replace('"ENU"', '"EN\u00dc"').encode("latin-1"), ("not UTF-8",)),
                        (bytes(range(256)), ("not UTF-8",)),
                        (text.replace('"degree": 7', '"degree": ' + "7" * 5000).encode(), ("too many digits",)),
                        (text.replace('"degree": 7', '"degree": 1e999').encode(), ("degree",)),
                        (text[:-1].encode() + b', "x": ' + b"[" * 5000 + b"]" * 5000 + b"}", ("nests deeper",)),
                        (text[:-1].encode() + b', "frame": "ENU"}', ("frame", "given twice"))]:
        path.write_bytes(data)
        _refused(path, *words)


def test_long_values_are_echoed_short(tmp_path):
    data = _random_traj(segments=1).to_dict()
    data["frame"] = "N" * 5000
    (tmp_path / "t.json").write_text(json.dumps(data))
    _refused(tmp_path / "t.json", "frame", "… (5002 chars)")

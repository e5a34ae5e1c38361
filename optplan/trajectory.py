"""A timed piecewise-polynomial trajectory in 3-D (ENU metres), the output of the minimum-snap stage.

Each segment ``i`` lasts ``durations[i]`` seconds and holds, per axis, the coefficients of a polynomial in the
*normalised* time ``tau = (t - t_i) / durations[i]`` in ``[0, 1]``, ascending powers. The ``r``-th time
derivative is ``p^(r)(t) = (1 / T_i^r) d^r p / d tau^r``. 2-D scenes are lifted to ``z = scene.altitude``, so a
trajectory is always 3-D.

``trajectory.json`` holds::

    {"format": "optplan-trajectory", "version": 1, "degree": 7, "time": "normalised", "frame": "ENU",
     "durations": [T_0, ...], "coefficients": [[[x_0..x_D], [y_0..y_D], [z_0..z_D]], ...]}
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from apf.scene import load_document
from optplan._io import atomic_write
from optplan.errors import InputError

__all__ = ["Trajectory", "FORMAT", "VERSION"]

FORMAT = "optplan-trajectory"
"""Value of the ``format`` key of ``trajectory.json``."""
VERSION = 1
"""Version of the ``trajectory.json`` format written by :meth:`Trajectory.save`."""

_STATE_NAMES = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")

_GROUPED_MIN_SAMPLES = 24
"""Samples per segment (on average) from which :meth:`Trajectory.derivatives` evaluates segment by segment."""


def derivative_factors(n_coeffs: int, order: int) -> np.ndarray:
    """Factors of the ``order``-th derivative of the monomials ``tau^j``, ``j = 0..n_coeffs-1``.

    ``d^order/dtau^order tau^j = fac[j] tau^(j - order)`` with the falling factorial
    ``fac[j] = j (j-1) ... (j-order+1)``, zero where ``j < order``. The one implementation of these factors
    (the minimum-snap bases and cost of :mod:`optplan.minsnap.basis` use it too).

    Parameters
    ----------
    n_coeffs : int
        Number of coefficients (degree + 1).
    order : int
        Derivative order, >= 0.

    Returns
    -------
    numpy.ndarray, shape (n_coeffs,)
    """
    j = np.arange(n_coeffs, dtype=float)
    fac = np.ones(n_coeffs)
    for m in range(order):
        fac *= j - m
    return np.where(j >= order, fac, 0.0)


class Trajectory:
    """Piecewise polynomial in normalised time per segment, always 3-D (x, y, z ENU metres).

    Parameters
    ----------
    durations : array, shape (S,)
        Segment durations, seconds, each finite and > 0.
    coeffs : array, shape (S, 3, degree + 1)
        Per segment, per axis, coefficients of ascending powers of ``tau`` in ``[0, 1]``, metres.

    Raises
    ------
    InputError
        On wrong shapes, non-finite values or non-positive durations.
    """

    __slots__ = ("durations", "coeffs", "_times")

    def __init__(self, durations: np.ndarray, coeffs: np.ndarray, *, source: str = "<trajectory>"):
        durations = np.asarray(durations, dtype=float).reshape(-1)
        coeffs = np.asarray(coeffs, dtype=float)
        if durations.size == 0:
            raise InputError(source, "durations", durations.tolist(), "a trajectory needs at least one segment")
        if not np.all(np.isfinite(durations)) or np.any(durations <= 0):
            raise InputError(source, "durations", durations.tolist(), "every duration must be finite and > 0 s")
        if coeffs.ndim != 3 or coeffs.shape[0] != durations.size or coeffs.shape[1] != 3 or coeffs.shape[2] < 1:
            raise InputError(source, "coefficients", list(coeffs.shape),
                             f"expected shape (segments={durations.size}, 3, degree + 1)")
        if not np.all(np.isfinite(coeffs)):
            raise InputError(source, "coefficients", "non-finite", "every coefficient must be finite")
        self.durations = durations
        self.coeffs = coeffs
        self._times = np.concatenate([[0.0], np.cumsum(durations)])

    # ------------------------------------------------------------------ properties
    @property
    def degree(self) -> int:
        """Polynomial degree of every segment."""
        degree: int = self.coeffs.shape[2] - 1
        return degree

    @property
    def n_segments(self) -> int:
        return self.durations.size

    @property
    def duration(self) -> float:
        """Total duration, seconds."""
        return float(self._times[-1])

    @property
    def times(self) -> np.ndarray:
        """Segment boundary times, seconds, shape ``(S + 1,)``, from 0 to :attr:`duration`."""
        return self._times.copy()

    # ------------------------------------------------------------------ evaluation
    def _segments(self, t: np.ndarray) -> np.ndarray:
        """Segment of each time (a boundary time belongs to the segment it starts; the end to the last one)."""
        return np.clip(np.searchsorted(self._times, t, side="right") - 1, 0, self.n_segments - 1)

    def segment_at(self, t: float) -> int:
        """Index of the segment flown at time ``t``, s (clipped to ``[0, duration]``; the end time belongs to the
        last segment)."""
        if not math.isfinite(t):
            raise InputError("Trajectory.segment_at", "t", t, "expected a finite time")
        return int(self._segments(np.array([float(t)]))[0])

    def evaluate(self, t: Any, order: int = 0) -> np.ndarray:
        """Position (``order=0``) or its ``order``-th time derivative (up to 4, snap) at times ``t``.

        Parameters
        ----------
        t : float or array-like, seconds
            Clipped to ``[0, duration]``.
        order : int
            0 position (m), 1 velocity (m/s), 2 acceleration (m/s^2), 3 jerk (m/s^3), 4 snap (m/s^4).

        Returns
        -------
        array, shape (n, 3)
        """
        return self.derivatives(t, (order,))[0]

    def derivatives(self, t: Any, orders: tuple[int, ...] = (0, 1, 2, 3, 4)) -> list[np.ndarray]:
        """Several derivatives at the same times ``t`` at once (segments, powers of tau and coefficients looked up
        once): one ``(n, 3)`` array per entry of ``orders``, as :meth:`evaluate` gives them."""
        for order in orders:
            if isinstance(order, bool) or not isinstance(order, int | np.integer) or not 0 <= order <= 4:
                raise InputError("Trajectory.evaluate", "order", order, "expected an integer 0..4")
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)).reshape(-1), 0.0, self.duration)
        if not np.all(np.isfinite(t)):
            raise InputError("Trajectory.evaluate", "t", "non-finite", "times must be finite")
        seg = self._segments(t)
        T = self.durations[seg]
        tau = np.clip((t - self._times[seg]) / T, 0.0, 1.0)
        n = self.coeffs.shape[2]
        powers = np.empty((t.size, n))                          # tau^0 .. tau^(n-1)
        powers[:, 0] = 1.0
        for k in range(1, n):
            np.multiply(powers[:, k - 1], tau, out=powers[:, k])
        ordered = bool(np.all(seg[1:] >= seg[:-1]))
        if ordered:   # times in order (the usual case): the segments' runs from the changes of segment
            starts = np.concatenate([[0], np.flatnonzero(seg[1:] != seg[:-1]) + 1])
            used, count = seg[starts], np.diff(np.append(starts, seg.size))
        else:
            used, count = np.unique(seg, return_counts=True)
        if t.size >= _GROUPED_MIN_SAMPLES * used.size:
            return self._derivatives_grouped(powers, seg, used, count, orders, ordered)
        C = self.coeffs[seg]                                    # (samples, 3, n)
        out = []
        for order in orders:
            fac = derivative_factors(n, order)[order:]          # the monomials of degree >= order survive
            basis = fac[None, :] * powers[:, : n - order]
            out.append(np.einsum("nk,nak->na", basis, C[:, :, order:]) / T[:, None] ** order)
        return out

    def _derivatives_grouped(self, powers: np.ndarray, seg: np.ndarray, used: np.ndarray, count: np.ndarray,
                             orders: tuple[int, ...], ordered: bool) -> list[np.ndarray]:
        """:meth:`derivatives` with many samples per segment: one matrix product per segment.

        Per segment ``i``, ``M_i[m, (o, a)] = fac_o[m + o] c_(i, a, m + o) / T_i^o`` (zero where ``m + o``
        exceeds the degree), so the samples of segment ``i`` give ``powers @ M_i`` for every order and axis at
        once. ``used`` and ``count`` are the segments with samples and their numbers of samples, in segment order;
        samples out of time order (``ordered`` false) are grouped by segment and put back.
        """
        n = self.coeffs.shape[2]
        R = len(orders)
        M: np.ndarray = np.zeros((used.size, n, R, 3))
        c = self.coeffs[used].transpose(0, 2, 1)                # (used, n, 3): power, axis
        T = self.durations[used]
        for q, order in enumerate(orders):
            fac = derivative_factors(n, order)[order:]
            M[:, : n - order, q, :] = fac[None, :, None] * c[:, order:, :] / T[:, None, None] ** order
        M = M.reshape(used.size, n, 3 * R)
        perm = None if ordered else np.argsort(seg, kind="stable")
        P = powers if ordered else powers[perm]
        res = np.empty((seg.size, 3 * R))
        ends = np.cumsum(count)
        start = 0
        for g, end in enumerate(ends):
            np.matmul(P[start:end], M[g], out=res[start:end])
            start = end
        if perm is not None:
            back = np.empty_like(res)
            back[perm] = res
            res = back
        return [res[:, 3 * q: 3 * q + 3] for q in range(R)]

    def state(self, t: Any) -> dict[str, np.ndarray]:
        """Flat outputs at times ``t`` under RotorPy's names: ``x, x_dot, x_ddot, x_dddot, x_ddddot``, each (n, 3)."""
        return dict(zip(_STATE_NAMES, self.derivatives(t), strict=True))

    def sample(self, rate_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Sample times at ``rate_hz`` and the state there, as the setpoints stage samples them.

        ``floor(duration * rate_hz) + 1`` times ``k / rate_hz``, the last one replaced by exactly
        :attr:`duration` (at least the two ends when the trajectory is shorter than one sample period), the
        same times as :func:`optplan.setpoints.sampling.sample_times`.

        Parameters
        ----------
        rate_hz : float
            Sample rate, Hz, finite and > 0.

        Returns
        -------
        t : numpy.ndarray, shape (m,)
            Seconds, from 0 to :attr:`duration`.
        state : dict
            :meth:`state` at ``t``.
        """
        if (isinstance(rate_hz, bool) or not isinstance(rate_hz, int | float) or not math.isfinite(rate_hz)
                or rate_hz <= 0):
            raise InputError("Trajectory.sample", "rate_hz", rate_hz, "expected a finite rate > 0 Hz")
        m = max(int(math.floor(self.duration * rate_hz + 1e-9)), 1)
        t = np.arange(m + 1, dtype=float) / rate_hz
        t[-1] = self.duration
        return t, self.state(t)

    def time_scaled(self, k: float) -> Trajectory:
        """The same path flown ``k`` times slower: durations times ``k``, same normalised coefficients.

        Velocity scales by ``1/k``, acceleration by ``1/k^2``, jerk by ``1/k^3``, snap by ``1/k^4``.
        """
        if not (math.isfinite(k) and k > 0):
            raise InputError("Trajectory.time_scaled", "k", k, "expected a finite factor > 0")
        return Trajectory(self.durations * k, self.coeffs.copy())

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """The ``trajectory.json`` mapping."""
        return {"format": FORMAT, "version": VERSION, "degree": self.degree, "time": "normalised", "frame": "ENU",
                "durations": self.durations.tolist(), "coefficients": self.coeffs.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "<trajectory>") -> Trajectory:
        """Build from a ``trajectory.json`` mapping; :class:`InputError` names the source, key and value."""
        if not isinstance(d, Mapping):
            raise InputError(source, "<top level>", type(d).__name__, "a trajectory must be a mapping")
        expected = {"format": FORMAT, "version": VERSION, "time": "normalised", "frame": "ENU"}
        for key in ("format", "version", "degree", "time", "frame", "durations", "coefficients"):
            if key not in d:
                raise InputError(source, key, None, "is required")
        unknown = sorted(set(d) - set(expected) - {"degree", "durations", "coefficients"})
        if unknown:
            raise InputError(source, unknown[0], d[unknown[0]], "unknown key in a trajectory file")
        for key, want in expected.items():
            if d[key] != want:
                raise InputError(source, key, d[key], f"expected {want!r}")
        degree = d["degree"]
        if isinstance(degree, bool) or not isinstance(degree, int) or degree < 0:
            raise InputError(source, "degree", degree, "expected an integer >= 0")
        try:
            durations = np.asarray(d["durations"], dtype=float)
        except (TypeError, ValueError) as e:
            raise InputError(source, "durations", d["durations"], "expected a list of numbers") from e
        try:
            coeffs = np.asarray(d["coefficients"], dtype=float)
        except (TypeError, ValueError) as e:
            raise InputError(source, "coefficients", "ragged or non-numeric",
                             "expected [[[x...], [y...], [z...]], ...] per segment") from e
        if durations.ndim != 1:
            raise InputError(source, "durations", d["durations"], "expected a flat list of seconds")
        if coeffs.ndim == 3 and coeffs.shape[2] != degree + 1:
            raise InputError(source, "coefficients", list(coeffs.shape),
                             f"degree {degree} needs {degree + 1} coefficients per axis")
        return cls(durations, coeffs, source=source)

    def save(self, path: str | Path) -> Path:
        """Write ``trajectory.json`` atomically (:func:`optplan._io.atomic_write`: written, flushed and synced to
        a temporary file in the same folder, then renamed onto ``path``); returns ``path``."""
        data = self.to_dict()
        return atomic_write(path, lambda f: json.dump(data, f))

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a ``trajectory.json``; :class:`InputError` names the file, key and value when it is bad.

        The file is read by :func:`apf.scene.load_document` (a regular UTF-8 file of at most 16 MiB, keys given
        once, bounded nesting, no number beyond the float range).
        """
        path = Path(path)
        return cls.from_dict(load_document(path, fmt="json", error=InputError), source=str(path))

    def __repr__(self) -> str:
        return f"Trajectory(segments={self.n_segments}, degree={self.degree}, duration={self.duration:.3f} s)"

"""Flight simulators: one module each, behind one protocol and one registry.

A simulator solves one problem (:class:`SimProblem`): the closed loop of RotorPy's multirotor model (the profile's
scaled parameter set, :func:`optplan.fly.rotorpy_params`) under RotorPy's ``SE3Control``, following the
interpolated setpoints (:class:`optplan.fly.RotorpyTrajectory`) at a fixed control rate from a hover at the first
setpoint, stopped by RotorPy's checks (:class:`SimExit`). It answers with the states at every control step
(:class:`SimRun`); :func:`optplan.fly.fly` judges them, whichever simulator ran.

``casadi``
    The default: the same model and controller written once as CasADi expressions (one control step, a named
    ``ca.Function``) and rolled out over the whole flight in one call (``mapaccum``), the checks applied to the
    states afterwards. Hundreds of times faster than real time; agrees with ``rotorpy`` within micrometres
    (``tests/optplan/fly/test_simulators.py``, ``comparisons/results/flight_sim.md``).
``rotorpy``
    RotorPy's own ``Environment`` loop (``solve_ivp`` at every step): the reference, about real time.

Adding a simulator is one module here (a function ``simulate(problem) -> SimRun``) and one line of
:data:`REGISTRY`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from apf.plugins import Line, Registry

__all__ = ["REGISTRY", "Reference", "SimExit", "SimProblem", "SimRun", "first_exit"]

OVER_SPEED_MPS = 20.0
"""RotorPy's check: any velocity component beyond this is a vehicle out of control, m/s."""
OVER_SPIN_RADPS = 100.0
"""RotorPy's check: any body rate beyond this is a vehicle out of control, rad/s."""
ARRIVED_POSITION_M = 0.02
"""After the setpoints' end, within this distance of the last setpoint ..."""
ARRIVED_SPEED_MPS = 0.05
"""... and slower than this the flight is complete."""


class SimExit(StrEnum):
    """Why a simulated flight stopped: RotorPy's checks, applied after every control step."""

    COMPLETE = "complete: hovering at the last setpoint"
    TIMEOUT = "timeout: not hovering at the last setpoint by the end of the settling time"
    OVER_SPEED = f"out of control: a velocity component beyond {OVER_SPEED_MPS:g} m/s"
    OVER_SPIN = f"out of control: a body rate beyond {OVER_SPIN_RADPS:g} rad/s"
    COLLISION = "collision: within the safety margin of a block, or out of the world's bounds"
    NON_FINITE = "diverged: the state is no longer finite"


class Reference(Protocol):
    """What the controller follows (:class:`optplan.fly.RotorpyTrajectory`): the setpoints, interpolated."""

    @property
    def duration(self) -> float: ...
    @property
    def setpoints(self) -> Any: ...
    def evaluate(self, t: Any, order: int = 0) -> np.ndarray: ...
    def yaw(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def update(self, t: float) -> dict[str, Any]: ...


@dataclass(frozen=True)
class SimProblem:
    """One closed-loop flight to simulate.

    Attributes
    ----------
    params : dict
        RotorPy's parameter set of the vehicle (:func:`optplan.fly.rotorpy_params`).
    reference : Reference
        The setpoints, interpolated: what the controller follows (ENU, SI).
    initial_state : array, shape (17,)
        ``x, v, q (x y z w), w, rotor speeds``: a hover at the first setpoint, its velocity and yaw
        (:func:`optplan.fly.model.hover_state`).
    world : dict
        RotorPy's world map (:func:`optplan.fly.model.world_dict`): the bounds and the blocks.
    safety_margin_m : float
        Distance to a block at which the flight stops as a collision, m.
    rate_hz : float
        Control and simulation rate, Hz.
    t_final_s : float
        The flight stops by this time at the latest (the setpoints' duration plus the settling time), s.
    aero : bool
        Frame and rotor drag on.
    """

    params: dict[str, Any]
    reference: Reference
    initial_state: np.ndarray
    world: dict[str, Any]
    safety_margin_m: float
    rate_hz: float
    t_final_s: float
    aero: bool = False


@dataclass(frozen=True)
class SimRun:
    """The states of a simulated flight at every control step until it stopped.

    Attributes
    ----------
    t : array, shape (n,)
        Times, s.
    x, v : array, shape (n, 3)
        Position and velocity, ENU, m and m/s.
    q : array, shape (n, 4)
        Attitude, quaternion ``x y z w`` (body to ENU).
    w : array, shape (n, 3)
        Body rates, rad/s.
    rotor_speeds : array, shape (n, rotors)
        rad/s.
    exit : SimExit
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    q: np.ndarray
    w: np.ndarray
    rotor_speeds: np.ndarray
    exit: SimExit

    @classmethod
    def from_states(cls, t: np.ndarray, states: np.ndarray, exit: SimExit) -> SimRun:
        """From the state vectors of :attr:`SimProblem.initial_state`'s layout, one row a step."""
        return cls(t, states[:, 0:3], states[:, 3:6], states[:, 6:10], states[:, 10:13], states[:, 13:], exit)


def first_exit(problem: SimProblem, t: np.ndarray, states: np.ndarray) -> tuple[int, SimExit]:
    """Where RotorPy's loop would have stopped a rolled-out flight: the first step whose state fails its checks,
    in its order (out of control, collision, hovering at the end, time up), and why.

    Parameters
    ----------
    problem : SimProblem
    t : array, shape (n,)
        Times of the states, s, reaching ``problem.t_final_s``.
    states : array, shape (n, 17)
        The states, in :attr:`SimProblem.initial_state`'s layout.

    Returns
    -------
    (int, SimExit)
        The index of the last state the flight has, and why it stopped there.
    """
    x, v, w = states[:, 0:3], states[:, 3:6], states[:, 10:13]
    finite = np.all(np.isfinite(states), axis=1)
    end = problem.reference.setpoints.position[-1]
    checks = [
        (~finite, SimExit.NON_FINITE),
        (np.any(np.abs(v) > OVER_SPEED_MPS, axis=1), SimExit.OVER_SPEED),
        (np.any(np.abs(w) > OVER_SPIN_RADPS, axis=1), SimExit.OVER_SPIN),
        (_collisions(problem.world, x, problem.safety_margin_m), SimExit.COLLISION),
        ((t >= problem.reference.duration) & (np.linalg.norm(x - end, axis=1) < ARRIVED_POSITION_M)
         & (np.linalg.norm(v, axis=1) < ARRIVED_SPEED_MPS), SimExit.COMPLETE),
        (t >= problem.t_final_s, SimExit.TIMEOUT),
    ]
    hits = np.column_stack([flag for flag, _ in checks])
    steps = np.flatnonzero(hits.any(axis=1))
    k = int(steps[0]) if steps.size else len(t) - 1
    which = np.flatnonzero(hits[k])
    return k, (checks[int(which[0])][1] if which.size else SimExit.TIMEOUT)


def _collisions(world: dict[str, Any], x: np.ndarray, margin: float, chunk: int = 2_000_000) -> np.ndarray:
    """RotorPy's collision check at each position: within ``margin`` of a block, or out of the world's bounds
    (checked only in a world with blocks, as RotorPy does)."""
    blocks = np.array([b["extents"] for b in world.get("blocks", [])], dtype=float).reshape(-1, 6)
    hit = np.zeros(len(x), dtype=bool)
    if not len(blocks):
        return hit
    lo, hi = blocks[:, 0::2], blocks[:, 1::2]
    rows = max(1, chunk // len(blocks))
    with np.errstate(invalid="ignore"):
        for i in range(0, len(x), rows):
            p = x[i:i + rows, None, :]
            gap = np.linalg.norm(p - np.clip(p, lo[None], hi[None]), axis=-1)
            hit[i:i + rows] = gap.min(axis=1) < margin
        bounds = np.asarray(world["bounds"]["extents"], dtype=float)
        outside = np.any((x < bounds[0::2]) | (x > bounds[1::2]), axis=1)
    return np.asarray(hit | outside)


Simulator = Callable[[SimProblem], SimRun]
"""The protocol: a function from the problem to the states it flew."""

REGISTRY: Registry[Simulator] = Registry("flight simulator", {
    "casadi": Line(f"{__name__}.casadi_se3:simulate"),
    "rotorpy": Line(f"{__name__}.rotorpy_env:simulate", requires="rotorpy"),
})
"""The simulators, by name (imported on first use)."""

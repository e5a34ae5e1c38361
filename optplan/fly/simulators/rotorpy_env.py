"""The flight in RotorPy itself: its ``Environment`` loop, ``Multirotor`` and ``SE3Control`` (the reference)."""

from __future__ import annotations

from typing import Any

import numpy as np

from optplan.fly.model import import_rotorpy
from optplan.fly.simulators import ARRIVED_POSITION_M, ARRIVED_SPEED_MPS, SimExit, SimProblem, SimRun

__all__ = ["simulate"]

import_rotorpy()                                  # RotorpyMissing (an ImportError) with the install hint


def simulate(problem: SimProblem) -> SimRun:
    """Fly ``problem`` in RotorPy, step by step, stopped by its own checks and the arrival at the last setpoint.

    Raises
    ------
    ValueError, ArithmeticError, numpy.linalg.LinAlgError
        RotorPy's integrator failed (the caller reports a diverged flight).
    """
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.simulate import ExitStatus
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    s0 = problem.initial_state
    initial = {"x": s0[0:3], "v": s0[3:6], "q": s0[6:10], "w": s0[10:13], "wind": np.zeros(3),
               "rotor_speeds": s0[13:]}
    ref, x_end = problem.reference, problem.reference.setpoints.position[-1]

    def arrived(t: float, state: dict[str, Any]) -> Any:
        if (t >= ref.duration and np.linalg.norm(state["x"] - x_end) < ARRIVED_POSITION_M
                and np.linalg.norm(state["v"]) < ARRIVED_SPEED_MPS):
            return ExitStatus.COMPLETE
        return None

    env = Environment(vehicle=Multirotor(problem.params, initial_state=initial, aero=problem.aero),
                      controller=SE3Control(problem.params), trajectory=ref, world=World(problem.world),
                      sim_rate=int(round(problem.rate_hz)), safety_margin=problem.safety_margin_m)
    with np.errstate(all="ignore"):
        out = env.run(t_final=problem.t_final_s, terminate=arrived)
    t, state, exit_status = np.asarray(out["time"], dtype=float), out["state"], out["exit"]
    states = np.hstack([np.asarray(state[k], dtype=float).reshape(len(t), -1)
                        for k in ("x", "v", "q", "w", "rotor_speeds")])
    name = exit_status.name if exit_status is not None else ""
    return SimRun.from_states(t, states, SimExit[name] if name in SimExit.__members__ else SimExit.NON_FINITE)

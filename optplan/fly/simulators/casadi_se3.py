"""RotorPy's multirotor model and ``SE3Control``, as CasADi expressions rolled out over the whole flight at once.

The problem is RotorPy's (``rotorpy.vehicles.multirotor.Multirotor`` flown by
``rotorpy.controllers.quadrotor_control.SE3Control`` in ``rotorpy.simulate``), term for term:

Controller, at every control step ``k`` from the state and the flat outputs ``x_r, v_r, a_r, yaw_r, yawdot_r``:
    ``F = m (-Kp (x - x_r) - Kd (v - v_r) + a_r + g e3)``, thrust ``u1 = F . R e3``; the desired attitude from
    ``b3 = F / |F|`` and the yaw; the attitude error ``e_R = vee(R_d^T R - R^T R_d) / 2``; the moment
    ``u2 = J (-kp_att e_R - kd_att (w - yawdot_r e3)) + w x J w``; the rotor speeds from the allocation matrix,
    ``sign(f) sqrt(|f| / k_eta)``, clipped to the rotors' range.
Vehicle, held at those commands over the step:
    ``x' = v``, ``m v' = R F_B + m g``, ``q' = G(q)^T w / 2``, ``J w' = M_B - w x J w``, first-order rotors
    ``w_i' = (c_i - w_i) / tau_m``; ``F_B``, ``M_B`` the rotor thrusts and yaw moments and, with ``aero``, the
    frame's quadratic drag, the rotors' linear drag and induced inflow, translational lift and flapping moment.
    After the step the quaternion is normalised and the rotor speeds clipped, as RotorPy does.

Method: the step is one ``ca.Function`` (``se3_step``: the controller, then ``SUBSTEPS`` classical Runge-Kutta
steps of the vehicle), built once per vehicle and rate, rolled out by ``mapaccum`` over every step to the
settling time's end in one call with the references evaluated for all steps at once; RotorPy's stopping checks
are applied to the states afterwards (:func:`optplan.fly.simulators.first_exit`). RotorPy integrates each step
with ``solve_ivp`` (RK45, its default tolerances): the two agree within micrometres on the shipped scenes
(``comparisons/results/flight_sim.md``).
"""

from __future__ import annotations

import logging
from typing import Any

import casadi as ca
import numpy as np

from optplan.fly.simulators import SimProblem, SimRun, first_exit

__all__ = ["simulate", "step_function"]

log = logging.getLogger(__name__)

SUBSTEPS = 2
"""Runge-Kutta steps per control step: at 100 Hz, 5 ms each, the rotors' time constant of the hummingbird
(the stiffest part of the model). More change a shipped flight by micrometres, one with the rotors at their
limits by a few tenths of a millimetre."""
KP_POS = (6.5, 6.5, 15.0)
KD_POS = (4.0, 4.0, 9.0)
"""``SE3Control``'s position and velocity gains."""
GRAVITY = 9.81


def simulate(problem: SimProblem) -> SimRun:
    """Fly ``problem`` in one rollout and stop it where RotorPy's checks would (see the module notes)."""
    dt = 1.0 / problem.rate_hz
    steps = int(np.ceil(problem.t_final_s / dt)) + 1
    t = np.cumsum(np.r_[0.0, np.full(steps, dt)])               # the times RotorPy's loop accumulates
    ref = problem.reference
    tc = np.clip(t[:-1], 0.0, ref.duration)
    yaw, yaw_rate, _ = ref.yaw(tc)
    flat = np.vstack([ref.evaluate(tc, 0).T, ref.evaluate(tc, 1).T, ref.evaluate(tc, 2).T, yaw, yaw_rate])
    rollout = step_function(problem.params, dt, problem.aero).mapaccum("se3_rollout", steps)
    s0 = problem.initial_state
    with np.errstate(all="ignore"):
        states = np.vstack([s0, np.asarray(rollout(s0, flat)).T])
    k, why = first_exit(problem, t, states)
    log.debug("casadi flight: %d steps of %d, %s", k + 1, len(t), why.name)
    return SimRun.from_states(t[:k + 1], states[:k + 1], why)


_STEPS: dict[tuple[str, float, bool], ca.Function] = {}
"""Built step functions, by the parameters (their ``repr``), step and drag (a vehicle flown again reuses its own)."""


def step_function(params: dict[str, Any], dt: float, aero: bool) -> ca.Function:
    """``se3_step(state, flat) -> next state``: one control step of the closed loop (see the module notes), built
    once per parameter set, step and drag.

    ``state`` is ``x, v, q (x y z w), w, rotor speeds`` (17); ``flat`` is ``x_r, v_r, a_r, yaw_r, yawdot_r`` (11).
    """
    key = (repr(sorted(params.items())), dt, aero)
    if key not in _STEPS:
        if len(_STEPS) >= 16:
            _STEPS.clear()
        _STEPS[key] = _build_step(params, dt, aero)
    return _STEPS[key]


def _build_step(p: dict[str, Any], dt: float, aero: bool) -> ca.Function:
    rotor_pos = np.array([np.asarray(r, dtype=float) for r in p["rotor_pos"].values()])
    model = _Model(p, rotor_pos, aero)
    s, flat = ca.SX.sym("state", 17), ca.SX.sym("flat", 11)
    cmd = model.control(s, flat)
    h, y = dt / SUBSTEPS, s
    for _ in range(SUBSTEPS):
        k1 = model.derivative(y, cmd)
        k2 = model.derivative(y + h / 2 * k1, cmd)
        k3 = model.derivative(y + h / 2 * k2, cmd)
        k4 = model.derivative(y + h * k3, cmd)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q = y[6:10] / ca.norm_2(y[6:10])
    rotors = ca.fmin(ca.fmax(y[13:17], model.speed_min), model.speed_max)
    return ca.Function("se3_step", [s, flat], [ca.vertcat(y[0:6], q, y[10:13], rotors)], ["state", "flat"], ["next"])


class _Model:
    """RotorPy's vehicle and controller parameters, and the two expressions built from them."""

    def __init__(self, p: dict[str, Any], rotor_pos: np.ndarray, aero: bool):
        self.m, self.aero, self.r = float(p["mass"]), aero, rotor_pos
        self.J = np.array([[p["Ixx"], p["Ixy"], p["Ixz"]], [p["Ixy"], p["Iyy"], p["Iyz"]],
                           [p["Ixz"], p["Iyz"], p["Izz"]]], dtype=float)
        self.J_inv = np.linalg.inv(self.J)
        self.k_eta, self.k_m, self.tau = float(p["k_eta"]), float(p["k_m"]), float(p["tau_m"])
        self.dirs = np.asarray(p["rotor_directions"], dtype=float)
        self.speed_min, self.speed_max = float(p["rotor_speed_min"]), float(p["rotor_speed_max"])
        self.kp_att, self.kd_att = float(p.get("kp_att", 310.0)), float(p.get("kd_att", 57.0))
        self.drag = np.array([p.get("c_Dx", 0.0), p.get("c_Dy", 0.0), p.get("c_Dz", 0.0)], dtype=float)
        self.k_d, self.k_z = float(p.get("k_d", 0.0)), float(p.get("k_z", 0.0))
        self.k_h, self.k_flap = float(p.get("k_h", 0.0)), float(p.get("k_flap", 0.0))
        f_to_tm = np.vstack([np.ones(len(rotor_pos)), rotor_pos[:, 1], -rotor_pos[:, 0],
                             self.k_m / self.k_eta * self.dirs])
        self.tm_to_f = np.linalg.inv(f_to_tm)

    def control(self, s: ca.SX, flat: ca.SX) -> ca.SX:
        """``SE3Control``'s rotor speed commands, clipped to the rotors' range."""
        x, v, w = s[0:3], s[3:6], s[10:13]
        R = _rotation(s[6:10])
        F = self.m * (-np.array(KP_POS) * (x - flat[0:3]) - np.array(KD_POS) * (v - flat[3:6]) + flat[6:9]
                      + ca.DM([0.0, 0.0, GRAVITY]))
        u1 = ca.dot(F, R[:, 2])
        b3 = F / ca.norm_2(F)
        c1 = ca.vertcat(ca.cos(flat[9]), ca.sin(flat[9]), 0.0)
        b2 = ca.cross(b3, c1)
        b2 = b2 / ca.norm_2(b2)
        R_d = ca.horzcat(ca.cross(b2, b3), b2, b3)
        S = 0.5 * (R_d.T @ R - R.T @ R_d)
        e_R = ca.vertcat(-S[1, 2], S[0, 2], -S[0, 1])
        e_w = w - ca.vertcat(0.0, 0.0, flat[10])
        u2 = self.J @ (-self.kp_att * e_R - self.kd_att * e_w) + ca.cross(w, self.J @ w)
        f = (self.tm_to_f @ ca.vertcat(u1, u2)) / self.k_eta
        speeds: ca.SX = ca.fmin(ca.fmax(ca.sign(f) * ca.sqrt(ca.fabs(f)), self.speed_min), self.speed_max)
        return speeds

    def derivative(self, s: ca.SX, cmd: ca.SX) -> ca.SX:
        """The vehicle's state derivative at the rotor speed commands ``cmd`` (held over the step)."""
        v, q, w, omega = s[3:6], s[6:10], s[10:13], s[13:17]
        R = _rotation(q)
        force_b, moment_b = self._wrench(R.T @ v, w, omega)
        qx, qy, qz, qw = q[0], q[1], q[2], q[3]
        G = ca.vertcat(ca.horzcat(qw, qz, -qy, -qx), ca.horzcat(-qz, qw, qx, -qy), ca.horzcat(qy, -qx, qw, -qz))
        v_dot = R @ force_b / self.m - ca.DM([0.0, 0.0, GRAVITY])
        w_dot = self.J_inv @ (moment_b - ca.cross(w, self.J @ w))
        derivative: ca.SX = ca.vertcat(v, v_dot, 0.5 * G.T @ w, w_dot, (cmd - omega) / self.tau)
        return derivative

    def _wrench(self, air_b: ca.SX, w: ca.SX, omega: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Force and moment in the body frame: each rotor's thrust ``k_eta omega_i^2`` along body z at its hub and
        yaw moment ``+-k_m omega_i^2``; with ``aero`` (body airspeed ``u``, no wind; ``u_i = u + w x r_i`` at
        hub ``i``) also the frame's drag ``-|u| C_D u``, each rotor's drag ``-omega_i diag(k_d, k_d, k_z) u_i``
        and translational lift ``k_h (u_ix^2 + u_iy^2)`` at its hub, and its flapping moment
        ``-k_flap omega_i (u_i x e3)``."""
        force = -ca.norm_2(air_b) * (self.drag * air_b) if self.aero else ca.SX.zeros(3)
        moment = ca.vertcat(0.0, 0.0, ca.sum1(self.dirs * self.k_m * omega ** 2))
        for i, r in enumerate(self.r):
            hub = ca.vertcat(0.0, 0.0, self.k_eta * omega[i] ** 2)
            if self.aero:
                u = air_b + ca.cross(w, ca.DM(r))
                hub += ca.vertcat(-omega[i] * self.k_d * u[0], -omega[i] * self.k_d * u[1],
                                  -omega[i] * self.k_z * u[2] + self.k_h * (u[0] ** 2 + u[1] ** 2))
                moment -= self.k_flap * omega[i] * ca.vertcat(u[1], -u[0], 0.0)
            force += hub
            moment += ca.cross(ca.DM(r), hub)
        return force, moment


def _rotation(q: ca.SX) -> ca.SX:
    """The rotation matrix of a quaternion ``x y z w`` (normalised first, as scipy's ``Rotation`` does)."""
    n = ca.norm_2(q)
    x, y, z, w = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return ca.vertcat(ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
                      ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
                      ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


"""Exceptions of :mod:`optplan.setpoints` (all subclasses of :class:`optplan.errors.OptplanError`)."""

from __future__ import annotations

from optplan.errors import OptplanError

__all__ = ["SetpointLimitError", "UnsafeSetpointsError", "StreamError", "CommandDeniedError", "CommandTimeoutError",
           "MissionClearanceError"]


class SetpointLimitError(OptplanError, ValueError):
    """A setpoint breaks a vehicle limit; raised before anything is written or sent.

    Attributes
    ----------
    time : float
        Time of the first offending sample, s from the start of the trajectory.
    quantity : str
        What is over its limit, e.g. ``"horizontal speed"``.
    value, limit : float
        The value and the limit, in the unit given by ``unit``.
    unit : str
        Unit of ``value`` and ``limit``.
    lower : bool
        The limit is a least value (the lowest thrust), which ``value`` falls below.
    """

    def __init__(self, time: float, quantity: str, value: float, limit: float, unit: str, lower: bool = False):
        self.time, self.quantity, self.value, self.limit, self.unit = time, quantity, value, limit, unit
        self.lower = lower
        u = f" {unit}" if unit else ""
        broken = (f"falls below the vehicle's least {limit:.4g}{u}" if lower
                  else f"exceeds the vehicle limit {limit:.4g}{u}")
        super().__init__(f"setpoint at t = {time:.3f} s: {quantity} {value:.4g}{u} {broken}; slow the trajectory "
                         "down or choose a vehicle profile that allows it")


class UnsafeSetpointsError(OptplanError, ValueError):
    """Setpoints that must not be flown: a jump between samples, a position outside the workspace, or a path
    closer to an obstacle than the clearance (:func:`optplan.setpoints.check_flyable`).

    Attributes
    ----------
    time : float
        Time of the first offending sample, s from the start of the trajectory.
    problem : str
        What is wrong, where and when.
    """

    def __init__(self, time: float, problem: str):
        self.time, self.problem = time, problem
        super().__init__(f"unsafe setpoints: {problem}; nothing was written or sent")


class StreamError(OptplanError, RuntimeError):
    """The MAVLink stream failed: the connection could not be opened or written to (wrapped ``from`` the underlying
    error), no HEARTBEAT came from the autopilot, or a command was refused or not answered.

    ``exit_code`` 1: the stream ran and failed (bad input is 2, :class:`optplan.errors.OptplanError`).
    """

    exit_code = 1


class CommandDeniedError(StreamError):
    """PX4 answered a command of the stream (OFFBOARD or arm) with a COMMAND_ACK other than ACCEPTED.

    Raised after the stream has held the last position for ``hold_s``.

    Attributes
    ----------
    command : str
        ``"set_mode"`` (OFFBOARD) or ``"arm"``.
    result : int
        The ``MAV_RESULT`` of the COMMAND_ACK.
    result_name : str
        Its name, e.g. ``"MAV_RESULT_DENIED"``.
    report : StreamReport
        What was sent up to the stop.
    """

    def __init__(self, command: str, result: int, result_name: str, report: object, hold_s: float):
        self.command, self.result, self.result_name, self.report = command, result, result_name, report
        what = "the OFFBOARD mode switch (MAV_CMD_DO_SET_MODE)" if command == "set_mode" else \
            "arming (MAV_CMD_COMPONENT_ARM_DISARM)"
        super().__init__(f"PX4 refused {what}: COMMAND_ACK {result_name} ({result}); held the last setpoint for "
                         f"{hold_s:g} s and stopped the stream. Check the vehicle is ready (QGroundControl shows "
                         "the reason)")


class CommandTimeoutError(StreamError):
    """No final COMMAND_ACK (IN_PROGRESS is not final) came for a command of the stream within ``ack_timeout_s``.

    Raised after the stream has held the last setpoint for ``hold_s``; after an unanswered OFFBOARD request the
    arm command is never sent.

    Attributes
    ----------
    command : str
        ``"set_mode"`` (OFFBOARD) or ``"arm"``.
    connection : str
        The connection the command was sent on.
    timeout_s : float
        The wait, s.
    report : StreamReport
        What was sent up to the stop.
    """

    def __init__(self, command: str, connection: str, timeout_s: float, report: object, hold_s: float):
        self.command, self.connection, self.timeout_s, self.report = command, connection, timeout_s, report
        if command == "set_mode":
            what, after = "the OFFBOARD mode switch (MAV_CMD_DO_SET_MODE)", "did not arm, "
        else:
            what, after = "arming (MAV_CMD_COMPONENT_ARM_DISARM)", "the vehicle may be armed (never disarmed here), "
        super().__init__(f"no COMMAND_ACK for {what} from the autopilot on {connection} within {timeout_s:g} s; "
                         f"{after}held the last setpoint for {hold_s:g} s and stopped the stream. Is this PX4's "
                         "offboard link, and does it answer commands?")


class MissionClearanceError(OptplanError, ValueError):
    """A mission leg (the straight line between two consecutive waypoints) comes closer to an obstacle than the
    scene's clearance, and no finer decimation helps: the polyline through every setpoint sample breaks it.

    Attributes
    ----------
    leg : int
        Index of the offending leg (0: from the first waypoint to the second) at ``tolerance_m``.
    clearance_m : float
        The leg's distance to the nearest obstacle, m (negative: through it).
    required_m : float
        The scene's clearance, m.
    tolerance_m : float
        Decimation tolerance of the legs judged, m (0: every sample is a waypoint).
    """

    def __init__(self, leg: int, clearance_m: float, required_m: float, tolerance_m: float):
        self.leg, self.clearance_m, self.required_m, self.tolerance_m = leg, clearance_m, required_m, tolerance_m
        waypoints = "every setpoint sample a waypoint" if tolerance_m == 0 else f"decimated to {tolerance_m:g} m"
        super().__init__(f"mission leg {leg} (waypoint {leg + 1} to {leg + 2}, {waypoints}) comes "
                         f"{clearance_m:.3f} m from an obstacle, below the scene clearance {required_m:.3f} m; the "
                         "trajectory itself is too close to an obstacle for a mission of straight legs: re-plan it")

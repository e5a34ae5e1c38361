"""Exceptions of :mod:`optplan.setpoints` (all subclasses of :class:`optplan.errors.OptplanError`)."""

from __future__ import annotations

from optplan.errors import OptplanError

__all__ = ["SetpointLimitError", "StreamError"]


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
    """

    def __init__(self, time: float, quantity: str, value: float, limit: float, unit: str):
        self.time, self.quantity, self.value, self.limit, self.unit = time, quantity, value, limit, unit
        super().__init__(f"setpoint at t = {time:.3f} s: {quantity} {value:.4g} {unit} exceeds the vehicle limit "
                         f"{limit:.4g} {unit}; slow the trajectory down or choose a vehicle profile that allows it")


class StreamError(OptplanError, RuntimeError):
    """The MAVLink connection could not be opened or written to (wrapped ``from`` the underlying error)."""

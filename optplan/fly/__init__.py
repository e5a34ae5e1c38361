"""Fly a trajectory in the RotorPy simulator (the ``sim`` extra) and judge the flight by exact geometry.

>>> from optplan.fly import fly, FlightSettings
>>> result = fly(trajectory, scene)          # doctest: +SKIP
>>> result.success, result.summary()["tracking_error_mean_m"]   # doctest: +SKIP
"""

from optplan.fly.flight import fly
from optplan.fly.model import RotorpyTrajectory, rotorpy_params, rotorpy_world
from optplan.fly.plot import plot_flight
from optplan.fly.result import FlightResult, FlightStatus
from optplan.fly.settings import FlightSettings

__all__ = ["FlightResult", "FlightSettings", "FlightStatus", "RotorpyTrajectory", "fly", "plot_flight",
           "rotorpy_params", "rotorpy_world"]

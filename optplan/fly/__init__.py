"""Fly a trajectory in the RotorPy simulator (the ``sim`` extra) and judge the flight by exact geometry.

>>> from optplan.fly import fly, FlightSettings
>>> result = fly(trajectory, scene)          # doctest: +SKIP
>>> result.success, result.summary()["tracking_error_mean_m"]   # doctest: +SKIP

The names are imported from their submodules on first use (PEP 562): the settings need neither RotorPy nor
matplotlib.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.fly.flight import fly
    from optplan.fly.model import RotorpyTrajectory, rotorpy_params, rotorpy_world
    from optplan.fly.plot import plot_flight
    from optplan.fly.result import FlightResult, FlightStatus
    from optplan.fly.settings import FlightSettings

__all__ = ["FlightResult", "FlightSettings", "FlightStatus", "RotorpyTrajectory", "fly", "plot_flight",
           "rotorpy_params", "rotorpy_world"]

_SUBMODULES = {
    "flight": ("fly",),
    "model": ("RotorpyTrajectory", "rotorpy_params", "rotorpy_world"),
    "plot": ("plot_flight",),
    "result": ("FlightResult", "FlightStatus"),
    "settings": ("FlightSettings",),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())

"""Fly a trajectory in the RotorPy simulator (the ``sim`` extra) and judge the flight by exact geometry.

>>> from optplan.fly import fly, FlightSettings
>>> result = fly(trajectory, scene)          # doctest: +SKIP
>>> result.success, result.summary()["tracking_error_mean_m"]   # doctest: +SKIP

The names are imported from their submodules on first use (PEP 562): the settings need neither RotorPy nor
matplotlib.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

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
_LAZY = {name: f"{__name__}.{module}" for module, names in _SUBMODULES.items() for name in names}


def __getattr__(name: str) -> object:
    """Import a public name from its submodule on first access (and keep it)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

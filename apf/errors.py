"""Exceptions raised by :mod:`apf`."""

from __future__ import annotations

__all__ = ["ApfError", "ArgumentError", "SceneError"]


class ApfError(Exception):
    """Base class of every error raised by :mod:`apf`."""


class ArgumentError(ApfError, ValueError):
    """A bad argument to an :mod:`apf` function (wrong shape, value out of range); the message says which."""


class SceneError(ApfError, ValueError):
    """A scene file (or mapping) that does not describe a valid scene.

    The message names the source (file), the key and the offending value, and says how to fix it.

    Attributes
    ----------
    source : str
        The file the scene came from (or ``"<mapping>"``).
    key : str
        Dotted path of the offending key, e.g. ``"obstacles[2].max"``.
    value : object
        The value found there.
    """

    def __init__(self, source: str, key: str, value: object, problem: str):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        super().__init__(f"{source}: {key} = {value!r}: {problem}")

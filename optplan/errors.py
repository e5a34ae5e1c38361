"""Exceptions raised by :mod:`optplan` (scene errors come from :mod:`apf` as :class:`apf.SceneError`)."""

from __future__ import annotations

from apf.errors import short_repr

__all__ = ["OptplanError", "InputError", "SolverError"]


class OptplanError(Exception):
    """Base class of every error raised by :mod:`optplan`.

    ``exit_code`` is what the command line exits with: 2 (bad input) unless a subclass says otherwise.
    """

    exit_code = 2


class InputError(OptplanError, ValueError):
    """Bad input other than a scene file: an option, a vehicle profile, a trajectory file.

    The message names where the value came from, the key and the value (cut by :func:`apf.errors.short_repr`),
    and how to fix it.
    """

    def __init__(self, source: str, key: str, value: object, problem: str):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        super().__init__(f"{source}: {key} = {short_repr(value)}: {problem}")


class SolverError(OptplanError, RuntimeError):
    """A numerical backend failed in a way the stage could not turn into a status (wrapped ``from e``)."""

    exit_code = 1

"""Exceptions raised by :mod:`apf`."""

from __future__ import annotations

import math
import reprlib

__all__ = ["ApfError", "ArgumentError", "FieldError", "SceneError", "short_repr"]

SHORT_REPR_CHARS = 200
"""Longest value an error message echoes, characters (longer ones are cut, saying how long they were)."""

_BOUNDED = reprlib.Repr()
_BOUNDED.maxlevel, _BOUNDED.maxother = 4, SHORT_REPR_CHARS
_BOUNDED.maxlist = _BOUNDED.maxtuple = _BOUNDED.maxdict = _BOUNDED.maxset = _BOUNDED.maxfrozenset = 20
_BOUNDED.maxstring = _BOUNDED.maxlong = SHORT_REPR_CHARS


def short_repr(value: object, limit: int = SHORT_REPR_CHARS) -> str:
    """``repr(value)`` for a message: at most ``limit`` characters, then ``"… (N chars)"``.

    Strings, bytes and numbers are printed in full first (linear work), so ``N`` is the length of their whole
    repr; containers go through :mod:`reprlib`, which bounds the work (a value built with shared references can
    be exponentially large) and abbreviates deep or long parts with ``...``.
    """
    try:
        text = repr(value) if isinstance(value, str | bytes | bytearray | int | float) else _BOUNDED.repr(value)
    except ValueError:  # an integer too long to print (Python refuses beyond 4300 digits)
        if isinstance(value, int):
            return f"<an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits>"
        return f"<{type(value).__name__} holding an integer too long to print>"
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text)} chars)"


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
        The value found there (the message shows it cut by :func:`short_repr`).
    """

    def __init__(self, source: str, key: str, value: object, problem: str):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        super().__init__(f"{source}: {key} = {short_repr(value)}: {problem}")


class FieldError(ApfError, RuntimeError):
    """A CasADi evaluation of the field failed (the planners turn it into their ``FIELD_ERROR`` status)."""

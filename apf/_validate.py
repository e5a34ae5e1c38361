"""Checks of scene-file values, shared by the scene and the obstacle types: each raises
:class:`~apf.errors.SceneError` naming the file, the key and the value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apf.errors import SceneError

MAX_STRING_CHARS = 10_000
"""Longest string accepted in a file, characters."""

def check_name(name: Any, source: str, key: str = "name", max_chars: int = MAX_STRING_CHARS) -> None:
    """A name (of a scene or an obstacle): a non-empty string of at most ``max_chars`` printable characters."""
    if not isinstance(name, str) or not name.strip():
        raise SceneError(source, key, name, "expected a non-empty string")
    if len(name) > max_chars or any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise SceneError(source, key, name, f"expected at most {max_chars} printable characters "
                                            "(no NUL or other control character)")


def number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise SceneError(source, key, value, "expected a number")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range
        raise SceneError(source, key, value, "must be finite (it is beyond the float range)") from None
    if not math.isfinite(x):
        raise SceneError(source, key, value, "must be finite")
    return x


def positive(value: Any, source: str, key: str) -> float:
    x = number(value, source, key)
    if x <= 0:
        raise SceneError(source, key, value, "must be > 0")
    return x


def vector(value: Any, d: int, source: str, key: str) -> np.ndarray:
    if not isinstance(value, list | tuple) or len(value) != d:
        raise SceneError(source, key, value, f"expected a list of {d} numbers")
    return np.array([number(v, source, f"{key}[{k}]") for k, v in enumerate(value)], dtype=float)


def frozen_vector(value: Any, d: int | None, source: str, key: str) -> np.ndarray:
    """A read-only float copy of a 1-D array of ``d`` finite numbers (any size > 0 when ``d`` is None)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise SceneError(source, key, value, "expected an array of numbers") from None
    if a.ndim != 1 or a.size == 0 or (d is not None and a.size != d):
        raise SceneError(source, key, value, f"expected a list of {d or 'some'} numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SceneError(source, key, a.tolist(), "every number must be finite")
    a.setflags(write=False)
    return a


def check_ordered(lo: np.ndarray, hi: np.ndarray, source: str, key_lo: str, key_hi: str) -> None:
    bad = np.nonzero(lo >= hi)[0]
    if bad.size:
        raise SceneError(source, key_hi, hi.tolist(),
                         f"must be greater than {key_lo} {lo.tolist()} on every axis (axis {int(bad[0])} is not)")

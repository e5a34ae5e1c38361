"""Names that become paths: a scene or suite name is turned into one safe component (it is data, never a path).
A name chosen from a table (planner, vehicle, camera, solver, yaw mode) is read in any case by
:func:`apf.plugins.canonical`."""

from __future__ import annotations

import re

__all__ = ["safe_component", "MAX_COMPONENT"]

MAX_COMPONENT = 100
"""The longest component :func:`safe_component` returns, in characters."""

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def safe_component(name: str) -> str:
    """One safe path component (a file or folder name) made from a free-form name.

    Letters, digits and ``-_.`` (ASCII) are kept, every other character (``/``, ``\\``, spaces, ``:``, non-ASCII,
    control characters) becomes ``-``; leading dots are stripped (no hidden files, no ``.`` or ``..``), and the
    result is cut to :data:`MAX_COMPONENT` characters. A name with nothing left (empty, ``.``, ``..``, ``...``)
    becomes ``"unnamed"``. The result never contains a separator and is never ``.`` or ``..``, so
    ``folder / safe_component(name)`` always stays inside ``folder``.

    Parameters
    ----------
    name : str
        The name, e.g. a scene's or a suite's ``name`` (anything else is converted with ``str``).

    Returns
    -------
    str
        The component: 1 to :data:`MAX_COMPONENT` characters of ``[A-Za-z0-9._-]``, not starting with a dot.

    Examples
    --------
    >>> safe_component("forest-3d-s1")
    'forest-3d-s1'
    >>> safe_component("../..")
    '-..'
    >>> safe_component("/etc/passwd")
    '-etc-passwd'
    >>> safe_component("..")
    'unnamed'
    """
    text = _UNSAFE.sub("-", str(name)).lstrip(".")[:MAX_COMPONENT]
    return text if text.strip(".") else "unnamed"

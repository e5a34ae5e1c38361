"""Numba's ``njit`` as this project compiles with it: machine code cached on disk where it can be, IEEE arithmetic.

Imported only by the compiled modules (:mod:`apf.obstacles._kernels`, :mod:`optplan.photogrammetry._views`), which
are themselves imported at first use, so importing :mod:`apf` or :mod:`optplan` does not import Numba (0.34 s).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, TypeVar, cast

from numba import njit

__all__ = ["compiled"]

_F = TypeVar("_F", bound=Callable[..., object])


def compiled(inline: bool = False) -> Callable[[_F], _F]:
    """``numba.njit`` (the GIL released, ``x / 0`` inf or nan as in numpy, no fast-math: each operation rounded as
    written; ``inline``: into its callers, for the small steps: 23 % faster in the triangle scans), the machine code
    cached beside the module or in the user's cache folder; compiled afresh in each process where no folder can hold
    the cache (a read-only install without a home folder: Numba refuses ``cache=True`` there)."""
    mode: Literal["never", "always"] = "always" if inline else "never"

    def decorate(f: _F) -> _F:
        try:
            return cast(_F, njit(f, cache=True, nogil=True, error_model="numpy", inline=mode))
        except RuntimeError:  # "cannot cache function ...: no locator available"
            return cast(_F, njit(f, nogil=True, error_model="numpy", inline=mode))

    return decorate

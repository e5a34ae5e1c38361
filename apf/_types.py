"""Type aliases of :mod:`apf`'s annotations (no runtime role)."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoolArray", "FloatArray", "IntArray"]

FloatArray: TypeAlias = NDArray[np.float64]
"""A float array (coordinates, distances, field values)."""
IntArray: TypeAlias = NDArray[np.intp]
"""An index array."""
BoolArray: TypeAlias = NDArray[np.bool_]
"""A mask."""

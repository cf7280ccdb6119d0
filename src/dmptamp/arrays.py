"""The array types of the library's signatures (numpy's `NDArray` of one element type, any shape).

Shapes are given in each docstring, e.g. ``(T+1, 3)`` for a hand path in metres.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

__all__ = ["BoolArray", "FloatArray", "IntArray"]

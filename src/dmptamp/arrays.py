"""The array types of the library's signatures (numpy's `NDArray` of one element type, any shape).

Shapes are given in each docstring, e.g. ``(T+1, 3)`` for a hand path in metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from dmptamp.errors import InputError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

__all__ = ["BoolArray", "FloatArray", "IntArray", "check_finite", "checked_path"]


def check_finite(values: Sequence[float], what: str) -> None:
    """InputError unless every value is a finite real number (bools are not)."""
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
        raise InputError(f"{what} must be finite numbers, got {list(values)}")


def checked_path(path: FloatArray) -> FloatArray:
    """A copy of `path` as an (n, 3) float array of finite positions, n ≥ 2 (InputError otherwise)."""
    path = np.array(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise InputError(f"a path must be an (n, 3) array with n >= 2, got shape {path.shape}")
    if not np.isfinite(path).all():
        raise InputError("the path contains NaN or infinite positions")
    return path

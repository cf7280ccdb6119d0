"""Argument types and small helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from dmptamp.errors import InputError
from dmptamp.io import cache_dir

MAX_CELLS = 100  # 10 × 10: Fast Downward's grounding of a larger grid task outgrows these machines' memory


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def check_grid_size(rows: int, cols: int) -> None:
    if rows * cols > MAX_CELLS:
        raise InputError(f"a {rows}×{cols} grid has {rows * cols} cells; the planners handle at most {MAX_CELLS}")


def probability(text: str) -> float:
    value = finite_float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"a probability lies in [0, 1], got {value:g}")
    return value


def _whole(text: str, minimum: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{what} must be at least {minimum}, got {value}")
    return value


def positive_int(text: str) -> int:
    return _whole(text, 1, "this value")


def seed(text: str) -> int:
    return _whole(text, 0, "a seed")


def default_policy_path() -> Path:
    """Where `train` writes and every other command looks for the policy by default."""
    return cache_dir() / "policy.npz"


def info(message: str) -> None:
    """Progress and status lines go to stderr, so that stdout stays clean for --json."""
    print(message, file=sys.stderr, flush=True)

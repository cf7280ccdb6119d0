"""Argument types and small helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from dmptamp.io import cache_dir


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed must be >= 0, got {value}")
    return value


def default_policy_path() -> Path:
    """Where `train` writes and every other command looks for the policy by default."""
    return cache_dir() / "policy.npz"


def info(message: str) -> None:
    """Progress and status lines go to stderr, so that stdout stays clean for --json."""
    print(message, file=sys.stderr, flush=True)

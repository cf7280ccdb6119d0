"""Argument types and small helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from dmptamp.io import check_holds, check_writable, write_json


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def robot_option(text: str) -> str:
    """A `--robot` value: a built-in robot's name, or an arm's MJCF file, found and measured now (cached) so that
    a model that lacks a part is refused before anything runs."""
    from dmptamp.errors import InputError
    from dmptamp.world.robots import ROBOT_NAMES
    from dmptamp.world.user_arms import is_model_path

    if text in ROBOT_NAMES:
        return text
    if not is_model_path(text):
        raise argparse.ArgumentTypeError(f"unknown robot '{text}'; known: {', '.join(ROBOT_NAMES)}, "
                                         "or an arm's MJCF file (PATH.xml)")
    from dmptamp.sim.arm_parts import check_loads
    from dmptamp.sim.robots import hand_spec

    try:
        hand_spec(text)
        check_loads(text)   # a cached file whose meshes have gone since: refused here, not mid-run
    except InputError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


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


__all__ = ["JsonOutput", "add_json_option", "finite_float", "info", "positive_int", "probability", "seed"]


def info(message: str) -> None:
    """Progress and status lines go to stderr, so that stdout stays clean for --json."""
    print(message, file=sys.stderr, flush=True)


def add_json_option(parser: argparse.ArgumentParser, what: str) -> None:
    """The one `--json PATH` of every command: PATH, or '-' for stdout."""
    parser.add_argument("--json", metavar="PATH", help=f"write {what} as JSON to PATH ('-': to stdout)")


class JsonOutput:
    """A command's results: JSON to `--json PATH` (or stdout for '-'), the human-readable lines to stdout,
    or to stderr when the JSON takes stdout."""

    def __init__(self, path: str | None) -> None:
        self.path = path
        if path is not None and path != "-":
            check_writable(path)   # fail before the long work, not after it
            check_holds(path, "JSON", "--json")

    @property
    def to_stdout(self) -> bool:
        return self.path == "-"

    def say(self, text: str) -> None:
        print(text, file=sys.stderr if self.to_stdout else sys.stdout, flush=True)

    def write(self, data: Any, what: str = "results") -> None:
        """Write the JSON (nothing without --json)."""
        if self.path is None:
            return
        if self.to_stdout:
            print(json.dumps(data, indent=2))
        else:
            self.say(f"{what} written to {write_json(self.path, data)}")

"""System dependencies that a few tests need (headless Chromium, EGL for offscreen rendering).

On a developer's machine without one, such a test is skipped with the reason.  In CI (the
environment variable CI set to anything but "", "0", "false" or "no"; `.ci/run` exports CI=true)
it fails instead: CI must never pass by skipping what it was meant to check.  Every skip in the
suite goes through `missing` (`tests/test_needs.py` holds this).
"""

from __future__ import annotations

import os
from typing import NoReturn

import pytest

OFF = ("", "0", "false", "no")
INSTALL = "scripts/system-deps.sh installs the system packages"


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in OFF


def missing(what: str, detail: str = "") -> NoReturn:
    """`what` is not available here: skip the test, or fail it under CI."""
    message = f"missing {what}{f' ({detail})' if detail else ''}; {INSTALL}"
    if in_ci():
        pytest.fail(f"{message}.  CI={os.environ['CI']!r}: a missing dependency fails the test instead of skipping it",
                    pytrace=False)
    pytest.skip(message)

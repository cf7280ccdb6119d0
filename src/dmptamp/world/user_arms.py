"""A user's arm (`--robot PATH.xml`) as planning sees it: its hand measured on its model, read from the cache.

`sim.user_arm` finds the arm's parts in the MJCF, measures its hand and writes what it found to
``$DMPTAMP_CACHE/arms/<digest>.json`` (beside the policy), keyed by the SHA-256 of the model file's bytes;
planning and grounding read the hand's boxes back from there and import no MuJoCo.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from dmptamp.errors import InputError
from dmptamp.io import JSONObject, cache_dir, read_bytes
from dmptamp.world.arms import ArmGeometry
from dmptamp.world.jaw_hand import MeasuredHand

CACHE_VERSION = 1   # raised whenever what `sim.user_arm` finds or measures changes


def is_model_path(robot: str) -> bool:
    """Whether `robot` names a model file rather than a built-in robot."""
    return robot.lower().endswith(".xml")


def digest(path: str | Path) -> str:
    """The SHA-256 of the model file's bytes (InputError for a file that cannot be read)."""
    return hashlib.sha256(read_bytes(path, "arm model")).hexdigest()


def cache_path(path: str | Path) -> Path:
    """Where the measurement of the model at `path` is cached."""
    return cache_dir() / "arms" / f"{digest(path)[:20]}.json"


def read_measurement(path: str | Path) -> JSONObject | None:
    """The cached measurement of the model at `path`, or None when there is none of this version and file."""
    cached = cache_path(path)
    try:
        data = json.loads(cached.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("version") != CACHE_VERSION or data.get("sha256") != digest(path):
        return None
    if data.get("check") != content_check(data.get("found"), data.get("hand")):
        return None   # edited by hand, or half written: measured again
    return data


def content_check(found: object, hand: object) -> str:
    """A digest of what was found and measured, so that an entry edited or damaged is measured again."""
    return hashlib.sha256(json.dumps([found, hand], sort_keys=True).encode()).hexdigest()


def user_arm_geometry(path: str) -> ArmGeometry:
    """The hand of the user's arm at `path`, as measured (`sim.user_arm`) and cached.

    Raises:
        InputError: the model has not been measured yet, or its cache entry is damaged (exit code 2).
    """
    data = read_measurement(path)
    hand = data.get("hand") if data is not None else None
    numbers = [float(v) for v in hand if isinstance(v, (int, float))] if isinstance(hand, list) else []
    if len(numbers) != 28:
        raise InputError(f"{path}: the arm has not been measured yet (or its cache entry {cache_path(path)} is "
                         "damaged): dmptamp.hand_spec(PATH) or any command with --robot PATH measures it")
    return ArmGeometry(arm=path, measured=MeasuredHand.of_numbers(numbers))

"""What the online loop asks a world to execute (`PickPlace`), and what the robot's controller may ask
the loop back during the motion (`Reactions`): defined once, for every `tamp.World`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from dmptamp.arrays import FloatArray
from dmptamp.control.detour import DetourRequest

# A replan while carrying a cube: (cube, commanded position m, velocity m/s, hand yaw °, the duration s of the
# rest) → (new target cell, the rest of the place path from that position), or None (no plan: carry on).
Retarget = Callable[[str, FloatArray, FloatArray, float, float], "tuple[str, FloatArray] | None"]
# A detour around an obstacle that came to rest in the way: the stopped move → (the rest of its path from where
# the hand stands, played over the motion time, and its yaws per waypoint), or None (no way around: wait).
Detour = Callable[[DetourRequest], "tuple[FloatArray, FloatArray] | None"]


@dataclass(frozen=True)
class PickPlace:
    """`pickplace source target cube` along two hand paths: `pick` must start where the hand stands and
    `place` where `pick` ends ((n, 3) TCP positions in m, equally spaced in time); `pick_yaw` and
    `place_yaw` give the hand's yaw at their waypoints (degrees; None: unchanged).  `source` is None for
    a cube that lies on no cell (putting a displaced cube back); `label` goes before the action in a
    recorder's caption (e.g. the plan step)."""

    pick: FloatArray
    place: FloatArray
    cube: str
    source: str | None
    target: str
    pick_yaw: FloatArray | None = None
    place_yaw: FloatArray | None = None
    label: str = ""


@dataclass(frozen=True)
class Reactions:
    """What the controller may ask during a motion (a world that cannot tell may ignore them): `retarget`
    for a new target and the rest of the place path when the target is taken while the hand carries its
    cube there, `detour` for the rest of a pick or place around an obstacle at rest in the way (without
    it the hand waits)."""

    retarget: Retarget | None = None
    detour: Detour | None = None

"""The robots `--robot` names: one registry for planning (the hand's geometry), the simulator (its
MuJoCo description, named by module path so that nothing here loads MuJoCo) and the cameras."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass

from dmptamp.errors import InputError
from dmptamp.world.arms import ARMS, ArmGeometry
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.jaw_hand import PandaGeometry
from dmptamp.world.user_arms import is_model_path, user_arm_geometry


@dataclass(frozen=True)
class Robot:
    """A robot the tools know by name."""

    name: str
    geometry: Callable[[], HandGeometry]   # what planning and grounding must clear (`world.hands`)
    spec: str                              # "module:Class" of its `sim.hand.HandSpec`, imported by `sim.robots`
    camera_azimuth: float                  # degrees: the view of videos and environments (the Panda's base at −X)
    arm: str = ""                          # a built-in arm of `world.arms` (its spec's `arm`); "": none


ROBOTS = {
    "gripper": Robot("gripper", GripperGeometry, "dmptamp.sim.gripper:GripperSpec", 60.0),
    "panda": Robot("panda", PandaGeometry, "dmptamp.sim.panda:PandaSpec", 125.0),
    **{name: Robot(name, functools.partial(ArmGeometry, arm=name), "dmptamp.sim.arms:ArmSpec", 125.0, arm=name)
       for name in ARMS},
}
ROBOT_NAMES = tuple(ROBOTS)
ARM_NAMES = tuple(name for name in ROBOTS if name != "gripper")   # the robots with joints


def robot(name: str | os.PathLike[str]) -> Robot:
    """The robot `name` names, or a user's arm from its MJCF file (a path ending in .xml, `world.user_arms`);
    InputError for any other name."""
    if isinstance(name, os.PathLike):
        name = os.fspath(name)
    if not isinstance(name, str):
        raise InputError(f"a robot is named by a string ('gripper', 'panda', 'ur5e', …, or PATH.xml), got {name!r}")
    if is_model_path(name):
        return Robot(name, functools.partial(user_arm_geometry, name), "dmptamp.sim.user_arm:user_arm_spec", 125.0,
                     arm=name)
    if name not in ROBOTS:
        raise InputError(f"unknown robot '{name}'; known: {', '.join(ROBOTS)}, or an arm's MJCF file (PATH.xml)")
    return ROBOTS[name]

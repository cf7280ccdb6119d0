"""The robots `--robot` names, and the simulator settings that suit one of them for given blocks."""

from __future__ import annotations

from dmptamp.control.settings import ReactiveSettings
from dmptamp.errors import InputError
from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.settings import SimSettings
from dmptamp.world.grid import CubeSize
from dmptamp.world.hands import HANDS as ROBOTS


def hand_spec(robot: str) -> HandSpec:
    """The default description of `robot` (the Panda's module, which loads `mink`, only when asked for)."""
    if robot == "gripper":
        return GripperSpec()
    if robot == "panda":
        from dmptamp.sim.panda import PandaSpec

        return PandaSpec()
    raise InputError(f"unknown robot '{robot}'; known: {', '.join(ROBOTS)}")


def sim_settings(hand: HandSpec, cube: CubeSize, reaction: ReactiveSettings | None = None) -> SimSettings:
    """Default settings with `hand`, grasping blocks of `cube` at the height that hand needs for them, and
    the reactive controller's `reaction` (default: `ReactiveSettings()`)."""
    return SimSettings(hand=hand, grasp_height=hand.grasp_height(cube), reaction=reaction or ReactiveSettings())

"""The robots `--robot` names, and the simulator settings that suit one of them for given blocks."""

from __future__ import annotations

import importlib
import os

from dmptamp.control.settings import ReactiveSettings
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.settings import SimSettings
from dmptamp.world.grid import CubeSize
from dmptamp.world.robots import robot


def hand_spec(name: str | os.PathLike[str]) -> HandSpec:
    """The default description of the robot `name` (`world.robots`).

    Its module is imported when first asked for (the Panda's and the arms' load `mink`).

    Args:
        name: a `--robot` name: "gripper", "panda", or a built-in arm ("ur5e", "iiwa", "kinova3", "sawyer", "xarm7").

    Returns:
        The robot's `HandSpec`: its hand's geometry for grounding, and for an arm its IK and joint limits.

    Raises:
        InputError: an unknown name (exit code 2).
    """
    described = robot(name)
    module, _, cls = described.spec.partition(":")
    options = {"arm": described.arm} if described.arm else {}
    spec: HandSpec = getattr(importlib.import_module(module), cls)(**options)
    return spec


def sim_settings(hand: HandSpec, cube: CubeSize, reaction: ReactiveSettings | None = None) -> SimSettings:
    """Default settings with `hand`, grasping blocks of `cube` at the height that hand needs for them.

    Args:
        hand: the robot's description (`hand_spec`).
        cube: the blocks' size.
        reaction: the reactive controller's settings (default: `ReactiveSettings()`).

    Returns:
        The simulator's settings.
    """
    return SimSettings(hand=hand, grasp_height=hand.grasp_height(cube), reaction=reaction or ReactiveSettings())

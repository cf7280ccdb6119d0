"""The robots `--robot` names, and the simulator settings that suit one of them for given blocks."""

from __future__ import annotations

import importlib

from dmptamp.control.settings import ReactiveSettings
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.settings import SimSettings
from dmptamp.world.grid import CubeSize
from dmptamp.world.robots import robot


def hand_spec(name: str) -> HandSpec:
    """The default description of the robot `name` (`world.robots`), its module imported when first asked
    for (the Panda's loads `mink`)."""
    described = robot(name)
    module, _, cls = described.spec.partition(":")
    options = {"arm": described.arm} if described.arm else {}
    spec: HandSpec = getattr(importlib.import_module(module), cls)(**options)
    return spec


def sim_settings(hand: HandSpec, cube: CubeSize, reaction: ReactiveSettings | None = None) -> SimSettings:
    """Default settings with `hand`, grasping blocks of `cube` at the height that hand needs for them, and
    the reactive controller's `reaction` (default: `ReactiveSettings()`)."""
    return SimSettings(hand=hand, grasp_height=hand.grasp_height(cube), reaction=reaction or ReactiveSettings())

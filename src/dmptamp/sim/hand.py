"""The hand interface: what the scene, the simulator and the grounding need of a robot hand.

Two hands implement it: the floating parallel-jaw gripper (`sim.gripper`) and the Franka Emika
Panda arm with its hand (`sim.panda`).  Both are described relative to the tool-centre point
(TCP), midway between the finger pads, with the jaws closing along world Y and the fingers
pointing down at yaw 0; the simulator moves the TCP along Cartesian paths, turning the hand
about the vertical by a yaw (`world.grasps`), and never sees joints.

A `HandSpec` is the frozen description that builds the MJCF and the controller: a
`world.hands.HandGeometry` (the boxes and grasp height that the grounding uses, no MuJoCo) plus
masses and gains; a `HandController` reads and commands the hand of one compiled model.  The
success check (`sim.monitor`) is the same for every hand: it watches the geoms that
`HandController.geoms` lists.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from dmptamp.world.grid import Layout
from dmptamp.world.hands import HandGeometry
from dmptamp.world.stacks import Scene

__all__ = ["HandController", "HandMJCF", "HandSpec"]


@dataclass(frozen=True)
class HandMJCF:
    """MJCF fragments of a hand, spliced into the scene by `scene.build_scene`."""

    worldbody: str
    actuator: str
    equality: str = ""
    asset: str = ""
    default: str = ""


class HandController(Protocol):
    """Reads and commands the hand of a compiled model."""

    geoms: np.ndarray       # every geom of the robot: contacts of these with other cubes or the table are forbidden
    pad_geoms: np.ndarray   # the finger pads (their friction alone acts on a grasped block)

    def place(self, data: mujoco.MjData, tcp: np.ndarray, yaw: float = 0.0) -> None:
        """Put the hand, open and at rest, with its TCP at `tcp` and turned by `yaw` degrees (only for resets)."""

    def command(self, data: mujoco.MjData, position: np.ndarray, velocity: np.ndarray,
                yaw: float | None = None, yaw_rate: float = 0.0) -> None:
        """Servo the TCP towards `position`, which moves at `velocity`, and (unless None) the hand's yaw
        towards `yaw` degrees, turning at `yaw_rate` degrees/s; called once per time step."""

    def yaw(self, data: mujoco.MjData) -> float:
        """The hand's measured yaw about the vertical (degrees; 0: jaws along Y)."""

    def open(self, data: mujoco.MjData) -> None: ...

    def close(self, data: mujoco.MjData) -> None: ...

    def tcp(self, data: mujoco.MjData) -> np.ndarray:
        """The measured TCP position now."""

    def gap(self, data: mujoco.MjData) -> float:
        """The measured distance between the pads."""

    def set_pad_friction(self, model: mujoco.MjModel, friction: float) -> None:
        """Sliding friction coefficient of both pads."""


class HandSpec(HandGeometry, Protocol):
    """A hand's description for the simulator: its geometry, and `name` is what `--robot` calls it."""

    @property
    def pad_friction(self) -> float: ...

    def mjcf(self, layout: Layout | Scene) -> HandMJCF:
        """The hand's MJCF for a scene of `layout`, a grid's or a stacking scene's places (a fixed arm stands
        beside them)."""

    def controller(self, model: mujoco.MjModel, timestep: float) -> HandController: ...

    def check(self, timestep: float, grasp_height: float) -> None:
        """Raise `InputError` when this hand cannot be simulated at `timestep` or grasp at `grasp_height`."""

    def check_layout(self, layout: Layout, grasp_height: float) -> None:
        """Raise `InputError` when this hand cannot grasp the blocks of `layout` at `grasp_height` or
        reach its cells."""

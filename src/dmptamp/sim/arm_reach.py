"""Where an arm's links would pass along an action: the IK replayed ahead of the motion, kinematics only.

Grounding models the hand (its palm, wrist and fingers, `world.jaw_hand`), not the links above it:
an arm's forearm can reach over a tall tower on the side nearer its base while the hand works
beyond it.  `ArmReach.first_touch` follows the action's two paths with a second copy of the arm's
IK (the controller's law, `sim.arm_control`, from the posture the arm stands in now, one IK step
per `STRIDE` waypoints), and at each step measures MuJoCo's distance from every geom of the arm
but the hand's to every block but the carried one (on a scratch `MjData`: the world is not
touched).  A link within `MARGIN` of a block is the action's refusal, before the hand moves: the
loop between stacks feeds it back to the task planner like a move beyond the policy's range.
The replay is the controller's reference, not the arm's dynamics: the servos lag it by a few
millimetres, which `MARGIN` covers.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.sim.arm_control import ArmController, ArmIK

MARGIN = 0.01   # m: a link nearer a block than this is a touch (the servos' lag, the IK replayed coarser)
STRIDE = 4      # waypoints of a path per replayed IK step


@dataclass(frozen=True)
class Touch:
    """A link of the arm that would come within `MARGIN` of a block: which, how near (m), and on which path."""

    link: str
    block: str
    distance: float
    path: str


class ArmReach:
    """The links of an arm of a compiled scene, and a replay of its IK along paths (module docstring)."""

    def __init__(self, model: mujoco.MjModel, controller: ArmController, blocks: list[str]) -> None:
        self.model, self._controller = model, controller
        ik = controller.ik
        self.label = ik.chain.label   # how messages name the arm ("Panda")
        self._ik = ArmIK(ik.model, ik.chain, controller.ik_settings, ik.base)
        self._data = mujoco.MjData(model)
        hand = {model.body(f).id for f in ik.chain.finger_bodies}
        hand |= {int(model.body_parentid[b]) for b in hand}
        self._links = [int(g) for g in controller.geoms if model.geom_bodyid[g] not in hand]
        self._blocks = {b: model.geom(b).id for b in blocks}

    def first_touch(self, data: mujoco.MjData, paths: tuple[tuple[str, np.ndarray, np.ndarray | None], ...],
                    carried: str) -> Touch | None:
        """The first link within `MARGIN` of a block along `paths` ((name, positions, yaws or None) each, the
        arm starting in the posture of `data`), the carried block left out; None: every link stays clear."""
        self._data.qpos[:] = data.qpos
        self._ik.configuration.update(self._controller.ik.q)
        others = [(b, g) for b, g in self._blocks.items() if b != carried]
        yaw = self._controller.current_yaw
        for name, positions, yaws in paths:
            dt = self._controller.dt * STRIDE
            for k in range(STRIDE, len(positions) + STRIDE - 1, STRIDE):
                i = min(k, len(positions) - 1)
                yaw = yaw if yaws is None else float(yaws[i])
                self._ik.step(positions[i], dt, yaw)
                touch = self._nearest(others, name)
                if touch is not None:
                    return touch
        return None

    def _nearest(self, others: list[tuple[str, int]], path: str) -> Touch | None:
        self._controller.set_arm(self._data, self._ik.q)
        mujoco.mj_kinematics(self.model, self._data)
        for g in self._links:
            for block, b in others:
                d = mujoco.mj_geomDistance(self.model, self._data, g, b, MARGIN, None)
                if d < MARGIN:
                    return Touch(self.model.body(self.model.geom_bodyid[g]).name, block, float(d), path)
        return None

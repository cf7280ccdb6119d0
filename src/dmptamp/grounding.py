"""Grounding a symbolic action without search (thesis Fig. 2.1, blue): obstacles → policy → DMP.

For ``pickplace ?from ?to ?cube`` and the observed blocks:

  pick   the open hand, from where it stands to the cube's grasp pose: L̃ = (1, 20) (r_L = 1, §3.4),
         r_c from the blocks its fingers would sweep (`world.obstacles`), the clearance when none;
  place  the hand with the cube, from the grasp pose to the target cell: L̃ and r_c from the blocks in
         the way; with none, r_c is the clearance and r_L is drawn at random (§3.4.2).

Each (r_c, r_L) goes through the policy to θ; the DMP is rolled out, rotated and dilated onto the
actual start and goal.  The rolled-out path is then checked against every block, box by box in 3D
(`world.obstacles.penetration`), and the lowest part against the table.  The policy's height is
precise to a few per cent (Fig. 3.5), and the thesis' H is measured only at the two observation
points, so a rare path can still graze a block; then r_c is raised by the missing height and the
policy asked again (at most `max_corrections` times).  A situation that needs an r_c beyond the
policy's range, or whose path cannot be made collision-free, is refused with `OutOfRangeError` and
never executed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import GroundingConfig, from_dict
from dmptamp.errors import OutOfRangeError
from dmptamp.io import JSONObject
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.grid import CubeSize, Layout
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.obstacles import Box, Obstacles, describe, penetration, sweeps

TABLE_TOLERANCE = 0.002  # how far (m) the lowest part may press below the table top (contact compliance)


@dataclass(frozen=True)
class Motion:
    """One hand path: the situation the policy was asked for and the T + 1 TCP positions it gave."""

    kind: str                     # "pick" or "place"
    positions: FloatArray         # (T+1, 3)
    r_c: float
    r_L: float
    obstacles: Obstacles
    corrections: int              # how often r_c was raised after the collision check
    seconds: float                # obstacle description + policy + DMP + check

    def to_json(self) -> JSONObject:
        return {"kind": self.kind, "r_c": self.r_c, "r_L": self.r_L, "corrections": self.corrections,
                "seconds": self.seconds, "positions": self.positions.tolist()}


@dataclass(frozen=True)
class GroundedAction:
    action: Action
    pick: Motion
    place: Motion

    @property
    def seconds(self) -> float:
        return self.pick.seconds + self.place.seconds

    def to_json(self) -> JSONObject:
        return {"action": str(self.action), "pick": self.pick.to_json(), "place": self.place.to_json()}


def block_boxes(positions: dict[str, FloatArray], size: CubeSize, margin: float) -> dict[str, Box]:
    """Each block as a box standing on the table, its footprint grown by `margin`."""
    half = size.L / 2 + margin
    return {name: Box((float(p[0]), float(p[1])), (half, half), 0.0, size.H) for name, p in positions.items()}


class Grounder:
    """Turns actions into pick and place paths with the learned policy (no search).

    `hand` is any `world.hands.HandGeometry` (default: the floating gripper's); `grasp_height`
    defaults to the height that hand grasps blocks of `layout.cube` at.  `rng` draws r_L for moves
    with nothing in the way (§3.4.2).
    """

    def __init__(self, policy: Policy, layout: Layout, *, hand: HandGeometry | None = None,
                 grasp_height: float | None = None, cfg: GroundingConfig | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.policy, self.layout = policy, layout
        self.cfg = cfg or GroundingConfig()
        self.dmp = DMP(from_dict({"dmp": policy.settings["dmp"]}).dmp)   # the DMP θ was trained for
        self.n_borders = int(policy.settings["shaping"]["n_borders"])
        self.hand = hand if hand is not None else GripperGeometry()
        self.grasp_height = self.hand.grasp_height(layout.cube) if grasp_height is None else float(grasp_height)
        self.hand.check_blocks(layout.cube, self.grasp_height)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.open_hand = self.hand.parts(None, self.grasp_height)
        self.loaded_hand = self.hand.parts(layout.cube, self.grasp_height)

    def ground(self, action: Action, blocks: dict[str, FloatArray], hand: FloatArray) -> GroundedAction:
        """Paths for `action`, given every block's observed XY position (cube → (x, y)) and the TCP."""
        boxes = block_boxes(blocks, self.layout.cube, self.cfg.footprint_margin)
        grasp = np.array([*blocks[action.cube][:2], self.grasp_height])
        target = np.array([*self.layout.xy(action.target), self.grasp_height])
        pick = self._motion("pick", np.asarray(hand, float), grasp, self.open_hand, list(boxes.values()))
        others = [b for name, b in boxes.items() if name != action.cube]
        place = self._motion("place", grasp, target, self.loaded_hand, others)
        return GroundedAction(action, pick, place)

    def _motion(self, kind: str, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box]) -> Motion:
        start = time.perf_counter()
        length = float(np.linalg.norm(g - y0))
        if length < 1e-6:
            raise OutOfRangeError(f"the {kind} move has zero length: start and goal coincide")
        swept = sweeps(y0, g, parts, blocks)
        obst = describe(y0, g, swept, self.n_borders, clearance=self.cfg.clearance, margin=self.cfg.margin,
                        continuous=self.policy.continuous)
        lowest = min(p.bottom for p in parts)
        if kind == "pick":
            r_L = 1.0   # L̃ = (1, 20), §3.4
        elif obst.r_L is not None:
            r_L = obst.r_L
        else:  # nothing in the way: the steepness does not matter (§3.4.2)
            r_L = float(self.rng.choice(self.policy.r_L_values))
        r_c = obst.r_c
        placement = Placement.between(y0, g, self.dmp.cfg.demo_length)
        for corrections in range(self.cfg.max_corrections + 1):
            if r_c > self.policy.rc_range[1]:
                why = (f"a {obst.height * 1000:.0f} mm rise over {length * 1000:.0f} mm" if corrections == 0
                       else f"after {corrections} correction(s) of a path that grazed a block")
                raise OutOfRangeError(
                    f"the {kind} needs r_c = {r_c:.2f} ({why}), beyond the policy's trained "
                    f"r_c* = {self.policy.rc_range[1]:g}; train with a larger [shaping] rc_star")
            path = placement.apply(self.dmp.rollout(self.policy.theta(r_c, r_L)))
            deficit = max(penetration(path, y0, g, swept), -TABLE_TOLERANCE - (path[:, 2].min() + lowest))
            if deficit <= 0.0:
                return Motion(kind, path, float(r_c), float(r_L), obst, corrections, time.perf_counter() - start)
            r_c += deficit / length + self.cfg.correction_step
        raise OutOfRangeError(f"no collision-free {kind} path after {self.cfg.max_corrections} corrections of r_c")

"""Grounding a move between stacks without search: the grid's obstacles → policy → DMP → check, at any height.

For ``pickplace FROM TO BLOCK`` and the stacks as they stand:

  pick   the open hand, from where it stands to BLOCK's grasp pose on top of its stack (its bottom plus
         the hand's grasp height for its size): L̃ = (1, 20) (r_L = 1, §3.4), r_c from every block the
         fingers would sweep, BLOCK included (the open jaws come down around it), towers at their true
         heights (`world.stacks.stack_boxes`);
  place  the hand with BLOCK, from the grasp pose to TO's top (a place: the table; a block: its top)
         plus the grasp height: L̃ and r_c from the blocks in the way, the supports' own tops included
         (lowered by `TOUCH`: the carried block rests on the one at the start and comes to rest on the
         other), so that the last stretch comes down onto it; nothing in the way: r_c the clearance,
         r_L drawn (§3.4.2).

The obstacle description is measured above the line from start to goal
(`world.obstacles.describe`), so picks down from a tower and places up onto one are described as the
grid's level moves are; the rolled-out path is checked box by box in 3D and r_c raised where it grazes
(`MotionCore.motion`). A situation that needs an r_c beyond the policy's trained range is refused
(`OutOfRangeError`) with its rise and length: a tower taller than the default policy's r_c* = 1 allows
between two places. The hand grasps with the thesis' yaw (0°, jaws along Y, across the block's W) where
that grounds, else, for a block square in the plane, with the jaws along X (90°, `GRASP_YAWS`), turning
during the pick and keeping the yaw for the place (a square block stands square either way).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import GroundingConfig
from dmptamp.errors import InputError, OutOfRangeError
from dmptamp.grounding.core import MotionCore
from dmptamp.grounding.records import GroundedAction, Motion
from dmptamp.motion.dmp import Placement
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.obstacles import Box, Obstacles
from dmptamp.world.stacks import Scene, Stacks, as_cube, stack_boxes, supports, top_height

TOUCH = 0.001     # m: the support's top as an obstacle of the place that ends on it lies this much lower
GRASP_YAWS = (0.0, 90.0)  # degrees: the jaws along Y (the thesis'), then along X (ch. 4)
OFF_PLACE = "off-place"   # the source of an action that puts back a block lying on the table off every place
MIN_MOVE = 0.001  # m: a pick shorter than this in the plane goes straight to the grasp (a DMP needs a heading)


class StackGrounder(MotionCore):
    """Pick and place paths between stacks with the learned policy (module docstring)."""

    def __init__(self, policy: Policy, scene: Scene, *, hand: HandGeometry | None = None,
                 cfg: GroundingConfig | None = None, rng: np.random.Generator | None = None) -> None:
        super().__init__(policy, cfg=cfg, rng=rng)
        self.sloped = True
        self.scene = scene
        self.hand = hand if hand is not None else GripperGeometry()
        self.grasp_height: dict[str, float] = {}
        for name, size in scene.blocks.items():
            cube = as_cube(size)
            self.grasp_height[name] = self.hand.grasp_height(cube)
            try:
                self.hand.check_blocks(cube, self.grasp_height[name])
            except InputError as exc:
                raise InputError(f"block {name}: {exc}") from None

    def placement(self, y0: FloatArray, g: FloatArray) -> Placement:
        """Up kept vertical (`motion.dmp.Placement.upright`): picks and places between heights stay upright."""
        return Placement.upright(y0, g, self.dmp.cfg.demo_length)

    def grasp_pose(self, stacks: Stacks, block: str, seen: FloatArray | None = None) -> FloatArray:
        """Where the TCP grasps `block` where it stands: over its observed centre `seen` (x, y, and z if
        given), else centred on its place at the height the stack's sizes add up to."""
        centre = seen if seen is not None else self.scene.xy(_place_of(stacks, block))
        bottom = (float(seen[2]) - self.scene.blocks[block].H / 2 if seen is not None and len(seen) > 2
                  else top_height(self.scene, stacks, supports(stacks)[block]))
        return np.array([centre[0], centre[1], bottom + self.grasp_height[block]])

    def _top(self, stacks: Stacks, support: str, observed: dict[str, FloatArray]) -> float:
        """The height of `support`'s top: as observed (a block seen, its centre z + H/2), else as the sizes add up."""
        seen = observed.get(support)
        if seen is not None and len(seen) > 2:
            return float(seen[2]) + self.scene.blocks[support].H / 2
        return top_height(self.scene, stacks, support)

    def ground(self, action: Action, stacks: Stacks, tcp: FloatArray, *,
               observed: dict[str, FloatArray] | None = None, hand_yaw: float = 0.0) -> GroundedAction:
        """The pick and place paths of `action` from the stacks as they stand, the TCP and the hand's yaw
        (degrees); `observed` gives blocks' centres (x, y, and z if given) where they were seen, else each
        stands centred on its place at the height the sizes add up to (a tall stack's contacts give a
        little: ten 0.04 m cubes stand about 5 mm lower than 0.4 m)."""
        block, observed = action.cube, observed or {}
        grasp = self.grasp_pose(stacks, block, observed.get(block))
        around = self._names(stacks, observed)   # the block itself too: the open jaws come down around it
        after = {p: tuple(b for b in tower if b != block) for p, tower in stacks.items()}
        rests = {action.target, supports(stacks)[block]}   # where the carried block rests at the start and the end
        start = _Start(np.asarray(tcp, float), float(hand_yaw))
        return self._first_yaw(block, lambda yaw: self._grounded(action, start, (grasp, around, yaw), after,
                                                                 observed, rests))

    def ground_loose(self, block: str, xy: FloatArray, target: str, stacks: Stacks, tcp: FloatArray, *,
                     observed: dict[str, FloatArray] | None = None, hand_yaw: float = 0.0) -> GroundedAction:
        """Paths that put `block`, lying upright on the table at `xy` off every place (`stacks` without it),
        onto `target` (``pickplace off-place TARGET BLOCK``)."""
        size, margin = self.scene.blocks[block], self.cfg.footprint_margin
        grasp = np.array([xy[0], xy[1], self.grasp_height[block]])
        lying = Box((float(xy[0]), float(xy[1])), (size.L / 2 + margin, size.W / 2 + margin), 0.0, size.H)
        around = {**self._names(stacks, observed or {}), lying: block}
        action = Action("pickplace", (OFF_PLACE, target, block))
        start = _Start(np.asarray(tcp, float), float(hand_yaw))
        return self._first_yaw(block, lambda yaw: self._grounded(action, start, (grasp, around, yaw), stacks,
                                                                 observed or {}, {target}))

    def _first_yaw(self, block: str, ground_at: Callable[[float], GroundedAction]) -> GroundedAction:
        """The grounding at the first grasp yaw that grounds: the jaws along Y (0°), then, for a block square in
        the plane, along X (90°: the same block between the jaws); the first yaw's refusal when none does."""
        size = self.scene.blocks[block]
        refusal: OutOfRangeError | None = None
        for yaw in GRASP_YAWS if size.L == size.W else GRASP_YAWS[:1]:
            try:
                return ground_at(yaw)
            except OutOfRangeError as exc:
                refusal = refusal or exc
        assert refusal is not None
        raise refusal

    def _grounded(self, action: Action, start: _Start, pick_at: tuple[FloatArray, dict[Box, str], float], after: Stacks,
                  observed: dict[str, FloatArray], rests: set[str]) -> GroundedAction:
        """The pick to the grasp pose among the boxes of `pick_at`, at its yaw, then the place onto the target of
        `action` among the stacks `after` the block left, the tops of `rests` lowered by `TOUCH`."""
        (block, target), (grasp, around, yaw) = (action.cube, action.target), pick_at
        tcp = start.tcp
        if np.hypot(*(grasp - tcp)[:2]) < MIN_MOVE:   # already over it: straight down (or nowhere), no shape
            still = Obstacles(pair=None, r_L=None, height=0.0, r_c=0.0, blocked=())
            pick = Motion("turn", np.linspace(tcp, grasp, self.dmp.cfg.n_steps + 1), 0.0, 1.0, still, 0, 0.0,
                          start.yaw, yaw)
        else:
            open_hand = self.hand.parts(None, self.grasp_height[block])
            situation = self.situation(tcp, grasp, open_hand, list(around), (start.yaw, yaw))
            pick = self.named_motion("pick", situation, around, from_above=action.source == OFF_PLACE)
        centre = observed.get(target) if target in self.scene.blocks else None
        if centre is None:
            centre = self.scene.xy(target if self.scene.is_place(target) else _place_of(after, target))
        goal = np.array([centre[0], centre[1], self._top(after, target, observed) + self.grasp_height[block]])
        names = {(Box(b.centre, b.half, b.bottom, b.top - TOUCH) if name in rests else b): name
                 for name, b in zip(*self._named_boxes(after, observed), strict=True)}
        carried = self.hand.parts(as_cube(self.scene.blocks[block]), self.grasp_height[block])
        place = self.named_motion("place", self.situation(grasp, goal, carried, list(names), (yaw, yaw)), names)
        return GroundedAction(action, pick, place)

    def _names(self, stacks: Stacks, observed: dict[str, FloatArray]) -> dict[Box, str]:
        return {b: name for name, b in zip(*self._named_boxes(stacks, observed), strict=True)}

    def _named_boxes(self, stacks: Stacks, observed: dict[str, FloatArray]) -> tuple[list[str], list[Box]]:
        """Every block of `stacks` as its box, at its observed centre where one is given (x, y, and z if given)."""
        boxes = stack_boxes(self.scene, stacks, self.cfg.footprint_margin)
        for name, seen in observed.items():
            if name in boxes:
                b = boxes[name]
                dz = float(seen[2]) - (b.bottom + b.top) / 2 if len(seen) > 2 else 0.0
                boxes[name] = Box((float(seen[0]), float(seen[1])), b.half, b.bottom + dz, b.top + dz)
        return list(boxes), list(boxes.values())


@dataclass(frozen=True)
class _Start:
    """Where a pick starts: the TCP and the hand's yaw (degrees)."""

    tcp: FloatArray
    yaw: float


def _place_of(stacks: Stacks, block: str) -> str:
    return next(p for p, tower in stacks.items() if block in tower)

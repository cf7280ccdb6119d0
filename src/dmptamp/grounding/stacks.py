"""Grounding a move between stacks without search: the grid's obstacles → policy → DMP → check, at any height.

For ``pickplace FROM TO BLOCK`` and the stacks as they stand:

  pick   the open hand, from where it stands to BLOCK's grasp pose on top of its stack (its bottom plus
         the hand's grasp height for its size): L̃ = (1, 20) (r_L = 1, §3.4), r_c from every block the
         fingers would sweep, BLOCK included (the open jaws come down around it), towers at their true
         heights (`world.stack_geometry.stack_boxes`);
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
during the pick; both are measured from the yaw of the block's place (a place with a yaw turns its
blocks), and the place turns the hand by the least turn that sets the block down square on its
target (a square block stands square every 90°, an oblong one every 180°).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import GroundingConfig
from dmptamp.errors import InputError, OutOfRangeError
from dmptamp.grounding.core import DESCENT_GAP, MotionCore, Refusal
from dmptamp.grounding.records import GroundedAction, Motion
from dmptamp.motion.dmp import Placement
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.obstacles import Box, Obstacles
from dmptamp.world.stack_geometry import footprint, rotated_xy, stack_boxes, top_height
from dmptamp.world.stacks import Scene, Stacks, as_cube, supports

TOUCH = 0.001     # m: the support's top as an obstacle of the place that ends on it lies this much lower
GRASP_YAWS = (0.0, 90.0)  # degrees: the jaws along Y (the thesis'), then along X (ch. 4)
OFF_PLACE = "off-place"   # the source of an action that puts back a block lying on the table off every place
MIN_MOVE = 0.001  # m: a pick shorter than this in the plane goes straight to the grasp (a DMP needs a heading)
Around = Callable[[float], dict[Box, str]]   # the blocks a pick comes down among, as boxes in a turned frame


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
        def around(frame: float) -> dict[Box, str]:   # the block itself too: the open jaws come down around it
            return self._names(stacks, observed, frame)
        after = {p: tuple(b for b in tower if b != block) for p, tower in stacks.items()}
        rests = {action.target, supports(stacks)[block]}   # where the carried block rests at the start and the end
        start = _Start(np.asarray(tcp, float), float(hand_yaw))
        return self._first_yaw(block, lambda yaw: self._grounded(action, start, (grasp, around, yaw), after,
                                                                 observed, rests),
                               turn=self._yaw_on(after, action.source))

    def ground_loose(self, block: str, lying: tuple[FloatArray, float], target: str, stacks: Stacks,
                     tcp: FloatArray, *, observed: dict[str, FloatArray] | None = None,
                     hand_yaw: float = 0.0) -> GroundedAction:
        """Paths that put `block`, lying upright on the table off every place (`stacks` without it) at `lying`'s
        centre (x, y) turned by its yaw (degrees), onto `target` (``pickplace off-place TARGET BLOCK``): the
        jaws close along its faces, so that they do not turn it against a neighbour."""
        (xy, turn), size, margin = lying, self.scene.blocks[block], self.cfg.footprint_margin
        grasp = np.array([xy[0], xy[1], self.grasp_height[block]])
        def around(frame: float) -> dict[Box, str]:
            x, y = rotated_xy(np.asarray(xy, float), -frame)
            there = Box((float(x), float(y)), footprint(size, turn - frame, margin), 0.0, size.H)
            return {**self._names(stacks, observed or {}, frame), there: block}
        action = Action("pickplace", (OFF_PLACE, target, block))
        start = _Start(np.asarray(tcp, float), float(hand_yaw))
        return self._first_yaw(block, lambda yaw: self._grounded(action, start, (grasp, around, yaw), stacks,
                                                                 observed or {}, {target}), turn=turn)

    def _first_yaw(self, block: str, ground_at: Callable[[float], GroundedAction], *,
                   turn: float = 0.0) -> GroundedAction:
        """The grounding at the first grasp yaw that grounds: the jaws along the block's Y (0° on a place of yaw
        `turn`, degrees), then, for a block square in the plane, along its X (90°: the same block between the
        jaws); the first yaw's refusal when none does."""
        size = self.scene.blocks[block]
        refusal: OutOfRangeError | None = None
        for yaw in GRASP_YAWS if size.L == size.W else GRASP_YAWS[:1]:
            try:
                return ground_at(yaw + turn)
            except OutOfRangeError as exc:
                refusal = refusal or exc
        assert refusal is not None
        raise refusal

    def _grounded(self, action: Action, start: _Start, pick_at: tuple[FloatArray, Around, float], after: Stacks,
                  observed: dict[str, FloatArray], rests: set[str]) -> GroundedAction:
        """The pick to the grasp pose among the boxes of `pick_at`, at its yaw, then the place onto the target of
        `action` among the stacks `after` the block left, the tops of `rests` lowered by `TOUCH`.

        Each motion is grounded in the frame turned as the hand stands at its end (`_frame`), where the hand's
        boxes and its block's are exact: a place with a yaw is bounded by boxes no larger than it must be.
        """
        (block, target), (grasp, around, yaw) = (action.cube, action.target), pick_at
        tcp = start.tcp
        f, open_hand = _frame(yaw), self.hand.parts(None, self.grasp_height[block])
        boxes = around(f)
        if np.hypot(*(grasp - tcp)[:2]) < MIN_MOVE:   # already over it: straight down (or nowhere), no shape
            met = self.met_straight_down(open_hand, list(boxes), (rotated_xy(tcp, -f), rotated_xy(grasp, -f)), yaw - f)
            if met is not None:
                raise Refusal(f"straight down onto {block}, the open hand would come within {DESCENT_GAP * 1000:.0f} "
                              f"mm of {boxes[met]}", math.inf, (boxes[met],))
            still = Obstacles(pair=None, r_L=None, height=0.0, r_c=0.0, blocked=())
            pick = Motion("turn", np.linspace(tcp, grasp, self.dmp.cfg.n_steps + 1), 0.0, 1.0, still, 0, 0.0,
                          start.yaw, yaw)
        else:
            situation = self.situation(rotated_xy(tcp, -f), rotated_xy(grasp, -f), open_hand, list(boxes),
                                       (start.yaw - f, yaw - f))
            pick = _turned(self.named_motion("pick", situation, boxes, from_above=action.source == OFF_PLACE), f)
        centre = observed.get(target) if target in self.scene.blocks else None
        if centre is None:
            centre = self.scene.xy(target if self.scene.is_place(target) else _place_of(after, target))
        goal = np.array([centre[0], centre[1], self._top(after, target, observed) + self.grasp_height[block]])
        end = yaw + self._turn(block, yaw, self._yaw_on(after, target))   # the grasp: along the block's faces
        f = _frame(end)
        names = {(Box(b.centre, b.half, b.bottom, b.top - TOUCH) if name in rests else b): name
                 for name, b in zip(*self._named_boxes(after, observed, f), strict=True)}
        carried = self.hand.parts(as_cube(self.scene.blocks[block]), self.grasp_height[block])
        situation = self.situation(rotated_xy(grasp, -f), rotated_xy(goal, -f), carried, list(names),
                                   (yaw - f, end - f))
        place = _turned(self.named_motion("place", situation, names), f)
        return GroundedAction(action, pick, place)

    def _yaw_on(self, stacks: Stacks, support: str) -> float:
        """The yaw (degrees) a block stands at on `support`: a place's, or a block's place's."""
        return self.scene.yaw(support if self.scene.is_place(support) else _place_of(stacks, support))

    def _turn(self, block: str, source: float, target: float) -> float:
        """The least turn of the hand (degrees) that sets `block`, grasped at yaw `source` along its faces, down
        square at yaw `target`: modulo 90° for a block square in the plane, 180° otherwise."""
        size = self.scene.blocks[block]
        period = 90.0 if size.L == size.W else 180.0
        return (target - source + period / 2) % period - period / 2

    def _names(self, stacks: Stacks, observed: dict[str, FloatArray], frame: float = 0.0) -> dict[Box, str]:
        return {b: name for name, b in zip(*self._named_boxes(stacks, observed, frame), strict=True)}

    def _named_boxes(self, stacks: Stacks, observed: dict[str, FloatArray],
                     frame: float = 0.0) -> tuple[list[str], list[Box]]:
        """Every block of `stacks` as its box in the frame turned by `frame` degrees (`stack_boxes`), at its observed
        centre where one is given (x, y, and z if given)."""
        boxes = stack_boxes(self.scene, stacks, self.cfg.footprint_margin, frame=frame)
        for name, seen in observed.items():
            if name in boxes:
                b = boxes[name]
                dz = float(seen[2]) - (b.bottom + b.top) / 2 if len(seen) > 2 else 0.0
                x, y = rotated_xy(np.asarray(seen[:2], float), -frame)
                boxes[name] = Box((float(x), float(y)), b.half, b.bottom + dz, b.top + dz)
        return list(boxes), list(boxes.values())


@dataclass(frozen=True)
class _Start:
    """Where a pick starts: the TCP and the hand's yaw (degrees)."""

    tcp: FloatArray
    yaw: float


def _frame(yaw: float) -> float:
    """The turn (degrees, in [−45°, 45°]) of the frame whose axes the hand's, at `yaw`, lie along."""
    return yaw - 90.0 * round(yaw / 90.0)


def _turned(motion: Motion, frame: float) -> Motion:
    """A motion grounded in the frame turned by `frame` degrees, back in the world's."""
    if frame == 0.0:
        return motion
    return replace(motion, positions=rotated_xy(motion.positions, frame), yaw_start=motion.yaw_start + frame,
                   yaw_end=motion.yaw_end + frame)


def _place_of(stacks: Stacks, block: str) -> str:
    return next(p for p, tower in stacks.items() if block in tower)

"""The grounding core: a move's situation (its sweeps and obstacle description, `world.obstacles`) and its
path (policy → DMP → the collision check, r_c raised where a path grazes a block).  `Grounder` builds on it;
the yaw choice (`grounding.yaws`) and the detour (`grounding.detour`) use it."""

from __future__ import annotations

import math
import time

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import GroundingConfig
from dmptamp.errors import InputError, OutOfRangeError
from dmptamp.grounding.records import TABLE_TOLERANCE, Motion, Situation
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.motion.policy import Policy
from dmptamp.motion.shapes import canonical
from dmptamp.world.grasps import GRASP_MODES, turn_stretches, turned_parts, turning_parts
from dmptamp.world.grid import Layout
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.obstacles import Box, Sweep, clipped, describe, needs, penetration, sweeps

RISE_STEPS = 5    # waypoints at least of the straight rise before a pick that could not start where the hand stood
DESCENT_STEPS = 5  # waypoints at least of the straight line down of a pick onto a block from above (`onto_from_above`)
DESCENT_GAP = 0.01  # m: the open hand coming down keeps this from other blocks (the block it comes down onto is
                    # bounded as it lies turned, and the jaws close along its faces: they turn nothing into a neighbour)


class Refusal(OutOfRangeError):
    """A move whose situation needs an r_c beyond the policy's trained range (inf: no collision-free path), and
    the blocks that made it fail where the grounder names them (what the task planner is told,
    `task.constraints`)."""

    def __init__(self, message: str, r_c: float, in_way: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.r_c, self.in_way = r_c, in_way


class MotionCore:
    """What every move is grounded with, whatever the world: the policy, its DMP, the settings, and the random
    stream that draws r_L for moves with nothing in the way (§3.4.2).  `situation` and `motion` take the
    hand's parts and the blocks in the way as boxes, so a grid (`GroundingCore`) and stacks
    (`grounding.stacks`) share them."""

    def __init__(self, policy: Policy, *, cfg: GroundingConfig | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.policy = policy
        self.cfg = cfg or GroundingConfig()
        self.dmp = DMP(policy.trained.dmp)   # the DMP θ was trained for
        self.n_borders = policy.trained.shaping.n_borders
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.sloped = False   # H above the start plane (the grid's level moves), or above the line (stacks)

    def _drawn_r_L(self) -> float:
        """One of the policy's r_L values at random (§3.4.2): the draw of ``rng.choice(values)`` (an index from
        ``integers(0, n)``, the same stream), without its conversion of the values to an array (~10 µs)."""
        values = self.policy.r_L_values
        return float(values[int(self.rng.integers(0, len(values)))])

    def placement(self, y0: FloatArray, g: FloatArray) -> Placement:
        """How a canonical shape is put onto a move: roto-dilatation (§2.2.1)."""
        return Placement.between(y0, g, self.dmp.cfg.demo_length)

    def sweeps(self, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box],
                yaws: tuple[float, float]) -> list[Sweep]:
        """The sweeps of a move that turns the hand from yaws[0] to yaws[1] in its middle stretch."""
        if yaws[0] == yaws[1]:
            return sweeps(y0, g, turned_parts(parts, yaws[0]), blocks)
        stages = (turned_parts(parts, yaws[0]), turning_parts(parts, *yaws), turned_parts(parts, yaws[1]))
        stretches = turn_stretches(float(np.hypot(*(g - y0)[:2])))
        stage_of = {id(p): k for k, stage in enumerate(stages) for p in stage}
        found = sweeps(y0, g, [p for stage in stages for p in stage], blocks)   # one sweep of all stages' parts
        return [cut for sw in found for cut in clipped([sw], *stretches[stage_of[id(sw.part)]])]

    def situation(self, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box],
                   yaws: tuple[float, float]) -> Situation:
        """What a move must clear (`obstacles.describe`), before the policy is asked."""
        start = time.perf_counter()
        swept = self.sweeps(y0, g, parts, blocks, yaws)
        obst = describe(y0, g, swept, self.n_borders, clearance=self.cfg.clearance, margin=self.cfg.margin,
                        continuous=self.policy.continuous, sloped=self.sloped)
        return Situation(y0, g, parts, swept, obst, yaws, time.perf_counter() - start, tuple(blocks))

    def motion(self, kind: str, situation: Situation) -> Motion:
        """The path of a move (policy → DMP → the check, r_c raised where it grazes a block); `Refusal` beyond
        the policy's range.  A pick refused where the hand stands low beside taller blocks (after a place, its
        open jaws around the block it released) is tried once more from straight above where it stands: the
        hand first rises until its lowest part clears every block the pick sweeps by the margin (a straight line
        up at the pick's own spacing of waypoints: nothing stands above the hand), then picks from there, its
        shape put on the move with "up" kept vertical (`Placement.upright`: it comes down onto the block), else
        as any move (roto-dilatation)."""
        try:
            return self._shaped(kind, situation)
        except Refusal:
            risen = self._risen_start(situation) if kind == "pick" else None
            if risen is None:
                raise
        higher = self.situation(risen, situation.goal, situation.parts, list(situation.blocks), situation.yaws)
        try:
            pick = self._shaped(kind, higher, Placement.upright(risen, situation.goal, self.dmp.cfg.demo_length))
        except Refusal:
            pick = self._shaped(kind, higher)
        step = float(np.mean(np.linalg.norm(np.diff(pick.positions, axis=0), axis=1)))   # the pick's own pace
        n = max(RISE_STEPS, int(np.ceil((risen[2] - situation.start[2]) / max(step, 1e-6))))
        rise = np.linspace(situation.start, risen, n, endpoint=False)
        return Motion(kind, np.vstack([rise, pick.positions]), pick.r_c, pick.r_L, pick.obstacles, pick.corrections,
                      situation.seconds + pick.seconds, *situation.yaws, float(risen[2] - situation.start[2]))

    def named_motion(self, kind: str, situation: Situation, names: dict[Box, str], *,
                     from_above: bool = False) -> Motion:
        """`motion`, its refusal naming the blocks in the way (`Refusal.in_way`; `names`: each block's box → name).
        `from_above`: a pick refused so may still come straight down onto its block (`onto_from_above`)."""
        try:
            return self.motion(kind, situation)
        except Refusal as exc:
            found = self.onto_from_above(situation) if from_above and kind == "pick" else None
            if found is None:
                met = self.met_coming_down(situation) if from_above and kind == "pick" else None
                why = "" if met is None or met not in names else \
                    f"; straight down from above, the open hand would come within {DESCENT_GAP * 1000:.0f} mm of " \
                    f"{names[met]}"
                raise Refusal(str(exc) + why, exc.r_c, self.in_way(situation, names)) from None
            return found

    def onto_from_above(self, situation: Situation) -> Motion | None:
        """A pick that comes straight down onto its block from where the hand's lowest part clears every block the
        move sweeps by the margin: the policy's shape to that point above the goal (rising first where the hand
        stands low, as `motion`), then a straight line down at the pick's own pace, the open hand's boxes swept
        down it kept `DESCENT_GAP` from every other block (`met_coming_down`).  For a block that lies
        beside a tower (pushed off one): the line from above the towers to it passes the tower's side.  None
        when no such pick grounds."""
        goal, above = situation.goal, self._above(situation)
        if above is None or self.met_coming_down(situation) is not None:
            return None
        clear, parts, blocks = float(above[2]), situation.parts, list(situation.blocks)
        try:
            over = self.motion("pick", self.situation(situation.start, above, parts, blocks, situation.yaws))
        except Refusal:
            return None
        step = float(np.mean(np.linalg.norm(np.diff(over.positions, axis=0), axis=1)))   # the pick's own pace
        n = max(DESCENT_STEPS, int(np.ceil((clear - goal[2]) / max(step, 1e-6))))
        return Motion("pick", np.vstack([over.positions, np.linspace(above, goal, n + 1)[1:]]), over.r_c, over.r_L,
                      over.obstacles, over.corrections, over.seconds, *situation.yaws, over.rise)

    def _above(self, situation: Situation) -> FloatArray | None:
        """Straight above the move's goal, where the hand's parts clear every block it sweeps by the margin; None
        when the goal is that high already."""
        goal, clear = situation.goal, self._clear(situation)
        return None if clear <= goal[2] + 1e-6 else np.array([goal[0], goal[1], clear])

    def _clear(self, situation: Situation) -> float:
        """The TCP's height at which the hand's lowest part clears every block the move sweeps by the margin."""
        return max((sw.block.top - sw.part.bottom + self.cfg.margin for sw in situation.swept), default=-math.inf)

    def met_coming_down(self, situation: Situation) -> Box | None:
        """The block (other than the one at the goal) that the open hand would come within `DESCENT_GAP` of, coming
        straight down onto the goal from `_above`; None when it meets none (or there is no way down)."""
        above = self._above(situation)
        if above is None:
            return None
        return _met_going_down(turned_parts(situation.parts, situation.yaws[1]), list(situation.blocks), above,
                               situation.goal, DESCENT_GAP)

    def met_straight_down(self, parts: list[Box], blocks: list[Box], ends: tuple[FloatArray, FloatArray],
                          yaw: float) -> Box | None:
        """The block (other than the one at the end) that the open hand, turned by `yaw` degrees, would come within
        `DESCENT_GAP` of, its TCP going straight down between `ends` (start, end); None when it meets none."""
        return _met_going_down(turned_parts(parts, yaw), blocks, ends[0], ends[1], DESCENT_GAP)

    def in_way(self, situation: Situation, names: dict[Box, str]) -> tuple[str, ...]:
        """The blocks that made a move refused: the one that alone needs more than r_c* allows, the highest (more
        blocks about can only need more); where none does alone (a path that grazed), every block it sweeps."""
        start, goal = situation.start, situation.goal
        length = float(np.hypot(*(goal - start)[:2]))   # r_c = H / l + clearance, l in the plane (`describe`)
        allowed = (self.policy.rc_range[1] - self.cfg.clearance) * length
        need = needs(start, goal, situation.swept, margin=self.cfg.margin, sloped=self.sloped)
        named = [(n, names[sw.block]) for sw, n in zip(situation.swept, need, strict=True) if sw.block in names]
        over = [(n, name) for n, name in named if n > allowed]
        return (max(over)[1],) if over else tuple(sorted({name for _, name in named}))

    def _risen_start(self, situation: Situation) -> FloatArray | None:
        """Straight above the move's start, where its parts clear the tops of the blocks it sweeps by the margin;
        None when the hand stands that high already (rising would not change the move)."""
        clear = self._clear(situation)
        if clear <= situation.start[2] + 1e-6:
            return None
        return np.array([situation.start[0], situation.start[1], clear])

    def _shaped(self, kind: str, situation: Situation, placement: Placement | None = None) -> Motion:
        start = time.perf_counter()
        y0, g, parts, swept, obst = situation.start, situation.goal, situation.parts, situation.swept, situation.obst
        d = g - y0
        length = math.sqrt(d.dot(d))   # np.linalg.norm's own arithmetic
        if length < 1e-6:
            raise OutOfRangeError(f"the {kind} move has zero length: start and goal coincide")
        lowest = min(p.bottom for p in parts)
        if kind == "pick":
            r_L = 1.0   # L̃ = (1, 20), §3.4
        elif obst.r_L is not None:
            r_L = obst.r_L
        else:  # nothing in the way: the steepness does not matter (§3.4.2)
            r_L = self._drawn_r_L()
        r_c = max(obst.r_c, self.policy.rc_range[0])   # a recorded demonstration clears r_c,min by itself
        placement = placement or self.placement(y0, g)
        for corrections in range(self.cfg.max_corrections + 1):
            if r_c > self.policy.rc_range[1]:
                why = (f"a {obst.height * 1000:.0f} mm rise over {length * 1000:.0f} mm" if corrections == 0
                       else f"after {corrections} correction(s) of a path that grazed a block")
                shown = f"{r_c:.2f}" if round(r_c, 2) > self.policy.rc_range[1] else f"{r_c:.4f}"   # not "1.00 > 1"
                raise Refusal(
                    f"the {kind} needs r_c = {shown} ({why}), beyond the policy's trained "
                    f"r_c* = {self.policy.rc_range[1]:g}; train with a larger [shaping] rc_star", float(r_c))
            path = placement.apply(canonical(self.policy, r_c, r_L))   # θ → DMP, remembered per policy
            deficit = max(penetration(path, y0, g, swept), -TABLE_TOLERANCE - (path[:, 2].min() + lowest))
            if deficit <= 0.0:
                seconds = situation.seconds + time.perf_counter() - start
                return Motion(kind, path, float(r_c), float(r_L), obst, corrections, seconds, *situation.yaws)
            r_c += deficit / length + self.cfg.correction_step
        raise Refusal(f"no collision-free {kind} path after {self.cfg.max_corrections} corrections of r_c", math.inf)


def _met_going_down(parts: list[Box], blocks: list[Box], above: FloatArray, goal: FloatArray,
                    gap: float) -> Box | None:
    """The first block other than the one at the goal (whose centre is the goal's x, y) that a part of the hand
    (relative to its TCP) comes within `gap` of, the TCP going straight down from `above` to `goal`: boxes
    overlap where they do along x, along y, and in height over the whole way down.  None: it meets none."""
    for b in blocks:
        if math.hypot(b.centre[0] - goal[0], b.centre[1] - goal[1]) < 1e-9:
            continue   # the block the hand comes down onto
        for p in parts:
            if (abs(goal[0] + p.centre[0] - b.centre[0]) < p.half[0] + b.half[0] + gap
                    and abs(goal[1] + p.centre[1] - b.centre[1]) < p.half[1] + b.half[1] + gap
                    and goal[2] + p.bottom < b.top + gap and above[2] + p.top > b.bottom - gap):
                return b
    return None


class GroundingCore(MotionCore):
    """The policy, the layout, the hand's parts and the settings every move of a `Grounder` is grounded with.

    `hand` is any `world.hands.HandGeometry` (default: the floating gripper's); `grasp_height`
    defaults to the height that hand grasps blocks of `layout.cube` at.  `rng` draws r_L for moves
    with nothing in the way (§3.4.2).  `grasp` is "auto" (both yaws) or "fixed" (the thesis' 0°).
    """

    def __init__(self, policy: Policy, layout: Layout, *, hand: HandGeometry | None = None,
                 grasp_height: float | None = None, cfg: GroundingConfig | None = None,
                 rng: np.random.Generator | None = None, grasp: str = "auto") -> None:
        if grasp not in GRASP_MODES:
            raise InputError(f"unknown grasp mode '{grasp}'; choose one of {', '.join(GRASP_MODES)}")
        super().__init__(policy, cfg=cfg, rng=rng)
        self.layout, self.grasp = layout, grasp
        self.hand = hand if hand is not None else GripperGeometry()
        self.grasp_height = self.hand.grasp_height(layout.cube) if grasp_height is None else float(grasp_height)
        self.hand.check_blocks(layout.cube, self.grasp_height)
        self.open_hand = self.hand.parts(None, self.grasp_height)
        self.loaded_hand = self.hand.parts(layout.cube, self.grasp_height)
        # how far the open hand reaches from its TCP, whatever its yaw (a turn about the TCP keeps it)
        self.reach = max(math.hypot(abs(p.centre[0]) + p.half[0], abs(p.centre[1]) + p.half[1])
                          for p in self.open_hand)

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

Grasp yaw (thesis ch. 4, `world.grasps`).  With `grasp="auto"` the hand may grasp with its jaws along
Y (0°) or along X (90°), turned further by the block's own observed yaw offset so that the jaws meet
its faces.  Each yaw is tried: it must leave the open hand clear of every other
block at the grasp pose and at the release pose (a yaw that needs a neighbour moved is skipped), and
its pick and place must ground; of those, the one with the lower r_c (pick + place, from the
obstacle descriptions) is taken, the thesis' 0° unless 90° is lower by more than `TURNED_BIAS`.  The
pick turns the hand from its current yaw, the place turns the block square to the grid; each turn
happens in the middle of the move (`grasps.TURN`), and the sweep and the check use the parts at the
start yaw before it, the bound of the turning parts during it and the end yaw after it.
`grasp="fixed"` keeps the thesis' constant orientation (0°), refusing a grasp its neighbours block.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import GroundingConfig, from_dict
from dmptamp.errors import GraspError, InputError, OutOfRangeError
from dmptamp.io import JSONObject
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.motion.policy import Policy
from dmptamp.motion.reactive import reroll
from dmptamp.task.strips import Action
from dmptamp.world.grasps import (
    GRASP_MODES,
    IN_PLACE,
    YAW_TOLERANCE,
    YAWS,
    nearest_turn,
    overlaps,
    square_offset,
    turn_in_place_clear,
    turn_stretches,
    turned,
    turned_parts,
    turning_parts,
    yaw_profile,
)
from dmptamp.world.grid import CubeSize, Layout
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.obstacles import Box, Obstacles, Sweep, clipped, describe, penetration, sweeps

TABLE_TOLERANCE = 0.002  # how far (m) the lowest part may press below the table top (contact compliance)
# r_c (pick + place) by which the turned grasp must do better than the thesis' 0° to be taken: a release
# with the jaws along X leaves the next pick along X to lift a finger over the released block (measured:
# a Panda run at the default pitch refused such a pick of 85 mm blocks, r_c 1.29, beyond the trained 1)
TURNED_BIAS = 0.1


@dataclass(frozen=True)
class Motion:
    """One hand path: the situation the policy was asked for and the T + 1 TCP positions it gave."""

    kind: str                     # "pick" or "place"; "turn": a pick that only turns the hand over its block
    positions: FloatArray         # (T+1, 3)
    r_c: float
    r_L: float
    obstacles: Obstacles
    corrections: int              # how often r_c was raised after the collision check
    seconds: float                # obstacle description + policy + DMP + check
    yaw_start: float = 0.0        # the hand's yaw (degrees, `world.grasps`) at the start and at the end
    yaw_end: float = 0.0

    @property
    def yaws(self) -> FloatArray:
        """The hand's yaw (degrees) at each waypoint: constant, or turning mid-move (`grasps.yaw_profile`)."""
        return yaw_profile(self.positions, self.positions[0], self.positions[-1], self.yaw_start, self.yaw_end)

    def to_json(self) -> JSONObject:
        return {"kind": self.kind, "r_c": self.r_c, "r_L": self.r_L, "corrections": self.corrections,
                "seconds": self.seconds, "yaw": self.yaw_end, "positions": self.positions.tolist()}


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


@dataclass(frozen=True)
class Situation:
    """A move before the policy is asked: its ends, the hand's parts, their sweeps and the description."""

    start: FloatArray
    goal: FloatArray
    parts: list[Box]
    swept: list[Sweep]
    obst: Obstacles
    yaws: tuple[float, float]     # the hand's yaw at the start and at the end (degrees)
    seconds: float                # the sweep and the description


def block_boxes(positions: dict[str, FloatArray], size: CubeSize, margin: float,
                yaws: dict[str, float] | None = None) -> dict[str, Box]:
    """Each block as a box standing on the table (the bound of a block turned by its yaw in degrees,
    `grasps.turned`), its footprint grown by `margin`."""
    out = {}
    for name, p in positions.items():
        box = turned(Box((0.0, 0.0), (size.L / 2, size.L / 2), 0.0, size.H), (yaws or {}).get(name, 0.0))
        half = (box.half[0] + margin, box.half[1] + margin)
        out[name] = Box((float(p[0]), float(p[1])), half, 0.0, size.H)
    return out


class Grounder:
    """Turns actions into pick and place paths with the learned policy (no search).

    `hand` is any `world.hands.HandGeometry` (default: the floating gripper's); `grasp_height`
    defaults to the height that hand grasps blocks of `layout.cube` at.  `rng` draws r_L for moves
    with nothing in the way (§3.4.2).  `grasp` is "auto" (both yaws) or "fixed" (the thesis' 0°).
    """

    def __init__(self, policy: Policy, layout: Layout, *, hand: HandGeometry | None = None,
                 grasp_height: float | None = None, cfg: GroundingConfig | None = None,
                 rng: np.random.Generator | None = None, grasp: str = "auto") -> None:
        if grasp not in GRASP_MODES:
            raise InputError(f"unknown grasp mode '{grasp}'; choose one of {', '.join(GRASP_MODES)}")
        self.policy, self.layout, self.grasp = policy, layout, grasp
        self.cfg = cfg or GroundingConfig()
        self.dmp = DMP(from_dict({"dmp": policy.settings["dmp"]}).dmp)   # the DMP θ was trained for
        self.n_borders = int(policy.settings["shaping"]["n_borders"])
        self.hand = hand if hand is not None else GripperGeometry()
        self.grasp_height = self.hand.grasp_height(layout.cube) if grasp_height is None else float(grasp_height)
        self.hand.check_blocks(layout.cube, self.grasp_height)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.open_hand = self.hand.parts(None, self.grasp_height)
        self.loaded_hand = self.hand.parts(layout.cube, self.grasp_height)

    def ground(self, action: Action, blocks: dict[str, FloatArray], hand: FloatArray, *, hand_yaw: float = 0.0,
               block_yaws: dict[str, float] | None = None) -> GroundedAction:
        """Paths for `action`, given every block's observed XY position (cube → (x, y)), the TCP, the hand's
        yaw and the blocks' observed yaws (degrees; absent: square to the grid)."""
        yaws = block_yaws or {}
        boxes = block_boxes(blocks, self.layout.cube, self.cfg.footprint_margin, yaws)
        grasp = np.array([*blocks[action.cube][:2], self.grasp_height])
        target = np.array([*self.layout.xy(action.target), self.grasp_height])
        others = {name: b for name, b in boxes.items() if name != action.cube}
        offset = square_offset(yaws.get(action.cube, 0.0)) if self.grasp == "auto" else 0.0
        candidates, refusals = [], []
        for yaw in YAWS if self.grasp == "auto" else YAWS[:1]:
            grasp_yaw = nearest_turn(yaw + offset, hand_yaw)
            place_yaw = grasp_yaw - offset
            start_yaw = grasp_yaw if abs(grasp_yaw - hand_yaw) < YAW_TOLERANCE else hand_yaw   # measured: no turn
            blocked = self._blocked(grasp, grasp_yaw, others) + self._blocked(target, place_yaw, others)
            if blocked:
                refusals.append(f"yaw {yaw:g}°: the open hand would touch {', '.join(dict.fromkeys(blocked))}")
                continue
            pick: Motion | Situation
            if np.hypot(*(grasp - hand)[:2]) < IN_PLACE:   # a regrasp over the block it just released
                turn = self._turn(np.asarray(hand, float), grasp, others, (start_yaw, grasp_yaw))
                if turn is None:
                    refusals.append(f"yaw {yaw:g}°: the open hand cannot turn in place between the blocks")
                    continue
                pick = turn
            else:
                pick = self._situation(np.asarray(hand, float), grasp, self.open_hand, list(boxes.values()),
                                       (start_yaw, grasp_yaw))
            place = self._situation(grasp, target, self.loaded_hand, list(others.values()), (grasp_yaw, place_yaw))
            rise = pick.obstacles.r_c if isinstance(pick, Motion) else pick.obst.r_c
            bias = 0.0 if yaw == YAWS[0] else TURNED_BIAS
            candidates.append((rise + place.obst.r_c + bias, yaw, pick, place))
        first: OutOfRangeError | None = None
        for _, yaw, pick, place in sorted(candidates, key=lambda c: c[0]):   # stable: 0° first on a tie
            try:
                first_move = pick if isinstance(pick, Motion) else self._motion("pick", pick)
                return GroundedAction(action, first_move, self._motion("place", place))
            except OutOfRangeError as exc:
                first = first or exc
                refusals.append(f"yaw {yaw:g}°: {exc}")
        if first is not None and len(refusals) == len(candidates):   # no yaw was blocked: the policy's range
            raise first
        raise GraspError(f"no grasp of {action.cube} for '{action}': {'; '.join(refusals)}")

    def reground(self, start: FloatArray, velocity: FloatArray, target: str, blocks: dict[str, FloatArray], *,
                 cube: str, yaw: float, duration: float, block_yaws: dict[str, float] | None = None) -> Motion:
        """The rest of a place, from where the hand is now and as fast as it moves (`velocity`, m/s), to
        `target`'s grasp pose (a replan while carrying `cube`): obstacles → policy → the DMP re-rolled from
        that state (`motion.reactive.reroll`, continuous in position and velocity) → the collision check,
        r_c raised as in `ground`.  The hand keeps its `yaw`."""
        started = time.perf_counter()
        boxes = block_boxes({n: xy for n, xy in blocks.items() if n != cube}, self.layout.cube,
                            self.cfg.footprint_margin, block_yaws)
        goal = np.array([*self.layout.xy(target), self.grasp_height])
        start = np.asarray(start, float)
        situation = self._situation(start, goal, self.loaded_hand, list(boxes.values()), (yaw, yaw))
        obst, length = situation.obst, float(np.linalg.norm(goal - start))
        r_L = obst.r_L if obst.r_L is not None else 1.0
        r_c, lowest = obst.r_c, min(p.bottom for p in situation.parts)
        for corrections in range(self.cfg.max_corrections + 1):
            if r_c > self.policy.rc_range[1] or length < 1e-6:
                break
            path = reroll(self.dmp, self.policy.theta(r_c, r_L), start, velocity, goal, duration)
            deficit = max(penetration(path, start, goal, situation.swept),
                          -TABLE_TOLERANCE - (path[:, 2].min() + lowest))
            if deficit <= 0.0:
                return Motion("place", path, float(r_c), float(r_L), obst, corrections,
                              time.perf_counter() - started, yaw, yaw)
            r_c += deficit / length + self.cfg.correction_step
        raise OutOfRangeError(f"no collision-free way from where the hand is to {target} (r_c {r_c:.2f})")

    def _turn(self, hand: FloatArray, grasp: FloatArray, others: dict[str, Box],
              yaws: tuple[float, float]) -> Motion | None:
        """A pick that only turns the open hand in place over the block, or stays (None: it would touch a
        neighbour)."""
        start = time.perf_counter()
        low = [p for p in self.open_hand if self.grasp_height + p.bottom < self.layout.cube.H]
        # the block between the jaws reaches its corners' radius (whatever its yaw) from the axis, if centred
        inner = float(np.hypot(*(grasp - hand)[:2])) + self.layout.cube.L / np.sqrt(2) + self.cfg.footprint_margin
        if yaws[0] != yaws[1] and not turn_in_place_clear(low, inner, list(others.values()), hand):
            return None
        path = np.linspace(hand, grasp, self.dmp.cfg.n_steps + 1)
        still = Obstacles(pair=None, r_L=None, height=0.0, r_c=0.0, blocked=())
        return Motion("turn", path, 0.0, 1.0, still, 0, time.perf_counter() - start, *yaws)

    def _blocked(self, pose: FloatArray, yaw: float, others: dict[str, Box]) -> list[str]:
        """The blocks that the open hand, turned by `yaw`, would touch with its TCP at `pose`."""
        parts = turned_parts(self.open_hand, yaw)
        return [name for name, block in others.items() if any(overlaps(p, block, pose) for p in parts)]

    def _sweeps(self, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box],
                yaws: tuple[float, float]) -> list[Sweep]:
        """The sweeps of a move that turns the hand from yaws[0] to yaws[1] in its middle stretch."""
        if yaws[0] == yaws[1]:
            return sweeps(y0, g, turned_parts(parts, yaws[0]), blocks)
        stages = (turned_parts(parts, yaws[0]), turning_parts(parts, *yaws), turned_parts(parts, yaws[1]))
        length = float(np.hypot(*(g - y0)[:2]))
        return [sw for stage, (lo, hi) in zip(stages, turn_stretches(length), strict=True)
                for sw in clipped(sweeps(y0, g, stage, blocks), lo, hi)]

    def _situation(self, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box],
                   yaws: tuple[float, float]) -> Situation:
        """What a move must clear (`obstacles.describe`), before the policy is asked."""
        start = time.perf_counter()
        swept = self._sweeps(y0, g, parts, blocks, yaws)
        obst = describe(y0, g, swept, self.n_borders, clearance=self.cfg.clearance, margin=self.cfg.margin,
                        continuous=self.policy.continuous)
        return Situation(y0, g, parts, swept, obst, yaws, time.perf_counter() - start)

    def _motion(self, kind: str, situation: Situation) -> Motion:
        start = time.perf_counter()
        y0, g, parts, swept, obst = situation.start, situation.goal, situation.parts, situation.swept, situation.obst
        length = float(np.linalg.norm(g - y0))
        if length < 1e-6:
            raise OutOfRangeError(f"the {kind} move has zero length: start and goal coincide")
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
                seconds = situation.seconds + time.perf_counter() - start
                return Motion(kind, path, float(r_c), float(r_L), obst, corrections, seconds, *situation.yaws)
            r_c += deficit / length + self.cfg.correction_step
        raise OutOfRangeError(f"no collision-free {kind} path after {self.cfg.max_corrections} corrections of r_c")

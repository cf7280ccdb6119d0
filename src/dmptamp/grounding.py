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

A detour (`Grounder.detour`, thesis ch. 4).  The rest of a pick or place from where the hand stands
still, around an obstacle that came to rest in the way (a forearm, `control.separation` R.12): no obstacle
description, since the obstacle hangs in the air across the way; instead the steepest shape (r_L = 1)
from rest at rising r_c, each rollout turned about the start–goal line (R.13) to go over it or beside
it, checked waypoint by waypoint against the blocks, the table and the obstacle's separation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray, IntArray
from dmptamp.config import GroundingConfig, from_dict
from dmptamp.control.detour import turned_about_line
from dmptamp.control.execution import PickPlace
from dmptamp.control.geometry import Capsule, HandBoxes, path_separations
from dmptamp.control.regrounding import reroll
from dmptamp.control.separation import ROBOT_SPEED, SeparationMonitoring
from dmptamp.errors import GraspError, InputError, OutOfRangeError
from dmptamp.io import JSONObject
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.grasps import (
    GRASP_MODES,
    IN_PLACE,
    YAW_TOLERANCE,
    YAWS,
    nearest_turn,
    overlap_matrix,
    path_overlaps,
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
# A detour (`Grounder.detour`): the planes its bump is tried in, turned about the start–goal line (R.13), in
# this order (over first, then ever further to either side), and the r_c between two tries
DETOUR_PLANES = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
DETOUR_STEP = 0.05
DETOUR_CLEAR = 0.002       # m a detour keeps above S_p⁰ (R.12): the 1 mm band to full speed, 1 mm to spare
DETOUR_SLOW = 0.05         # m/s towards the obstacle at most on a detour's first stretch (S_p⁰ + 1.5 mm at most)
DETOUR_SAMPLING = 8        # every how many waypoints the quick upper bound of the separation looks first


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

    def pickplace(self, source: str | None, *, label: str = "") -> PickPlace:
        """What a `tamp.World` executes of it: its paths and yaws, from `source` (None: a cube on no cell)."""
        return PickPlace(self.pick.positions, self.place.positions, self.action.cube, source, self.action.target,
                         pick_yaw=self.pick.yaws, place_yaw=self.place.yaws, label=label)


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


@dataclass(frozen=True)
class _Context:
    """What every yaw of one action is grounded from."""

    offset: float                 # the block's yaw from square (degrees; 0 with `grasp="fixed"`)
    hand: FloatArray              # the TCP now
    hand_yaw: float               # degrees
    grasp: FloatArray             # the grasp pose
    target: FloatArray            # the release pose
    boxes: dict[str, Box]         # every block
    others: dict[str, Box]        # every block but the one to move


def _rise(pick: Motion | Situation) -> float:
    """The r_c of a pick: described (a situation) or already made (a turn in place)."""
    return pick.obstacles.r_c if isinstance(pick, Motion) else pick.obst.r_c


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


@dataclass(frozen=True)
class _DetourCheck:
    """What each candidate path of one detour must pass (`Grounder.detour`): at every waypoint no part of
    the hand meets a block or presses into the table, and the monitoring of an obstacle at rest never
    stops the hand on it: d ≥ S_p⁰(v) + `DETOUR_CLEAR` of (R.12), with v the speed towards the obstacle at
    full rate, v_r Δd/‖Δy‖ between waypoints (the path moves no faster than v_r, and d changes by at most
    ‖Δy‖).  The parts turn as `yaw_profile` turns the hand: before, after and (their bound) while."""

    yaws: tuple[float, float]
    stages: tuple[tuple[list[Box], HandBoxes], ...]   # the parts at yaws[0], at yaws[1], while turning
    boxes: list[Box]
    obstacle: Capsule
    monitoring: SeparationMonitoring
    at_start: float               # m, d at the start, from the hand's boxes

    @classmethod
    def of(cls, parts: list[Box], yaws: tuple[float, float], boxes: list[Box], obstacle: Capsule,
           monitoring: SeparationMonitoring, start: FloatArray) -> _DetourCheck:
        stages = tuple((p, HandBoxes.of(p)) for p in (turned_parts(parts, yaws[0]), turned_parts(parts, yaws[1]),
                                                       turning_parts(parts, *yaws)))
        at_start = float(path_separations(obstacle, stages[0][1], np.asarray(start, float)[None])[0])
        return cls(yaws, stages, boxes, obstacle, monitoring, at_start)

    @property
    def floor(self) -> float:
        """m, the least d on a detour past its first stretch: S_p⁰ of a hand that does not approach, +
        `DETOUR_CLEAR`."""
        return self.monitoring.at_rest(0.0) + DETOUR_CLEAR

    @property
    def lowest(self) -> float:
        """m, the least d anywhere on a passing path (the quick bound's threshold): the floor, or 1 mm short
        of the start on the first stretch (`_keeps_away`)."""
        return min(self.floor, self.at_start - DETOUR_CLEAR / 2)

    def at_end(self, goal: FloatArray) -> float:
        """m, d with the TCP at the move's end `goal`, the hand at its end yaw."""
        return float(path_separations(self.obstacle, self.stages[1][1], np.asarray(goal, float)[None])[0])

    def first_clear(self, paths: FloatArray) -> int | None:
        """The index of the first of `paths` (k, n, 3) that passes, or None: the blocks, the table and a quick
        upper bound of d (points on the hand, every `DETOUR_SAMPLING` waypoints) for all at once, then the
        exact d (R.10) of those left, in order."""
        k, n = paths.shape[:2]
        stage = np.stack([self._stages(p) for p in paths])                        # (k, n): 0, 1 or 2
        ok = paths[..., 2].min(axis=1) + min(p.bottom for p in self.stages[0][0]) >= -TABLE_TOLERANCE
        flat, sampled = paths.reshape(-1, 3), paths[:, ::DETOUR_SAMPLING]
        for s, (parts, hand) in enumerate(self.stages):
            mask = (stage == s) & ok[:, None]
            if not mask.any():
                continue
            ok &= ~(path_overlaps(parts, self.boxes, flat).reshape(k, n) & mask).any(axis=1)
            points = (sampled[:, :, None, :] + hand.samples).reshape(-1, 3)
            near = (self.obstacle.axis_distance(points) - self.obstacle.radius).reshape(k, sampled.shape[1], -1)
            ok &= ~((np.maximum(near.min(axis=2), 0.0) < self.lowest) & mask[:, ::DETOUR_SAMPLING]).any(axis=1)
        return next((int(i) for i in np.flatnonzero(ok) if self._keeps_away(paths[i], stage[i])), None)

    def _keeps_away(self, path: FloatArray, stage: IntArray) -> bool:
        """d ≥ S_p⁰(v) + `DETOUR_CLEAR` at every waypoint (the class docstring), but for a first stretch that
        approaches the obstacle no faster than `DETOUR_SLOW` and comes no closer than 1 mm short of where it
        starts: the hand's boxes bound it, so near the obstacle their d is less than the monitoring
        measures, and a hand moving away from it is not stopped.  Waypoints farther than
        S_p⁰(v_r) + `DETOUR_CLEAR` + the longest step get a lower bound of d (`path_separations`), at least
        that much: they pass, and so do their neighbours, whose d differs by at most a step."""
        step = np.linalg.norm(np.diff(path, axis=0), axis=1)
        far = self.monitoring.at_rest(ROBOT_SPEED) + DETOUR_CLEAR + float(step.max())
        d = np.empty(len(path))
        for s, (_, hand) in enumerate(self.stages):
            at = stage == s
            if at.any():
                d[at] = path_separations(self.obstacle, hand, path[at], beyond=far)
        towards = np.minimum(ROBOT_SPEED * np.maximum(d[:-1] - d[1:], 0.0) / np.maximum(step, 1e-12), ROBOT_SPEED)
        least = self.monitoring.floor_m + towards * self.monitoring.approach_s + DETOUR_CLEAR
        # the boxes bound the hand, so they are closer to the obstacle than the hand the monitoring measures
        leaving = np.logical_and.accumulate(towards <= DETOUR_SLOW) & (d[1:] >= self.at_start - DETOUR_CLEAR / 2)
        return bool(((d[1:] >= least) | leaving).all())

    def _stages(self, path: FloatArray) -> IntArray:
        yaw = yaw_profile(path, path[0], path[-1], *self.yaws)
        stage: IntArray = np.where(yaw == self.yaws[0], 0, np.where(yaw == self.yaws[1], 1, 2))
        return stage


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
        # how far the open hand reaches from its TCP, whatever its yaw (a turn about the TCP keeps it)
        self._reach = max(math.hypot(abs(p.centre[0]) + p.half[0], abs(p.centre[1]) + p.half[1])
                          for p in self.open_hand)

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
        context = _Context(offset, np.asarray(hand, float), hand_yaw, grasp, target, boxes, others)
        refusals: list[tuple[float, str, bool]] = []   # (yaw, why, whether a neighbour was in the way)
        first: OutOfRangeError | None = None
        for yaw, pick, place in self._in_order(context, refusals):
            try:
                first_move = pick if isinstance(pick, Motion) else self._motion("pick", pick)
                return GroundedAction(action, first_move, self._motion("place", place))
            except OutOfRangeError as exc:
                first = first or exc
                refusals.append((yaw, str(exc), False))
        if first is not None and not any(blocked for _, _, blocked in refusals):   # the policy's range alone
            raise first
        reasons = "; ".join(f"yaw {yaw:g}°: {why}" for yaw, why, _ in refusals)
        raise GraspError(f"no grasp of {action.cube} for '{action}': {reasons}")

    def _in_order(self, context: _Context, refusals: list[tuple[float, str, bool]]
                  ) -> Iterator[tuple[float, Motion | Situation, Situation]]:
        """The yaws' pick and place situations, lower r_c (pick + place, 0° by `TURNED_BIAS` ahead) first.

        A yaw whose pick alone shows that it cannot be the lower one is described only if the lower ones
        fail to ground; so is every other yaw when 0° is as low as any can be (`_place_floor`)."""
        candidates: list[tuple[float, float, Motion | Situation, Situation]] = []
        floor, later = self.cfg.clearance, []
        yaws = YAWS if self.grasp == "auto" else YAWS[:1]
        for k, yaw in enumerate(yaws):
            bias = 0.0 if yaw == YAWS[0] else TURNED_BIAS
            beat = candidates[0][0] - bias - floor if candidates else math.inf   # what its pick must stay under
            found = self._candidate(yaw, context, beat)
            if isinstance(found, str):
                refusals.append((yaw, found, True))
            elif found is None:
                later.append(yaw)
            else:
                candidates.append((_rise(found[0]) + found[1].obst.r_c + bias, yaw, *found))
                floor = self._place_floor(found[1]) if yaw == YAWS[0] else floor
                if yaw == YAWS[0] and candidates[0][0] <= self.cfg.clearance + floor + TURNED_BIAS:
                    later += yaws[k + 1:]
                    break
        for _, yaw, pick, place in sorted(candidates, key=lambda c: c[0]):   # stable: 0° first on a tie
            yield yaw, pick, place
        for yaw in later:
            found = self._candidate(yaw, context, math.inf)
            if isinstance(found, str):
                refusals.append((yaw, found, True))
            elif found is not None:
                yield yaw, *found

    def reground(self, start: FloatArray, velocity: FloatArray, target: str, blocks: dict[str, FloatArray], *,
                 cube: str, yaw: float, duration: float, block_yaws: dict[str, float] | None = None) -> Motion:
        """The rest of a place, from where the hand is now and as fast as it moves (`velocity`, m/s), to
        `target`'s grasp pose (a replan while carrying `cube`): obstacles → policy → the DMP re-rolled from
        that state (`control.regrounding.reroll`, continuous in position and velocity) → the collision check,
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

    def detour(self, start: FloatArray, goal: FloatArray, blocks: dict[str, FloatArray], obstacle: Capsule, *,
               monitoring: SeparationMonitoring, cube: str | None, yaws: tuple[float, float],
               block_yaws: dict[str, float] | None = None, separation: float | None = None) -> Motion:
        """The rest of a pick (`cube` None: the open hand, to the grasp pose `goal`) or a place (carrying
        `cube`) from where the hand stands still, around `obstacle` (e.g. a forearm that came to rest in the
        way), on which `monitoring`'s thresholds of an obstacle at rest (`control.separation` R.12) never stop
        the hand, clear of the blocks, and ending no closer to the obstacle than S_p⁰ at v_r plus the
        vertical margin.

        The steepest shape (r_L = 1) from rest, r_c raised from the clearance by 2 `DETOUR_STEP` and then
        tried one step lower, each turned into the `DETOUR_PLANES` about the start–goal line (R.13): the
        first that `_DetourCheck` passes, i.e. the lowest r_c of that scan, over rather than beside on a
        tie.  OutOfRangeError where none within r_c* does, at once where the obstacle is too close to the
        hand (`separation` as measured, m; default: from the hand's boxes) or to the move's end."""
        started = time.perf_counter()
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        kind, length = "pick" if cube is None else "place", float(np.linalg.norm(goal - start))
        if length < 1e-6:
            raise OutOfRangeError(f"the {kind}'s detour has zero length: the hand stands at its end")
        boxes = list(block_boxes({n: xy for n, xy in blocks.items() if n != cube}, self.layout.cube,
                                 self.cfg.footprint_margin, block_yaws).values())
        check = _DetourCheck.of(self.open_hand if cube is None else self.loaded_hand, yaws, boxes, obstacle,
                                monitoring, start)
        self._refuse_detour(check, goal, kind, separation)
        for r_c in np.arange(self.cfg.clearance, self.policy.rc_range[1] + 1e-9, 2 * DETOUR_STEP):   # coarse first
            path = self._detour_at(r_c, start, goal, check)
            if path is not None:
                if r_c > self.cfg.clearance:   # the half step below
                    finer = self._detour_at(r_c - DETOUR_STEP, start, goal, check)
                    r_c, path = (r_c, path) if finer is None else (r_c - DETOUR_STEP, finer)
                obst = Obstacles(pair=None, r_L=1.0, height=r_c * length, r_c=r_c, blocked=())
                return Motion(kind, path, float(r_c), 1.0, obst, 0, time.perf_counter() - started, *yaws)
        raise OutOfRangeError(f"no way around the obstacle to the {kind}'s end within the policy's trained "
                              f"r_c* = {self.policy.rc_range[1]:g}, over it or beside it")

    def _refuse_detour(self, check: _DetourCheck, goal: FloatArray, kind: str, separation: float | None) -> None:
        """OutOfRangeError where the obstacle is too close to the hand (within S_p⁰ + `DETOUR_CLEAR` of a hand
        that does not approach: it cannot move at all) or to the move's end (within S_p⁰ at v_r + margin)."""
        at_start = check.at_start if separation is None else separation
        at_end = check.at_end(goal)
        keep = check.monitoring.at_rest(ROBOT_SPEED) + self.cfg.margin
        if at_start < check.floor:
            raise OutOfRangeError(f"the obstacle is {at_start * 1000:.0f} mm from the hand, within the "
                                  f"{check.floor * 1000:.0f} mm a hand keeps from an obstacle at rest: no way round")
        if at_end < keep:
            raise OutOfRangeError(f"the obstacle is {at_end * 1000:.0f} mm from the hand at the {kind}'s end, "
                                  f"within the {keep * 1000:.0f} mm to keep: no way around it")

    def _detour_at(self, r_c: float, start: FloatArray, goal: FloatArray, check: _DetourCheck) -> FloatArray | None:
        """The steepest shape at `r_c` from rest, in the first of the `DETOUR_PLANES` that `check` passes."""
        paths = turned_about_line(self.dmp.rollout_between(self.policy.theta(r_c, 1.0), start, goal), DETOUR_PLANES)
        first = check.first_clear(paths)
        return None if first is None else paths[first]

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

    def _candidate(self, yaw: float, c: _Context, beat: float) -> tuple[Motion | Situation, Situation] | str | None:
        """The pick and place situations of a grasp in `yaw` (+ the block's offset); why not (a refusal);
        or None when its pick's r_c alone reaches `beat`, so that it cannot be the lower one."""
        offset, hand, hand_yaw, grasp, target, boxes, others = (c.offset, c.hand, c.hand_yaw, c.grasp, c.target,
                                                                c.boxes, c.others)
        grasp_yaw = nearest_turn(yaw + offset, hand_yaw)
        place_yaw = grasp_yaw - offset
        start_yaw = grasp_yaw if abs(grasp_yaw - hand_yaw) < YAW_TOLERANCE else hand_yaw   # measured: no turn
        blocked = self._blocked(grasp, grasp_yaw, others)
        if blocked:
            return f"the open hand would touch {', '.join(blocked)}"
        pick: Motion | Situation
        if np.hypot(*(grasp - hand)[:2]) < IN_PLACE:   # a regrasp over the block it just released
            turn = self._turn(np.asarray(hand, float), grasp, others, (start_yaw, grasp_yaw))
            if turn is None:
                return "the open hand cannot turn in place between the blocks"
            pick = turn
        else:
            pick = self._situation(np.asarray(hand, float), grasp, self.open_hand, list(boxes.values()),
                                   (start_yaw, grasp_yaw))
        if _rise(pick) >= beat:
            return None
        blocked = self._blocked(target, place_yaw, others)
        if blocked:
            return f"the open hand would touch {', '.join(blocked)}"
        return pick, self._situation(grasp, target, self.loaded_hand, list(others.values()), (grasp_yaw, place_yaw))

    def _place_floor(self, place: Situation) -> float:
        """The least r_c any yaw's place can have: the carried block, the lowest part and square (the same
        box in every yaw), must clear what it passes over in every yaw: clearance + H_block / l.  (A pick's
        least r_c is the clearance.)  Without a turn only: a turning place's parts differ by stretch."""
        if place.yaws[0] != place.yaws[1]:
            return self.cfg.clearance
        carried = turned_parts(self.loaded_hand, place.yaws[0])[-1]
        length = float(np.hypot(*(place.goal - place.start)[:2]))
        needs = [sw.block.top + self.cfg.margin - sw.part.bottom - float(place.start[2]) for sw in place.swept
                 if sw.part is carried and sw.s_b > 0.0 and sw.s_a < length]
        return max([0.0, *needs]) / length + self.cfg.clearance

    def _blocked(self, pose: FloatArray, yaw: float, others: dict[str, Box]) -> list[str]:
        """The blocks that the open hand, turned by `yaw`, would touch with its TCP at `pose`."""
        x, y = float(pose[0]), float(pose[1])
        near = [(name, b) for name, b in others.items()   # a block farther than the hand reaches is no matter
                if math.hypot(b.centre[0] - x, b.centre[1] - y) < self._reach + math.hypot(*b.half)]
        if not near:
            return []
        parts = turned_parts(self.open_hand, yaw)
        hit = np.asarray(overlap_matrix(parts, [b for _, b in near], pose).any(axis=0))
        return [name for (name, _), touched in zip(near, hit.tolist(), strict=True) if touched]

    def _sweeps(self, y0: FloatArray, g: FloatArray, parts: list[Box], blocks: list[Box],
                yaws: tuple[float, float]) -> list[Sweep]:
        """The sweeps of a move that turns the hand from yaws[0] to yaws[1] in its middle stretch."""
        if yaws[0] == yaws[1]:
            return sweeps(y0, g, turned_parts(parts, yaws[0]), blocks)
        stages = (turned_parts(parts, yaws[0]), turning_parts(parts, *yaws), turned_parts(parts, yaws[1]))
        stretches = turn_stretches(float(np.hypot(*(g - y0)[:2])))
        stage_of = {id(p): k for k, stage in enumerate(stages) for p in stage}
        found = sweeps(y0, g, [p for stage in stages for p in stage], blocks)   # one sweep of all stages' parts
        return [cut for sw in found for cut in clipped([sw], *stretches[stage_of[id(sw.part)]])]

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

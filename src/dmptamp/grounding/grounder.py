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

import copy
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.control.detour import DetourRequest
from dmptamp.control.regrounding import reroll
from dmptamp.errors import GraspError, InputError, OutOfRangeError
from dmptamp.grounding.core import GroundingCore
from dmptamp.grounding.detour import plan_detour
from dmptamp.grounding.records import TABLE_TOLERANCE, GroundedAction, Motion, block_boxes
from dmptamp.grounding.yaws import Context, in_order
from dmptamp.task.strips import Action
from dmptamp.world.grasps import square_offset
from dmptamp.world.grid import Layout, State
from dmptamp.world.observation import CubePose
from dmptamp.world.obstacles import penetration


class Grounder(GroundingCore):
    """Turns actions into pick and place paths with the learned policy (no search).

    `ground` an action, `reground` the rest of a place from a moving hand, `detour` around an obstacle at rest.
    `hand` is any `world.hands.HandGeometry` (default: the floating gripper's); `grasp_height`
    defaults to the height that hand grasps blocks of `layout.cube` at.  `rng` draws r_L for moves
    with nothing in the way (§3.4.2).  `grasp` is "auto" (both yaws) or "fixed" (the thesis' 0°).
    """

    def ground(self, action: Action, blocks: dict[str, FloatArray], tcp: FloatArray, *, hand_yaw: float = 0.0,
               block_yaws: dict[str, float] | None = None, ahead: Sequence[Action] = ()) -> GroundedAction:
        """The pick and place paths of `action` among the blocks as observed (§3.4).

        A grasp yaw that grounds is taken only if the next `LOOKAHEAD` of
        them can be grounded after it, from where it leaves the hand and the blocks (a depth-first search over
        their yaws, at most `LOOKAHEAD_BUDGET` groundings, on a copy of the random stream so that the draws
        of this action stay those without looking ahead); else the next yaw, and the first that grounds when
        none keeps the plan groundable.  A yaw that lowers this action's r_c can otherwise leave the hand
        where the next pick cannot be made.

        Args:
            action: the ``pickplace ?from ?to ?cube`` action to ground.
            blocks: every block's observed XY position (cube → (x, y), m), the moved cube's included.
            tcp: where the hand's tool-centre point stands, (3,) m: the pick path starts there.
            hand_yaw: the hand's yaw now (degrees, `world.grasps`; 0: jaws along Y).
            block_yaws: the blocks' observed yaws (cube → degrees); a block left out is square to the grid.
            ahead: the plan's next actions, which the chosen grasp yaw should leave groundable.

        Returns:
            The action with its `pick` and `place` `Motion`.

        Raises:
            OutOfRangeError: the pick or the place needs an r_c beyond the policy's trained range, or no
                collision-free path was found (exit code 2); never executed.
            GraspError: no grasp yaw leaves the open hand clear of the neighbouring blocks (an
                `OutOfRangeError` too).
        """
        pose = Pose(blocks, np.asarray(tcp, float), hand_yaw, block_yaws or {})
        fallback: GroundedAction | None = None
        for grounded in self._grounded(action, pose):
            ahead_of = list(ahead)[:LOOKAHEAD]
            if not ahead_of or _Lookahead(self).keeps_groundable(ahead_of, pose.after(grounded, self.layout)):
                return grounded
            fallback = fallback or grounded
        assert fallback is not None   # `_grounded` raises when no yaw grounds
        return fallback

    def check_ahead(self, actions: Sequence[Action], start: Pose, *,
                    siblings: Callable[[int], Sequence[Action]] | None = None,
                    ) -> tuple[int, list[tuple[Action, OutOfRangeError]]] | None:
        """Ground a whole plan before the hand moves, as its execution will ground it.

        Each action from where the one before leaves the hand and the blocks (its cube square on its target
        cell), on a copy of the random stream, so that this grounder's own draws stay those without the check
        (a plan that grounds is then executed exactly as without it).

        Args:
            actions: the plan, in order.
            start: the blocks, the TCP and the hand's yaw the plan starts from (`Pose.observed`, `Pose.planned`).
            siblings: the actions to ground instead of the k-th where that one is refused (from the same pose:
                e.g. the same cube to the other free cells), each refusal returned with it.

        Returns:
            The index k of the first action refused, and that action and each sibling refused, with their
            refusals (`grounding.core.Refusal` naming the blocks in the way, or a `GraspError`); None when
            every action grounds.
        """
        ahead = copy.copy(self)
        ahead.rng = copy.deepcopy(self.rng)
        pose = start
        for k, action in enumerate(actions):
            try:
                grounded = ahead.ground(action, pose.blocks, pose.tcp, hand_yaw=pose.hand_yaw,
                                        block_yaws=pose.block_yaws, ahead=actions[k + 1:])
            except OutOfRangeError as exc:
                return k, [(action, exc), *ahead._refused(siblings(k) if siblings else (), pose)]
            pose = pose.after(grounded, self.layout)
        return None

    def _refused(self, actions: Sequence[Action], pose: Pose) -> list[tuple[Action, OutOfRangeError]]:
        """Those of `actions` that are refused from `pose`, each with its refusal."""
        refused = []
        for action in actions:
            try:
                self.ground(action, pose.blocks, pose.tcp, hand_yaw=pose.hand_yaw, block_yaws=pose.block_yaws)
            except OutOfRangeError as exc:
                refused.append((action, exc))
        return refused

    def _grounded(self, action: Action, pose: Pose) -> Iterator[GroundedAction]:
        """Each yaw's grounding of `action` that succeeds, in the order of `yaws.in_order`.

        The refusal (the policy's range, or no grasp) is raised when none does.
        """
        boxes = block_boxes(pose.blocks, self.layout.cube, self.cfg.footprint_margin, pose.block_yaws)
        grasp = np.array([*pose.blocks[action.cube][:2], self.grasp_height])
        target = np.array([*self.layout.xy(action.target), self.grasp_height])
        others = {name: b for name, b in boxes.items() if name != action.cube}
        offset = square_offset(pose.block_yaws.get(action.cube, 0.0)) if self.grasp == "auto" else 0.0
        context = Context(offset, pose.tcp, pose.hand_yaw, grasp, target, boxes, others)
        refusals: list[tuple[float, str, tuple[str, ...] | None]] = []   # (yaw, why, the neighbours in the way)
        first: OutOfRangeError | None = None
        found = False
        names = {box: name for name, box in others.items()}   # a refusal names the cubes in the way
        for yaw, pick, place in in_order(self, context, refusals):
            try:
                first_move = pick if isinstance(pick, Motion) else self.named_motion("pick", pick, names)
                grounded = GroundedAction(action, first_move, self.named_motion("place", place, names))
            except OutOfRangeError as exc:
                first = first or exc
                refusals.append((yaw, str(exc), None))
                continue
            found = True
            yield grounded
        if found:
            return
        if first is not None and all(blocked is None for _, _, blocked in refusals):   # the policy's range alone
            raise first
        reasons = "; ".join(f"yaw {yaw:g}°: {why}" for yaw, why, _ in refusals)
        in_way = sorted({name for _, _, blocked in refusals for name in blocked or ()})
        raise GraspError(f"no grasp of {action.cube} for '{action}': {reasons}", tuple(in_way))

    def reground(self, start: FloatArray, velocity: FloatArray, target: str, blocks: dict[str, FloatArray], *,
                 cube: str, yaw: float, duration: float, block_yaws: dict[str, float] | None = None) -> Motion:
        """The rest of a place, from where the hand is now and as fast as it moves, to `target`'s grasp pose.

        A replan while carrying `cube`: obstacles → policy → the DMP re-rolled from that state
        (`control.regrounding.reroll`, continuous in position and velocity) → the collision check, r_c raised
        as in `ground`.  The hand keeps its `yaw`.

        Args:
            start: where the TCP is now, (3,) m.
            velocity: how fast it moves now, (3,) m/s.
            target: the cell the carried cube goes to.
            blocks: every block's observed XY position (cube → (x, y), m); the carried cube's is left out.
            cube: the cube in the hand.
            yaw: the hand's yaw, kept over the whole path (degrees).
            duration: the time the rest of the place is played over (s).
            block_yaws: the blocks' observed yaws (cube → degrees); a block left out is square to the grid.

        Returns:
            The rest of the place, a "place" `Motion` starting at `start`.

        Raises:
            OutOfRangeError: no collision-free path within the policy's trained range of r_c (exit code 2).
        """
        started = time.perf_counter()
        boxes = block_boxes({n: xy for n, xy in blocks.items() if n != cube}, self.layout.cube,
                            self.cfg.footprint_margin, block_yaws)
        goal = np.array([*self.layout.xy(target), self.grasp_height])
        start = np.asarray(start, float)
        situation = self.situation(start, goal, self.loaded_hand, list(boxes.values()), (yaw, yaw))
        obst, length = situation.obst, float(np.linalg.norm(goal - start))
        r_L = obst.r_L if obst.r_L is not None else 1.0
        r_c, lowest = max(obst.r_c, self.policy.rc_range[0]), min(p.bottom for p in situation.parts)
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

    def detour(self, request: DetourRequest, blocks: dict[str, FloatArray], *,
               block_yaws: dict[str, float] | None = None) -> Motion:
        """The rest of the pick or place that `request` stopped, around its obstacle at rest (thesis ch. 4).

        From where the hand stands still, around the obstacle and the blocks as observed
        (`grounding.detour.plan_detour`).

        Args:
            request: the stopped move: where the hand stands, its goal, the obstacle and the monitoring's
                thresholds (`control.detour.DetourRequest`).
            blocks: every block's observed XY position (cube → (x, y), m).
            block_yaws: the blocks' observed yaws (cube → degrees); a block left out is square to the grid.

        Returns:
            The detour, a `Motion` of the request's kind from where the hand stands to the move's end.

        Raises:
            OutOfRangeError: no way around the obstacle within the policy's trained range, or the obstacle
                too close to the hand at the start or the end (exit code 2).
        """
        return plan_detour(self, request, blocks, block_yaws)


LOOKAHEAD = 2            # the plan's next actions a grasp yaw must leave groundable
LOOKAHEAD_BUDGET = 16    # groundings the look-ahead may spend on one action (then it takes what it has)


@dataclass(frozen=True)
class Pose:
    """What grounding an action starts from: the blocks (XY, m; yaws, degrees), the TCP and the hand's yaw."""

    blocks: dict[str, FloatArray]
    tcp: FloatArray
    hand_yaw: float
    block_yaws: dict[str, float]

    @classmethod
    def observed(cls, poses: dict[str, CubePose], tcp: FloatArray, hand_yaw: float) -> Pose:
        """As observed: each cube's pose, the TCP (m) and the hand's yaw (degrees)."""
        return cls({n: p.pos[:2] for n, p in poses.items()}, np.asarray(tcp, float), hand_yaw,
                   {n: p.yaw_deg() for n, p in poses.items()})

    @classmethod
    def planned(cls, layout: Layout, state: State, tcp: FloatArray, hand_yaw: float) -> Pose:
        """As a plan leaves things: every cube square on its cell's centre."""
        return cls({c: layout.xy(cell) for cell, c in state.items() if c is not None}, np.asarray(tcp, float),
                   hand_yaw, {})

    def after(self, grounded: GroundedAction, layout: Layout) -> Pose:
        """Where `grounded` leaves things: its cube square on its target cell, the hand at the release."""
        cube = grounded.action.cube
        blocks = {**self.blocks, cube: np.asarray(layout.xy(grounded.action.target), float)}
        return Pose(blocks, grounded.place.positions[-1], grounded.place.yaw_end, {**self.block_yaws, cube: 0.0})


class _Lookahead:
    """The depth-first search of `Grounder.ground` over the next actions' yaws, with its own random stream."""

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = copy.copy(grounder)
        self.grounder.rng = copy.deepcopy(grounder.rng)   # this action's draws stay those without look-ahead
        self.left = LOOKAHEAD_BUDGET

    def keeps_groundable(self, actions: list[Action], pose: Pose) -> bool:
        """Whether `actions` can be grounded one after the other from `pose`.

        True too when the budget ends first: the look-ahead cannot tell, and the yaw is taken.
        """
        if not actions or self.left <= 0:
            return True
        try:
            for grounded in self.grounder._grounded(actions[0], pose):
                self.left -= 1
                if self.keeps_groundable(actions[1:], pose.after(grounded, self.grounder.layout)):
                    return True
                if self.left <= 0:
                    return True
        except InputError:   # refused (out of range, no grasp) or not possible from there
            self.left -= 1
        return False

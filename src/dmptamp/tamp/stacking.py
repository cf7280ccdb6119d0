"""The online loop of thesis Fig. 2.1 between stacks: plan, ground and execute each action, observe, replan.

    plan ← Fast Downward(observed stacks, the goal's on facts, the constraints C)   (`task.stacking.plan_stacks`)
           (no plan: the task is unsolvable and never attempted)
    with feedback (thesis ch. 4's first limitation, closed): ground every action of the plan ahead, from
           the believed stacks, the hand where the action before leaves it (on a stream of its own, so a
           plan that grounds is executed exactly as without feedback); a refusal becomes a constraint
           (`task.constraints.forbid`: that move, while the supports that made it fail stand as they do),
           C ← C ∪ {it}, and plan again what follows the steps before it that ground (a repair; the whole
           task where the rest has no plan); until a plan grounds, none exists under C (the task is
           unsolvable under C, its constraints listed), or after `max_feedback` rounds
    loop:
        observe, and compare with what the loop believes:
          a block on no support   (fallen, pushed off): a fault, detected; one lying upright on the table
                                  off every place is put back on the nearest empty place (a pick from
                                  where it lies), one tipped or hanging ends the run; then replan
          any other difference    note it, believe the observation, replan
        the plan is done: the run is complete when no block is off its supports and the goal's facts hold
        a ← the plan's next action
        paths ← ground(a) between the stacks as observed (`grounding.stacks.StackGrounder`: obstacles →
          policy → DMP, no search); refused (beyond the policy's range, or an arm's links above the hand
          would touch a block on the way: `StackWorld.check_reach`): with feedback a constraint, and
          plan again (nothing was executed: no action is recorded); without, the run ends with the reason
        execute them; observe; compare with a's effect.  Match: go on.  Mismatch: note it, replan
        (with feedback an action that failed `FEEDBACK_AFTER` times becomes a constraint; an action is
        tried at most `max_attempts` times; then the run ends)

The loop sees the world through a `StackWorld` (`tamp.stack_world`; `sim.StackSimulation` is one): its
stacks, its blocks' poses, the hand's TCP, and each action's report.  The record is the grid's
(`tamp.records`), with stacks and facts for the grid's cells.
"""

from __future__ import annotations

import copy
import time
from collections import Counter

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.control.execution import PickPlace
from dmptamp.errors import FeedbackEnded, NoPlanError, OutOfRangeError
from dmptamp.grounding.core import Refusal
from dmptamp.grounding.records import GroundedAction
from dmptamp.grounding.stacks import OFF_PLACE, StackGrounder
from dmptamp.tamp.loop import LoopLimits
from dmptamp.tamp.records import ActionRecord, Anomaly
from dmptamp.tamp.stack_world import StackDisturbance, StackRunRecord, StackWorld
from dmptamp.task.constraints import Forbidden, forbid
from dmptamp.task.stacking import apply_move, plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.stack_observation import StackObservation, release_offset
from dmptamp.world.stacks import Stacks, StackTask, supports

FEEDBACK_AFTER = 2   # failures of one action in execution after which, with feedback, it becomes a constraint
AHEAD_SEED = 0       # the stream of r_L draws of the grounding ahead (the execution's own is not touched)
AHEAD_MARGIN = 0.02  # a refusal ahead that needs r_c within this of r_c* is left to the grounding at execution:
                     # towers planned stand higher than they will (≈ 0.5 mm per block, on 20 random 8-block tasks
                     # one move ahead needed r_c 1.0004 that grounded at 0.99 on the towers as they stood)


def _certain(refusal: Refusal, ahead: StackGrounder) -> bool:
    """Whether a refusal found ahead stands: it needs more than `AHEAD_MARGIN` beyond r_c*.

    Otherwise execution, on the towers as built, decides.
    """
    return refusal.r_c > ahead.policy.rc_range[1] + AHEAD_MARGIN


def run_stacks(world: StackWorld, grounder: StackGrounder, task: StackTask, *, planner: str = "fd",
               limits: LoopLimits | None = None, disturbance: StackDisturbance | None = None,
               feedback: bool = True) -> StackRunRecord:
    """Drive `world` from its stacks to `task`'s goal (module docstring).

    `disturbance` acts on the world meanwhile (`sim.stack_faults.StackFaultInjector`); `feedback` False:
    refusals end the run, as the thesis' one-way connection does.
    """
    return _StackLoop(world, grounder, task, planner, (limits or LoopLimits(), disturbance, feedback)).run()


class _StackLoop:
    def __init__(self, world: StackWorld, grounder: StackGrounder, task: StackTask, planner: str,
                 setup: tuple[LoopLimits, StackDisturbance | None, bool]) -> None:
        self.world, self.grounder, self.task, self.planner = world, grounder, task, planner
        self.limits, self.disturbance, self.feedback = setup
        seen = world.observe_stacks()
        self.state: Stacks = seen.stacks
        self.record = StackRunRecord(initial=dict(seen.stacks), goal=tuple(map(str, task.goal)))
        self.queue: list[Action] = []
        self.attempts: Counter[str] = Counter()
        self.task_s = 0.0

    def run(self) -> StackRunRecord:
        if self.world.observe_stacks().fallen:   # blocks off every support from the start: put back, then plan
            if not self._compare():
                return self._end()
            self.record.replans = 0
        else:
            try:
                self._plan()
            except NoPlanError as exc:   # FeedbackEnded: a plan may exist, none was found that grounds
                self.record.unsolvable, self.record.reason = not isinstance(exc, FeedbackEnded), str(exc)
                return self._end()
        self.record.plan_length = len(self.queue)
        while len(self.record.actions) < self.limits.max_actions:
            if not self._compare() or not self.queue:
                break
            action = self.queue.pop(0)
            self.attempts[str(action)] += 1
            if not self._act(action):
                break
        else:
            self.record.reason = f"stopped after {self.limits.max_actions} actions without reaching the goal"
        return self._end()

    def _plan(self) -> None:
        """A plan from the believed stacks under the constraints.

        With feedback, one whose every action grounds ahead (module docstring).  NoPlanError when none is found.
        """
        started = time.perf_counter()
        try:
            self.queue = self._planned(self.state)
            if self.feedback:
                self._ground_ahead()
        except NoPlanError as exc:
            if self.record.constraints and not isinstance(exc, FeedbackEnded):
                self.record.no_grounded_plan = True
                raise NoPlanError(f"{exc}; under {len(self.record.constraints)} constraint(s) fed back from motion: "
                                  f"{'; '.join(map(str, self.record.constraints))}") from None
            raise
        finally:
            spent = time.perf_counter() - started
            self.task_s += spent
            self.record.planning_s += spent

    def _planned(self, state: Stacks) -> list[Action]:
        return list(plan_stacks(self.task, self.planner, initial=state, constraints=self.record.constraints).actions)

    def _ground_ahead(self) -> None:
        """Rounds of feedback on the queue, until every step grounds.

        A refusal at its step k becomes constraints, the k steps before it (which ground) are kept and the rest is
        planned again from the stacks they leave (a repair: a search as deep as what is left), or from the
        believed stacks where the rest has no plan.
        """
        for _ in range(self.limits.max_feedback):
            k, refused = self._ahead()
            if not refused:
                return
            self._constrain(*refused)
            prefix = self.queue[:k]
            state = self.state
            for action in prefix:
                state = apply_move(state, action)
            try:
                self.queue = prefix + self._planned(state)
            except NoPlanError:
                if not prefix:
                    raise
                self.queue = self._planned(self.state)
        if self._ahead()[1]:   # not proven: the run ends before the hand moves, as on the grid
            raise FeedbackEnded(f"no plan grounds after {self.limits.max_feedback} rounds of feedback from motion "
                                "(LoopLimits.max_feedback)")

    def _ahead(self) -> tuple[int, list[Forbidden]]:
        """Ground every action of the queue from the believed stacks, on a stream of r_L draws of its own.

        The hand starts each action where the action before leaves it.  At the first refusal: its step and
        constraint and those of the same block's moves from there to every other clear support that are refused
        too (`_siblings`); none: all ground (those refused within `AHEAD_MARGIN` of r_c* are left to execution,
        the rest checked after them).
        """
        state, tcp, yaw = self.state, self.world.tcp, self.world.hand_yaw
        seen = {b: p.pos for b, p in self.world.cube_poses().items()}
        ahead = copy.copy(self.grounder)
        ahead.rng = np.random.default_rng(AHEAD_SEED)
        for k, action in enumerate(self.queue):
            try:
                grounded = ahead.ground(action, state, tcp, observed=seen, hand_yaw=yaw)
            except Refusal as exc:
                if _certain(exc, ahead):
                    return k, [forbid(action, state, exc.in_way, str(exc)),
                               *self._siblings(ahead, action, state, (tcp, yaw, seen))]
                state = apply_move(state, action)   # too close to tell from towers not yet built: execution
                tcp = ahead.grasp_pose(state, action.cube)   # decides; the rest is checked from where it leaves
                seen.pop(action.cube, None)
                continue
            state = apply_move(state, action)
            tcp, yaw = grounded.place.positions[-1], grounded.place.yaw_end
            size = self.grounder.scene.blocks[action.cube]   # where it will be seen: under the hand, on its support
            seen[action.cube] = tcp - [0.0, 0.0, self.grounder.grasp_height[action.cube] - size.H / 2]
        return len(self.queue), []

    def _siblings(self, ahead: StackGrounder, refused: Action, state: Stacks,
                  hand: tuple[FloatArray, float, dict[str, FloatArray]]) -> list[Forbidden]:
        """The constraints of the refused action's block moved from the same support to each other clear one.

        Only where that is refused too: the planner would try them next, one plan each.
        """
        source, target, block = refused.args
        tops = {t[-1] for t in state.values() if t} | {p for p, t in state.items() if not t}
        out = []
        for other in sorted(tops - {block, source, target}):
            sibling = Action("pickplace", (source, other, block))
            try:
                ahead.ground(sibling, state, hand[0], observed=hand[2], hand_yaw=hand[1])
            except Refusal as exc:
                if _certain(exc, ahead):
                    out.append(forbid(sibling, state, exc.in_way, str(exc)))
        return out

    def _constrain(self, *constraints: Forbidden) -> None:
        """One round of feedback: the constraints not already known (the same move while the same facts)."""
        known = {(c.move, c.kept) for c in self.record.constraints}
        self.record.constraints.extend(c for c in constraints if (c.move, c.kept) not in known)
        self.record.feedback_iterations += 1

    def _compare(self) -> bool:
        """Observe between actions (someone else may have acted); False when the run must end.

        Put back blocks that lie on the table off every place, believe the observation and replan on any
        difference.
        """
        seen = self.world.observe_stacks()
        if not seen.fallen and seen.stacks == self.state:
            return True
        for _ in range(self.limits.max_attempts):
            if not seen.fallen:
                break
            self.record.anomalies.append(Anomaly(len(self.record.actions), seen.fallen, "off every support"))
            stuck = sorted(set(seen.fallen) - set(seen.loose))
            if stuck:   # tipped, or hanging askew: nothing the hand can grasp
                self.record.reason = f"{', '.join(stuck)} fell and cannot be grasped"
                return False
            self.state = seen.stacks
            if not self._put_back(seen.loose[0]):
                return False
            seen = self.world.observe_stacks()
        if seen.fallen:
            self.record.reason = f"{', '.join(seen.fallen)} could not be put back on a place"
            return False
        if seen.stacks != self.state:
            changed = tuple(sorted(b for b, s in supports(seen.stacks).items() if supports(self.state).get(b) != s))
            self.record.anomalies.append(Anomaly(len(self.record.actions), changed, "unexpected stacks"))
        self.state = seen.stacks
        return self._replan()

    def _put_back(self, block: str) -> bool:
        """`block` from where it lies onto the nearest clear support that grounds, executed; False when none does.

        A clear support is an empty place, else a stack's top.
        """
        poses = self.world.cube_poses()
        xy = poses[block].pos[:2]
        scene = self.grounder.scene
        clear = [p for p, tower in self.state.items() if not tower] + [t[-1] for t in self.state.values() if t]
        where = {b: p for p, tower in self.state.items() for b in tower}
        clear.sort(key=lambda s: (not scene.is_place(s), float(np.hypot(*(scene.xy(where.get(s) or s) - xy)))))
        observed = {b: p.pos for b, p in poses.items() if b != block}
        refusal = None
        for target in clear:
            try:
                grounded = self.grounder.ground_loose(block, (xy, poses[block].yaw_deg()), target, self.state,
                                                      self.world.tcp, observed=observed, hand_yaw=self.world.hand_yaw)
                move = self._move_of(grounded)
            except OutOfRangeError as exc:
                refusal = refusal or exc
                continue
            self._execute(grounded, move, first=True)   # a slip or a fall: the caller observes it and tries again
            return True
        self._note(ActionRecord(Action("pickplace", (OFF_PLACE, clear[0] if clear else "-", block)), False, False,
                                str(refusal), self.task_s, 0.0))
        self.record.reason = f"putting {block} back refused: {refusal}"
        return False

    def _act(self, action: Action) -> bool:
        """Ground, execute and observe one action; False when the run must end."""
        first = self.attempts[str(action)] == 1
        observed = {b: p.pos for b, p in self.world.cube_poses().items()}
        try:
            grounded = self.grounder.ground(action, self.state, self.world.tcp, observed=observed,
                                            hand_yaw=self.world.hand_yaw)
            move = self._move_of(grounded)
        except OutOfRangeError as exc:
            if self.feedback and isinstance(exc, Refusal):   # the stacks as observed differ from those planned:
                self._constrain(forbid(action, self.state, exc.in_way, str(exc)))   # feedback, before the hand
                return self._replan()                                                # moved (no action made)
            self._note(ActionRecord(action, False, False, str(exc), self.task_s, 0.0))
            self.record.reason = f"'{action}' refused: {exc}"
            return False
        before = self.state
        expected = apply_move(before, action)
        seen = self._execute(grounded, move, first=first)
        if seen is None:
            return True   # a fall: seen, and handled, when the loop next compares
        self.state = seen.stacks
        if seen.stacks != expected:
            self.record.anomalies.append(Anomaly(len(self.record.actions), (action.cube,), "unexpected stacks"))
            failed = self.attempts[str(action)]
            if self.feedback and failed == FEEDBACK_AFTER:
                why = f"failed {failed} times in execution: {self.record.actions[-1].failure}"
                self._constrain(forbid(action, before, (), why))
            elif failed >= self.limits.max_attempts:
                self.record.reason = f"'{action}' failed {self.attempts[str(action)]} times"
                return False
            return self._replan()
        return True

    def _move_of(self, grounded: GroundedAction) -> PickPlace:
        """The paths of `grounded` as the world executes them, once its reach check passed (else a Refusal)."""
        source = grounded.action.source
        move = grounded.pickplace(None if source == OFF_PLACE else source, label=f"{len(self.record.actions) + 1}")
        self.world.check_reach(move)
        return move

    def _execute(self, grounded: GroundedAction, move: PickPlace, *, first: bool) -> StackObservation | None:
        """Execute one grounded action along `move` (someone else may act during and after it) and observe.

        None when a block fell (the next comparison handles it).
        """
        action = grounded.action
        pad = None if self.disturbance is None else self.disturbance.grasp_friction(action.cube)
        report = self.world.execute_pickplace(move, pad_friction=pad)
        # first_attempt as on the grid: succeeded at the action's first attempt
        self._note(ActionRecord(action, report.success, first and report.success, report.failure, self.task_s,
                                report.wall_time, grounded, report.verdict.touches, report.tracking))
        if report.success:
            self.record.offsets.append(release_offset(self.grounder.scene, self.world.cube_poses(), action.cube,
                                                      action.target))
        seen = self.world.observe_stacks()
        if self.disturbance is not None:
            self.disturbance.after_action(self.world, action.cube)
        return None if seen.fallen else seen

    def _replan(self) -> bool:
        self.record.replans += 1
        try:
            self._plan()
        except NoPlanError as exc:
            self.record.reason = str(exc)
            return False
        return True

    def _note(self, record: ActionRecord) -> None:
        self.record.actions.append(record)
        self.task_s = 0.0
        if record.success:
            for anomaly in self.record.anomalies:
                anomaly.recovered = True

    def _end(self) -> StackRunRecord:
        seen = self.world.observe_stacks()
        self.record.final, self.record.fallen = seen.stacks, seen.fallen or self.record.fallen
        self.record.completed = not seen.fallen and self.task.satisfied(seen.stacks)
        return self.record

"""The online loop of thesis Fig. 2.1: plan, ground and execute each action, observe, replan.

    plan ← Fast Downward(observed state, goal, the grasps' neighbour requirements, the constraints from
           motion), every action grounded ahead (`tamp.grid_feedback`: a refusal is a constraint, and
           the planner plans again; no plan: the task is unsolvable and never attempted)
    loop:
        observe, and compare with what the loop believes:
          a cube on no cell      put it back on the nearest free cell (a pick from where it lies; a
                                 cube turned on its cell goes to the nearest other one), or end the
                                 run if it cannot be grasped (tipped over, off the table)
          any other difference   note it, believe the observation, replan
        the plan is done: the run is complete when the observed state satisfies the goal
        a ← the plan's next action (its preconditions fail: replan)
        paths ← ground(a) (obstacles → policy → DMP, no search; refused: a constraint and a replan, or the
          run ends); execute them in the simulator,
          which may ask during a motion for a replan (its target taken: `Retarget`) or for a detour
          (an obstacle at rest in the way: `Detour`)
        observe; compare with a's expected effects.  Match: go on.  Mismatch: note it, believe the
        observation and replan (an action is tried at most `max_attempts` times; then the run ends)

Every difference between belief and observation is an `Anomaly`: what was seen, the cubes involved
and when; it counts as recovered once an action succeeds after it, or the goal is reached.  The
loop sees the world only through a `World`: its observation and each action's `ActionReport`.
`sim.Simulation` is one; a real robot with perception can be another.  Someone else acting on the
world (a `Disturbance`, e.g. fault injection) is told when an action starts and ends, and is never
asked what it did.  A run ends after `max_actions` actions at the latest.

The record keeps, per action, the situation given to the policy (r_c, r_L), the task-planning,
motion-planning and execution times, and the forbidden contacts the world reported.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.control.detour import DetourRequest
from dmptamp.control.execution import Reactions
from dmptamp.errors import DmptampError, FeedbackEnded, InvalidPlanError, NoPlanError, OutOfRangeError
from dmptamp.grounding import Grounder
from dmptamp.tamp.grid_feedback import GridFeedback, start_of
from dmptamp.tamp.records import ActionRecord, Anomaly, RunRecord
from dmptamp.tamp.world import Disturbance, World
from dmptamp.task.grid_constraints import Blocked
from dmptamp.task.rearrangement import apply, plan_holding, plan_task
from dmptamp.task.strips import Action
from dmptamp.world.grasps import GraspRules
from dmptamp.world.grid import Layout, State, cube_cells, cube_order
from dmptamp.world.observation import CubePose, Observation, SuccessCriteria, rests_on_table

OFF_CELL = "off-cell"  # the source of an action that puts back a cube lying on no cell
SHOWN = 3              # constraints a run's reason lists (all are in its `constraints`)
MIN_MOVE = 0.01        # m: a cube turned on its cell is put back on the nearest other free cell (a move needs length)


def goal_reached(state: State, goal: State) -> bool:
    """Whether every cube of `goal` stands on its goal cell in `state` (the goal's free cells are not checked)."""
    return all(state.get(cell) == cube for cell, cube in goal.items() if cube is not None)


WorldT = TypeVar("WorldT", bound=World)


@dataclass(frozen=True)
class LoopLimits:
    """How long the loop keeps trying."""

    max_attempts: int = 3     # tries of one action before the run ends
    max_actions: int = 100    # actions of a run at most
    max_feedback: int = 20    # rounds of feedback from motion to one plan at most; 0: none (the thesis' one-way loop)


@dataclass(frozen=True)
class _Setup(Generic[WorldT]):
    """Everything but the world, the grounder and the goal that a run of the loop is given."""

    planner: str
    limits: LoopLimits
    rules: GraspRules | None
    on_action: Callable[[ActionRecord], None] | None
    disturbance: Disturbance[WorldT] | None


def run_task(
    world: WorldT,
    grounder: Grounder,
    goal: State,
    *,
    planner: str = "fd",
    limits: LoopLimits | None = None,
    rules: GraspRules | None = None,
    on_action: Callable[[ActionRecord], None] | None = None,
    disturbance: Disturbance[WorldT] | None = None,
) -> RunRecord:
    """Drive `world` (e.g. a `sim.Simulation`) from its current state to the configuration `goal` (Fig. 2.1).

    Plan, ground and execute each action, observe, replan (the module docstring).

    Args:
        world: what the loop acts in and observes (any `World`; `sim.Simulation` is MuJoCo's).
        grounder: turns each action into the hand's pick and place paths (obstacles → policy → DMP).
        goal: the configuration to reach, cell → cube (None: air); a partial goal names only some cells.
        planner: the task planner, one of `task.planner.PLANNERS` ("fd", "fd-lama", "pyperplan").
        limits: how long the loop keeps trying (None: `LoopLimits`' defaults, 3 tries of an action, 100
            actions and 20 rounds of feedback from motion to one plan at most; `max_feedback=0`: no feedback,
            the thesis' one-way loop, a refused move ends the run).
        rules: the grasps' neighbour requirements the planner must respect (`world.grasps.grasp_rules`; None:
            none).
        on_action: sees each action's record as it is made (None: nothing does).
        disturbance: acts on the world meanwhile, e.g. fault injection (None: nobody).

    Returns:
        The run's record: every action with the situation given to the policy (r_c, r_L) and its task-planning,
            motion-planning and execution times (s), the anomalies, whether the goal was reached (`completed`)
            or why not (`reason`); a task without a plan is `unsolvable` and never attempted; the constraints fed
            back from motion (`constraints`, `feedback_iterations`, `no_grounded_plan`: no plan avoids them).

    Raises:
        InputError: an unknown `planner`, or pyperplan asked to respect `rules` (exit code 2).
    """
    setup = _Setup(planner, limits or LoopLimits(), rules, on_action, disturbance)
    return _OnlineLoop(world, grounder, goal, setup).run()


class _OnlineLoop(Generic[WorldT]):
    def __init__(self, world: WorldT, grounder: Grounder, goal: State, setup: _Setup[WorldT]) -> None:
        self.world, self.grounder, self.goal, self.planner = world, grounder, goal, setup.planner
        self.max_attempts, self.max_actions = setup.limits.max_attempts, setup.limits.max_actions
        self.on_action, self.disturbance = setup.on_action, setup.disturbance
        observation = world.observe()
        self.record = RunRecord(initial=dict(observation.state), goal=dict(goal))
        self.state: State = observation.state           # what the loop believes
        self.off_cell: set[str] = set(observation.elsewhere)
        self.queue: list[Action] = []
        self.stale = False                              # the plan no longer fits the belief
        self.attempts: Counter[str] = Counter()
        self.task_s = 0.0                               # planning time not yet charged to an action
        self.rules = setup.rules
        self.retargeted: tuple[str, State, set[str]] | None = None   # a replan during the current motion
        limit = setup.limits.max_feedback   # pyperplan reads Table 3.1's PDDL, which carries no constraints
        self.feedback = GridFeedback(grounder, self.record, limit) if limit > 0 and self.planner != "pyperplan" \
            else None

    def run(self) -> RunRecord:
        try:
            self._plan()
        except NoPlanError as exc:
            self.record.no_grounded_plan = bool(self.record.constraints) and not isinstance(exc, FeedbackEnded)
            self.record.unsolvable, self.record.reason = not self.record.constraints, self._no_plan(exc)
            return self.record
        self.record.plan_length = len(self.queue)
        while self.record.reason is None:
            observation = self.world.observe()
            self._compare(observation)
            if len(self.record.actions) >= self.max_actions:
                self.record.reason = f"stopped after {self.max_actions} actions without reaching the goal"
            elif observation.elsewhere:
                self._put_back(observation.elsewhere[0])
            elif self.stale:
                self._replan()
            elif not self.queue:
                self.record.completed = goal_reached(self.state, self.goal)
                if self.record.completed:
                    self._recovered()
                    break
                self.record.reason = "the plan ended without reaching the goal"
            else:
                action = self.queue.pop(0)
                try:
                    expected = apply(self.state, action)
                except InvalidPlanError:
                    self.stale = True  # the plan does not fit the world
                    continue
                self._execute(action, action.source, expected, self.off_cell)
        return self.record

    # -- planning --------------------------------------------------------------------------------

    def _plan(self) -> None:
        started = time.perf_counter()
        try:
            self.queue = self.feedback.plan(self._planned, start_of(self.world), self.state) if self.feedback \
                else self._planned(())
        finally:
            self.task_s += time.perf_counter() - started
        self.stale = False

    def _planned(self, constraints: Sequence[Blocked]) -> list[Action]:
        return list(plan_task(self.world.layout.grid, self.state, self.goal, planner=self.planner, rules=self.rules,
                              constraints=constraints).actions)

    def _no_plan(self, exc: NoPlanError) -> str:
        """Why the run ends without a plan; with constraints from motion, the planner proved none avoids them."""
        if not self.record.constraints or isinstance(exc, FeedbackEnded):
            return str(exc)
        shown = self.record.constraints[:SHOWN]
        more = f"; … {len(self.record.constraints)} in all (the run's constraints)" if self.record.constraints[SHOWN:] \
            else ""
        return f"no plan grounds under the constraints from motion: {'; '.join(map(str, shown))}{more}"

    def _replan(self) -> None:
        self.record.replans += 1
        try:
            self._plan()
        except NoPlanError as exc:
            self.record.no_grounded_plan = bool(self.record.constraints) and not isinstance(exc, FeedbackEnded)
            self.record.reason = f"replanning failed: {self._no_plan(exc)}"
        except DmptampError as exc:
            self.record.reason = f"replanning failed: {exc}"

    # -- observing -------------------------------------------------------------------------------

    def _compare(self, observation: Observation) -> None:
        """Before an action: a world that is not the believed one is noted and believed."""
        cubes, what = _differences(self.state, self.off_cell, observation)
        if cubes:
            self._note(cubes, f"before the next action: {what}")
            self.stale = True
        self.state, self.off_cell = observation.state, set(observation.elsewhere)

    def _note(self, cubes: tuple[str, ...], what: str) -> None:
        self.record.anomalies.append(Anomaly(len(self.record.actions), cubes, what))

    def _recovered(self) -> None:
        for anomaly in self.record.anomalies:
            anomaly.recovered = True

    # -- acting ----------------------------------------------------------------------------------

    def _put_back(self, cube: str) -> None:
        """Put a cube that lies on no cell back on the nearest free cell, or end the run."""
        pose = self.world.cube_poses()[cube]
        problem = unreachable(cube, pose, self.world.layout, self.world.criteria)
        if problem:
            self.record.reason = problem
            return
        free = [cell for cell, content in self.state.items() if content is None]
        away = [c for c in free if np.linalg.norm(self.world.layout.xy(c) - pose.pos[:2]) > MIN_MOVE] or free
        target = min(away, key=lambda cell: float(np.linalg.norm(self.world.layout.xy(cell) - pose.pos[:2])))
        expected = dict(self.state, **{target: cube})
        self._execute(Action("pickplace", (OFF_CELL, target, cube)), None, expected, self.off_cell - {cube})
        self.stale = True  # the plan was made without this cube

    def _execute(self, action: Action, source: str | None, expected: State, expected_off: set[str]) -> None:
        key = str(action)
        self.attempts[key] += 1
        poses = self.world.cube_poses()
        blocks = {name: pose.pos[:2] for name, pose in poses.items()}
        yaws = {name: pose.yaw_deg() for name, pose in poses.items()}
        try:
            grounded = self.grounder.ground(action, blocks, self.world.tcp, hand_yaw=self.world.hand_yaw,
                                            block_yaws=yaws, ahead=self.queue)   # a yaw that keeps them groundable
        except OutOfRangeError as exc:
            if source is not None and self.feedback and self.feedback.constrain(action, self.state, exc):
                self.record.feedback_iterations += 1   # refused as the cubes stand: plan again around it
                self.stale = True
                return
            entry = ActionRecord(action, False, False, f"refused: {exc}", self.task_s, 0.0)
            self._log(entry)
            self.record.reason = entry.failure
            return
        friction = self.disturbance.grasp_friction(action.cube) if self.disturbance else None
        step = len(self.record.actions) + 1
        move = grounded.pickplace(source, label=f"step {step}/{step + len(self.queue)}")
        report = self.world.execute_pickplace(move, pad_friction=friction,
                                              reactions=Reactions(self._retarget, self._detour))
        moved = self._taken_retarget()
        if moved is not None:   # the target was taken during the motion: the new plan's first place
            new_target, expected, expected_off = moved
            action = Action("pickplace", (action.args[0], new_target, action.cube))
        observation = self.world.observe()
        cubes, what = _differences(expected, expected_off, observation)
        ok = report.success and not cubes
        failure = None if ok else (report.failure or what)
        entry = ActionRecord(action, ok, ok and self.attempts[key] == 1, failure, self.task_s, report.wall_time,
                             grounded=grounded, touches=report.verdict.touches, tracking=report.tracking)
        self._log(entry)
        if ok:
            self.state, self.off_cell = expected, expected_off
            self._recovered()
        else:
            self._note(tuple(sorted({action.cube, *cubes})), f"{key}: {failure}")
            self.state, self.off_cell = observation.state, set(observation.elsewhere)
            self.stale = True
            if self.attempts[key] >= self.max_attempts:
                self.record.reason = f"{key} failed {self.max_attempts} times; last: {failure}"
        if self.disturbance and self.record.reason is None:
            self.disturbance.after_action(self.world, action.cube)

    def _retarget(self, cube: str, position: FloatArray, velocity: FloatArray, yaw: float,
                  duration: float) -> tuple[str, FloatArray] | None:
        """A replan while the hand carries `cube`, from the world as observed now.

        The plan starts with the cube in the hand (`plan_holding`, a warm search); its first place becomes the
        motion's new end, re-grounded from the hand's state (`Grounder.reground`).  The rest of the plan replaces
        the queue.
        """
        observation = self.world.observe()
        poses = self.world.cube_poses()
        rules = self.rules
        k = 0 if rules is None else min(range(len(rules.yaws)),
                                        key=lambda i: abs((yaw - rules.yaws[i] + 90) % 180 - 90))   # its grasp
        started = time.perf_counter()
        try:
            plan = plan_holding(self.world.layout.grid, observation.state, self.goal, cube, self.planner,
                                rules=self.rules, yaw=k)
            target = plan.actions[0].target
            motion = self.grounder.reground(position, velocity, target, {n: p.pos[:2] for n, p in poses.items()},
                                            cube=cube, yaw=yaw, duration=duration,
                                            block_yaws={n: p.yaw_deg() for n, p in poses.items()})
        except DmptampError as exc:
            self._note((cube,), f"replanning during the motion failed: {exc}")
            return None
        finally:
            self.task_s += time.perf_counter() - started
        self.record.replans += 1
        self.retargeted = (target, dict(observation.state, **{target: cube}), set(observation.elsewhere) - {cube})
        self.queue = list(plan.actions[1:])
        return target, motion.positions

    def _detour(self, request: DetourRequest) -> tuple[FloatArray, FloatArray] | None:
        """The rest of a pick or place from where the hand stands, around the obstacle at rest.

        It avoids the blocks as observed now (`Grounder.detour`); None where the policy finds no way (the hand
        waits).
        """
        poses = self.world.cube_poses()
        started = time.perf_counter()
        try:
            motion = self.grounder.detour(request, {n: p.pos[:2] for n, p in poses.items()},
                                          block_yaws={n: p.yaw_deg() for n, p in poses.items()})
        except DmptampError:
            return None
        finally:
            self.task_s += time.perf_counter() - started
        return motion.positions, motion.yaws

    def _taken_retarget(self) -> tuple[str, State, set[str]] | None:
        moved, self.retargeted = self.retargeted, None
        return moved

    def _log(self, entry: ActionRecord) -> None:
        self.task_s = 0.0
        self.record.actions.append(entry)
        if self.on_action:
            self.on_action(entry)


def unreachable(cube: str, pose: CubePose, layout: Layout, criteria: SuccessCriteria) -> str | None:
    """Why a cube lying on no cell cannot be put back, or None when it stands upright on the table."""
    if rests_on_table(pose, layout, criteria):
        return None
    if pose.pos[2] < 0:
        return f"{cube} is no longer on the table, and the goal needs it"
    x, y, z = pose.pos
    if pose.tilt_deg() >= criteria.max_tilt_deg:
        return f"{cube} lies tipped over ({pose.tilt_deg():.0f}°) at ({x:.3f}, {y:.3f}) m and cannot be grasped"
    return f"{cube} lies on something at ({x:.3f}, {y:.3f}) m (its centre {z * 1000:.0f} mm up) and cannot be grasped"


def _differences(expected: State, expected_off: set[str], observed: Observation) -> tuple[tuple[str, ...], str]:
    """The cubes not where `expected` has them, and a description: 'cube3 on no cell instead of cell16'."""
    want, got = cube_cells(expected), cube_cells(observed.state)
    cubes = sorted(set(want) | set(got) | expected_off | set(observed.elsewhere), key=cube_order)
    diffs = [(c, got.get(c, "no cell"), want.get(c, "no cell")) for c in cubes]
    diffs = [d for d in diffs if d[1] != d[2]]
    return tuple(c for c, _, _ in diffs), "; ".join(f"{c} on {is_} instead of {was}" for c, is_, was in diffs)

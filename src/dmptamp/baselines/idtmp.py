"""IDTMP-style task and motion planning: iterative deepening over an incremental SMT encoding, each
candidate plan refined action by action with RRT-Connect (Dantam et al. 2018, Alg. 1; thesis §1.2).

    k ← 0
    loop
        while the solver finds a plan a_1 … a_k of k actions (`smt.TaskEncoding.solve`):
            for i = 1 … k: pick and place paths for a_i (`rrt.RRTConnectPlanner`)
            all found: return the plan and its paths
            a_i failed: assert "not a_i in this situation" (`TaskEncoding.forbid`); search again
        k ← k + 1: the motion constraints are discarded with the goal's scope (`TaskEncoding.deepen`)

The situation of a failed pick is the symbolic state and where the hand comes from (the previous
action's target); of a failed place, the state alone.  One time limit bounds the whole call: Z3 checks
and motion queries get what is left of it, and a call that runs out reports itself unsolved.
Times are split as in thesis Fig. 3.7: task planning (building the encoding, Z3, feeding failures
back) and motion planning (every motion query, the failed ones included).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from dmptamp.baselines.rrt import MotionResult, RRTConnectPlanner, RRTSettings
from dmptamp.baselines.smt import TaskEncoding
from dmptamp.errors import InputError, PlannerTimeout
from dmptamp.task.rearrangement import Goal, apply
from dmptamp.task.strips import Action
from dmptamp.world.grid import Layout, State
from dmptamp.world.hands import GRASP_HEIGHT, grasp_pose, start_pose


class MotionPlanner(Protocol):
    """What the refinement needs (`rrt.RRTConnectPlanner`; tests substitute failing ones)."""

    def pick(self, state: State, cell: str, hand: np.ndarray, time_limit: float | None = None) -> MotionResult: ...

    def place(self, state: State, source: str, target: str, time_limit: float | None = None) -> MotionResult: ...


@dataclass(frozen=True)
class IDTMPSettings:
    time_limit: float = 60.0            # s for one planning call, task and motion planning together
    max_horizon: int | None = None      # give up after plans of this many actions (None: only the time limit)
    motion: RRTSettings = field(default_factory=RRTSettings)

    def __post_init__(self) -> None:
        if not self.time_limit > 0:
            raise InputError(f"the time limit must be positive, got {self.time_limit}")
        if self.max_horizon is not None and self.max_horizon < 0:
            raise InputError(f"the horizon bound must be 0 or more, got {self.max_horizon}")


@dataclass(frozen=True)
class RefinedAction:
    action: Action
    pick: MotionResult
    place: MotionResult


@dataclass(frozen=True)
class IDTMPResult:
    """A refined plan (when `solved`), the seconds spent, and how the search went."""

    solved: bool
    plan: tuple[RefinedAction, ...]
    task_s: float
    motion_s: float
    horizon: int                 # the last horizon searched
    candidates: int              # task plans the solver proposed
    motion_failures: int         # motion queries that found no path
    reason: str | None = None    # why an unsolved call stopped

    @property
    def actions(self) -> list[Action]:
        return [r.action for r in self.plan]

    @property
    def total_s(self) -> float:
        return self.task_s + self.motion_s


@dataclass(frozen=True)
class _Failure:
    step: int
    state: State
    action: Action
    hand_cell: str | None


def plan(layout: Layout, initial: State, goal: Goal, *, hand: np.ndarray | None = None,
         settings: IDTMPSettings | None = None, seed: int = 0, grasp_height: float = GRASP_HEIGHT,
         motion_planner: MotionPlanner | None = None) -> IDTMPResult:
    """Plan `initial` → `goal` with the hand starting at `hand` (default: `world.hands.start_pose`)."""
    settings = settings or IDTMPSettings()
    hand = start_pose(layout, initial, grasp_height) if hand is None else np.asarray(hand, float)
    planner = motion_planner or RRTConnectPlanner(layout, settings.motion, grasp_height=grasp_height, seed=seed)
    deadline = time.perf_counter() + settings.time_limit
    clock = _Clock()
    candidates = failures = 0

    def result(solved: bool, refined: tuple[RefinedAction, ...] = (), reason: str | None = None) -> IDTMPResult:
        return IDTMPResult(solved, refined, clock.seconds["task"], clock.seconds["motion"], encoding.horizon,
                           candidates, failures, reason)

    with clock.timing("task"):
        encoding = TaskEncoding(layout.grid, initial, goal)
    while True:
        while True:
            try:
                with clock.timing("task"):
                    actions = encoding.solve(timeout=deadline - time.perf_counter())
            except PlannerTimeout as exc:
                return result(False, reason=f"time limit of {settings.time_limit:g} s reached ({exc})")
            if actions is None:
                break
            candidates += 1
            with clock.timing("motion"):
                refined, failure = _refine(planner, layout, initial, actions, hand, grasp_height, deadline)
            failures += failure is not None
            if failure is None:
                return result(True, refined)
            if time.perf_counter() >= deadline:
                return result(False, reason=f"time limit of {settings.time_limit:g} s reached while refining "
                                            f"'{failure.action}'")
            with clock.timing("task"):
                encoding.forbid(failure.step, failure.state, failure.action, failure.hand_cell)
        if settings.max_horizon is not None and encoding.horizon >= settings.max_horizon:
            return result(False, reason=f"no refinable plan of up to {settings.max_horizon} actions")
        with clock.timing("task"):
            encoding.deepen()


def _refine(planner: MotionPlanner, layout: Layout, initial: State, actions: list[Action], hand: np.ndarray,
            grasp_height: float, deadline: float) -> tuple[tuple[RefinedAction, ...], _Failure | None]:
    """Paths for each action in turn, until one has none: the refined prefix and the failure."""
    state, refined = dict(initial), list[RefinedAction]()
    hand_cell: str | None = None
    for step, action in enumerate(actions):
        pick = planner.pick(state, action.source, hand, deadline - time.perf_counter())
        if not pick.solved:
            return tuple(refined), _Failure(step, state, action, hand_cell)
        place = planner.place(state, action.source, action.target, deadline - time.perf_counter())
        if not place.solved:
            return tuple(refined), _Failure(step, state, action, None)
        refined.append(RefinedAction(action, pick, place))
        state = apply(state, action)
        hand, hand_cell = grasp_pose(layout, action.target, grasp_height), action.target
    return tuple(refined), None


class _Clock:
    """Seconds spent per kind of work, "task" or "motion"."""

    def __init__(self) -> None:
        self.seconds = {"task": 0.0, "motion": 0.0}

    @contextmanager
    def timing(self, kind: str) -> Iterator[None]:
        started = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[kind] += time.perf_counter() - started

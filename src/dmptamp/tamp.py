"""The online loop of thesis Fig. 2.1: plan once, ground and execute each action, observe, replan.

    plan   ← Fast Downward(observed state, goal)
    for each action a of the plan:
        observe; if the world is not the state the plan expects (or a's preconditions fail): replan
        paths ← ground(a) (obstacles → policy → DMP, no search)
        execute the paths in the simulator
        observe the symbolic state; compare with a's expected effects
        match: go on.  mismatch: re-observe, replan from the observed state (an action is tried at most
        `max_attempts` times; then the run ends with the reason)

A run ends completed when the observed state satisfies the goal.  The record keeps, per action, the
situation given to the policy (r_c, r_L), the task-planning, motion-planning and execution times.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from dmptamp.errors import DmptampError, OutOfRangeError
from dmptamp.grounding import Grounder, GroundedAction
from dmptamp.sim.simulation import Simulation
from dmptamp.task.rearrangement import apply, plan_task
from dmptamp.task.strips import Action
from dmptamp.world.grid import State, cube_cells


@dataclass
class ActionRecord:
    action: str
    success: bool
    first_attempt: bool
    failure: str | None
    pick: dict
    place: dict
    task_s: float
    exec_s: float
    collision: bool = False
    grounded: GroundedAction | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        return {"action": self.action, "success": self.success, "first_attempt": self.first_attempt,
                "failure": self.failure, "pick": self.pick, "place": self.place,
                "task_s": self.task_s, "exec_s": self.exec_s}


@dataclass
class RunRecord:
    initial: State
    goal: State
    plan_length: int = 0
    replans: int = 0
    completed: bool = False
    reason: str | None = None
    actions: list[ActionRecord] = field(default_factory=list)


def goal_reached(state: State, goal: State) -> bool:
    return all(state.get(cell) == cube for cell, cube in goal.items() if cube is not None)


def _motion_json(grounded: GroundedAction | None, kind: str) -> dict:
    if grounded is None:
        return {"r_c": None, "r_L": None, "motion_s": None}
    m = getattr(grounded, kind)
    return {"r_c": round(m.r_c, 6), "r_L": round(m.r_L, 6), "motion_s": m.seconds, "corrections": m.corrections}


def run_task(
    sim: Simulation,
    grounder: Grounder,
    goal: State,
    planner: str = "fd",
    max_attempts: int = 3,
    on_action: Callable[[ActionRecord], None] | None = None,
) -> RunRecord:
    """Drive the simulator from its current state to `goal` (Fig. 2.1)."""
    grid = sim.layout.grid
    observation = sim.observe()
    record = RunRecord(initial=dict(observation.state), goal=dict(goal))
    state = observation.state
    attempts: Counter[str] = Counter()
    started = time.perf_counter()
    plan = plan_task(grid, state, goal, planner=planner)
    pending_task_s = time.perf_counter() - started
    record.plan_length = len(plan.actions)
    queue: list[Action] = list(plan.actions)

    def replan(observed: State) -> None:
        nonlocal queue, pending_task_s
        t = time.perf_counter()
        queue = list(plan_task(grid, observed, goal, planner=planner).actions)
        pending_task_s += time.perf_counter() - t
        record.replans += 1

    while queue:
        observation = sim.observe()
        if observation.elsewhere:
            record.reason = f"cubes left the grid: {', '.join(sorted(observation.elsewhere))}"
            return record
        if observation.state != state:  # the world changed between actions: believe what is observed
            state = observation.state
            replan(state)
            continue
        action = queue.pop(0)
        if state.get(action.source) != action.cube or state.get(action.target) is not None:
            replan(state)  # the plan does not fit the world
            continue
        attempts[str(action)] += 1
        blocks = {name: pose.pos[:2] for name, pose in sim.cube_poses().items()}
        try:
            grounded = grounder.ground(action, blocks, sim.tcp)
        except OutOfRangeError as exc:
            entry = ActionRecord(str(action), False, False, f"refused: {exc}", _motion_json(None, "pick"),
                                 _motion_json(None, "place"), pending_task_s, 0.0)
            record.actions.append(entry)
            record.reason = entry.failure
            if on_action:
                on_action(entry)
            return record
        report = sim.execute_pickplace(grounded.pick.positions, grounded.place.positions,
                                       action.cube, action.source, action.target)
        observation = sim.observe()
        expected = apply(state, action)
        ok = report.success and observation.state == expected and not observation.elsewhere
        failure = None if ok else (report.failure or _state_difference(expected, observation.state, observation.elsewhere))
        entry = ActionRecord(str(action), ok, ok and attempts[str(action)] == 1, failure,
                             _motion_json(grounded, "pick"), _motion_json(grounded, "place"),
                             pending_task_s, report.wall_time, collision=bool(report.outcome.touches),
                             grounded=grounded)
        pending_task_s = 0.0
        record.actions.append(entry)
        if on_action:
            on_action(entry)
        if ok:
            state = expected
            continue
        if attempts[str(action)] >= max_attempts:
            record.reason = f"{action} failed {max_attempts} times; last: {failure}"
            return record
        if observation.elsewhere:
            record.reason = f"cubes left the grid: {', '.join(sorted(observation.elsewhere))}"
            return record
        state = observation.state  # re-observe and replan from what is really there
        try:
            replan(state)
        except DmptampError as exc:
            record.reason = f"replanning failed: {exc}"
            return record
    record.completed = goal_reached(state, goal) and goal_reached(sim.observe().state, goal)
    if not record.completed and record.reason is None:
        record.reason = "the plan ended without reaching the goal"
    return record


def _state_difference(expected: State, observed: State, elsewhere: object) -> str:
    want, got = cube_cells(expected), cube_cells(observed)
    diffs = [f"{cube} on {got.get(cube, 'no cell')} instead of {cell}" for cube, cell in sorted(want.items())
             if got.get(cube) != cell]
    return "observed state differs: " + ("; ".join(diffs) if diffs else f"unexpected {elsewhere}")


def distinct_shapes(records: list[RunRecord]) -> Counter[tuple[float, float]]:
    """(r_c, r_L) pairs of all executed motions, r_c rounded to 0.01 as in thesis Fig. 3.8/3.9."""
    shapes: Counter[tuple[float, float]] = Counter()
    for run in records:
        for a in run.actions:
            for m in (a.pick, a.place):
                if m["r_c"] is not None:
                    shapes[(round(float(np.round(m["r_c"], 2)), 2), round(m["r_L"], 2))] += 1
    return shapes

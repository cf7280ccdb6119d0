"""The online loop of thesis Fig. 2.1 between stacks: plan, ground and execute each action, observe, replan.

    plan ← Fast Downward(observed stacks, the goal's on facts)   (`task.stacking.plan_stacks`)
           (no plan: the task is unsolvable and never attempted)
    loop:
        observe, and compare with what the loop believes:
          a block on no support   (fallen, tipped, off every place): a fault, detected; the run ends
                                  without success, whatever the goal's facts say
          any other difference    note it, believe the observation, replan
        the goal's facts hold: the run is complete
        a ← the plan's next action
        paths ← ground(a) between the stacks as observed (`grounding.stacks.StackGrounder`: obstacles →
          policy → DMP, no search); refused (beyond the policy's range): the run ends with the reason
        execute them; observe; compare with a's effect.  Match: go on.  Mismatch: note it, replan
        (an action is tried at most `max_attempts` times; then the run ends)

The loop sees the world through a `StackWorld` (`sim.StackSimulation` is one): its stacks, its blocks'
poses, the hand's TCP, and each action's report.  The record is the grid's (`tamp.records`), with
stacks and facts for the grid's cells.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Protocol

from dmptamp.arrays import FloatArray
from dmptamp.control.execution import PickPlace
from dmptamp.errors import NoPlanError, OutOfRangeError
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.io import JSONObject
from dmptamp.tamp.loop import LoopLimits
from dmptamp.tamp.records import ActionRecord, Anomaly
from dmptamp.task.stacking import apply_move, plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.observation import ActionReport, CubePose
from dmptamp.world.stack_observation import StackObservation, release_offset
from dmptamp.world.stacks import Stacks, StackTask


class StackWorld(Protocol):
    """What the loop between stacks needs of the world it acts in (`sim.StackSimulation` is one)."""

    @property
    def tcp(self) -> FloatArray: ...

    def cube_poses(self) -> dict[str, CubePose]: ...

    def observe_stacks(self) -> StackObservation: ...

    def execute_pickplace(self, move: PickPlace) -> ActionReport: ...


def stacks_json(stacks: Stacks) -> dict[str, list[str]]:
    """Stacks as the JSON writes them: place → its blocks, bottom to top."""
    return {place: list(tower) for place, tower in stacks.items()}


@dataclass
class StackRunRecord:
    """What one run of the loop between stacks did, action by action (the keys of `run --json`'s runs)."""

    initial: Stacks
    goal: tuple[str, ...]
    unsolvable: bool = False
    plan_length: int = 0
    replans: int = 0
    completed: bool = False
    reason: str | None = None
    final: Stacks = field(default_factory=dict)
    fallen: tuple[str, ...] = ()
    offsets: list[float] = field(default_factory=list)   # m: each executed block from its support's centre
    actions: list[ActionRecord] = field(default_factory=list)
    anomalies: list[Anomaly] = field(default_factory=list)

    def to_json(self) -> JSONObject:
        return {"initial": stacks_json(self.initial), "goal": list(self.goal), "unsolvable": self.unsolvable,
                "plan_length": self.plan_length, "replans": self.replans, "completed": self.completed,
                "reason": self.reason, "final": stacks_json(self.final), "fallen": list(self.fallen),
                "offsets_mm": [round(o * 1000, 3) for o in self.offsets],
                "actions": [a.to_json() for a in self.actions], "anomalies": [a.to_json() for a in self.anomalies]}


def run_stacks(world: StackWorld, grounder: StackGrounder, task: StackTask, *, planner: str = "fd",
               limits: LoopLimits | None = None) -> StackRunRecord:
    """Drive `world` from its stacks to `task`'s goal (module docstring)."""
    return _StackLoop(world, grounder, task, planner, limits or LoopLimits()).run()


class _StackLoop:
    def __init__(self, world: StackWorld, grounder: StackGrounder, task: StackTask, planner: str,
                 limits: LoopLimits) -> None:
        self.world, self.grounder, self.task, self.planner, self.limits = world, grounder, task, planner, limits
        seen = world.observe_stacks()
        self.state: Stacks = seen.stacks
        self.record = StackRunRecord(initial=dict(seen.stacks), goal=tuple(map(str, task.goal)))
        self.queue: list[Action] = []
        self.attempts: Counter[str] = Counter()
        self.task_s = 0.0

    def run(self) -> StackRunRecord:
        try:
            self._plan()
        except NoPlanError as exc:
            self.record.unsolvable, self.record.reason = True, str(exc)
            return self._end()
        self.record.plan_length = len(self.queue)
        while self.queue and len(self.record.actions) < self.limits.max_actions:
            action = self.queue.pop(0)
            self.attempts[str(action)] += 1
            if not self._act(action):
                return self._end()
        return self._end()

    def _plan(self) -> None:
        started = time.perf_counter()
        self.queue = list(plan_stacks(self.task, self.planner, initial=self.state).actions)
        self.task_s += time.perf_counter() - started

    def _act(self, action: Action) -> bool:
        """Ground, execute and observe one action; False when the run must end."""
        first = self.attempts[str(action)] == 1
        observed = {b: p.pos[:2] for b, p in self.world.cube_poses().items()}
        try:
            grounded = self.grounder.ground(action, self.state, self.world.tcp, observed=observed)
        except OutOfRangeError as exc:
            self._note(ActionRecord(action, False, first, str(exc), self.task_s, 0.0))
            self.record.reason = f"'{action}' refused: {exc}"
            return False
        step = f"{len(self.record.actions) + 1}"
        report = self.world.execute_pickplace(grounded.pickplace(action.source, label=step))
        self._note(ActionRecord(action, report.success, first, report.failure, self.task_s, report.wall_time,
                                grounded, report.verdict.touches, report.tracking))
        expected = apply_move(self.state, action)
        seen = self.world.observe_stacks()
        self.record.offsets.append(release_offset(self.grounder.scene, self.world.cube_poses(), action.cube,
                                                  action.target))
        if seen.fallen:
            self.record.fallen = seen.fallen
            self.record.anomalies.append(Anomaly(len(self.record.actions), seen.fallen, "fell"))
            self.record.reason = f"{', '.join(seen.fallen)} fell (after '{action}')"
            self.state = seen.stacks
            return False
        self.state = seen.stacks
        if seen.stacks != expected:
            self.record.anomalies.append(Anomaly(len(self.record.actions), (action.cube,), "unexpected stacks"))
            if self.attempts[str(action)] >= self.limits.max_attempts:
                self.record.reason = f"'{action}' failed {self.attempts[str(action)]} times"
                return False
            return self._replan()
        return True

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
        self.record.completed = not self.record.fallen and self.task.satisfied(seen.stacks)
        return self.record

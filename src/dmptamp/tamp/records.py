"""What a run of the online loop did, action by action (`RunRecord`, `ActionRecord`, `Anomaly`), and their JSON.

Their JSON is the keys of a run in `dmptamp run --json` (a public interface).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from dmptamp.grounding import GroundedAction, Motion
from dmptamp.io import JSONObject
from dmptamp.task.grid_constraints import Blocked
from dmptamp.task.strips import Action
from dmptamp.world.grid import AIR, State
from dmptamp.world.observation import Touch, Tracking


def motion_json(motion: Motion | None) -> JSONObject:
    """`pick` / `place` of an action's JSON: the situation asked for and the motion-planning time."""
    if motion is None:
        return {"r_c": None, "r_L": None, "motion_s": None, "corrections": None, "yaw": None}
    rise = {"rise_mm": round(motion.rise * 1000, 3)} if motion.rise > 0 else {}
    return {"r_c": round(motion.r_c, 6), "r_L": round(motion.r_L, 6), "motion_s": motion.seconds,
            "corrections": motion.corrections, "yaw": round(motion.yaw_end, 3), **rise}


def tracking_json(tracking: Tracking | None) -> JSONObject | None:
    """`tracking` of an action's JSON: the TCP's largest and median distance from its paths (mm); None: not executed."""
    return None if tracking is None else {"max_mm": round(tracking.max * 1000, 3),
                                          "median_mm": round(tracking.median * 1000, 3)}


@dataclass(frozen=True)
class ActionRecord:
    """One action of the online loop: executed, or refused before execution (`grounded` None)."""

    action: Action
    success: bool
    first_attempt: bool
    failure: str | None
    task_s: float                       # task planning charged to this action (the plans made since the last one)
    exec_s: float                       # wall-clock time of its execution
    grounded: GroundedAction | None = field(default=None, repr=False)
    touches: tuple[Touch, ...] = ()     # forbidden contacts during the action, first of each pair
    tracking: Tracking | None = field(default=None, repr=False)   # None: not executed

    @property
    def pick(self) -> Motion | None:
        """The grounded pick motion (to the grasp), or None where the action was refused."""
        return None if self.grounded is None else self.grounded.pick

    @property
    def place(self) -> Motion | None:
        """The grounded place motion (carrying the cube), or None where the action was refused."""
        return None if self.grounded is None else self.grounded.place

    @property
    def motion_s(self) -> float | None:
        """Motion planning of pick and place (None: refused)."""
        return None if self.grounded is None else self.grounded.seconds

    @property
    def collision(self) -> bool:
        """Whether the hand or the carried cube touched anything it must not touch."""
        return bool(self.touches)

    @property
    def contacts(self) -> list[str]:
        """What the hand or the carried block touched that it must not touch: cubes, or the table."""
        return list(dict.fromkeys(t.other for t in self.touches))

    def to_json(self) -> JSONObject:
        """The action as `dmptamp run --json` writes it (a public interface).

        Returns:
            A JSON object: ``action`` (its text), ``success``, ``first_attempt``, ``failure`` (None, or why),
                ``pick`` and ``place`` (`motion_json`: r_c, r_L, ``motion_s`` in s, ``corrections``, ``yaw`` in
                degrees, ``rise_mm`` where the motion rises), ``task_s`` and ``exec_s`` (s), ``tracking``
                (``max_mm``, ``median_mm``; None: not executed), ``collision`` and ``contacts``.
        """
        return {"action": str(self.action), "success": self.success, "first_attempt": self.first_attempt,
                "failure": self.failure, "pick": motion_json(self.pick), "place": motion_json(self.place),
                "task_s": self.task_s, "exec_s": self.exec_s, "tracking": tracking_json(self.tracking),
                "collision": self.collision, "contacts": self.contacts}


@dataclass
class Anomaly:
    """A difference between what the loop believed and what it observed."""

    action: int                 # how many actions had been executed when it was seen
    cubes: tuple[str, ...]      # the cubes involved
    what: str
    recovered: bool = False     # an action succeeded after it, or the goal was reached

    def to_json(self) -> JSONObject:
        """The anomaly as the run JSON writes it.

        Returns:
            A JSON object: ``action`` (how many actions had been executed when it was seen), ``cubes``, ``what``
                and ``recovered``.
        """
        return {"action": self.action, "cubes": list(self.cubes), "what": self.what, "recovered": self.recovered}


def cells_json(state: State) -> dict[str, str]:
    """A state as the JSON writes it: cell → cube, or "air"."""
    return {cell: cube if cube is not None else AIR for cell, cube in state.items()}


@dataclass
class RunRecord:
    """What one run of the online loop did, action by action."""

    initial: State
    goal: State
    unsolvable: bool = False        # no plan reaches the goal (with the grasps' requirements): nothing was tried
    plan_length: int = 0
    replans: int = 0
    completed: bool = False
    reason: str | None = None
    actions: list[ActionRecord] = field(default_factory=list)
    anomalies: list[Anomaly] = field(default_factory=list)
    constraints: list[Blocked] = field(default_factory=list)   # fed back from motion to the planner, in order
    feedback_iterations: int = 0     # rounds of feedback (a refusal ahead, a plan again), the whole run
    no_grounded_plan: bool = False   # the planner proved that no plan avoids the constraints

    def to_json(self) -> JSONObject:
        """The run as `dmptamp run --json` writes it (a public interface).

        Returns:
            A JSON object: ``initial`` and ``goal`` (cell → cube, or "air"), ``unsolvable``, ``plan_length``,
                ``replans``, ``completed``, ``reason`` (None, or why the run ended without the goal), ``actions``
                (`ActionRecord.to_json`, in order), ``anomalies`` (`Anomaly.to_json`), ``constraints`` (fed back
                from motion, `Blocked.to_json`), ``feedback_iterations`` and ``no_grounded_plan``.
        """
        return {"initial": cells_json(self.initial), "goal": cells_json(self.goal), "unsolvable": self.unsolvable,
                "plan_length": self.plan_length,
                "replans": self.replans, "completed": self.completed, "reason": self.reason,
                "actions": [a.to_json() for a in self.actions], "anomalies": [a.to_json() for a in self.anomalies],
                "constraints": [c.to_json() for c in self.constraints],
                "feedback_iterations": self.feedback_iterations, "no_grounded_plan": self.no_grounded_plan}


def distinct_shapes(records: list[RunRecord]) -> Counter[tuple[float, float]]:
    """(r_c, r_L) pairs of all executed motions, counted, r_c rounded to 0.01 as in thesis Fig. 3.8/3.9.

    Both are rounded from the six decimals the JSON records; a turn in place is no DMP shape and is left out.
    """
    shapes: Counter[tuple[float, float]] = Counter()
    for run in records:
        for a in run.actions:
            for m in (a.pick, a.place):
                if m is not None and m.kind != "turn":   # a turn in place is no DMP shape
                    shapes[(round(float(np.round(round(m.r_c, 6), 2)), 2), round(round(m.r_L, 6), 2))] += 1
    return shapes

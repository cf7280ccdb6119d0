"""What the loop between stacks (`tamp.stacking`) sees of the world it acts in, and what it records of a run.

`StackWorld` is the world (`sim.StackSimulation` is one): its blocks' poses and stacks, the hand's TCP and
yaw, a reach check of the robot's links above its hand, and each action's report.  `StackDisturbance` is
someone else acting on the towers (`sim.stack_faults`).  `StackRunRecord` is one run, action by action, as
`dmptamp run --json` writes it for towers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

from dmptamp.arrays import FloatArray
from dmptamp.control.execution import PickPlace
from dmptamp.io import JSONObject
from dmptamp.tamp.records import ActionRecord, Anomaly
from dmptamp.task.constraints import Forbidden
from dmptamp.world.observation import ActionReport, CubePose
from dmptamp.world.stack_observation import StackObservation
from dmptamp.world.stacks import Stacks


class StackWorld(Protocol):
    """What the loop between stacks needs of the world it acts in (`sim.StackSimulation` is one)."""

    @property
    def tcp(self) -> FloatArray:
        """Where the hand's tool-centre point is now, (x, y, z) in m."""
        ...

    @property
    def hand_yaw(self) -> float:
        """The hand's yaw about the vertical now (degrees; 0: jaws along Y)."""
        ...

    def cube_poses(self) -> dict[str, CubePose]:
        """Every block's current pose."""
        ...

    def observe_stacks(self) -> StackObservation:
        """The stacks the world shows now (place → blocks, bottom to top), and the blocks on no support."""
        ...

    def check_reach(self, move: PickPlace) -> None:
        """Raise `grounding.core.Refusal` when the robot's links above its hand would touch a block along `move`.

        Grounding models the hand alone; a floating hand has no links above it.
        """
        ...

    def execute_pickplace(self, move: PickPlace, *, pad_friction: float | None = None) -> ActionReport:
        """Carry out `move` and report how it went; `pad_friction` overrides the pads' friction (fault injection)."""
        ...


class StackDisturbance(Protocol):
    """Someone else acting on the towers while the robot works (`sim.stack_faults.StackFaultInjector`)."""

    def grasp_friction(self, cube: str) -> float | None:
        """An action on `cube` is about to be executed: the pads' friction for its grasp (None: unchanged)."""

    def after_action(self, sim: StackWorld, cube: str) -> None:
        """The action on `cube` is over and observed; the hand stands open until the next one."""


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
    offsets: list[float] = field(default_factory=list)   # m: each block placed from its support's centre
    actions: list[ActionRecord] = field(default_factory=list)
    anomalies: list[Anomaly] = field(default_factory=list)
    constraints: list[Forbidden] = field(default_factory=list)   # fed back from motion, in order
    feedback_iterations: int = 0   # rounds of feedback, all plans of the run
    no_grounded_plan: bool = False   # the planner proved that no plan avoids the constraints (or gave up)
    planning_s: float = 0.0        # s: planning and grounding ahead, the run's whole

    def to_json(self) -> JSONObject:
        """The run as `dmptamp run --json` writes it for towers (a public interface).

        Returns:
            A JSON object: ``initial`` and ``final`` (place → its blocks, bottom to top), ``goal`` (the `On` facts
                as PDDL text), ``unsolvable``, ``plan_length``, ``replans``, ``completed``, ``reason``, ``fallen``
                (the blocks off every support at the end), ``offsets_mm`` (each placed block from its support's
                centre, mm), ``actions`` and ``anomalies`` (as on the grid, `RunRecord.to_json`),
                ``constraints`` (fed back from motion, in order), ``feedback_iterations``, ``no_grounded_plan``
                and ``planning_s`` (s).
        """
        return {"initial": stacks_json(self.initial), "goal": list(self.goal), "unsolvable": self.unsolvable,
                "plan_length": self.plan_length, "replans": self.replans, "completed": self.completed,
                "reason": self.reason, "final": stacks_json(self.final), "fallen": list(self.fallen),
                "offsets_mm": [round(o * 1000, 3) for o in self.offsets],
                "actions": [a.to_json() for a in self.actions], "anomalies": [a.to_json() for a in self.anomalies],
                "constraints": [c.to_json() for c in self.constraints],
                "feedback_iterations": self.feedback_iterations, "no_grounded_plan": self.no_grounded_plan,
                "planning_s": round(self.planning_s, 6)}

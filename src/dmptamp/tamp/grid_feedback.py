"""The grid's task planner hears from the motion layer (thesis ch. 4, "limited connectivity").

    plan ← Fast Downward(state, goal, grasp rules, constraints)
    repeat (at most `LoopLimits.max_feedback` rounds, then the run ends before the hand moves):
        ground every action of the plan ahead, as its execution will (`Grounder.check_ahead`)
        all ground: execute the plan
        action k refused: its constraint (`task.grid_constraints.blocked`) from the state the plan leaves
            before k; plan again under every constraint (no plan: the run ends, `no_grounded_plan`)

A refusal is turned into a constraint where the geometry names its cause: the cubes in the way of a move
beyond r_c* (`Refusal.in_way`; a pick or place that grazed: every cube it sweeps), the neighbours the open
hand would touch in a grasp that no yaw fits (`GraspError.in_way`; unnamed: every occupied cell beside the
source and the target).  The same cube's moves from the same cell to the other free cells are grounded with
the refused one (`siblings`), and each of their refusals is a constraint too.  Grounding ahead sees the cubes a plan
moves on their cells' centres, execution where they stand (within a millimetre or so): a refusal ahead is a
constraint however close to r_c* it lies (the towers' loop leaves those to execution: planned towers stand
higher than built ones), and a refusal whose constraint is already known ends the check.  The check draws on
a copy of the grounder's random stream, so a plan that grounds is executed exactly as without feedback: the
thesis' experiments, whose plans all ground, are unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from dmptamp.errors import FeedbackEnded, GraspError, OutOfRangeError
from dmptamp.grounding import Grounder
from dmptamp.grounding.core import Refusal
from dmptamp.grounding.grounder import Pose
from dmptamp.tamp.records import RunRecord
from dmptamp.tamp.world import World
from dmptamp.task.grid_constraints import Blocked, blocked, neighbours
from dmptamp.task.rearrangement import apply
from dmptamp.task.strips import Action
from dmptamp.world.grasps import start_grasp
from dmptamp.world.grid import State

Planner = Callable[[Sequence[Blocked]], list[Action]]   # a plan from the loop's belief under the constraints


def start_of(world: World) -> Pose:
    """Where grounding a plan starts in `world`: as observed now."""
    return Pose.observed(world.cube_poses(), world.tcp, world.hand_yaw)


def start_planned(grounder: Grounder, state: State) -> Pose:
    """Where grounding a plan of a task starts: its cubes on their cells' centres, the hand at its start."""
    tcp, yaw = start_grasp(grounder.hand, grounder.layout, state, grounder.grasp_height)
    return Pose.planned(grounder.layout, state, tcp, yaw)


@dataclass
class GridFeedback:
    """Plans whose every action grounds (module docstring); the constraints go into the run's `record`."""

    grounder: Grounder
    record: RunRecord
    max_rounds: int

    def plan(self, planner: Planner, start: Pose, state: State) -> list[Action]:
        """A plan from `state` whose every action grounds from `start`; the hand moves on no other.

        Raises:
            NoPlanError: no plan reaches the goal under the constraints (the planner's proof); `FeedbackEnded`
                when none grounded within `max_rounds` rounds, or a refusal taught nothing new (the run ends
                before the hand moves; the record keeps the constraints).
        """
        rounds = 0
        while True:
            actions = planner(self.record.constraints)   # NoPlanError: none avoids the constraints
            if not self._refused(actions, start, state):
                return actions
            if rounds == self.max_rounds:
                raise FeedbackEnded(f"no plan grounds after {self.max_rounds} rounds of feedback from motion "
                                    "(LoopLimits.max_feedback)")
            rounds += 1
            self.record.feedback_iterations += 1

    def _refused(self, actions: list[Action], start: Pose, state: State) -> bool:
        """Ground `actions` ahead from `state` and `start`: whether one is refused, its constraints then learned
        (FeedbackEnded where it teaches nothing new)."""
        states = [state]
        for action in actions:
            states.append(apply(states[-1], action))
        refused = self.grounder.check_ahead(actions, start, siblings=lambda k: siblings(actions[k], states[k]))
        if refused is None:
            return False
        k, moves = refused
        if not [self.constrain(action, states[k], exc) for action, exc in moves][0]:
            raise FeedbackEnded(f"'{actions[k]}' is refused ({moves[0][1]}) and teaches the planner nothing new")
        return True

    def constrain(self, action: Action, state: State, exc: OutOfRangeError) -> bool:
        """Add the constraint of `action` refused in `state`; False where none is learned (module docstring)."""
        new = constraint_of(action, state, exc, self.grounder)
        if new is None or any(c.move == new.move and c.cells == new.cells for c in self.record.constraints):
            return False
        self.record.constraints.append(new)
        return True


def siblings(action: Action, state: State) -> list[Action]:
    """The same cube's moves from the same cell to every other free cell: where `action` is refused they often
    are too (a grasp the neighbours block), and grounding them now saves a round each."""
    source, target, cube = action.args
    return [Action("pickplace", (source, cell, cube)) for cell, content in state.items()
            if content is None and cell not in (source, target)]


def constraint_of(action: Action, state: State, exc: OutOfRangeError, grounder: Grounder) -> Blocked | None:
    """The constraint a refusal teaches, or None where the task planner can change nothing (a move of no length)."""
    if isinstance(exc, GraspError):   # the neighbours the open hand would touch; else every one beside
        beside = neighbours(grounder.layout.grid, [action.source, action.target])
        named = exc.in_way or tuple(cube for c in beside if (cube := state.get(c)) is not None)
        return blocked(action, state, named, str(exc))
    if isinstance(exc, Refusal):
        return blocked(action, state, exc.in_way, str(exc))
    return None

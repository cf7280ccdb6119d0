"""The incremental Z3 encoding of the baseline: shortest valid plans, motion constraints and their scope."""

import numpy as np
import pytest

from dmptamp.baselines.smt import TaskEncoding
from dmptamp.errors import InputError, PlannerTimeout
from dmptamp.task.grid_domain import domain
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import apply, grid_problem, min_moves
from dmptamp.task.strips import Action, validate_plan
from dmptamp.world.grid import GridSpec, random_task


def deepen_until_plan(encoding: TaskEncoding, max_horizon: int = 12) -> list[Action]:
    plan = encoding.solve()
    while plan is None:
        assert encoding.horizon < max_horizon, "no plan within the horizon bound"
        encoding.deepen()
        plan = encoding.solve()
    return plan


@pytest.mark.parametrize("rows, cols, cubes, seed", [(2, 2, 3, 0), (2, 2, 3, 1), (2, 3, 4, 2), (3, 3, 5, 3),
                                                     (3, 3, 8, 4), (3, 3, 8, 5)])
def test_random_task_plans_are_valid_and_shortest(rows, cols, cubes, seed):
    grid = GridSpec(rows, cols)
    initial, goal = random_task(grid, cubes, np.random.default_rng(seed))
    encoding = TaskEncoding(grid, initial, goal)
    plan = deepen_until_plan(encoding)
    validate_plan(domain(), grid_problem(grid, initial, goal), plan)
    assert len(plan) == encoding.horizon == min_moves(initial, goal)


@pytest.mark.parametrize("length", [1, 4, 7])
def test_a_task_of_known_length_is_solved_at_exactly_that_horizon(length):
    grid = GridSpec()
    initial, goal = task_of_length(grid, 8, length, np.random.default_rng(length))
    encoding = TaskEncoding(grid, initial, goal)
    answers = [encoding.solve()]
    while answers[-1] is None:
        encoding.deepen()
        answers.append(encoding.solve())
    assert len(answers) == length + 1 and all(a is None for a in answers[:-1])
    validate_plan(domain(), grid_problem(grid, initial, goal), answers[-1])


def test_a_reached_goal_needs_no_action():
    grid = GridSpec(2, 2)
    initial, _ = random_task(grid, 3, np.random.default_rng(0))
    assert TaskEncoding(grid, initial, initial).solve() == []


def test_a_partial_goal_leaves_other_cubes_free():
    grid = GridSpec()
    initial = {c: None for c in grid.cells} | {"cell11": "cube1", "cell12": "cube2"}
    plan = deepen_until_plan(TaskEncoding(grid, initial, {"cube1": "cell12"}))
    assert len(plan) == 2  # cube2 out of the way, then cube1 in
    state = initial
    for action in plan:
        state = apply(state, action)
    assert state["cell12"] == "cube1"


def test_a_goal_naming_an_unknown_cube_is_refused():
    grid = GridSpec(2, 2)
    initial = {c: None for c in grid.cells} | {"cell11": "cube1"}
    with pytest.raises(InputError, match="cube7"):
        TaskEncoding(grid, initial, {"cube7": "cell12"})


def test_motion_constraints_hold_until_the_horizon_grows():
    """Forbid the first action of every plan of the shortest horizon until none is left; one step
    more, the constraints are gone and the same shortest actions come back into play."""
    grid = GridSpec()
    initial = {c: None for c in grid.cells} | {"cell11": "cube1", "cell15": "cube2"}
    goal = {"cube1": "cell13"}
    encoding = TaskEncoding(grid, initial, goal)
    encoding.deepen()
    forbidden = []
    while (plan := encoding.solve()) is not None:
        assert plan[0] not in forbidden
        forbidden.append(plan[0])
        encoding.forbid(0, initial, plan[0])
    assert forbidden == [Action("pickplace", ("cell11", "cell13", "cube1"))]
    encoding.deepen()
    first_moves = set()
    while (plan := encoding.solve()) is not None and len(first_moves) < 50:
        first_moves.add(plan[0])
        encoding.forbid(0, initial, plan[0])
    assert forbidden[0] in first_moves  # allowed again at horizon 2 (then followed by a move of cube2)


def applicable(state):
    return [Action("pickplace", (src, dst, cube)) for src, cube in state.items() if cube is not None
            for dst, there in state.items() if there is None]


@pytest.mark.parametrize("hand_cell, solvable", [("cell14", True), ("cell13", False), (None, False)])
def test_a_failure_that_depends_on_the_hand_forbids_only_that_approach(hand_cell, solvable):
    """Pin the plan to [cube2 → cell14, cube1 → cell13, cube3 → cell15] (the hand then comes from cell13)
    and forbid its last action in that state: only a constraint for the hand coming from cell14 spares it."""
    grid = GridSpec()
    initial = {c: None for c in grid.cells} | {"cell11": "cube1", "cell12": "cube2", "cell16": "cube3"}
    goal = {"cube1": "cell13", "cube2": "cell14", "cube3": "cell15"}
    pinned = [Action("pickplace", ("cell12", "cell14", "cube2")), Action("pickplace", ("cell11", "cell13", "cube1")),
              Action("pickplace", ("cell16", "cell15", "cube3"))]
    encoding = TaskEncoding(grid, initial, goal)
    for _ in range(3):
        encoding.deepen()
    state = initial
    for step, keep in enumerate(pinned[:2]):
        for action in applicable(state):
            if action != keep:
                encoding.forbid(step, state, action)
        state = apply(state, keep)
    assert encoding.solve() == pinned
    encoding.forbid(2, state, pinned[2], hand_cell=hand_cell)
    assert (encoding.solve() == pinned) if solvable else encoding.solve() is None


def test_forbid_outside_the_horizon_is_an_error():
    grid = GridSpec(2, 2)
    initial, goal = random_task(grid, 3, np.random.default_rng(0))
    with pytest.raises(ValueError):
        TaskEncoding(grid, initial, goal).forbid(0, initial, Action("pickplace", ("cell11", "cell12", "cube1")))


def test_the_solver_stops_at_its_time_limit():
    grid = GridSpec()
    initial, goal = task_of_length(grid, 8, 10, np.random.default_rng(0))
    encoding = TaskEncoding(grid, initial, goal)
    for _ in range(9):
        encoding.deepen()
    with pytest.raises(PlannerTimeout):
        encoding.solve(timeout=0.001)
    with pytest.raises(PlannerTimeout):
        encoding.solve(timeout=0.0)

"""The grid domain: goals, `apply` against the STRIPS model, `min_moves` against breadth-first search."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmptamp.errors import InputError, InvalidPlanError, NoPlanError, PDDLError
from dmptamp.task import (
    Action,
    apply,
    check_plan,
    check_problem,
    domain,
    grid_problem,
    min_moves,
    parse_problem,
    problem_text,
)
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.strips import instantiate, successor
from dmptamp.world.grid import AIR, GridSpec, State, cube_cells, cube_name, random_task
from test_task_strips import APPENDIX_GOAL, APPENDIX_INITIAL, APPENDIX_PLAN

GRID = GridSpec(3, 3)


def atoms(state: State) -> frozenset:
    return frozenset(("on", cell, cube or AIR) for cell, cube in state.items())


@st.composite
def state_and_action(draw):
    rows, cols = draw(st.integers(1, 3)), draw(st.integers(2, 3))
    grid = GridSpec(rows, cols)
    n = draw(st.integers(1, grid.n_cells - 1))
    initial, _ = random_task(grid, n, np.random.default_rng(draw(st.integers(0, 2**32 - 1))))
    cells = st.sampled_from(grid.cells)
    cube = draw(st.sampled_from([cube_name(i) for i in range(1, n + 1)]))
    source = draw(st.one_of(st.just(cube_cells(initial)[cube]), cells))  # applicable often enough
    return grid, initial, Action("pickplace", (source, draw(cells), cube))


@settings(max_examples=200, deadline=None)
@given(state_and_action())
def test_apply_is_the_strips_successor(case):
    grid, state, action = case
    problem = grid_problem(grid, state, {})
    instantiated = instantiate(domain(), problem, action)
    applicable = instantiated.precondition <= problem.init
    if applicable:
        assert atoms(apply(state, action)) == successor(problem.init, instantiated)
    else:
        with pytest.raises(InvalidPlanError):
            apply(state, action)


def test_check_plan_runs_the_appendix_plan():
    plan = [Action.parse(line) for line in APPENDIX_PLAN]
    assert check_plan(GRID, APPENDIX_INITIAL, APPENDIX_GOAL, plan) == APPENDIX_GOAL
    with pytest.raises(InvalidPlanError, match="step 2: 'pickplace cell14 cell12 cube1'.*cell12 is not an empty cell"):
        check_plan(GRID, APPENDIX_INITIAL, APPENDIX_GOAL, [plan[0], plan[2]])
    with pytest.raises(PDDLError, match="unknown action 'slide'"):
        apply(APPENDIX_INITIAL, Action("slide", ("cell11", "cell19", "cube3")))


def shortest_plan_by_bfs(initial: State, goal: State) -> int:
    """Breadth-first search over grid states with `apply`: the independent count of optimal length."""
    key = lambda s: tuple(sorted((c, x or "") for c, x in s.items()))  # noqa: E731
    frontier, seen = deque([(initial, 0)]), {key(initial)}
    while frontier:
        state, depth = frontier.popleft()
        if state == goal:
            return depth
        for source, cube in state.items():
            for target, there in state.items():
                if cube is not None and there is None:
                    nxt = apply(state, Action("pickplace", (source, target, cube)))
                    if key(nxt) not in seen:
                        seen.add(key(nxt))
                        frontier.append((nxt, depth + 1))
    raise AssertionError("unreachable")


@pytest.mark.parametrize("rows, cols, cubes", [(2, 2, 3), (2, 3, 4), (2, 3, 5), (1, 4, 2)])
def test_min_moves_matches_breadth_first_search(rows, cols, cubes):
    grid = GridSpec(rows, cols)
    rng = np.random.default_rng(rows * 10 + cubes)
    for _ in range(6):
        initial, goal = random_task(grid, cubes, rng)
        assert min_moves(initial, goal) == shortest_plan_by_bfs(initial, goal)


def test_min_moves_of_the_appendix_task_is_ten():
    # All 8 cubes are misplaced, in two cycles: cell11 → cell13 → cell18 → cell11 (cube3, cube2, cube4) and
    # cell12 → cell17 → cell15 → cell16 → cell14 → cell12 (cube8, cube7, cube5, cube6, cube1): 8 + 2 = 10,
    # the length of the thesis' plan, which is therefore optimal.
    assert min_moves(APPENDIX_INITIAL, APPENDIX_GOAL) == 10


def test_min_moves_refuses_a_full_grid():
    full = {cell: cube_name(k) for k, cell in enumerate(GridSpec(1, 2).cells, start=1)}
    with pytest.raises(NoPlanError, match="every cell is full"):
        min_moves(full, {"cell11": "cube2", "cell12": "cube1"})


@pytest.mark.parametrize("goal, message", [
    ({"cube1": "cell11", "cube2": "cell11"}, "puts both cube1 and cube2 on cell11"),
    ({**APPENDIX_GOAL, "cell19": "cube3"}, "cubes placed in two cells at once: cube3"),
    ({"cube9": "cell11"}, "names cube9, which is not on the grid"),
    ({"cube1": "cell99"}, "unknown cell 'cell99'"),
    ({**APPENDIX_GOAL, "cell13": None}, "leaves out cube3"),
])
def test_inconsistent_goal_is_an_input_error(goal, message):
    with pytest.raises(InputError, match=message):
        problem_text(GRID, APPENDIX_INITIAL, goal)


def test_partial_goal_constrains_only_its_cubes():
    problem = grid_problem(GRID, APPENDIX_INITIAL, {"cube3": "cell19"})
    assert problem.goal == (("on", "cell19", "cube3"),)


PROBLEM_HEAD = "(define (problem p) (:domain grid-rearrangement)\n (:objects cell11 cell12 - cell cube1 cube2 - cube)\n"


@pytest.mark.parametrize("body, message", [
    (" (:init (on cell11 cube1) (on cell12 air))\n (:goal (and (on cell12 cube1)\n (on cell12 cube2))))",
     "p.pddl:5: the goal puts both cube1 and cube2 on cell12"),
    (" (:init (on cell11 cube1) (on cell12 air))\n (:goal (and (on cell11 cube1)\n (on cell12 cube1))))",
     "p.pddl:5: the goal puts cube1 on both cell11 and cell12"),
    (" (:init (on cell11 cube1)\n (on cell11 cube2))\n (:goal (and)))",
     "p.pddl:4: the initial state puts both cube1 and cube2"),
])
def test_check_problem_finds_contradictions_with_their_line(body, message):
    problem = parse_problem(PROBLEM_HEAD + body, domain(), "p.pddl")
    with pytest.raises(PDDLError, match=message):
        check_problem(domain(), problem)


def test_task_of_length_has_exactly_that_shortest_plan():
    rng = np.random.default_rng(0)
    for length in range(1, 11):
        initial, goal = task_of_length(GridSpec(), 8, length, rng)
        assert min_moves(initial, goal) == length
    big = GridSpec(5, 5)
    assert min_moves(*task_of_length(big, 24, 36, rng)) == 36
    with pytest.raises(InputError):
        task_of_length(GridSpec(), 2, 10, rng)

"""Grid tasks in SAS form: the split (pick/place) encoding and Table 3.1's, their sizes, the same optimal
plan lengths, the translation back to pickplace, and the fast path for PDDL files of the grid domain."""

from __future__ import annotations

import numpy as np
import pytest

import dmptamp.task.fast_downward as fast_downward
from dmptamp.errors import InputError, InvalidPlanError
from dmptamp.task import (
    check_plan,
    domain_text,
    grid_problem,
    is_grid_domain,
    min_moves,
    parse_domain,
    parse_problem,
    plan_task,
    solve_problem,
)
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import goal_conditions
from dmptamp.task.sas import SMALL_TASK, encoding_for, pickplace_steps, task_sas
from dmptamp.task.strips import Action
from dmptamp.world.grid import GridSpec, random_task
from test_task_pddl import ipc_task


def operators(sas: str) -> list[str]:
    lines = sas.splitlines()
    return [lines[i + 1] for i, line in enumerate(lines) if line == "begin_operator"]


@pytest.mark.parametrize("rows, cols, cubes", [(3, 3, 8), (5, 5, 24), (10, 10, 60)])
def test_the_split_task_grows_with_cells_times_cubes(rows, cols, cubes):
    grid = GridSpec(rows, cols)
    initial, goal = random_task(grid, cubes, np.random.default_rng(0))
    conditions = goal_conditions(grid, initial, goal)
    split = operators(task_sas(grid.cells, initial, conditions, encoding="split"))
    assert len(split) == 2 * grid.n_cells * cubes
    assert {op.split()[0] for op in split} == {"pick", "place"}
    if grid.n_cells <= 25:   # Table 3.1's own grows with cells² × cubes
        table = operators(task_sas(grid.cells, initial, conditions, encoding="pickplace"))
        assert len(table) == grid.n_cells * (grid.n_cells - 1) * cubes


def test_auto_keeps_table_3_1_on_the_thesis_grid_and_splits_above():
    assert encoding_for(9, 8) == "pickplace" and 9 * 8 * 8 <= SMALL_TASK
    assert encoding_for(16, 15) == "split" and encoding_for(100, 99) == "split"
    assert encoding_for(100, 99, "pickplace") == "pickplace" and encoding_for(9, 8, "split") == "split"
    with pytest.raises(InputError, match="unknown encoding 'lifted'"):
        encoding_for(9, 8, "lifted")


@pytest.mark.parametrize("length", [1, 4, 7, 10])
def test_both_encodings_give_shortest_plans_on_3x3(length):
    grid, rng = GridSpec(3, 3), np.random.default_rng(length)
    for _ in range(3):
        initial, goal = task_of_length(grid, 8, length, rng)
        for encoding in ("split", "pickplace"):
            plan = plan_task(grid, initial, goal, "fd", encoding=encoding).actions
            assert len(plan) == length == min_moves(initial, goal)
            check_plan(grid, initial, goal, plan)


@pytest.mark.parametrize("planner", ["fd", "fd-lama"])
def test_split_plans_are_valid_pickplace_plans_on_larger_grids(planner):
    grid = GridSpec(4, 5)
    initial, goal = random_task(grid, 12, np.random.default_rng(7))
    plan = plan_task(grid, initial, goal, planner, encoding="split").actions
    assert all(a.name == "pickplace" for a in plan)
    check_plan(grid, initial, goal, plan)
    assert len(plan) >= min_moves(initial, goal) and (planner == "fd-lama" or len(plan) == min_moves(initial, goal))


def test_a_partial_goal_with_the_split_encoding():
    grid = GridSpec(4, 4)
    initial, _ = random_task(grid, 10, np.random.default_rng(1))
    cube = next(c for c in initial.values() if c is not None)
    target = next(cell for cell, c in initial.items() if c is None)
    plan = plan_task(grid, initial, {cube: target}, "fd", encoding="split").actions
    assert [str(a) for a in plan] == [f"pickplace {next(c for c, x in initial.items() if x == cube)} {target} {cube}"]


def test_picks_and_places_become_pickplace_actions():
    steps = [Action.parse(s) for s in ("pick cell11 cube1", "place cell13 cube1", "pick cell12 cube2",
                                       "place cell12 cube2", "pick cell12 cube2", "place cell11 cube2")]
    joined = [str(a) for a in pickplace_steps(steps)]
    assert joined == ["pickplace cell11 cell13 cube1", "pickplace cell12 cell11 cube2"]
    with pytest.raises(InvalidPlanError, match="odd number"):
        pickplace_steps(steps[:3])
    with pytest.raises(InvalidPlanError, match="not a pick and a place of one cube"):
        pickplace_steps([steps[0], Action.parse("place cell13 cube2")])
    assert pickplace_steps(steps[:2], encoding="pickplace") == steps[:2]


def grid_files(name: str = "grid-rearrangement", rename: dict[str, str] | None = None):
    text = domain_text().replace("(domain grid-rearrangement)", f"(domain {name})")
    for old, new in (rename or {}).items():
        text = text.replace(old, new)
    grid = GridSpec(3, 3)
    initial, goal = task_of_length(grid, 8, 10, np.random.default_rng(3))
    domain = parse_domain(text, "d.pddl")
    problem_text = grid_problem(grid, initial, goal, "p").text.replace("grid-rearrangement", name)
    return domain, parse_problem(problem_text, domain, "p.pddl")


@pytest.fixture
def no_translator(monkeypatch):
    def refuse(*_):
        raise AssertionError("the translator was asked")
    monkeypatch.setattr(fast_downward, "_translate", refuse)


@pytest.mark.parametrize("name, rename", [("grid-rearrangement", None), ("my-grid", {"?from": "?a", "?to": "?b"})])
def test_grid_domain_files_take_the_fast_path(no_translator, name, rename):
    domain, problem = grid_files(name, rename)
    assert is_grid_domain(domain)
    plan = solve_problem(domain, problem, "fd").actions
    assert len(plan) == 10


def test_other_domains_go_through_the_translator(no_translator):
    repeated = ":precondition (and (on ?to air) (on ?to air)"
    changed, problem = grid_files(rename={":precondition (and (on ?to air)": repeated})
    assert is_grid_domain(changed)   # a repeated atom is the same precondition
    other, problem = grid_files(rename={"(on ?from air) (on ?to ?cube)": "(on ?from air)"})   # no cube arrives
    assert not is_grid_domain(other)
    with pytest.raises(AssertionError, match="the translator was asked"):
        solve_problem(other, problem, "fd")
    with pytest.raises(AssertionError, match="the translator was asked"):
        solve_problem(*ipc_task("satellite", "problem.pddl"), "fd")


def test_the_thesis_untyped_table_3_1_takes_the_fast_path(no_translator):
    """Table 3.1 as the thesis prints it (no types; cells are what the init puts things on), and a problem
    without types: the SAS path, the same optimal plan, validated against that domain."""
    from dmptamp.task.grid_domain import TABLE_3_1_UNTYPED

    grid = GridSpec(3, 3)
    initial, goal = task_of_length(grid, 8, 10, np.random.default_rng(3))
    domain = parse_domain(TABLE_3_1_UNTYPED.replace("table-3-1", "thesis"), "d.pddl")
    objects = " ".join([*grid.cells, *sorted(c for c in initial.values() if c)])
    init = " ".join(f"(on {cell} {cube or 'air'})" for cell, cube in initial.items())
    wanted = " ".join(f"(on {cell} {cube})" for cell, cube in goal.items() if cube)
    problem = parse_problem(f"(define (problem p) (:domain thesis) (:objects {objects}) (:init {init}) "
                            f"(:goal (and {wanted})))", domain, "p.pddl")
    assert is_grid_domain(domain)
    assert len(solve_problem(domain, problem, "fd").actions) == 10

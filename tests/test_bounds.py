"""The closed-form lower bound of grid tasks (`task.bounds`): exact against A* + LM-cut on partial goals, and
the proof that lets ``fd`` take the closed form's plan, or LAMA's, on grids larger than the thesis'."""

from __future__ import annotations

import numpy as np
import pytest

import dmptamp.task.rearrangement as rearrangement
from dmptamp.task.bounds import moves_lower_bound
from dmptamp.task.rearrangement import goal_conditions, plan_task
from dmptamp.world.grid import AIR, GridSpec, random_task


def test_swaps_cycles_chains_and_blockers_count_as_the_docstring_says():
    state = {"a": "x", "b": "y", "c": None, "d": "z", "e": "w", "f": None}
    assert moves_lower_bound(state, {"a": "y", "b": "x"}) == 3               # a swap: two cubes, one cycle
    assert moves_lower_bound(state, {"a": "y", "b": "z", "d": "x"}) == 4      # a 3-cycle
    assert moves_lower_bound(state, {"c": "x", "a": "y", "b": "z"}) == 3      # a chain into the free cell c
    assert moves_lower_bound(state, {"d": "x"}) == 2                          # z, with no goal, is in the way
    assert moves_lower_bound(state, {"e": AIR}) == 1 and moves_lower_bound(state, {"a": "x"}) == 0


@pytest.mark.parametrize("seed", range(6))
def test_the_bound_is_the_optimum_of_partial_goals(seed):
    """Random 3×3 tasks whose goal names only some cells (some of them air): A* + LM-cut's optimal plans are as
    long as the closed form."""
    grid = GridSpec(rows=3, cols=3)
    rng = np.random.default_rng(seed)
    initial, goal = random_task(grid, 6, rng)
    kept = [c for c in grid.cells if rng.random() < 0.6]
    partial = {c: goal[c] for c in kept} or {grid.cells[0]: goal[grid.cells[0]]}
    conditions = goal_conditions(grid, initial, partial)
    assert len(plan_task(grid, initial, partial, "fd").actions) == moves_lower_bound(initial, conditions)


def _searches(monkeypatch) -> list[str]:
    """The planner of every search `plan_task` asks Fast Downward for, from now on."""
    calls: list[str] = []
    solve = rearrangement.solve_sas
    monkeypatch.setattr(rearrangement, "solve_sas", lambda *a, **k: calls.append(a[2]) or solve(*a, **k))
    return calls


@pytest.mark.parametrize("seed", range(3))
def test_fd_on_a_larger_grid_takes_the_closed_forms_plan_as_long_as_a_stars(seed, monkeypatch):
    grid = GridSpec(rows=4, cols=4)
    initial, goal = random_task(grid, 14, np.random.default_rng(seed))
    calls = _searches(monkeypatch)
    built = plan_task(grid, initial, goal, "fd")
    assert calls == [] and built.planner == "closed-form"   # no search at all
    assert len(built.actions) == moves_lower_bound(initial, goal_conditions(grid, initial, goal))
    monkeypatch.setattr(rearrangement, "THESIS_CELLS", 16)     # the same task by A* + LM-cut alone
    assert len(plan_task(grid, initial, goal, "fd").actions) == len(built.actions) and calls == ["fd"]


@pytest.mark.parametrize("seed", range(2))
def test_where_the_closed_form_has_no_plan_fd_takes_lamas_where_it_meets_the_bound(seed, monkeypatch):
    grid = GridSpec(rows=4, cols=4)
    initial, goal = random_task(grid, 14, np.random.default_rng(seed))
    calls = _searches(monkeypatch)
    monkeypatch.setattr(rearrangement, "closed_form_plan", lambda *a: None)   # as where no cell is left for it
    proven = plan_task(grid, initial, goal, "fd")
    assert calls == ["fd-lama"] and proven.planner == "fd"   # no A* search was needed
    assert len(proven.actions) == moves_lower_bound(initial, goal_conditions(grid, initial, goal))


def test_where_lamas_plan_would_miss_the_bound_fd_searches_nothing(monkeypatch):
    """5×5, 24 cubes, seed 1: LAMA's plan has 28 actions, the bound 26; A* + LM-cut alone took 22 s to prove 26
    (`python -m benchmarks bound`). The closed form's plan meets the bound: optimal, no search."""
    grid = GridSpec(rows=5, cols=5)
    initial, goal = random_task(grid, 24, np.random.default_rng(1))
    calls = _searches(monkeypatch)
    result = plan_task(grid, initial, goal, "fd")
    assert calls == [] and result.planner == "closed-form" and len(result.actions) == 26


def test_a_grid_pddl_file_of_a_larger_grid_takes_the_same_way(monkeypatch):
    """`plan DOMAIN PROBLEM` with `fd` on a 4×4 grid file: the closed form's plan, validated against the file's
    own domain (A* + LM-cut took seconds on such files before)."""
    from dmptamp.task.grid_domain import domain_text
    from dmptamp.task.pddl import parse_domain, parse_problem

    grid = GridSpec(rows=4, cols=4)
    initial, goal = random_task(grid, 14, np.random.default_rng(2))
    task_domain = parse_domain(domain_text())
    problem = parse_problem(rearrangement.problem_text(grid, initial, goal), task_domain)
    calls = _searches(monkeypatch)
    result = rearrangement.solve_problem(task_domain, problem, "fd")
    assert calls == [] and result.planner == "closed-form"
    assert len(result.actions) == moves_lower_bound(initial, goal_conditions(grid, initial, goal))


def test_closed_form_without_its_plan_goes_to_a_star_at_once_and_fd_asks_lama_first(monkeypatch):
    """4×4, 15 cubes, the one free cell wanted as air while cube2 wants cube1's cell: the construction has no
    cell to put cube1 on (A* finds 3 moves through the cells the goal names); `closed-form` then searches with
    A* + LM-cut alone, `fd` asks LAMA first (its plan of 3 misses the bound of 2)."""
    grid = GridSpec(rows=4, cols=4)
    initial = {c: f"cube{i + 1}" for i, c in enumerate(grid.cells[:-1])} | {grid.cells[-1]: None}
    goal = {grid.cells[0]: "cube2", grid.cells[-1]: None}
    calls = _searches(monkeypatch)
    assert plan_task(grid, initial, goal, "closed-form").planner == "fd" and calls == ["fd"]
    calls.clear()
    assert len(plan_task(grid, initial, goal, "fd").actions) == 3 and calls == ["fd-lama", "fd"]


def test_the_thesis_grid_keeps_a_star_and_lm_cut(monkeypatch):
    grid = GridSpec(rows=3, cols=3)
    initial, goal = random_task(grid, 8, np.random.default_rng(0))
    calls = _searches(monkeypatch)
    plan_task(grid, initial, goal, "fd")
    assert calls == ["fd"]


def test_a_plan_of_lamas_longer_than_the_bound_goes_to_a_star(monkeypatch):
    """Where LAMA's plan does not meet the bound and the closed form has none, nothing proves a plan optimal: A* +
    LM-cut plans (the bound made one lower here, as for the tasks whose first LAMA plan is longer, e.g. 28
    against 26 on 5×5; the closed form made to find none, as where the table leaves it no free cell)."""
    grid = GridSpec(rows=4, cols=4)
    initial, goal = random_task(grid, 14, np.random.default_rng(0))
    calls = _searches(monkeypatch)
    monkeypatch.setattr(rearrangement, "moves_lower_bound", lambda *a: moves_lower_bound(*a) - 1)
    monkeypatch.setattr(rearrangement, "closed_form_plan", lambda *a: None)
    assert plan_task(grid, initial, goal, "fd").planner == "fd"
    assert calls == ["fd-lama", "fd"]

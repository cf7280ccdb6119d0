"""The closed form's plans (`task.closed_form`): as long as A* + LM-cut's and the bound on random tasks, whole
and partial goals; deterministic; and Fast Downward's plan wherever the construction does not apply."""

from __future__ import annotations

import json

import numpy as np
import pytest

import dmptamp.task.rearrangement as rearrangement
from dmptamp.errors import NoPlanError
from dmptamp.task.bounds import moves_lower_bound
from dmptamp.task.closed_form import closed_form_plan
from dmptamp.task.rearrangement import check_plan, goal_conditions, plan_task
from dmptamp.task.strips import Action
from dmptamp.world.grasps import grasp_rules
from dmptamp.world.grid import AIR, CubeSize, GridSpec, random_task
from dmptamp.world.hands import GripperGeometry


@pytest.mark.parametrize("seed", range(8))
def test_plans_are_as_long_as_a_star_on_the_thesis_grid(seed):
    grid = GridSpec(3, 3)
    rng = np.random.default_rng(seed)
    initial, goal = random_task(grid, int(rng.integers(2, 9)), rng)
    built = plan_task(grid, initial, goal, "closed-form")
    assert built.planner == "closed-form"
    assert len(built.actions) == len(plan_task(grid, initial, goal, "fd").actions)
    check_plan(grid, initial, goal, built.actions)


@pytest.mark.parametrize("seed", range(6))
def test_partial_goals_with_air_meet_the_bound_and_a_star(seed):
    grid = GridSpec(3, 3)
    rng = np.random.default_rng(100 + seed)
    initial, goal = random_task(grid, 6, rng)
    partial = {c: goal[c] for c in grid.cells if rng.random() < 0.6} or {grid.cells[0]: goal[grid.cells[0]]}
    conditions = goal_conditions(grid, initial, partial)
    built = closed_form_plan(initial, conditions)
    assert built is not None and len(built) == moves_lower_bound(initial, conditions)
    assert len(built) == len(plan_task(grid, initial, partial, "fd").actions)
    check_plan(grid, initial, partial, built)


def test_a_swap_goes_through_a_free_cell_and_cubes_in_the_way_to_cells_the_goal_leaves_free():
    state = {"a": "c1", "b": "c2", "c": None, "d": "c3", "e": None}
    assert closed_form_plan(state, {"a": "c2", "b": "c1"}) == [
        Action.parse(s) for s in ("pickplace a c c1", "pickplace b a c2", "pickplace c b c1")]
    # d must leave (its cell must hold air) and c must stay free: d goes to e, which the goal does not name
    assert closed_form_plan(state, {"d": AIR, "c": AIR}) == [Action.parse("pickplace d e c3")]


def test_where_no_cell_is_left_for_the_construction_fast_downward_plans(monkeypatch):
    """cube1 must leave cell11 for cube2, and the only free cell must end as air: the bound's two moves cannot be
    made (the construction: None); Fast Downward's plan parks cube1 there for a while: three."""
    grid = GridSpec(1, 3)
    initial = {"cell11": "cube1", "cell12": "cube2", "cell13": None}
    goal = {"cell11": "cube2", "cell13": None}
    assert closed_form_plan(initial, goal_conditions(grid, initial, goal)) is None
    calls: list[str] = []
    solve = rearrangement.solve_sas
    monkeypatch.setattr(rearrangement, "solve_sas", lambda *a, **k: calls.append(a[2]) or solve(*a, **k))
    result = plan_task(grid, initial, goal, "closed-form")
    assert result.planner == "fd" and calls == ["fd"] and len(result.actions) == 3


def test_the_same_task_gives_the_same_plan_and_ten_by_ten_plans_at_once():
    grid = GridSpec(10, 10)
    initial, goal = random_task(grid, 99, np.random.default_rng(3))
    first = plan_task(grid, initial, goal, "closed-form")
    assert first.actions == plan_task(grid, initial, goal, "closed-form").actions
    assert len(first.actions) == moves_lower_bound(initial, goal_conditions(grid, initial, goal))


def test_grasp_requirements_go_to_fast_downward():
    grid = GridSpec(v_x=0.065, v_y=0.065)
    rules = grasp_rules(GripperGeometry(), grid, CubeSize(), 0.02, margin=0.003)
    initial, goal = random_task(grid, 5, np.random.default_rng(1))
    result = plan_task(grid, initial, goal, "closed-form", rules=rules)
    assert result.planner == "fd"


def test_the_command_line_plans_by_the_closed_form_and_fd_plans_towers_for_it(tmp_path, capsys):
    from dmptamp.cli import main

    out = tmp_path / "plan.json"
    assert main(["plan", "--random", "--rows", "10", "--cols", "10", "--cubes", "99", "--seed", "1",
                 "--planner", "closed-form", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["planner"] == "closed-form" and data["length"] == len(data["plan"]) == 103
    assert main(["plan", "--task", "examples/blocksworld/bw-04.pddl", "--planner", "closed-form", "--json",
                 str(out)]) == 0
    assert json.loads(out.read_text())["planner"] == "fd"   # the closed form is the grid's: fd plans towers
    assert main(["plan", "--random", "--planner", "closed-form", "--time-limit", "-1"]) == 2   # checked as for fd
    assert "the time limit must be a positive number" in capsys.readouterr().err


@pytest.mark.parametrize("initial, goal, bound", [
    # cube1 and cube2 are wanted away; cube2 stands where cube3 wants to go, and cube3's cell is one the goal
    # leaves free: cube2 first gives that cell back for cube1 (by name order cube1 took the only free one)
    ({"cell11": None, "cell12": "cube1", "cell13": "cube2", "cell14": "cube3", "cell15": "cube4",
      "cell16": "cube5"}, {"cell12": None, "cell13": "cube3", "cell15": "cube5", "cell16": "cube4"}, 6),
    ({"cell11": "cube6", "cell12": "cube3", "cell13": "cube1", "cell14": None, "cell15": "cube5",
      "cell16": "cube4", "cell17": None, "cell18": "cube2"}, {"cell11": "cube1", "cell15": None, "cell18": None}, 4),
    ({"cell11": None, "cell12": "cube4", "cell13": "cube2", "cell14": "cube1", "cell15": "cube5",
      "cell16": "cube3"}, {"cell16": "cube4", "cell14": None}, 3),
])
def test_cubes_wanted_away_that_free_a_cell_are_parked_first(initial, goal, bound):
    """Three tasks a hostile tester found where parking the cubes the goal wants away by name order left no cell
    (Fast Downward then planned: a 3 × 4 one of the same kind ran past two minutes)."""
    grid = GridSpec(2, 3 if len(initial) == 6 else 4)
    conditions = goal_conditions(grid, initial, goal)
    built = closed_form_plan(initial, conditions)
    assert built is not None and len(built) == moves_lower_bound(initial, conditions) == bound
    check_plan(grid, initial, goal, built)


@pytest.mark.parametrize("seed", range(40))
def test_partial_goals_with_air_on_small_grids_meet_the_bound_wherever_a_star_does(seed):
    rng = np.random.default_rng(1000 + seed)
    grid = GridSpec(*[(2, 3), (2, 4), (3, 3)][seed % 3])
    initial, goal = random_task(grid, int(rng.integers(2, grid.n_cells)), rng)
    partial = {c: (goal[c] if rng.random() < 0.7 else None) for c in grid.cells if rng.random() < 0.5}
    partial = partial or {grid.cells[0]: None}
    conditions = goal_conditions(grid, initial, partial)
    built = closed_form_plan(initial, conditions)
    if built is None:   # then no plan meets the bound: A*'s optimum is longer, or there is none
        try:
            assert len(plan_task(grid, initial, partial, "fd").actions) > moves_lower_bound(initial, conditions)
        except NoPlanError:
            pass
    else:
        check_plan(grid, initial, partial, built)
        assert len(built) == moves_lower_bound(initial, conditions)

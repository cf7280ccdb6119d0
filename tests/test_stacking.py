"""Towers: the stacking world (`world.stacks`), its planner (`task.stacking`), its task files and the
competitions' blocks world (`task.blocksworld`).

The planner's plans are checked against two things it does not use: a breadth-first search over
the states of small tasks (the optimal length, counted independently), and the competition's own
4-operator domain (`blocksworld.pddl`) through the STRIPS validator.
"""

from __future__ import annotations

import pickle
import shutil
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from dmptamp.errors import InputError, InvalidPlanError
from dmptamp.task.blocksworld import (
    blocksworld_domain,
    blocksworld_problem,
    check_in_competition_terms,
    competition_plan,
    task_from_blocksworld,
)
from dmptamp.task.files import read_any_task
from dmptamp.task.planner import solve
from dmptamp.task.stacking import apply_move, check_stack_plan, plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.grid import TABLE, GridSpec
from dmptamp.world.stack_geometry import block_poses, top_height
from dmptamp.world.stacks import (
    BlockSize,
    On,
    Place,
    Scene,
    StackTask,
    grid_places,
    random_stack_task,
    row_places,
    satisfies,
)
from test_hostile_input import cli

ROOT = Path(__file__).resolve().parents[1]
BLOCKSWORLD = sorted((ROOT / "examples" / "blocksworld").glob("*.pddl"))


def scene_of(n_places: int, blocks: str) -> Scene:
    return Scene(row_places(n_places), {b: BlockSize() for b in blocks})


# -- an independent count: breadth-first search over stacks ------------------------------------------

def _moves(state: tuple[tuple[str, ...], ...], names: list[str]):
    """Every successor of a state (a tuple of stacks, in the places' order): a top block to another stack."""
    for i, tower in enumerate(state):
        if not tower:
            continue
        for j in range(len(state)):
            if j != i:
                nxt = list(state)
                nxt[i], nxt[j] = tower[:-1], (*state[j], tower[-1])
                yield tuple(nxt)


def shortest(task: StackTask) -> int:
    """The length of a shortest plan, by breadth-first search (no planner, no SAS, no PDDL)."""
    names = task.scene.place_names
    start = tuple(task.initial[p] for p in names)
    seen, frontier = {start: 0}, deque([start])
    while frontier:
        state = frontier.popleft()
        if satisfies(dict(zip(names, state, strict=True)), task.goal):
            return seen[state]
        for nxt in _moves(state, names):
            if nxt not in seen:
                seen[nxt] = seen[state] + 1
                frontier.append(nxt)
    raise AssertionError("no plan")


@pytest.mark.parametrize("seed", range(12))
def test_plans_are_as_short_as_a_breadth_first_search_finds(seed):
    rng = np.random.default_rng(seed)
    scene = scene_of(3, "abcde"[: 3 + seed % 3])
    task = random_stack_task(scene, rng)
    if seed % 2:   # a partial goal: two of the whole goal's facts
        task = StackTask(scene, task.initial, tuple(task.goal[:2]), "partial")
    for planner, encoding in (("fd", "auto"), ("fd", "split"), ("fd", "pddl")):
        result = plan_stacks(task, planner, encoding=encoding)
        assert len(result.actions) == shortest(task), (planner, encoding)
    satisficing = plan_stacks(task, "fd-lama")
    assert len(satisficing.actions) >= shortest(task)
    check_stack_plan(task, task.initial, satisficing.actions)


def test_a_reversed_tower_moves_each_block_once():
    task = read_any_task(ROOT / "examples" / "tower.toml")
    assert isinstance(task, StackTask)
    plan = plan_stacks(task).actions
    assert len(plan) == 6 == shortest(task)
    assert sorted(a.cube for a in plan) == list("abcdef")


def test_a_plan_is_checked_step_by_step():
    scene = scene_of(2, "ab")
    task = StackTask(scene, {"p1": ("a", "b")}, (On("a", "b"),))
    with pytest.raises(InvalidPlanError, match="a is not clear"):
        check_stack_plan(task, task.initial, [Action("pickplace", ("p1", "p2", "a"))])
    with pytest.raises(InvalidPlanError, match="p1 is not clear"):
        apply_move({"p1": ("a",), "p2": ("b",)}, Action("pickplace", ("p2", "p1", "b")))
    with pytest.raises(InvalidPlanError, match="without reaching the goal"):
        check_stack_plan(task, task.initial, [Action("pickplace", ("a", "p2", "b"))])


# -- the world ---------------------------------------------------------------------------------------

def test_blocks_stand_at_the_heights_their_sizes_add_up_to():
    scene = Scene((Place("p1", 0.0, 0.0), Place("p2", 0.2, 0.0)),
                  {"big": BlockSize(0.05, 0.05, 0.03), "cube": BlockSize(), "small": BlockSize(0.03, 0.03, 0.02)})
    stacks = {"p1": ("big", "cube", "small"), "p2": ()}
    poses = block_poses(scene, stacks)
    assert poses["big"][2] == pytest.approx(0.015)
    assert poses["cube"][2] == pytest.approx(0.05)
    assert poses["small"][2] == pytest.approx(0.08)
    assert top_height(scene, stacks, "small") == pytest.approx(0.09)
    assert top_height(scene, stacks, "p2") == 0.0


def test_the_grid_is_one_way_to_make_places():
    grid = GridSpec(2, 3)
    places = grid_places(grid)
    assert [p.name for p in places] == grid.cells
    assert all((p.x, p.y) == grid.nominal_xy(p.name) for p in places)


@pytest.mark.parametrize("goal, words", [
    ((On("a", "a"),), "on itself"),
    ((On("a", "b"), On("b", "a")), "in a circle"),
    ((On("a", "b"), On("a", "p2")), "on both"),
    ((On("a", "p2"), On("b", "p2")), "both a and b on p2"),
    ((On("a", "zz"),), "neither a place nor a block"),
    ((On("q", "p1"),), "not a block"),
    ((), "names no fact"),
])
def test_impossible_goals_are_refused_in_one_line(goal, words):
    with pytest.raises(InputError, match=words):
        StackTask(scene_of(2, "ab"), {"p1": ("a", "b")}, goal)


def test_on_the_table_means_on_any_place():
    scene = scene_of(3, "abc")
    task = StackTask(scene, {"p1": ("a", "b", "c")}, (On("a", TABLE), On("c", "b"), On("b", TABLE)))
    plan = plan_stacks(task).actions
    assert len(plan) == shortest(task) == 3   # c to a free place, b to another, c onto b
    assert satisfies(check_stack_plan(task, task.initial, plan), task.goal)


def test_places_too_close_for_their_blocks_are_refused():
    with pytest.raises(InputError, match="apart"):
        Scene((Place("p1", 0.0, 0.0), Place("p2", 0.03, 0.0)), {"a": BlockSize()})


# -- the competitions' blocks world ------------------------------------------------------------------

@pytest.mark.parametrize("path", BLOCKSWORLD, ids=lambda p: p.stem)
def test_competition_problems_plan_optimally_and_validate_in_their_own_domain(path):
    text = path.read_text()
    task = task_from_blocksworld(text, str(path))
    plan = plan_stacks(task).actions
    check_in_competition_terms(text, str(path), task, plan)
    reference = solve(blocksworld_domain(), blocksworld_problem(text, str(path)), "fd")   # their domain, by the
    assert 2 * len(plan) == len(reference.actions)                                        # translator: optimal too
    assert len(competition_plan(task, plan)) == 2 * len(plan)


def test_competition_names_in_any_case_and_its_variants_read_alike():
    upper = (BLOCKSWORLD[0]).read_text()
    lower = upper.lower().replace("ontable", "on-table").replace("(:objects a b c d)", "(:objects a b c d - block)")
    first, second = task_from_blocksworld(upper, "upper.pddl"), task_from_blocksworld(lower, "lower.pddl")
    assert first.goal == second.goal and first.initial == second.initial
    assert first.initial["p1"] == ("a",) and len(first.scene.places) == 4


def test_a_competition_task_travels_to_worker_processes_whole():
    """`run --task bw-04.pddl --workers 2` pickles the task: its names, read with their lines, come back alike."""
    task = task_from_blocksworld(BLOCKSWORLD[0].read_text(), str(BLOCKSWORLD[0]))
    again = pickle.loads(pickle.dumps(task))
    assert again == task and [b.line for b in again.scene.blocks] == [b.line for b in task.scene.blocks]


def test_a_toml_file_lays_out_the_table_of_a_competition_problem(tmp_path):
    """`problem = "FILE.pddl"` and the places (and optionally the blocks' size): the problem's table as you lay it."""
    shutil.copy(BLOCKSWORLD[0], tmp_path / "bw.pddl")
    places = "".join(f'[[places]]\nname = "s{k}"\nx = {0.12 * k}\ny = 0.0\n' for k in range(4))
    (tmp_path / "laid.toml").write_text(f'problem = "bw.pddl"\nblock = [0.05, 0.05, 0.03]\n{places}')
    task = read_any_task(tmp_path / "laid.toml")
    plain = task_from_blocksworld(BLOCKSWORLD[0].read_text(), str(BLOCKSWORLD[0]))
    assert [p.name for p in task.scene.places] == ["s0", "s1", "s2", "s3"] and task.scene.xy("s3")[0] == 0.36
    assert {b: s.H for b, s in task.scene.blocks.items()} == dict.fromkeys(plain.scene.blocks, 0.03)
    assert task.goal == plain.goal and len(plan_stacks(task).actions) == len(plan_stacks(plain).actions)
    (tmp_path / "bad.toml").write_text('problem = "bw.pddl"\nblocks = 3\n' + places)
    with pytest.raises(InputError, match="bad.toml: unknown key 'blocks'; a file with problem"):
        read_any_task(tmp_path / "bad.toml")


def test_competition_goals_on_the_table_plan():
    text = (ROOT / "examples" / "blocksworld" / "bw-06.pddl").read_text()
    task = task_from_blocksworld(text, "bw-06.pddl")
    assert On("f", TABLE) in task.goal
    assert len(plan_stacks(task).actions) == 6


@pytest.mark.parametrize("problem, words", [
    ("(define (problem x) (:domain blocks) (:objects a b) (:init (ontable a) (on b c) (handempty)) (:goal (on a b)))",
     "c"),
    ("(define (problem x) (:domain blocks) (:objects a b) (:init (ontable a) (handempty)) (:goal (on a b)))",
     "b stands neither"),
    ("(define (problem x) (:domain blocks) (:objects a b) (:init (ontable a) (holding b)) (:goal (on a b)))",
     "in the hand"),
    ("(define (problem x) (:domain blocks) (:objects a b) (:init (ontable a) (ontable b)) (:goal (clear a)))",
     "not supported"),
])
def test_broken_competition_problems_are_one_line(problem, words):
    with pytest.raises(InputError, match=words):
        task_from_blocksworld(problem, "bad.pddl")


# -- task files and the command line -----------------------------------------------------------------

def test_the_examples_read_as_stacking_tasks():
    shuffle = read_any_task(ROOT / "examples" / "shuffle.toml")
    assert isinstance(shuffle, StackTask)
    assert [p.name for p in shuffle.scene.places] == ["cell11", "cell12", "cell13"]
    assert shuffle.scene.blocks["big"] == BlockSize(0.05, 0.05, 0.03)
    assert len(plan_stacks(shuffle).actions) == shortest(shuffle)


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace('name = "p2"', 'name = "p1"'), "names two things"),
    (lambda t: t.replace('p1 = ["a", "b", "c", "d", "e", "f"]', 'p1 = ["a", "b", "c", "d", "e"]'), "leaves out f"),
    (lambda t: t.replace('p1 = ["a", "b", "c", "d", "e", "f"]', 'p1 = ["a", "a", "b", "c", "d", "e", "f"]'),
     "both p1 and p1"),
    (lambda t: t.replace('["e", "f"]', '["e", "q"]'), "neither a place nor a block"),
    (lambda t: t.replace("x = 0.15", "x = 0.01"), "apart"),
    (lambda t: t.replace("x = 0.15", 'x = "far"'), "finite number"),
    (lambda t: t.replace('name = "f"', 'name = "f"\nsize = [0.04, 0.04, 1e-9]'), "block sizes"),
    (lambda t: t + "\n[colour]\nred = 1\n", "unknown section"),
    (lambda t: t.replace('[goal]', '[goal]\np1 = ["a"]'), "not both"),
])
def test_a_broken_stacking_file_is_one_line_naming_it(tmp_path, edit, words):
    path = tmp_path / "bad.toml"
    path.write_text(edit((ROOT / "examples" / "tower.toml").read_text()))
    code, _, err = cli("plan", "--task", str(path))
    assert code == 2 and words in err and str(path) in err and len(err.strip().splitlines()) == 1, err


def test_plan_takes_towers_and_competition_problems(tmp_path):
    code, out, _ = cli("plan", "--task", str(ROOT / "examples" / "tower.toml"), "--json", str(tmp_path / "p.json"))
    assert code == 0 and out.count("pickplace") == 6
    code, out, _ = cli("plan", "--task", str(BLOCKSWORLD[-1]), "--planner", "fd-lama")
    assert code == 0 and "pickplace" in out
    code, _, err = cli("plan", "--task", str(ROOT / "examples" / "tower.toml"), "--planner", "pyperplan")
    assert code == 2 and "Fast Downward" in err

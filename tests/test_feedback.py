"""Motion failures fed back to the task planner (thesis ch. 4's first limitation; `task.constraints`,
`tamp.stacking`): each constraint kind changes the plan where it holds and nowhere else, the loop
plans around moves the policy cannot ground, and proves a task unsolvable under them."""

from __future__ import annotations

import itertools
import json
from collections import deque
from pathlib import Path

import pytest

from dmptamp.errors import InvalidPlanError, NoPlanError
from dmptamp.task.constraints import Forbidden, chain, forbid, holds_in
from dmptamp.task.stacking import apply_move, check_stack_plan, plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.stacks import On, Stacks, StackTask, cube_scene, holds
from test_hostile_input import cli

ROOT = Path(__file__).resolve().parents[1]
OVER_THE_TOWER = ROOT / "examples" / "over_the_tower.toml"


def three_blocks() -> StackTask:
    scene = cube_scene(3, 3)   # places p1 p2 p3, blocks b1 b2 b3
    return StackTask(scene, {"p1": ("b1", "b2"), "p2": ("b3",), "p3": ()}, (On("b2", "b3"),), "three")


def moves(state: Stacks) -> list[Action]:
    """Every applicable pickplace in `state` (an enumeration independent of the SAS operators)."""
    tops = [t[-1] for t in state.values() if t]
    below = {b: (t[i - 1] if i else p) for p, t in state.items() for i, b in enumerate(t)}
    targets = [p for p, t in state.items() if not t] + tops
    return [Action("pickplace", (below[b], t, b)) for b in tops for t in targets if t != b and t != below[b]]


def shortest(task: StackTask, constraints: list[Forbidden]) -> int | None:
    """Breadth-first search over stacks: the length of the shortest plan that no constraint forbids."""
    start = task.initial
    seen, queue = {repr(sorted(start.items()))}, deque([(start, 0)])
    while queue:
        state, depth = queue.popleft()
        if all(holds(f, state) for f in task.goal):
            return depth
        for action in moves(state):
            if any(c.move == action.args and holds_in(c, state) for c in constraints):
                continue
            successor = apply_move(state, action)
            key = repr(sorted(successor.items()))
            if key not in seen:
                seen.add(key)
                queue.append((successor, depth + 1))
    return None


def test_a_constraint_keeps_the_chains_that_fix_the_move():
    state = {"p1": ("a", "b", "c"), "p2": ("d",), "p3": ("e", "f")}
    assert chain(state, "c") == (On("c", "b"), On("b", "a"), On("a", "p1"))
    c = forbid(Action("pickplace", ("b", "f", "c")), state, ("d",), "refused")
    # c's own support is the move's precondition; b, a below it, f and e under the target, d in the way
    assert set(c.kept) == {On("b", "a"), On("a", "p1"), On("f", "e"), On("e", "p3"), On("d", "p2")}
    assert holds_in(c, state)
    assert not holds_in(c, {**state, "p2": (), "p3": ("e", "f", "d")})   # d gone from the way: allowed
    assert c.to_json()["kind"] == "forbidden-move" and c.to_json()["action"] == "pickplace b f c"


def test_a_forbidden_move_is_planned_around_where_its_facts_hold_and_only_there():
    task = three_blocks()
    first = plan_stacks(task).actions
    assert [str(a) for a in first] == ["pickplace b1 b3 b2"]
    c = forbid(first[0], task.initial, ("b3",), "refused")
    second = plan_stacks(task, constraints=[c]).actions
    assert first[0] not in second and len(second) == shortest(task, [c])
    check_stack_plan(task, task.initial, second, [c])
    with pytest.raises(InvalidPlanError, match="breaks the constraint"):
        check_stack_plan(task, task.initial, first, [c])
    elsewhere = {"p1": ("b1", "b2"), "p2": (), "p3": ("b3",)}   # b3 elsewhere: the same move is allowed
    assert [str(a) for a in plan_stacks(task, initial=elsewhere, constraints=[c]).actions] == ["pickplace b1 b3 b2"]


def test_a_move_forbidden_always_is_never_planned():
    task = three_blocks()
    never = Forbidden("b2", "b1", "b3", (), "failed twice", "pickplace b1 b3 b2")
    assert not never.kept and never.to_json()["kind"] == "never"
    plan = plan_stacks(task, constraints=[never]).actions
    assert Action("pickplace", ("b1", "b3", "b2")) not in plan and len(plan) == shortest(task, [never]) == 2


@pytest.mark.parametrize("seed", range(4))
def test_constrained_plans_are_optimal_against_an_independent_search(seed):
    """Random constraints on random 4-block tasks: Fast Downward's plan length equals breadth-first search's."""
    import numpy as np

    from dmptamp.world.stacks import random_stack_task

    rng = np.random.default_rng(seed)
    task = random_stack_task(cube_scene(3, 4), rng)
    constraints, state = [], task.initial
    for action in itertools.islice(plan_stacks(task).actions, 2):   # forbid the first two moves where taken
        constraints.append(forbid(action, state, (), "test"))
        state = apply_move(state, action)
    expected = shortest(task, constraints)
    if expected is None:
        with pytest.raises(NoPlanError):
            plan_stacks(task, constraints=constraints)
    else:
        assert len(plan_stacks(task, constraints=constraints).actions) == expected


def test_a_move_over_a_tower_is_refused_without_feedback_and_planned_around_with_it(reduced_policy, tmp_path):
    policy = reduced_policy.save(tmp_path / "policy.npz")
    off, on = tmp_path / "off.json", tmp_path / "on.json"
    code, _, err = cli("run", "--task", str(OVER_THE_TOWER), "--policy", str(policy), "--json", str(off),
                       "--feedback", "off")
    assert code == 1, err
    run = json.loads(off.read_text())["runs"][0]
    assert not run["completed"] and "refused" in run["reason"] and run["constraints"] == []
    code, out, err = cli("run", "--task", str(OVER_THE_TOWER), "--policy", str(policy), "--json", str(on))
    assert code == 0, err
    data = json.loads(on.read_text())
    run, totals = data["runs"][0], data["totals"]
    assert run["completed"] and run["feedback_iterations"] == 1 and totals["constraints"] == 1
    assert run["plan_length"] == 2   # grounded ahead: the first plan the loop takes is the one that grounds
    (c,) = run["constraints"]
    assert c["action"] == "pickplace p1 p3 x" and "(on e d)" in c["while"] and "r_c" in c["reason"]
    # grounded ahead: the refused move was never tried in execution; every move made was the first attempt
    assert totals["refused"] == 0 and totals["first_attempt"] == totals["actions"] and totals["collisions"] == 0
    assert "pickplace p1 p3 x" not in [a["action"] for a in run["actions"]]


def test_a_task_no_groundable_plan_solves_is_exit_3_with_its_constraints(reduced_policy, tmp_path):
    """Two places, x beside a 7-block tower it must crown: the only move up is beyond r_c*."""
    blocks = "".join(f'[[blocks]]\nname = "{b}"\n' for b in "xabcdefg")
    tower = ", ".join(f'["{b}", "{a}"]' for a, b in itertools.pairwise("abcdefgx"))
    path = tmp_path / "crown.toml"
    path.write_text('[[places]]\nname = "p1"\nx = 0.0\ny = 0.0\n[[places]]\nname = "p2"\nx = 0.10\ny = 0.0\n'
                    f'{blocks}[initial]\np1 = ["x"]\np2 = {json.dumps(list("abcdefg"))}\n[goal]\non = [{tower}]\n')
    out = tmp_path / "crown.json"
    code, _, err = cli("run", "--task", str(path), "--policy", str(reduced_policy.save(tmp_path / "p.npz")),
                       "--json", str(out))
    assert code == 3, err
    run = json.loads(out.read_text())["runs"][0]
    assert run["no_grounded_plan"] and run["constraints"][0]["action"] == "pickplace p1 g x"
    assert "under 1 constraint(s) fed back from motion" in run["reason"] and run["actions"] == []


def test_feedback_that_never_fires_changes_no_run(reduced_policy, tmp_path):
    policy = reduced_policy.save(tmp_path / "policy.npz")
    runs = {}
    for mode in ("on", "off"):
        out = tmp_path / f"{mode}.json"
        code, _, err = cli("run", "--scene", "stacks", "--places", "3", "--blocks", "4", "--runs", "2", "--seed", "3",
                           "--policy", str(policy), "--json", str(out), "--feedback", mode)
        assert code == 0, err
        runs[mode] = json.loads(out.read_text())["runs"]
    for a, b in zip(runs["on"], runs["off"], strict=True):   # the same moves and shapes, wall-clock times aside
        assert a["constraints"] == b["constraints"] == [] and timeless(a["actions"]) == timeless(b["actions"])


def timeless(actions: list[dict]) -> list[dict]:
    return [{k: ({m: v for m, v in val.items() if m != "motion_s"} if isinstance(val, dict) else val)
             for k, val in a.items() if k not in ("task_s", "exec_s")} for a in actions]


def test_constraints_on_one_operator_past_the_cap_leave_out_the_oldest():
    from dmptamp.task.constraints import MAX_COPIES, encodable

    values = {b: [f"s{k}" for k in range(12)] for b in "abcdefgh"}
    many = [Forbidden("a", "p1", "p2", tuple(On(b, f"s{k}") for b in "bcdefgh"), "r", "o") for k in range(4)]
    kept = encodable(many, values)
    assert kept and kept[-1] is many[-1] and len(kept) < len(many)     # the newest stay
    assert (7 * 11) ** len(kept) <= MAX_COPIES or len(kept) == 1
    other = Forbidden("b", "p1", "p2", (On("a", "s0"),), "r", "o")    # another operator's keep their own
    assert other in encodable([*many, other], values)


def test_a_run_stopped_by_its_action_limit_says_so(reduced_policy):
    import dmptamp
    from dmptamp.task.files import read_any_task

    record = dmptamp.simulate(read_any_task(ROOT / "examples" / "tower.toml"), reduced_policy, max_actions=1)
    assert not record.completed and len(record.actions) == 1
    assert record.reason == "stopped after 1 actions without reaching the goal"


def test_the_python_api_takes_feedback_as_a_switch(reduced_policy):
    import dmptamp
    from dmptamp.errors import InputError
    from dmptamp.task.files import read_any_task

    towers = read_any_task(OVER_THE_TOWER)
    assert not dmptamp.simulate(towers, reduced_policy, feedback=False).completed
    assert dmptamp.simulate(towers, reduced_policy).completed
    grid = dmptamp.simulate(read_any_task(ROOT / "examples" / "swap.toml"), reduced_policy, feedback=True)
    assert grid.completed and grid.constraints == [] and grid.feedback_iterations == 0
    with pytest.raises(InputError, match="feedback is True, False or None"):
        dmptamp.simulate(towers, reduced_policy, feedback="on")


def test_towers_feedback_that_runs_out_of_rounds_ends_the_run_before_the_hand_moves(reduced_policy):
    """As on the grid: no round allowed, the one-move plan over the tower refused ahead: the run ends unproven
    (not `no_grounded_plan`, not unsolvable) and nothing is executed."""
    import dmptamp
    from dmptamp.grounding.stacks import StackGrounder
    from dmptamp.sim.robots import hand_spec
    from dmptamp.sim.stack_simulation import StackSimulation, stack_settings
    from dmptamp.tamp import LoopLimits
    from dmptamp.tamp.stacking import run_stacks

    task = dmptamp.read_task(OVER_THE_TOWER)
    hand = hand_spec("gripper")
    sim = StackSimulation(task.scene, task.initial, settings=stack_settings(hand, task.scene))
    record = run_stacks(sim, StackGrounder(reduced_policy, task.scene, hand=hand), task,
                        limits=LoopLimits(max_feedback=0))
    assert not record.completed and record.actions == [] and not record.no_grounded_plan and not record.unsolvable
    assert record.reason.startswith("no plan grounds after 0 rounds of feedback from motion")

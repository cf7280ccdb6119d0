"""The grid's task planner hears from the motion layer (`tamp.grid_feedback`, `task.grid_constraints`): a move
that grounding refuses ahead becomes a constraint of the SAS task, and the planner plans around it, or proves
that no plan avoids it; `--feedback off` keeps the thesis' one-way refusal."""

from __future__ import annotations

import json

import pytest

from dmptamp.grounding import Grounder
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import LoopLimits, run_task
from dmptamp.task.grid_constraints import MAX_COPIES, Blocked, copies, encodable, neighbours
from dmptamp.task.rearrangement import plan_task
from dmptamp.task.sas import task_sas
from dmptamp.world.grid import CubeSize, GridSpec, Layout
from test_cli_run import cli
from test_feedback import timeless

GRID = GridSpec(rows=3, cols=3)


def two_cubes() -> dict[str, str | None]:
    state: dict[str, str | None] = dict.fromkeys(GRID.cells)
    state.update(cell11="a", cell12="b")
    return state


def moves(actions) -> list[str]:
    return [str(a) for a in actions]


def test_a_forbidden_move_is_planned_only_while_one_of_its_cells_is_empty():
    """No pickplace cell11 cell13 a while cell12 holds a cube: the one-move plan gives way to two moves."""
    assert moves(plan_task(GRID, two_cubes(), {"cell13": "a"}).actions) == ["pickplace cell11 cell13 a"]
    constraint = Blocked("a", "cell11", "cell13", ("cell12",), "r_c 1.2", "pickplace cell11 cell13 a")
    plan = plan_task(GRID, two_cubes(), {"cell13": "a"}, constraints=[constraint])
    assert len(plan.actions) == 2 and "pickplace cell11 cell13 a" not in moves(plan.actions)
    with_b_gone = plan_task(GRID, two_cubes(), {"cell13": "a", "cell15": "b"}, constraints=[constraint])
    assert len(with_b_gone.actions) == 2                                      # b first, then a straight over
    assert moves(with_b_gone.actions) == ["pickplace cell12 cell15 b", "pickplace cell11 cell13 a"]


def test_a_never_constraint_drops_its_operator_and_the_copies_are_one_per_empty_cell():
    never = Blocked("a", "cell11", "cell13", (), "no path", "pickplace cell11 cell13 a")
    assert copies([never]) == [] and "pickplace cell11 cell13 a" not in moves(
        plan_task(GRID, dict(two_cubes(), cell12=None), {"cell13": "a"}, constraints=[never]).actions)
    two = [Blocked("a", "s", "t", ("c1", "c2"), "", ""), Blocked("a", "s", "t", ("c2", "c3"), "", "")]
    assert copies(two) == [("c1", "c2"), ("c1", "c3"), ("c2",), ("c2", "c3")]
    sas = task_sas(GRID.cells, two_cubes(), {"cell13": "a"}, encoding="pickplace",
                   constraints=(Blocked("a", "cell11", "cell13", ("cell12",), "", ""),))
    plain = task_sas(GRID.cells, two_cubes(), {"cell13": "a"}, encoding="pickplace")
    assert "pickplace cell11 cell13 a\n0\n" in plain                  # no prevail condition
    assert "pickplace cell11 cell13 a\n1\n1 2\n" in sas                # cell12 (variable 1) holds air (value 2)
    assert int(sas.split("end_goal\n")[1].split("\n")[0]) == int(plain.split("end_goal\n")[1].split("\n")[0])


def test_constraints_past_the_cap_leave_out_the_oldest_of_their_operator():
    many = [Blocked("a", "s", "t", tuple(f"c{k}{j}" for j in range(9)), "", "") for k in range(6)]
    kept = encodable(many)
    assert kept[-1] is many[-1] and len(kept) < len(many) and 9 ** len(kept) <= MAX_COPIES
    other = Blocked("b", "s", "t", ("c1",), "", "")
    assert other in encodable([*many, other])


def test_the_neighbours_of_cells_are_their_8_neighbourhood():
    assert neighbours(GRID, ["cell11"]) == ["cell12", "cell14", "cell15"]
    assert neighbours(GRID, ["cell15"]) == [c for c in GRID.cells if c != "cell15"]


DENSE = Layout(grid=GridSpec(rows=3, cols=3, v_x=0.1, v_y=0.065), cube=CubeSize(0.04, 0.04))


def dense_run(policy, initial: dict, goal: dict, limits: LoopLimits | None = None):
    state = dict.fromkeys(DENSE.grid.cells) | initial
    sim = Simulation(DENSE, state)
    return run_task(sim, Grounder(policy, DENSE, grasp="fixed"), goal, limits=limits)


def test_a_grasp_the_neighbours_block_teaches_their_cells_and_the_planner_moves_them_first(reduced_policy):
    """Jaws along Y only (--grasp fixed) at a dense pitch, the planner told nothing of grasps: the place on
    cell16 would touch cube2 on cell13, the constraint names cell13, and cube2 is moved out of the way first."""
    one_way = dense_run(reduced_policy, {"cell11": "cube1", "cell13": "cube2"}, {"cell16": "cube1"},
                        LoopLimits(max_feedback=0))
    assert not one_way.completed and "would touch cube2" in one_way.reason and one_way.constraints == []
    record = dense_run(reduced_policy, {"cell11": "cube1", "cell13": "cube2"}, {"cell16": "cube1"})
    assert record.completed and all(a.success and a.first_attempt and not a.collision for a in record.actions)
    assert moves(a.action for a in record.actions)[-1] == "pickplace cell11 cell16 cube1"
    assert record.constraints[0].move == ("cell11", "cell16", "cube1") and record.constraints[0].cells == ("cell13",)
    assert "would touch cube2" in record.constraints[0].reason


def test_where_no_plan_avoids_the_constraints_the_run_ends_saying_so(reduced_policy):
    """cube1 and cube2 are Y-neighbours: neither can be grasped while the other stands there."""
    record = dense_run(reduced_policy, {"cell11": "cube1", "cell14": "cube2"}, {"cell13": "cube1"})
    assert not record.completed and record.no_grounded_plan and not record.unsolvable and record.actions == []
    assert record.reason.startswith("no plan grounds under the constraints from motion")
    assert {c.cells for c in record.constraints} == {("cell14",), ("cell11",)}
    data = record.to_json()
    assert data["no_grounded_plan"] and data["feedback_iterations"] == record.feedback_iterations >= 1
    assert all(c["kind"] == "forbidden-move" and c["while"] for c in data["constraints"])


@pytest.mark.slow
def test_feedback_never_fires_in_the_thesis_experiment_and_changes_no_json(tmp_path, reduced_policy):
    """Grounding ahead draws on a copy of the grounder's random stream: runs whose plans ground are the same
    with feedback on and off, actions and shapes, wall-clock times aside."""
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    runs = {}
    for mode in ("on", "off"):
        out = tmp_path / f"{mode}.json"
        code, _, err = cli("run", "--runs", "3", "--seed", "11", "--feedback", mode, "--policy", str(policy),
                           "--json", str(out))
        assert code == 0, err
        data = json.loads(out.read_text())
        assert data["feedback"] == mode and data["totals"]["constraints"] == 0
        runs[mode] = data["runs"]
    assert [timeless(r["actions"]) for r in runs["on"]] == [timeless(r["actions"]) for r in runs["off"]]


@pytest.mark.parametrize("mode, code", [("on", 3), ("off", 1)])
def test_the_command_exits_3_when_no_plan_grounds_and_1_when_refused_one_way(tmp_path, reduced_policy, mode, code):
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    task = tmp_path / "neighbours.toml"
    task.write_text('[grid]\nrows = 3\ncols = 3\npitch = [0.1, 0.065]\n[initial]\ncell11 = "cube1"\n'
                    'cell14 = "cube2"\n[goal]\ncell13 = "cube1"\n')
    got, out, err = cli("run", "--task", str(task), "--grasp", "fixed", "--feedback", mode, "--policy", str(policy))
    assert got == code, err
    assert ("no plan that grounds" in out) == (mode == "on")


def test_feedback_grounds_exactly_the_tasks_a_planner_told_the_grasps_can_solve(reduced_policy):
    """Random dense tasks, jaws along Y only, the planner told nothing of grasps: feedback ends with a plan
    that grounds exactly where the planner that knows the grasps' requirements (`grasp_rules(mode="fixed")`)
    finds one, and with a proof that none exists everywhere else (planning only: no simulator)."""
    import numpy as np

    from dmptamp.config import GroundingConfig
    from dmptamp.errors import NoPlanError
    from dmptamp.experiments.spec import TaskSource
    from dmptamp.tamp.grid_feedback import GridFeedback, start_planned
    from dmptamp.tamp.records import RunRecord
    from dmptamp.world.grasps import grasp_rules

    source = TaskSource(pitch=(0.10, 0.065), cubes=3)
    outcomes = []
    for seed in range(12):
        layout, initial, goal = source.draw(np.random.default_rng(seed))
        grounder = Grounder(reduced_policy, layout, rng=np.random.default_rng(seed), grasp="fixed")
        rules = grasp_rules(grounder.hand, layout.grid, layout.cube, grounder.grasp_height, mode="fixed",
                            margin=GroundingConfig().footprint_margin)
        try:
            plan_task(layout.grid, initial, goal, rules=rules)
            solvable = True
        except NoPlanError:
            solvable = False
        start, record = start_planned(grounder, initial), RunRecord(initial=dict(initial), goal=dict(goal))
        try:
            plan = GridFeedback(grounder, record, 200).plan(
                lambda c, lay=layout, i=initial, g=goal: list(plan_task(lay.grid, i, g, constraints=c).actions),
                start, initial)
            grounds = grounder.check_ahead(plan, start) is None
        except NoPlanError:
            grounds = False
        assert grounds == solvable, seed
        outcomes.append(solvable)
    assert 0 < sum(outcomes) < len(outcomes)   # both kinds occur among these seeds


def test_feedback_that_runs_out_of_rounds_ends_the_run_before_the_hand_moves(reduced_policy):
    """Two rounds are needed to prove that no plan grounds; with one allowed, the run ends unproven (exit 1,
    not 3) and nothing is executed: the hand never moves on a plan known to be refused."""
    record = dense_run(reduced_policy, {"cell11": "cube1", "cell14": "cube2"}, {"cell13": "cube1"},
                       LoopLimits(max_feedback=1))
    assert not record.completed and record.actions == [] and not record.no_grounded_plan and not record.unsolvable
    assert record.reason == "no plan grounds after 1 rounds of feedback from motion (LoopLimits.max_feedback)"
    assert record.feedback_iterations == 1 and record.constraints


def test_the_report_refuses_to_write_over_its_input(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "run.json").write_text('{"runs": []}')
    code, _, err = cli("report", str(run_dir), "--out", str(run_dir / "run.json"))
    assert code == 2 and "must end in .html" in err and (run_dir / "run.json").read_text() == '{"runs": []}'


def test_an_idle_option_is_warned_about_once(tmp_path, reduced_policy):
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    code, _, err = cli("run", "--task", "examples/swap.toml", "--reactive", "off", "--policy", str(policy))
    assert code == 0 and err.count("--reactive does nothing without --dynamic") == 1

"""The side-by-side benchmark: tasks of a given shortest plan length, both planners on them, its JSON,
figure and `dmptamp bench planning`."""

import dataclasses
import json

import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.config import Config
from dmptamp.experiments.comparison import ComparisonSpec, compare, growth, times_figure, to_json
from dmptamp.experiments.training import train
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import min_moves
from dmptamp.world.grid import GridSpec


@pytest.fixture(scope="module")
def policy():
    cfg = Config()
    return train(dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=2)), seed=0,
                 precision_samples=50).policy


@pytest.mark.parametrize("cubes, lengths", [(8, range(1, 13)), (3, range(1, 5)), (1, [1])])
def test_tasks_have_the_requested_shortest_plan_length(cubes, lengths):
    rng = np.random.default_rng(cubes)
    for length in lengths:
        initial, goal = task_of_length(GridSpec(), cubes, length, rng)
        assert min_moves(initial, goal) == length
        assert sum(c is not None for c in initial.values()) == cubes


def test_both_planners_solve_validate_and_execute_every_task(policy, tmp_path):
    spec = ComparisonSpec(max_length=2, tasks_per_length=1, seed=4)
    runs = compare(policy, spec)
    assert [r.length for r in runs] == [1, 2]
    for r in runs:
        for side in (r.ours, r.baseline):
            assert side.solved and side.valid and side.optimal and side.executed == r.length
            assert side.task_s > 0 and side.motion_s > 0
        assert len(r.motion_ours) == len(r.motion_rrt) == r.length
        assert all(m.success and m.clearance > 0.004 and m.path_length > 0.1 for m in r.motion_ours + r.motion_rrt)
    data = to_json(spec, runs)
    row = data["lengths"][1]
    assert set(row["ours"]) >= {"task_s", "motion_s", "total_s"}
    assert set(row["baseline"]) >= {"task_s", "motion_s", "total_s", "solved"}
    assert row["ratio"] == pytest.approx(row["baseline"]["total_s"] / row["ours"]["total_s"])
    assert data["motion"]["rrt"]["executed"] == "3/3" and data["motion"]["ours"]["actions"] == 3
    json.dumps(data)
    assert times_figure(data, tmp_path / "times.png").stat().st_size > 10_000


def test_growth_is_the_per_action_factor_of_an_exponential_fit():
    rows = [{"length": n, "a": {"task_s": 0.01 * 3.0**n, "solved": True}} for n in range(1, 11)]
    assert growth(rows, "a") == pytest.approx(3.0)


def test_bench_planning_cli_writes_json_and_figure(policy, tmp_path, capsys):
    policy_path = policy.save(tmp_path / "policy.npz")
    out = tmp_path / "bench.json"
    rc = main(["bench", "planning", "--max-length", "1", "--tasks", "1", "--no-sim", "--policy", str(policy_path),
               "--json", str(out), "--figures", str(tmp_path / "figs")])
    assert rc == 0
    data = json.loads(out.read_text())
    assert data["lengths"][0]["length"] == 1 and data["lengths"][0]["baseline"]["solved"]
    assert data["lengths"][0]["ours"]["executed"] is None
    assert (tmp_path / "figs" / "fig3_7_comparison.png").exists()
    assert "ratio" in capsys.readouterr().out


def test_the_closed_form_gives_our_side_plans_as_short_as_fast_downwards(policy):
    spec = ComparisonSpec(max_length=4, tasks_per_length=1, seed=2, execute=False)
    specs = [dataclasses.replace(spec, planner=planner) for planner in ("fd", "closed-form")]
    by_fd, by_closed_form = (to_json(s, compare(policy, s)) for s in specs)
    assert by_closed_form["spec"]["planner"] == "closed-form"
    for fd_task, task in zip(by_fd["tasks"], by_closed_form["tasks"], strict=True):
        assert len(task["ours"]["plan"]) == len(fd_task["ours"]["plan"]) == task["length"]
        assert task["ours"]["valid"] and task["ours"]["optimal"] and task["baseline"]["plan"]


@pytest.mark.parametrize("argv", [["bench"], ["bench", "planning", "--max-length", "13"],
                                  ["bench", "planning", "--time-limit", "0"]])
def test_bench_refuses_bad_values_with_exit_code_2(argv, capsys):
    assert main(argv) == 2


def test_bench_refuses_malformed_options():
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "planning", "--tasks", "0"])
    assert exit_info.value.code == 2

"""A user's task: `world.task.Task`, `task.files.read_task` (TOML and PDDL), and `--task FILE` on the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dmptamp.cli import main
from dmptamp.errors import InputError
from dmptamp.task.files import read_task, task_from_pddl, task_from_toml
from dmptamp.task.rearrangement import plan_task, problem_text
from dmptamp.world.grid import GridSpec
from dmptamp.world.task import Task

ROOT = Path(__file__).resolve().parents[1]
SWAP = ROOT / "examples" / "swap.toml"

GOOD = """
[grid]
rows = 1
cols = 3
[initial]
cell11 = "cube1"
[goal]
cell13 = "cube1"
"""


def test_the_example_file_is_the_task_it_describes():
    task = read_task(SWAP)
    assert (task.grid.rows, task.grid.cols, task.grid.v_x, task.grid.v_y) == (2, 3, 0.10, 0.15)
    assert (task.layout.cube.L, task.layout.cube.H) == (0.04, 0.04) and task.name == "swap"
    assert task.initial == {"cell11": "cube1", "cell12": "cube2", "cell13": None, "cell14": "cube3",
                            "cell15": None, "cell16": None}
    assert task.goal["cell11"] == "cube2" and task.goal["cell16"] == "cube3" and task.goal["cell14"] is None
    assert task.cubes == ["cube1", "cube2", "cube3"]


def test_pitch_and_cube_size_are_read_and_defaulted():
    task = task_from_toml(GOOD.replace("cols = 3", "cols = 3\npitch = [0.12, 0.2]") + "[cube]\nL = 0.05\nH = 0.1\n")
    assert (task.grid.v_x, task.grid.v_y, task.layout.cube.L, task.layout.cube.H) == (0.12, 0.2, 0.05, 0.1)
    assert task.layout.xy("cell13").tolist() == [0.24, 0.0]
    plain = task_from_toml(GOOD)
    assert (plain.grid.v_x, plain.grid.v_y, plain.layout.cube.L) == (0.10, 0.15, 0.04)


@pytest.mark.parametrize("text, fragment", [
    (GOOD + "[extra]\n", "unknown section [extra]"),
    (GOOD.replace("cols = 3", "cols = 3\nsize = 2"), "unknown key 'size' in [grid]"),
    (GOOD.replace("rows = 1", "rows = 0"), "[grid] rows must be a whole number"),
    (GOOD.replace("rows = 1", "rows = 1.5"), "[grid] rows must be a whole number"),
    (GOOD.replace("[goal]", "[goal]\ncell12 = 3"), "must name a cube in quotes"),
    (GOOD.replace('cell13 = "cube1"', 'cell19 = "cube1"'), "unknown cell 'cell19'"),
    (GOOD.replace('cell13 = "cube1"', 'cell13 = "cube2"'), "cube2 is in the goal arrangement only"),
    (GOOD.replace('[goal]\ncell13 = "cube1"', '[goal]\ncell12 = "cube1"\ncell13 = "cube1"'), "puts cube1 on two cells"),
    (GOOD.replace('cell11 = "cube1"', 'cell11 = "Cube 1"').replace('cell13 = "cube1"', 'cell13 = "Cube 1"'),
     "cube name 'Cube 1'"),
    (GOOD + "[cube]\nL = 0.2\n", "do not fit cells"),                        # physically impossible
    (GOOD.replace("cols = 3", "cols = 3\npitch = [0.1]"), "[grid] pitch must be two positive lengths"),
    ('initial = 3\n[grid]\nrows = 1\ncols = 3\n[goal]\ncell13 = "cube1"\n', "[initial] must be a table"),
    ("[grid\n", "not valid TOML"),
    (GOOD.replace('[goal]\ncell13 = "cube1"\n', ""), "no [goal] section"),
])
def test_malformed_toml_tasks_are_input_errors(text, fragment):
    with pytest.raises(InputError) as err:
        task_from_toml(text, "t.toml")
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_a_problem_written_by_dmptamp_reads_back_as_the_same_task():
    task = read_task(SWAP)
    text = problem_text(task.grid, task.initial, task.goal, "grid2x3")
    again = task_from_pddl(text, "p.pddl")
    assert (again.initial, again.goal, again.grid.rows, again.grid.cols) == (task.initial, task.goal, 2, 3)


def test_a_pddl_problem_needs_its_grid_from_its_name_or_the_caller():
    task = read_task(SWAP)
    text = problem_text(task.grid, task.initial, task.goal, "mine")
    with pytest.raises(InputError, match="give --rows and --cols"):
        task_from_pddl(text, "p.pddl")
    assert task_from_pddl(text, "p.pddl", rows=2, cols=3).goal == task.goal
    assert task_from_pddl(text, "p.pddl", rows=3, cols=2).grid.rows == 3     # any shape with these six cells
    with pytest.raises(InputError, match="a 2×2 grid has 4 cells, the problem declares 6"):
        task_from_pddl(text, "p.pddl", rows=2, cols=2)


AIR_GOAL = """(define (problem grid1x3) (:domain grid-rearrangement)
  (:objects cell11 cell12 cell13 - cell cube1 cube2 - cube {extra})
  (:init (on cell11 {first}) (on cell12 cube2) (on cell13 air))
  (:goal (and {goal})))"""


def test_a_pddl_goal_that_a_cell_holds_air_is_kept():
    """`plan --task` once dropped `(on cell12 air)` from the goal: the empty plan, exit 0, the goal not met."""
    task = task_from_pddl(AIR_GOAL.format(extra="", first="cube1", goal="(on cell11 cube1) (on cell12 air)"))
    assert task.goal == {"cell11": "cube1", "cell12": None}
    assert [str(a) for a in plan_task(task.grid, task.initial, task.goal).actions] == ["pickplace cell12 cell13 cube2"]
    only_air = task_from_pddl(AIR_GOAL.format(extra="", first="cube1", goal="(on cell11 air)"))
    assert len(plan_task(only_air.grid, only_air.initial, only_air.goal).actions) == 1


def test_a_content_that_is_no_cube_is_refused_as_a_grid_task_and_left_to_the_translator(tmp_path, capsys):
    """pickplace moves cubes: a `thing - content` on a cell was moved as a cube (an invalid plan, exit 2)."""
    text = AIR_GOAL.format(extra="thing - content", first="thing", goal="(on cell13 thing)")
    with pytest.raises(InputError, match="'thing' is a content, not a cube"):
        task_from_pddl(text, "p.pddl")
    (tmp_path / "domain.pddl").write_text((ROOT / "src" / "dmptamp" / "task" / "domain.pddl").read_text())
    (tmp_path / "p.pddl").write_text(text)
    assert main(["plan", str(tmp_path / "domain.pddl"), str(tmp_path / "p.pddl")]) == 3   # no plan moves it
    assert "no plan exists" in capsys.readouterr().err


def test_a_task_file_of_another_domain_says_which_and_what_plans_it(capsys):
    """A competition problem of another domain given as --task: its domain named, and `plan DOMAIN PROBLEM`."""
    problem = ROOT / "tests" / "data" / "ipc" / "satellite" / "problem.pddl"
    assert main(["plan", "--task", str(problem)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "a problem of domain 'satellite'" in err and "dmptamp plan DOMAIN PROBLEM" in err
    assert main(["plan", str(ROOT / "tests" / "data" / "ipc" / "satellite" / "domain.pddl"), str(problem)]) == 0


def test_a_goal_that_leaves_cubes_out_is_partial(tmp_path):
    task = read_task(SWAP)
    text = problem_text(task.grid, task.initial, {"cube1": "cell13"}, "grid2x3")   # once refused
    partial = task_from_pddl(text, "p.pddl")
    assert partial.partial and partial.goal == {"cell13": "cube1"}
    assert not task.partial
    toml = task_from_toml(SWAP.read_text().replace('cell12 = "cube1"\ncell16 = "cube3"', ""), "t.toml")
    assert toml.partial and toml.goal == {"cell11": "cube2"}
    plan = plan_task(partial.grid, partial.initial, partial.goal).actions
    assert [str(a) for a in plan] == ["pickplace cell11 cell13 cube1"]


PARTIAL = """(define (problem partial-3x3) (:domain grid-rearrangement)
  (:objects cell11 cell12 cell13 cell14 cell15 cell16 cell17 cell18 cell19 - cell red blue green - cube)
  (:init (on cell11 red) (on cell12 green) (on cell13 blue) (on cell14 air) (on cell15 air) (on cell16 air)
         (on cell17 air) (on cell18 air) (on cell19 air))
  (:goal (and (on cell11 blue) (on cell13 red))))"""


def test_a_partial_goal_on_the_grid_runs_in_the_simulator(tmp_path, reduced_policy):
    problem, policy, out = tmp_path / "partial.pddl", tmp_path / "policy.npz", tmp_path / "run.json"
    problem.write_text(PARTIAL)
    reduced_policy.save(policy)
    assert main(["run", "--task", str(problem), "--policy", str(policy), "--json", str(out)]) == 0
    run = json.loads(out.read_text())["runs"][0]
    assert run["goal"] == {"cell11": "blue", "cell13": "red"} and run["completed"]
    assert len(run["actions"]) == 3 and all(a["success"] for a in run["actions"])


def test_tasks_are_checked_in_their_constructor():
    with pytest.raises(InputError, match="both must hold the same cubes"):
        Task.on_grid(1, 3, initial={"cell11": "cube1"}, goal={"cell13": "cube2"})
    with pytest.raises(InputError, match="do not fit"):
        Task.on_grid(1, 3, initial={"cell11": "cube1"}, goal={"cell13": "cube1"}, pitch=(0.04, 0.15))
    with pytest.raises(InputError, match="the initial arrangement"):
        Task(read_task(SWAP).layout, {"cell11": "cube1"}, {"cell11": "cube1"})
    task = Task.on_grid(1, 3, initial={"cell11": "cube1", "cell12": "air"}, goal={"cell13": "cube1"})
    assert task.initial["cell12"] is None


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def policy_file(tmp_path, reduced_policy) -> Path:
    path = tmp_path / "policy.npz"
    reduced_policy.save(path)
    return path


def test_run_task_writes_the_files_arrangements_to_stdout_json(capsys, policy_file):
    code, out, err = cli(capsys, "run", "--task", str(SWAP), "--policy", str(policy_file), "--json", "-")
    assert code == 0, err
    data = json.loads(out)                         # stdout is only JSON; the summary went to stderr
    assert "tasks completed" in err and data["task"] == str(SWAP)
    assert data["grid"] == {"rows": 2, "cols": 3, "cubes": 3} and data["totals"]["runs"] == 1
    run = data["runs"][0]
    assert run["initial"] == {"cell11": "cube1", "cell12": "cube2", "cell13": "air", "cell14": "cube3",
                              "cell15": "air", "cell16": "air"}
    assert run["goal"]["cell12"] == "cube1" and run["completed"]
    assert all(a["collision"] is False and a["contacts"] == [] for a in run["actions"])


def test_plan_task_from_toml_and_from_pddl_agree(capsys, tmp_path):
    code, out, _ = cli(capsys, "plan", "--task", str(SWAP), "--json", "-")
    assert code == 0
    toml_plan = json.loads(out)["plan"]
    task = read_task(SWAP)
    (tmp_path / "p.pddl").write_text(problem_text(task.grid, task.initial, task.goal, "grid2x3"))
    code, out, _ = cli(capsys, "plan", "--task", str(tmp_path / "p.pddl"), "--json", "-")
    assert code == 0 and json.loads(out)["plan"] == toml_plan and len(toml_plan) == 4


@pytest.mark.parametrize("command", ["run", "plan"])
def test_a_full_grid_with_another_goal_has_no_plan(capsys, tmp_path, policy_file, command):
    full = tmp_path / "full.toml"
    full.write_text('[grid]\nrows = 1\ncols = 2\n[initial]\ncell11 = "a"\ncell12 = "b"\n'
                    '[goal]\ncell11 = "b"\ncell12 = "a"\n')
    extra = ["--policy", str(policy_file)] if command == "run" else []
    code, _, err = cli(capsys, command, "--task", str(full), *extra)
    assert code == 3 and err.count("\n") == 1 and "no" in err.lower()


@pytest.mark.parametrize("change, fragment", [
    ("[cube]\nL = 0.075\n", "too wide"),          # the block fits its cell, not the gripper's jaws
    ("[cube]\nL = 0.2\n", "do not fit cells"),
    ("[grid]\nrows = 11\ncols = 10\n", "at most 100"),
])
def test_run_refuses_impossible_tasks_with_exit_code_2(capsys, tmp_path, policy_file, change, fragment):
    text = GOOD.replace("pitch", "#")
    if change.startswith("[grid]"):
        text = text.replace("[grid]\nrows = 1\ncols = 3\n", change)
    else:
        text = text.replace("[grid]\nrows = 1\ncols = 3", "[grid]\nrows = 1\ncols = 3\npitch = [0.12, 0.15]") + change
    path = tmp_path / "t.toml"
    path.write_text(text)
    code, out, err = cli(capsys, "run", "--task", str(path), "--policy", str(policy_file),
                         "--json", str(tmp_path / "r.json"))
    assert code == 2 and fragment in err and err.startswith("dmptamp: error: ") and err.count("\n") == 1
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("argv, fragment", [
    (["--task", str(SWAP), "--vary-sizes"], "a given task has its own"),
    (["--task", str(SWAP), "--cubes", "2"], "the task file says which cubes"),
    (["--task", str(SWAP), "--rows", "3", "--cols", "2"], "is a 2×3 task"),
])
def test_run_task_options_that_contradict_the_file(capsys, policy_file, argv, fragment):
    code, _, err = cli(capsys, "run", *argv, "--policy", str(policy_file))
    assert code == 2 and fragment in err


def test_the_grid_of_the_cli_is_the_default_without_a_task():
    assert GridSpec().n_cells == 9


def test_a_byte_order_mark_is_read_past_and_plan_refuses_a_grid_the_task_contradicts(tmp_path, capsys):
    """Some editors write a UTF-8 byte order mark first: the file read as one without (an invisible 'got \\ufeff'
    before). `plan --task` took --rows/--cols that a TOML task contradicts without a word (`run` refuses them)."""
    swap = ROOT / "examples" / "swap.toml"
    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + swap.read_bytes())
    assert main(["plan", "--task", str(marked)]) == 0
    marked_plan = capsys.readouterr().out.splitlines()[:-1]   # the actions; the last line's times differ
    assert main(["plan", "--task", str(swap)]) == 0
    assert marked_plan == capsys.readouterr().out.splitlines()[:-1] and len(marked_plan) == 4
    assert main(["plan", "--task", str(swap), "--rows", "5", "--cols", "5"]) == 2
    assert "--rows/--cols: " in capsys.readouterr().err

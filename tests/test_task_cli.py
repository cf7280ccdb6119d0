"""`dmptamp plan`: output formats, random tasks, and one-line errors with the right exit code.

Each test runs the command as the user does, in a fresh interpreter (~0.3 s each).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from dmptamp.task import check_plan, domain_text, grid_problem, plan_task
from dmptamp.task.strips import Action
from dmptamp.world.grid import GridSpec, random_task
from test_task_planner import sliding_tiles
from test_task_strips import APPENDIX_GOAL, APPENDIX_INITIAL, APPENDIX_PLAN


@pytest.fixture
def appendix_files(tmp_path):
    domain_file, problem_file = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    domain_file.write_text(domain_text())
    problem_file.write_text(grid_problem(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL, "appendix").text)
    return str(domain_file), str(problem_file)


def run(*argv: str) -> tuple[int, str, str]:
    done = subprocess.run([sys.executable, "-m", "dmptamp.cli", "plan", *argv], capture_output=True, text=True,
                          timeout=60)
    return done.returncode, done.stdout, done.stderr


def test_plan_prints_actions_in_thesis_notation_then_times(appendix_files):
    code, out, err = run(*appendix_files)
    lines = out.splitlines()
    assert code == 0 and err == ""
    assert len(lines) == 11 and all(line.startswith("pickplace cell1") for line in lines[:10])
    assert lines[-1].startswith("; 10 action(s), planner fd: translate ")
    assert "search" in lines[-1] and "wall" in lines[-1]


def test_the_thesis_task_gets_a_plan_as_short_as_the_thesis_one(appendix_files):
    code, out, _ = run(*appendix_files)
    plan = [Action.parse(line) for line in out.splitlines()[:-1]]
    assert code == 0 and len(plan) == len(APPENDIX_PLAN) == 10
    check_plan(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL, plan)


def test_with_table_3_1_as_the_encoding_the_thesis_plan_itself_comes_out():
    # A* + LM-cut breaks ties its own way; on the pickplace encoding it breaks them as the thesis' planner did.
    plan = plan_task(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL, encoding="pickplace").actions
    assert [str(a) for a in plan] == APPENDIX_PLAN


@pytest.mark.parametrize("planner", ["fd", "fd-lama", "pyperplan"])
def test_json_output(appendix_files, planner):
    code, out, _ = run(*appendix_files, "--planner", planner, "--json", "-")
    data = json.loads(out)
    assert code == 0 and set(data) == {"plan", "length", "planner", "seconds"}
    assert data["planner"] == planner and data["length"] == len(data["plan"]) >= 10
    assert set(data["seconds"]) == {"translate", "search", "wall"}


def test_random_task_writes_pddl_that_plans_the_same(tmp_path):
    code, out, _ = run("--random", "--rows", "3", "--cols", "4", "--cubes", "7", "--seed", "5",
                       "--write-pddl", str(tmp_path / "task"), "--json", "-")
    first = json.loads(out)
    assert code == 0 and first["length"] > 0
    code, out, _ = run(str(tmp_path / "task" / "domain.pddl"), str(tmp_path / "task" / "problem.pddl"), "--json", "-")
    # both optimal; the SAS encoding of --random and the translator's may break ties differently
    second = json.loads(out)
    assert code == 0 and second["length"] == first["length"]
    grid = GridSpec(3, 4)
    initial, goal = random_task(grid, 7, np.random.default_rng(5))
    for plan in (first["plan"], second["plan"]):
        check_plan(grid, initial, goal, [Action.parse(a) for a in plan])


def test_random_task_is_seeded():
    plans = [json.loads(run("--random", "--seed", str(seed), "--json", "-")[1])["plan"] for seed in (1, 1, 2)]
    assert plans[0] == plans[1] != plans[2]


def write(tmp_path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def assert_one_line_error(err: str, *fragments: str) -> None:
    assert err.count("\n") == 1 and err.startswith("dmptamp: error: ") and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err


def test_syntax_error_names_file_and_line(tmp_path, appendix_files):
    text = open(appendix_files[1]).read().replace("(on cell12 cube8)", "(on cell12 cube8")
    code, _, err = run(appendix_files[0], write(tmp_path, "broken.pddl", text))
    assert code == 2
    assert_one_line_error(err, "broken.pddl:6: '(' is never closed")


@pytest.mark.parametrize("old, new, fragment", [
    ("(on cell12 cube8)", "(onn cell12 cube8)", "unknown predicate 'onn'"),
    ("(on cell12 cube8)", "(on cell12 cube88)", "unknown object 'cube88'"),
    ("(on cell11 cube4)", "(on cell11 cube4) (on cell11 cube1)", "the goal puts both cube4 and cube1 on cell11"),
    ("(on cell12 cube1)", "(on cell12 cube4)", "the goal puts cube4 on both cell11 and cell12"),
])
def test_bad_problem_is_exit_code_2(tmp_path, appendix_files, old, new, fragment):
    text = open(appendix_files[1]).read()
    assert old in text
    code, _, err = run(appendix_files[0], write(tmp_path, "bad.pddl", text.replace(old, new, 1)))
    assert code == 2
    assert_one_line_error(err, "bad.pddl:", fragment)


def test_unsolvable_task_is_exit_code_3(tmp_path):
    domain_pddl, problem_pddl = sliding_tiles(2, solvable=False)
    code, _, err = run(write(tmp_path, "d.pddl", domain_pddl), write(tmp_path, "p.pddl", problem_pddl))
    assert code == 3
    assert_one_line_error(err, "no plan exists for", "p.pddl")


def test_time_out_is_exit_code_3(tmp_path):
    domain_pddl, problem_pddl = sliding_tiles(4, solvable=False)
    code, _, err = run(write(tmp_path, "d.pddl", domain_pddl), write(tmp_path, "p.pddl", problem_pddl),
                       "--time-limit", "0.3")
    assert code == 3
    assert_one_line_error(err, "time limit of 0.3 s")


@pytest.mark.parametrize("argv, fragment", [
    (["--random", "x.pddl"], "only one of them"),
    (["--random", "--task", "x.toml"], "only one of them"),
    (["--rows", "4"], "--rows: only valid with --random"),
    ([], "give a DOMAIN and a PROBLEM file, --task FILE or --random"),
    (["--task", "missing.toml"], "cannot read missing.toml"),
    (["--task", "examples/swap.toml", "--seed", "3"], "--seed: only valid with --random"),
    (["--random", "--cubes", "9"], "holds 1 to 8 cubes"),
    (["--random", "--rows", "0"], "at least one row"),
    (["--random", "--seed", "-1"], "--seed must be 0 or more"),
    (["--random", "--time-limit", "0"], "positive number of seconds"),
    (["nothing.pddl", "nothing.pddl"], "cannot read nothing.pddl"),
])
def test_bad_options_are_exit_code_2(argv, fragment):
    code, _, err = run(*argv)
    assert code == 2
    assert_one_line_error(err, fragment)


def test_unknown_planner_is_refused_by_argparse():
    code, _, err = run("--random", "--planner", "lama")
    assert code == 2
    assert_one_line_error(err.replace("dmptamp plan: error:", "dmptamp: error:"), "invalid choice: 'lama'")


def test_an_output_folder_that_is_a_file_is_refused_before_any_work(tmp_path):
    """`plan --write-pddl FILE` and `bench planning --figures FILE` said "File exists" (bench after its run)."""
    (tmp_path / "afile").write_text("")
    for argv in (["plan", "--random", "--write-pddl", str(tmp_path / "afile")],
                 ["bench", "planning", "--max-length", "1", "--tasks", "1", "--figures", str(tmp_path / "afile")]):
        done = subprocess.run([sys.executable, "-m", "dmptamp.cli", *argv], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and "is a file, not a folder" in done.stderr, done.stderr

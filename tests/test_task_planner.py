"""Planner backends on random grid tasks and competition (IPC) tasks, checked by unified-planning's validator;
unsolvable tasks; time-outs; pyperplan's refusal of what it cannot read."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.errors import InputError, InvalidPlanError, NoPlanError, PlannerTimeout
from dmptamp.task import (
    PLANNERS,
    Action,
    domain_text,
    grid_problem,
    min_moves,
    parse_domain,
    parse_problem,
    plan_task,
    solve,
    validate_plan,
)
from dmptamp.task.planner import searched
from dmptamp.task.rearrangement import solve_problem
from dmptamp.world.grid import GridSpec, random_task
from test_task_pddl import IPC_TASKS, ipc_files, ipc_task
from test_task_strips import APPENDIX_GOAL, APPENDIX_INITIAL


def independent_verdicts(domain_pddl: str, problem_pddl: str, plans: list[list]) -> list[bool]:
    """unified-planning's SequentialPlanValidator, which shares no code with dmptamp or the planners:
    whether each plan is valid (the task is read once)."""
    from unified_planning.engines.plan_validator import SequentialPlanValidator
    from unified_planning.engines.results import ValidationResultStatus
    from unified_planning.io import PDDLReader

    reader = PDDLReader()
    problem = reader.parse_problem_string(domain_pddl, problem_pddl)
    validator = SequentialPlanValidator()
    verdicts = []
    for plan in plans:
        up_plan = reader.parse_plan_string(problem, "\n".join(f"({action})" for action in plan))
        verdicts.append(validator.validate(problem, up_plan).status == ValidationResultStatus.VALID)
    return verdicts


def independently_valid(domain_pddl: str, problem_pddl: str, plan: list) -> bool:
    return independent_verdicts(domain_pddl, problem_pddl, [plan])[0]


SIZES = {  # planner → (rows, cols, cubes) of the random tasks it gets
    "fd": [(2, 2, 3), (2, 4, 5), (3, 3, 8), (4, 4, 12)],
    "fd-lama": [(2, 2, 3), (3, 3, 8), (4, 5, 16)],
    "pyperplan": [(2, 2, 3), (2, 3, 4), (3, 3, 6)],
    "closed-form": [(2, 2, 3), (3, 3, 8), (4, 4, 12), (10, 10, 60)],
}


@pytest.mark.parametrize("planner, rows, cols, cubes",
                         [(planner, *size) for planner in PLANNERS for size in SIZES[planner]])
def test_random_tasks_get_valid_plans(planner, rows, cols, cubes):
    grid = GridSpec(rows, cols)
    initial, goal = random_task(grid, cubes, np.random.default_rng(rows + 10 * cols + 100 * cubes))
    result = plan_task(grid, initial, goal, planner)
    larger = planner == "fd" and rows * cols > 9   # fd takes the closed form's plan there (`test_bounds`)
    assert result.planner == ("closed-form" if larger else planner) and result.actions
    assert independently_valid(domain_text(), grid_problem(grid, initial, goal).text, result.actions)
    assert len(result.actions) >= min_moves(initial, goal)
    s = result.seconds
    assert 0 < s.translate <= s.wall and 0 <= s.search <= s.wall


@pytest.mark.parametrize("planner", ["fd", "pyperplan"])
def test_optimal_plans_on_3x3_have_the_minimum_length(planner):
    grid = GridSpec(3, 3)
    rng = np.random.default_rng(7)
    for cubes in ([8, 6, 4, 8, 7, 2] if planner == "fd" else [5, 3]):
        initial, goal = random_task(grid, cubes, rng)
        assert len(plan_task(grid, initial, goal, planner).actions) == min_moves(initial, goal)


def test_fd_finds_a_plan_as_short_as_the_thesis_appendix():
    result = plan_task(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL)
    assert len(result.actions) == 10


def test_goal_already_reached_gives_the_empty_plan():
    for planner in PLANNERS:
        assert plan_task(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_INITIAL, planner).actions == []


def sliding_tiles(side: int, solvable: bool) -> tuple[str, str]:
    """The (side² − 1)-puzzle as PDDL.  Swapping two tiles of the solved board gives an unsolvable
    task (odd permutation) whose goal is still reachable in the delete relaxation, so only a
    search that exhausts all side²!/2 reachable boards can tell."""
    domain_pddl = """(define (domain sliding-tiles)
  (:requirements :strips :typing)
  (:types tile position)
  (:predicates (at ?t - tile ?p - position) (blank ?p - position) (adjacent ?p ?q - position))
  (:action slide
    :parameters (?t - tile ?from ?to - position)
    :precondition (and (at ?t ?from) (blank ?to) (adjacent ?from ?to))
    :effect (and (at ?t ?to) (blank ?from) (not (at ?t ?from)) (not (blank ?to)))))"""
    cells = [(r, c) for r in range(side) for c in range(side)]
    pos = {cell: f"p{r}{c}" for cell, (r, c) in zip(cells, cells, strict=True)}
    adjacent = [f"(adjacent {pos[a]} {pos[b]})" for a in cells for b in cells
                if abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1]
    tiles = [f"t{i}" for i in range(1, side * side)]
    board = list(tiles)
    if not solvable:
        board[0], board[1] = board[1], board[0]
    init = [f"(at {t} {pos[cell]})" for t, cell in zip(board, cells, strict=False)] + [f"(blank {pos[cells[-1]]})"]
    goal = [f"(at {t} {pos[cell]})" for t, cell in zip(tiles, cells, strict=False)]
    problem_pddl = (f"(define (problem tiles{side}) (:domain sliding-tiles)\n"
                    f"  (:objects {' '.join(tiles)} - tile {' '.join(pos.values())} - position)\n"
                    f"  (:init {' '.join(init + adjacent)})\n  (:goal (and {' '.join(goal)})))")
    return domain_pddl, problem_pddl


def parsed(domain_pddl: str, problem_pddl: str):
    task_domain = parse_domain(domain_pddl, "tiles-domain.pddl")
    return task_domain, parse_problem(problem_pddl, task_domain, "tiles.pddl")


@pytest.mark.parametrize("planner", PLANNERS)
def test_unsolvable_task_raises_no_plan(planner):
    with pytest.raises(NoPlanError, match="no plan exists for tiles.pddl"):
        solve(*parsed(*sliding_tiles(2, solvable=False)), planner)


@pytest.mark.parametrize("planner", PLANNERS)
def test_full_grid_has_no_plan(planner):
    grid = GridSpec(1, 3)
    full = {"cell11": "cube1", "cell12": "cube2", "cell13": "cube3"}
    with pytest.raises(NoPlanError, match="no plan exists"):
        plan_task(grid, full, {"cube1": "cell12", "cube2": "cell11"}, planner)


def test_a_user_domain_is_solved_and_validated():
    domain_pddl, problem_pddl = sliding_tiles(2, solvable=True)
    board = problem_pddl.replace("(at t1 p00) (at t2 p01)", "(at t1 p01) (at t2 p11)")
    board = board.replace("(at t3 p10)", "(at t3 p00)")
    board = board.replace("(blank p11)", "(blank p10)")
    for planner in PLANNERS:
        result = solve(*parsed(domain_pddl, board), planner)
        assert independently_valid(domain_pddl, board, result.actions)


@pytest.mark.parametrize("planner, limit", [("fd", 0.5), ("fd-lama", 0.5), ("pyperplan", 0.5)])
def test_time_limit_stops_the_search(planner, limit):
    task = parsed(*sliding_tiles(4 if planner != "pyperplan" else 3, solvable=False))
    started = time.perf_counter()
    with pytest.raises(PlannerTimeout, match=f"within the time limit of {limit:g} s"):
        solve(*task, planner, time_limit=limit)
    assert time.perf_counter() - started < limit + 2.0   # it stops (the task has no plan); slack for a loaded machine


@pytest.mark.parametrize("limit", [0, -1, float("nan"), float("inf"), 3e6])   # 3e6: Python's timers overflowed
def test_time_limit_must_be_positive_and_finite(limit):
    with pytest.raises(InputError, match="positive number of seconds up to 1,000,000"):
        plan_task(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL, time_limit=limit)



# ---------------------------------------------------------------- competition domains (tests/data/ipc)

def our_verdict(task: tuple, plan: list) -> bool:
    try:
        validate_plan(*task, plan)
    except InvalidPlanError:
        return False
    return True


@pytest.mark.parametrize("folder, problem", IPC_TASKS)
def test_ipc_tasks_get_plans_both_validators_accept(folder, problem):
    """Fast Downward plans; our validator and unified-planning's agree on the plan and on its mutations."""
    task = ipc_task(folder, problem)
    plan = solve(*task, "fd").actions
    assert plan
    dropped = [plan[:i] + plan[i + 1:] for i in range(len(plan))]
    swapped = [plan[:i] + [plan[i + 1], plan[i]] + plan[i + 2:] for i in range(len(plan) - 1)]
    texts = [path.read_text() for path in ipc_files(folder, problem)]
    theirs = independent_verdicts(*texts, [plan, *dropped, *swapped])
    ours = [our_verdict(task, p) for p in [plan, *dropped, *swapped]]
    assert theirs[0] and ours[0]
    # A* + LM-cut is optimal with unit costs, so no plan one step shorter is valid
    assert not any(theirs[1:len(plan) + 1]) and not any(ours[1:len(plan) + 1])
    assert ours == theirs  # on the swaps too, valid or not
    assert not all(ours[len(plan) + 1:]) or len(plan) == 1  # some swap breaks the plan


@pytest.mark.parametrize("plan, valid", [
    (["turn_to satellite0 groundstation2 phenomenon6", "turn_to satellite0 groundstation2 groundstation2"], False),
    (["turn_to satellite0 phenomenon6 phenomenon6"], False),
    (["turn_to satellite0 groundstation2 phenomenon6", "turn_to satellite0 phenomenon6 groundstation2"], True),
])
def test_the_independent_validator_sees_the_inequality_too(plan, valid):
    """An action that breaks (not (= ?d_new ?d_prev)) is invalid for both (the goal aside: checked on the prefix)."""
    satellite, problem = ipc_task("satellite")
    steps = [Action.parse(line) for line in plan]
    domain_file, problem_file = ipc_files("satellite")
    # a goal that any applicable plan reaches: what is left to check is applicability
    problem_text = problem_file.read_text().split("(:goal")[0] + "(:goal (and)))"
    task = satellite, parse_problem(problem_text, satellite, "sat.pddl")
    assert our_verdict(task, steps) == valid
    assert independent_verdicts(domain_file.read_text(), problem_text, [plan]) == [valid]


@pytest.mark.parametrize("folder, problem", IPC_TASKS)
def test_pyperplan_refuses_negative_preconditions_and_equality(folder, problem):
    with pytest.raises(InputError, match=r"^pyperplan does not read negative preconditions or equality \(.*"
                                         r"domain.pddl, action '.*': \(not .*\); use --planner fd or fd-lama$"):
        solve(*ipc_task(folder, problem), "pyperplan")


def test_pyperplan_refuses_a_negative_goal_and_reads_what_is_only_declared():
    domain_pddl, problem_pddl = sliding_tiles(2, solvable=True)
    domain_pddl = domain_pddl.replace(":strips :typing", ":strips :typing :equality :negative-preconditions")
    solved = problem_pddl.split("(:goal")[0]  # the solved board, blank at p11
    board = solved + "(:goal (at t3 p11)))"
    assert len(solve(*parsed(domain_pddl, board), "pyperplan").actions) == 1  # declared, not used: pyperplan reads it
    negative = solved + "(:goal (and (at t3 p11) (not (blank p10)))))"
    for planner in ("fd", "fd-lama"):
        assert len(solve(*parsed(domain_pddl, negative), planner).actions) == 2
    with pytest.raises(InputError, match=r"\(tiles.pddl, goal: \(not \(blank p10\)\)\); use --planner fd"):
        solve(*parsed(domain_pddl, negative), "pyperplan")


@pytest.mark.parametrize("goal, length", [("(and (on A B) (not (= A B)))", 2), ("(and (on A B) (= A A))", 2),
                                          ("(and (on A B) (= A B))", None), ("(not (= A A))", None)])
def test_goal_equalities_are_static(goal, length):
    blocks, _ = ipc_task("blocksworld-aima")
    problem = parse_problem("(define (problem p) (:domain blocksworld-aima) (:objects A B C - block)\n"
                            f"(:init (on A Table) (on B Table) (on C A) (clear B) (clear C))\n(:goal {goal}))",
                            blocks, "p.pddl")
    if length is None:
        with pytest.raises(NoPlanError, match="no plan exists for p.pddl"):
            solve(blocks, problem, "fd")
        with pytest.raises(InvalidPlanError, match=r"without reaching the goal: \((not \()?= a [ab]\)+ does not hold"):
            validate_plan(blocks, problem, [])
    else:
        assert len(solve(blocks, problem, "fd").actions) == length


def test_cli_plans_the_ipc_satellite_task(capsys):
    domain_file, problem_file = ipc_files("satellite")
    assert main(["plan", str(domain_file), str(problem_file)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 10 and out[-1].startswith("; 9 action(s), planner fd:")
    assert main(["plan", str(domain_file), str(problem_file), "--planner", "pyperplan"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dmptamp: error: pyperplan does not read") and "--planner fd" in err


@pytest.mark.parametrize("planner", PLANNERS)
def test_an_empty_goal_is_the_empty_plan_for_every_planner(planner):
    """`fd` once said exit 3 ("unsupported feature") where fd-lama and pyperplan gave the empty plan."""
    domain_pddl, problem_pddl = sliding_tiles(2, solvable=True)
    start = problem_pddl.index("(:goal")
    empty = problem_pddl[:start] + "(:goal (and)))"
    result = solve(*parsed(domain_pddl, empty), planner)
    assert result.actions == [] and result.planner == searched(planner)   # closed-form: a PDDL task goes to fd


WIDE_DOMAIN = """(define (domain wide) (:requirements :strips :typing) (:types thing)
 (:predicates (p ?a - thing) (q ?a ?b ?c ?d ?e ?f - thing))
 (:action link :parameters (?a ?b ?c ?d ?e ?f - thing)
  :precondition (and (p ?a) (p ?b) (p ?c) (p ?d) (p ?e) (p ?f)) :effect (q ?a ?b ?c ?d ?e ?f)))"""


WIDE_PROBLEM = (f"(define (problem w) (:domain wide) (:objects {' '.join(f'o{i}' for i in range(14))} - thing) "
                f"(:init {' '.join(f'(p o{i})' for i in range(14))}) (:goal (q o1 o2 o3 o4 o5 o6)))")   # 14⁶ actions


def test_the_time_limit_holds_for_the_translator_too():
    """`plan --time-limit 5` once ran a large grounding for 100 s: the in-process translator cannot be
    interrupted, so with a limit it runs in a child that is killed when the limit is spent (this task grounds
    14⁶ actions: more than a minute untimed).  In a subprocess, so that a translator that ignores the limit
    fails the test in 20 s instead of holding it."""
    problem = WIDE_PROBLEM
    code = ("import sys, time, multiprocessing\n"
            "from dmptamp.errors import PlannerTimeout\n"
            "from dmptamp.task.pddl import parse_domain, parse_problem\n"
            "from dmptamp.task.planner import solve\n"
            "d = parse_domain(sys.argv[1], 'wide.pddl')\n"
            "started = time.perf_counter()\n"
            "try:\n"
            "    solve(d, parse_problem(sys.argv[2], d, 'wide-problem.pddl'), 'fd', time_limit=1.0)\n"
            "except PlannerTimeout as exc:\n"
            "    print(exc)\n"
            "print(round(time.perf_counter() - started, 2), multiprocessing.active_children())\n")
    done = subprocess.run([sys.executable, "-c", code, WIDE_DOMAIN, problem], capture_output=True, text=True,
                          timeout=20)
    said, timing = done.stdout.splitlines()
    assert "within the time limit of 1 s" in said and float(timing.split()[0]) < 5 and timing.endswith("[]")


def test_the_translator_under_a_time_limit_dies_with_a_killed_parent():
    """A hostile tester's SIGTERM (or SIGKILL) to `plan --time-limit 60` left the translator's child grounding
    on, reparented, past the limit: it now asks the kernel to end it with its parent (`children.die_with`)."""
    import signal

    problem = WIDE_PROBLEM
    code = ("import sys, multiprocessing\n"
            "from dmptamp.task.pddl import parse_domain, parse_problem\n"
            "from dmptamp.task.planner import solve\n"
            "d = parse_domain(sys.argv[1], 'wide.pddl')\n"
            "p = parse_problem(sys.argv[2], d, 'wide-problem.pddl')\n"
            "print('planning', flush=True)\n"
            "solve(d, p, 'fd', time_limit=60.0)\n")
    parent = subprocess.Popen([sys.executable, "-c", code, WIDE_DOMAIN, problem], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None and parent.stdout.readline().strip() == "planning"
        child: list[str] = []
        for _ in range(100):
            child = subprocess.run(["pgrep", "-P", str(parent.pid)], capture_output=True, text=True).stdout.split()
            if child:
                break
            time.sleep(0.05)
        assert child, "no translator child started"
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    deadline = time.monotonic() + 10
    while _alive(int(child[0])) and time.monotonic() < deadline:
        time.sleep(0.05)
    survived = _alive(int(child[0]))
    if survived:   # a failing run still leaves no 14⁶-action grounding behind (it took 11 GB and a core)
        os.kill(int(child[0]), signal.SIGKILL)
    assert not survived


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie, dead but not yet reaped by its new parent, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def test_pyperplan_gives_one_plan_whatever_the_interpreters_string_hashes():
    """Three cubes to move, six shortest plans: pyperplan's choice among them followed the interpreter's hash
    seed (4 different plans over 5 seeds before); its search now runs with fixed hashes."""
    import os
    import subprocess
    import sys

    code = ("import dmptamp; t = dmptamp.Task.on_grid(3, 3, initial={'cell11': 'a', 'cell12': 'b', 'cell13': 'c'}, "
            "goal={'cell17': 'a', 'cell18': 'b', 'cell19': 'c'}); "
            "print([str(x) for x in dmptamp.plan(t, planner='pyperplan').actions])")
    plans = {subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONHASHSEED": str(h)},
                            capture_output=True, text=True, timeout=120).stdout for h in range(1, 6)}
    assert len(plans) == 1 and "pickplace" in next(iter(plans))


@pytest.mark.parametrize("planner", PLANNERS)
def test_an_empty_goal_on_the_grid_s_fast_path_is_the_empty_plan(planner, tmp_path):
    """The SAS path gave Fast Downward's A* an empty goal, which it refuses ("Usage error", exit 3)."""
    grid = GridSpec(1, 3)
    initial = {"cell11": "cube1", "cell12": None, "cell13": None}
    assert plan_task(grid, initial, {}, planner).actions == []
    text = grid_problem(grid, initial, {"cube1": "cell11"}).text.replace("(:goal (and (on cell11 cube1)))",
                                                                         "(:goal (and))")
    assert "(:goal (and))" in text
    task_domain = parse_domain(domain_text(), "d.pddl")
    assert solve_problem(task_domain, parse_problem(text, task_domain, "p.pddl"), planner).actions == []


def test_the_grid_planner_names_every_planner_when_one_is_unknown():
    with pytest.raises(InputError, match="unknown planner 'closed_form'; choose one of fd, fd-lama, pyperplan, "
                                         "closed-form"):
        plan_task(GridSpec(1, 2), {"cell11": "cube1", "cell12": None}, {"cube1": "cell12"}, "closed_form")


@pytest.mark.parametrize("planner", PLANNERS)
def test_a_goal_wanting_more_cells_empty_than_the_cubes_leave_is_no_plan_at_once(planner):
    """Eight cubes on 3 × 3 leave one cell free; a goal wanting two empty took A* about 12 s to refuse."""
    grid = GridSpec(3, 3)
    initial = {cell: (f"cube{k}" if k < 9 else None) for k, cell in enumerate(grid.cells, start=1)}
    with pytest.raises(NoPlanError, match="the goal wants 2 cells to hold air, but its 8 cubes leave 1 free"):
        plan_task(grid, initial, {"cell11": None, "cell12": None}, planner)   # before any search


def test_a_random_task_on_one_cell_says_what_is_wrong(capsys):
    from dmptamp.cli import main

    assert main(["plan", "--random", "--rows", "1", "--cols", "1", "--cubes", "1"]) == 2
    assert "a random task needs two cells at least" in capsys.readouterr().err

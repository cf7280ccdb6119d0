"""`dmptamp plan`: a task plan for PDDL files, a task file or a random grid task, in the thesis' notation."""

from __future__ import annotations

import argparse
import time

import numpy as np

from dmptamp.cli.common import JsonOutput, add_json_option
from dmptamp.errors import InputError
from dmptamp.io import check_folder, write_text
from dmptamp.task import (
    PLANNERS,
    PlanResult,
    check_problem,
    domain_text,
    plan_task,
    problem_text,
    read_domain,
    read_problem,
    solve_problem,
)
from dmptamp.task.files import read_any_task
from dmptamp.task.stacking import plan_stacks
from dmptamp.world.grid import GridSpec, check_grid_size, random_task
from dmptamp.world.stacks import StackTask

RANDOM_DEFAULTS = {"rows": 3, "cols": 3, "cubes": 8, "seed": 0}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "plan", help="plan a task: PDDL files, a task file (--task) or a random grid task (--random)",
        description="Print a plan, one action a line (pickplace cell11 cell19 cube3), then its times. "
                    "Exit code 2: bad input; 3: no plan exists or time-out.")
    parser.add_argument("domain", nargs="?", metavar="DOMAIN", help="PDDL domain file")
    parser.add_argument("problem", nargs="?", metavar="PROBLEM", help="PDDL problem file")
    parser.add_argument("--task", metavar="FILE",
                        help="a task file: TOML (a grid task, or stacks with [[places]] or [[blocks]]; see "
                             "examples/), a PDDL problem of the grid domain, or one of the competitions' blocks world")
    parser.add_argument("--planner", choices=PLANNERS, default="fd",
                        help="fd: optimal, A* + LM-cut (on grids larger than 3×3 the closed form's plan first, "
                             "then LAMA's where it meets the lower bound; default); fd-lama: LAMA's first iteration, "
                             "for large tasks; pyperplan: pure-Python A* + LM-cut; closed-form: a grid task's "
                             "optimal plan without search, in milliseconds (fd where it does not apply)")
    parser.add_argument("--time-limit", type=float, metavar="S", help="give up after S seconds (exit code 3)")
    add_json_option(parser, "{plan, length, planner, seconds: {translate, search, wall}}")
    grid = parser.add_argument_group("the grid (of --random, or of a PDDL --task whose name does not say)")
    grid.add_argument("--rows", type=int, help=f"grid rows (default {RANDOM_DEFAULTS['rows']})")
    grid.add_argument("--cols", type=int, help=f"grid columns (default {RANDOM_DEFAULTS['cols']})")
    random = parser.add_argument_group("random task (thesis §3.4)")
    random.add_argument("--random", action="store_true", help="plan a random task instead of PDDL files")
    random.add_argument("--cubes", type=int, help=f"number of cubes (default {RANDOM_DEFAULTS['cubes']})")
    random.add_argument("--seed", type=int, help=f"random seed (default {RANDOM_DEFAULTS['seed']})")
    random.add_argument("--write-pddl", metavar="DIR", help="also write DIR/domain.pddl and DIR/problem.pddl")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    output = JsonOutput(args.json)
    random_options = [f"--{name.replace('_', '-')}" for name in (*RANDOM_DEFAULTS, "write_pddl")
                      if getattr(args, name) is not None]
    files = [f for f in (args.domain, args.problem) if f]
    if sum(map(bool, (args.random, args.task, files))) > 1:
        raise InputError("give DOMAIN and PROBLEM files, --task FILE or --random, only one of them")
    if args.random:
        result = _random(args)
    else:
        if random_options and not (args.task and set(random_options) <= {"--rows", "--cols"}):
            raise InputError(f"{', '.join(random_options)}: only valid with --random")
        if args.task:
            task = read_any_task(args.task, rows=args.rows, cols=args.cols)
            if isinstance(task, StackTask):
                result = plan_stacks(task, args.planner, time_limit=args.time_limit)
            else:
                check_grid_size(task.grid.rows, task.grid.cols)
                if (args.rows, args.cols) not in ((None, None), (task.grid.rows, task.grid.cols)):   # as `run` says
                    raise InputError(f"--rows/--cols: {args.task} is a {task.grid.rows}×{task.grid.cols} task")
                result = plan_task(task.grid, task.initial, task.goal, args.planner, time_limit=args.time_limit)
        elif len(files) == 2:
            task_domain = read_domain(args.domain)
            problem = read_problem(args.problem, task_domain)
            check_problem(task_domain, problem)
            result = solve_problem(task_domain, problem, args.planner, time_limit=args.time_limit, started=started)
        else:
            raise InputError("give a DOMAIN and a PROBLEM file, --task FILE or --random (see 'dmptamp plan --help')")
    output.say(as_text(result))
    output.write(result.to_json(), "plan")
    return 0


def _random(args: argparse.Namespace) -> PlanResult:
    options = {name: RANDOM_DEFAULTS[name] if getattr(args, name) is None else getattr(args, name)
               for name in RANDOM_DEFAULTS}
    if options["seed"] < 0:
        raise InputError(f"--seed must be 0 or more, got {options['seed']}")
    check_grid_size(options["rows"], options["cols"])
    grid = GridSpec(options["rows"], options["cols"])
    initial, goal = random_task(grid, options["cubes"], np.random.default_rng(options["seed"]))
    name = "random-{rows}x{cols}-{cubes}cubes-seed{seed}".format(**options)
    if args.write_pddl:
        folder = check_folder(args.write_pddl, "--write-pddl")
        write_text(folder / "domain.pddl", domain_text())
        write_text(folder / "problem.pddl", problem_text(grid, initial, goal, name))
    return plan_task(grid, initial, goal, args.planner, time_limit=args.time_limit)


def as_text(result: PlanResult) -> str:
    """The plan one action a line, then a ';' comment with the times: still a valid plan file."""
    s = result.seconds
    times = (f"; {len(result.actions)} action(s), planner {result.planner}: translate {s.translate:.3f} s, "
             f"search {s.search:.3f} s, wall {s.wall:.3f} s")
    return "\n".join([*map(str, result.actions), times])

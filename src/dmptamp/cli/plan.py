"""`dmptamp plan`: a task plan for PDDL files or a random grid task, in the thesis' notation."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from dmptamp.cli.common import check_grid_size
from dmptamp.errors import InputError
from dmptamp.io import write_text
from dmptamp.task import (PLANNERS, PlanResult, check_problem, domain_text, plan_task, problem_text, read_domain,
                          read_problem, solve)
from dmptamp.world.grid import GridSpec, random_task

RANDOM_DEFAULTS = {"rows": 3, "cols": 3, "cubes": 8, "seed": 0}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plan", help="plan a task: PDDL files or a random grid task",
        description="Print a plan, one action a line (pickplace cell11 cell19 cube3), then its times. "
                    "Exit code 2: bad input; 3: no plan exists or time-out.")
    parser.add_argument("domain", nargs="?", metavar="DOMAIN", help="PDDL domain file")
    parser.add_argument("problem", nargs="?", metavar="PROBLEM", help="PDDL problem file")
    parser.add_argument("--planner", choices=PLANNERS, default="fd",
                        help="fd: A* + LM-cut, optimal (default); fd-lama: LAMA's first iteration, for large "
                             "tasks; pyperplan: pure-Python A* + LM-cut")
    parser.add_argument("--time-limit", type=float, metavar="S", help="give up after S seconds (exit code 3)")
    parser.add_argument("--json", action="store_true",
                        help="print {plan, length, planner, seconds: {translate, search, wall}}")
    random = parser.add_argument_group("random task (thesis §3.4)")
    random.add_argument("--random", action="store_true", help="plan a random task instead of PDDL files")
    random.add_argument("--rows", type=int, help=f"grid rows (default {RANDOM_DEFAULTS['rows']})")
    random.add_argument("--cols", type=int, help=f"grid columns (default {RANDOM_DEFAULTS['cols']})")
    random.add_argument("--cubes", type=int, help=f"number of cubes (default {RANDOM_DEFAULTS['cubes']})")
    random.add_argument("--seed", type=int, help=f"random seed (default {RANDOM_DEFAULTS['seed']})")
    random.add_argument("--write-pddl", metavar="DIR", help="also write DIR/domain.pddl and DIR/problem.pddl")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    random_options = [f"--{name.replace('_', '-')}" for name in (*RANDOM_DEFAULTS, "write_pddl")
                      if getattr(args, name) is not None]
    if args.random:
        if args.domain or args.problem:
            raise InputError("give DOMAIN and PROBLEM files or --random, not both")
        options = {name: RANDOM_DEFAULTS[name] if getattr(args, name) is None else getattr(args, name)
                   for name in RANDOM_DEFAULTS}
        if options["seed"] < 0:
            raise InputError(f"--seed must be 0 or more, got {options['seed']}")
        check_grid_size(options["rows"], options["cols"])
        grid = GridSpec(options["rows"], options["cols"])
        initial, goal = random_task(grid, options["cubes"], np.random.default_rng(options["seed"]))
        name = "random-{rows}x{cols}-{cubes}cubes-seed{seed}".format(**options)
        text = problem_text(grid, initial, goal, name)
        if args.write_pddl:
            folder = Path(args.write_pddl)
            write_text(folder / "domain.pddl", domain_text())
            write_text(folder / "problem.pddl", text)
        result = plan_task(grid, initial, goal, args.planner, args.time_limit)
    else:
        if random_options:
            raise InputError(f"{', '.join(random_options)}: only valid with --random")
        if not (args.domain and args.problem):
            raise InputError("give a DOMAIN and a PROBLEM file, or --random (see 'dmptamp plan --help')")
        task_domain = read_domain(args.domain)
        task = read_problem(args.problem, task_domain)
        check_problem(task_domain, task)
        result = solve(task_domain, task, args.planner, args.time_limit, started=started)
    print(json.dumps(as_json(result), indent=2) if args.json else as_text(result))
    return 0


def as_json(result: PlanResult) -> dict:
    return {"plan": [str(a) for a in result.actions], "length": len(result.actions), "planner": result.planner,
            "seconds": result.seconds.as_dict()}


def as_text(result: PlanResult) -> str:
    """The plan one action a line, then a ';' comment with the times: still a valid plan file."""
    s = result.seconds
    times = (f"; {len(result.actions)} action(s), planner {result.planner}: translate {s.translate:.3f} s, "
             f"search {s.search:.3f} s, wall {s.wall:.3f} s")
    return "\n".join([*map(str, result.actions), times])

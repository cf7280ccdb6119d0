"""`dmptamp bench`: measurements; `dmptamp bench planning` sets our planner against the IDTMP-style baseline.

Each benchmark is a sub-command registered in `BENCHMARKS` (name → function adding its parser).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmptamp import config as config_mod
from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, add_json_option, finite_float, info, positive_int, seed
from dmptamp.cli.demo import matching_policy
from dmptamp.cli.train import DEFAULT_SEED, run_training
from dmptamp.io import check_folder
from dmptamp.motion.policy import Policy
from dmptamp.task.planner import CLOSED_FORM, PLANNERS

if TYPE_CHECKING:   # the comparison loads MuJoCo, Z3 and OMPL: only when the benchmark runs (fast --help)
    from dmptamp.experiments.comparison import TaskComparison

TARGET_RATIO = 100.0  # the bar at the longest plan with Fast Downward; the thesis: "more than one order of magnitude"
TARGET_RATIO_CLOSED_FORM = 400.0   # with the closed form: no search process, only the motions


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("bench", help="benchmarks: planning (ours vs the IDTMP-style baseline)",
                       description=__doc__.splitlines()[0])
    p.set_defaults(func=lambda args: _usage(p))
    benchmarks = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    for add in BENCHMARKS.values():
        add(benchmarks)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def add_planning(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "planning", help="task + motion planning times by plan length, ours vs IDTMP-style (Fig. 3.7)",
        description="Random 3×3 tasks whose shortest plans have 1 … --max-length actions, planned by Fast Downward + "
                    "policy + DMP and by the IDTMP-style baseline (Z3 + RRT-Connect) in this process; both plans "
                    "validated and executed in the simulator; RRT-Connect also on our plans' actions (motion only).")
    p.add_argument("--max-length", type=positive_int, default=10, metavar="N", help="longest plan (default 10)")
    p.add_argument("--tasks", type=positive_int, default=3, metavar="N", help="tasks per plan length (default 3)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--cubes", type=positive_int, default=8, metavar="N", help="cubes on the grid (default 8)")
    p.add_argument("--time-limit", type=finite_float, default=60.0, metavar="S",
                   help="seconds for one baseline call; a length it cannot finish is reported unsolved (default 60)")
    p.add_argument("--planner", choices=PLANNERS, default="fd",
                   help="our task planner (default fd: A* + LM-cut; closed-form: the grid's optimal plan without "
                        "search, in this process)")
    p.add_argument("--no-sim", action="store_true", help="plan only, do not execute the plans in the simulator")
    p.add_argument("--policy", metavar="PATH",
                   help=f"policy file (default {default_policy_path()}, trained when missing)")
    add_json_option(p, "the results")
    p.add_argument("--figures", metavar="DIR", help="write the Fig. 3.7-like times figure")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="compare the tasks in N local processes (each task's times are measured where it runs)")
    where.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                       help="compare the tasks as Ray tasks, on the cluster at ADDRESS or a local instance")
    p.set_defaults(func=run_planning)


BENCHMARKS: dict[str, Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None]] = {
    "planning": add_planning,
}


def run_planning(args: argparse.Namespace) -> int:
    from dmptamp.experiments.comparison import ComparisonSpec, compare, to_json

    spec = ComparisonSpec(max_length=args.max_length, tasks_per_length=args.tasks, seed=args.seed, cubes=args.cubes,
                          time_limit=args.time_limit, execute=not args.no_sim, planner=args.planner)
    output = JsonOutput(args.json)
    if args.figures:
        check_folder(args.figures, "--figures")   # before the work
    policy = Policy.load(args.policy) if args.policy else matching_policy(default_policy_path())
    if policy is None:  # not saved: `dmptamp train` writes the cached policy
        policy = run_training(config_mod.Config(), DEFAULT_SEED).policy
    info(f"dmptamp bench planning: lengths 1 … {spec.max_length}, {spec.tasks_per_length} task(s) each, "
         f"seed {spec.seed}, our planner {spec.planner}")
    from dmptamp.experiments.engines.parallel import engine_for

    engine = engine_for(args.workers, args.ray)
    runs = compare(policy, spec, on_task=_progress, engine=engine)
    data = to_json(spec, runs)
    output.say(report(data))
    output.write(data)
    if args.figures:
        from dmptamp.experiments.comparison import times_figure

        output.say(f"figure written to {times_figure(data, Path(args.figures) / 'fig3_7_comparison.png')}")
    return 0


def _progress(run: TaskComparison) -> None:
    b = run.baseline
    info(f"  length {run.length:>2}: ours {run.ours.total_s:7.4f} s, baseline "
         f"{f'{b.total_s:7.3f} s' if b.solved else 'unsolved (' + str(b.reason) + ')'}")


def report(data: dict[str, Any]) -> str:
    """The table by plan length, the motion-only comparison, and the claims checked."""
    head = (f"{'length':>6} | {'ours task':>9} {'motion':>8} {'total':>8} | {'IDTMP task':>10} {'motion':>8} "
            f"{'total':>8} {'exec':>6} | {'ratio':>7}")
    ours = "Fast Downward" if data["spec"].get("planner") != CLOSED_FORM else "the closed form"
    lines = [f"planning seconds (median per length): ours = {ours} + policy + DMP, "
             "IDTMP = Z3 iterative deepening + RRT-Connect", head, "-" * len(head)]
    for r in data["lengths"]:
        o, b = r["ours"], r["baseline"]
        if b["solved"]:
            baseline = f"{b['task_s']:>10.4f} {b['motion_s']:>8.4f} {b['total_s']:>8.4f} {b['executed'] or '-':>6}"
            ratio = f"{r['ratio']:>6.1f}×"
        else:
            baseline = f"{'> time limit (' + format(data['spec']['time_limit'], 'g') + ' s)':>35}"
            ratio = f"{'-':>7}"
        lines.append(f"{r['length']:>6} | {o['task_s']:>9.4f} {o['motion_s']:>8.4f} {o['total_s']:>8.4f} | "
                     f"{baseline} | {ratio}")
    g = data["growth_per_action"]
    factor = {k: "n/a" if v is None else f"×{v:.2f}" for k, v in g.items()}
    lines.append(f"task time growth per added action (longer half): ours {factor['ours_task']}, "
                 f"IDTMP {factor['baseline_task']}")
    m = data["motion"]
    lines.append("\nmotion only, same actions (our plans):")
    lines.append(f"{'':<22}{'s / action':>11}{'path m':>9}{'min clear. m':>14}{'median clear.':>15}{'executed':>10}")
    for name, label in (("ours", "policy + DMP"), ("rrt", "RRT-Connect + simpl.")):
        s = m[name]
        if s["path_length_m"] is None:
            lines.append(f"{label:<22}{'no path':>11}")
            continue
        lines.append(f"{label:<22}{s['seconds_per_action']:>11.5f}{s['path_length_m']:>9.3f}{s['min_clearance_m']:>14.4f}"
                     f"{s['median_clearance_m']:>15.4f}{s['executed'] or '-':>10}")
    last = data["lengths"][-1]
    ratio = last["ratio"]
    line = (f"\nat {last['length']} actions: " + ("the baseline did not finish" if ratio is None else
                                                  f"ours is {ratio:.0f}× faster in total planning time"))
    if last["length"] >= 10:
        target = TARGET_RATIO_CLOSED_FORM if data["spec"].get("planner") == CLOSED_FORM else TARGET_RATIO
        line += f" (target ≥ {target:.0f}×: {'met' if ratio is not None and ratio >= target else 'NOT met'})"
    lines.append(line)
    return "\n".join(lines)

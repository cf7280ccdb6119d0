"""`dmptamp run` for towers: a stacking task file (`--task`), or random towers (`--scene stacks`)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, info
from dmptamp.errors import InputError
from dmptamp.io import check_holds, check_writable
from dmptamp.motion.policy import Policy
from dmptamp.world.stacks import StackTask

if TYPE_CHECKING:
    from dmptamp.experiments.stacking import StackRun, StackSpec, StackTotals

SCENES = ("grid", "stacks")


def add_scene_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", choices=SCENES, default=None,
                   help="grid: the thesis' cubes on a grid (default); stacks: random towers of --blocks cubes on "
                        "--places free places")
    p.add_argument("--places", type=int, default=None, metavar="P", help="with --scene stacks: places (default 4)")
    p.add_argument("--blocks", type=int, default=None, metavar="N", help="with --scene stacks: blocks (default 6)")
    p.add_argument("--feedback", choices=("on", "off"), default=None,
                   help="moves that grounding refuses become constraints of the task planner, which plans around "
                        "them (default on); off ends the run at the first refusal, as the thesis")


def stacking(args: argparse.Namespace) -> StackTask | bool:
    """The stacking task of `--task` (a `StackTask`), True for `--scene stacks`, False for the grid."""
    if args.scene != "stacks" and (args.places is not None or args.blocks is not None):
        raise InputError("--places and --blocks: only with --scene stacks")
    return _stacking(args)


def _stacking(args: argparse.Namespace) -> StackTask | bool:
    if args.task:
        from dmptamp.task.files import read_any_task

        task = read_any_task(args.task, rows=args.rows, cols=args.cols)
        if isinstance(task, StackTask):
            if args.scene == "stacks":
                raise InputError("--scene stacks draws random towers; a --task file gives its own")
            return task
        if args.scene == "stacks":
            raise InputError(f"--scene stacks: {args.task} is a grid task")
        return False
    return bool(args.scene == "stacks")


_GRID_ONLY = (("vary_sizes", "--vary-sizes"), ("rows", "--rows"), ("cols", "--cols"), ("cubes", "--cubes"),
              ("pitch", "--pitch"), ("dynamic", "--dynamic"), ("dynamic_rate", "--dynamic-rate"),
              ("reactive", "--reactive"), ("detour", "--detour"), ("figures", "--figures"), ("viewer", "--viewer"))


def spec_of(args: argparse.Namespace, task: StackTask | bool) -> StackSpec:
    """The stacking experiment of the options; InputError for an option towers do not take (yet)."""
    from dmptamp.experiments.stacking import StackSpec
    from dmptamp.sim.stack_faults import STACK_FAULT_KINDS

    given = [flag for name, flag in _GRID_ONLY if getattr(args, name, None) not in (None, False, ())]
    given += ["--grasp"] * (args.grasp != "auto") + ["--resume"] * args.resume
    if given:
        raise InputError(f"{given[0]}: not for towers (yet); towers take --runs, --seed, --planner, --robot, --policy, "
                         "--json, --video, --faults, --fault-kinds, --feedback, --workers and --ray")
    if args.fault_kinds and not args.faults:
        info("dmptamp: warning: --fault-kinds does nothing without --faults RATE")
    faults = dict(faults=args.faults, fault_kinds=tuple(args.fault_kinds or STACK_FAULT_KINDS),
                  feedback=args.feedback != "off")
    if isinstance(task, StackTask):
        return StackSpec(runs=args.runs or 1, seed=args.seed, planner=args.planner, robot=args.robot, task=task,
                         task_file=str(args.task), **faults)
    return StackSpec(runs=args.runs or args.default_runs, seed=args.seed, planner=args.planner, robot=args.robot,
                     places=4 if args.places is None else args.places, blocks=6 if args.blocks is None else args.blocks,
                     **faults)


def run_towers(args: argparse.Namespace, task: StackTask | bool) -> int:
    """Run the stacking experiment; exit 0 when every task completed with every action, 3 when the others ended
    because no plan grounds under the constraints fed back from motion, else 1."""
    from dmptamp.experiments.engines.parallel import RAY_VIDEO, Ray, engine_for, label
    from dmptamp.experiments.stacking import experiment
    from dmptamp.task.stacking import plan_stacks

    spec = spec_of(args, task)
    engine = engine_for(args.workers, args.ray)
    output = JsonOutput(args.json)
    if args.video:
        if isinstance(engine, Ray):
            raise InputError(RAY_VIDEO)   # before the policy loads (`experiment` refuses it too)
        check_writable(args.video)
        check_holds(args.video, "video", "--video")
    if spec.task is not None:
        plan_stacks(spec.task, spec.planner)   # no plan: exit code 3, before the simulator
    policy = Policy.load(args.policy or default_policy_path())
    what = f"the stacking task of {spec.task_file}" if spec.task_file else \
        f"random towers of {spec.blocks} blocks on {spec.places} places"
    info(f"dmptamp run: seed {spec.seed}, {spec.runs} run(s) of {what} ({spec.robot}; {label(engine)})")
    outcome = experiment(policy, spec, video=args.video, on_run=lambda k, run: _print_run(k, spec.runs, run),
                         engine=engine)
    totals = outcome.totals
    output.say(summary(spec, totals))
    output.write(outcome.data)
    if args.video:
        output.say(f"video of run 1 written to {args.video}")
    if totals.no_grounded_plan and totals.tasks_completed + totals.no_grounded_plan == totals.runs:
        return 3   # the planner proved that no plan avoids what motion refused (the constraints are in the JSON)
    if spec.faults > 0:   # failed actions are expected; every fault must be seen and every task completed
        return 0 if totals.tasks_completed == totals.runs and totals.faults_detected == totals.faults_injected else 1
    return 0 if totals.tasks_completed == totals.runs and totals.succeeded == totals.actions else 1


def _print_run(k: int, total: int, run: StackRun) -> None:
    rec = run.record
    ok = sum(a.success for a in rec.actions)
    status = "done" if rec.completed else f"FAILED: {rec.reason}"
    worst = f"{max(rec.offsets) * 1000:.1f} mm" if rec.offsets else "—"   # nothing placed: no offset
    info(f"run {k + 1:>3}/{total}  plan {rec.plan_length:>2}  actions {ok}/{len(rec.actions)} ok  replans "
         f"{rec.replans}  offset ≤ {worst}  {run.seconds:5.1f} s  {status}")


def summary(spec: StackSpec, t: StackTotals) -> str:
    scene = f"the task of {spec.task_file}" if spec.task_file else f"random towers, {spec.blocks} blocks on " \
                                                                     f"{spec.places} places"
    worst = "—" if t.worst_offset_mm is None else f"{t.worst_offset_mm:.1f} mm"
    lines = [f"seed {spec.seed}, {t.runs} run{'s' if t.runs != 1 else ''}, {spec.robot}: {scene}",
             f"  {'pickplace actions':<34}{t.actions:>8}",
             f"  {'succeeded':<34}{t.succeeded:>8}",
             f"  {'succeeded at the first attempt':<34}{t.first_attempt:>8}",
             f"  {'refused (beyond the policy)':<34}{t.refused:>8}",
             f"  {'collisions':<34}{t.collisions:>8}",
             f"  {'runs ended with a block fallen':<34}{t.fell:>8}",
             f"  {'constraints fed back from motion':<34}{t.constraints:>8}",
             *([f"  {'no plan grounds under them':<34}{t.no_grounded_plan:>8}"] if t.no_grounded_plan else []),
             f"  {'tasks completed':<34}{t.tasks_completed:>8}",
             f"  {'worst release off centre':<34}{worst:>8}",
             f"  {'time per run':<34}{t.seconds_per_run:>7.1f} s"]
    if spec.faults > 0:
        lines.append(f"  {'faults injected, detected':<34}{t.faults_injected:>4}, {t.faults_detected}")
    return "\n".join(lines)

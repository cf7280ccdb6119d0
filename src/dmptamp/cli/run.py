"""`dmptamp run`: rearrangement tasks end to end in MuJoCo — the experiments of thesis §3.4 (random tasks),
§3.5 (--vary-sizes), or your own task (--task FILE)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from dmptamp import thesis as thesis_numbers
from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, add_json_option, info, positive_int, probability, robot_option, seed
from dmptamp.cli.stacks import add_scene_options, run_towers, stacking
from dmptamp.errors import InputError
from dmptamp.io import check_folder, check_holds, check_writable
from dmptamp.motion.policy import Policy
from dmptamp.task.planner import PLANNERS
from dmptamp.world.grasps import GRASP_MODES
from dmptamp.world.grid import MAX_PITCH, PITCH, check_grid_size
from dmptamp.world.robots import ROBOT_NAMES

DYNAMIC_KINDS = ("intruder", "moved-target", "occupied-target")   # `sim.dynamic.DYNAMIC_KINDS`, without MuJoCo

if TYPE_CHECKING:  # the simulator and plotting load only when a command runs (fast --help, fast `plan`)
    from dmptamp.experiments.engines.parallel import Engine, Job
    from dmptamp.experiments.run import Run
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.totals import Totals
    from dmptamp.sim.viewer import LiveViewer


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("run", help="run rearrangement tasks end to end in the simulator: random ones, or yours",
                       description=__doc__)
    add_experiment_options(p)
    p.set_defaults(func=run)


def add_experiment_options(p: argparse.ArgumentParser, runs: int = 20, *, outputs: bool = True) -> None:
    """The options of an experiment; `outputs` False leaves out --json, --figures and --video (`demo` writes
    them into its --out folder)."""
    p.add_argument("--task", metavar="FILE", help="run this task (TOML, see examples/: a grid task or stacks; a PDDL "
                                                  "problem of the grid domain or of the competitions' blocks world) "
                                                  "instead of random ones; --runs then defaults to 1")
    if outputs:
        add_scene_options(p)
    else:
        p.set_defaults(scene=None, places=None, blocks=None, feedback=None)
    p.add_argument("--runs", type=positive_int, default=None, metavar="N",
                   help=f"number of tasks (default {runs}; 1 with --task)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="random seed of the experiment (default 0)")
    p.add_argument("--vary-sizes", action="store_true",
                   help="§3.5: random block size and cell noise per run (Table 3.4)")
    p.add_argument("--rows", type=positive_int, default=None, metavar="R", help="grid rows (default 3)")
    p.add_argument("--cols", type=positive_int, default=None, metavar="C", help="grid columns (default 3)")
    p.add_argument("--cubes", type=positive_int, default=None, metavar="N", help="cubes (default: all cells but one)")
    p.add_argument("--pitch", nargs=2, type=distance, default=None, metavar=("VX", "VY"),
                   help="cell spacing of random tasks in m (default 0.10 0.15, Table 3.2); dense pitches make "
                        "grasps need neighbouring cells empty, which the task planner then knows")
    p.add_argument("--dynamic", nargs="+", metavar="KIND", choices=DYNAMIC_KINDS,
                   help="people and things moving during actions: intruder (a forearm crossing the hand's path), "
                        "moved-target (the cube to pick is moved while the hand approaches), occupied-target (a "
                        "cube is set down on the target while the hand carries its own there)")
    p.add_argument("--dynamic-rate", type=probability, default=None, metavar="P",
                   help="the probability that an action gets a dynamic event (default 0.5)")
    p.add_argument("--reactive", choices=("on", "off"), default=None,
                   help="react while moving (default on); off runs the same episodes open loop, as the thesis")
    p.add_argument("--detour", choices=("on", "off"), default=None,
                   help="with --reactive on: go around an intruder that came to rest in the way (default on); "
                        "off waits for it to leave")
    p.add_argument("--grasp", choices=GRASP_MODES, default="auto",
                   help="grasp yaw: auto chooses jaws along Y or X from the surroundings; fixed keeps the "
                        "thesis' jaws along Y (default auto)")
    p.set_defaults(default_runs=runs)
    p.add_argument("--planner", choices=PLANNERS, default="fd",
                   help="task planner (default fd; closed-form: the grid's optimal plan without search, see plan)")
    p.add_argument("--robot", type=robot_option, default="gripper", metavar="ROBOT",
                   help=f"the hand: a floating parallel-jaw gripper, the Franka Panda arm, an arm of robosuite's files "
                        f"with the Franka hand ({', '.join(ROBOT_NAMES)}), or your arm's MJCF file PATH.xml with its "
                        "two-finger gripper (default gripper)")
    p.add_argument("--policy", metavar="PATH", help=f"policy file (default: {default_policy_path()})")
    if outputs:
        add_json_option(p, "the results")
        p.add_argument("--figures", metavar="DIR", help="write Fig. 3.7, 3.8/3.9 equivalents and trajectory plots")
        p.add_argument("--video", metavar="PATH", help="write an MP4 of the first run")
    else:
        p.set_defaults(json=None, figures=None, video=None)
    p.add_argument("--viewer", nargs="?", type=viewer_speed, const=1.0, metavar="SPEED",
                   help="show the runs in MuJoCo's viewer while they execute, at SPEED × real time (default 1; "
                        "0: as fast as they compute); needs a display (headless: under Xvfb)")
    if outputs:
        add_parallel_options(p)
    else:
        add_parallel_options(p, resume="the runs already journaled in DIR/run.json.jsonl of --out DIR")
    p.add_argument("--faults", type=probability, default=0.0, metavar="RATE",
                   help="inject a fault into each action with probability RATE "
                        "(default 0; the fault model: docs/faults.md)")
    p.add_argument("--fault-kinds", nargs="+", metavar="KIND",
                   help="among slip, nudge, move, remove, turn "
                        "(default: slip nudge move; a removal makes the goal unreachable)")


def add_parallel_options(p: argparse.ArgumentParser, *,
                         resume: str = "the runs already journaled in PATH.jsonl (needs --json PATH)") -> None:
    """--workers, --ray and --resume: where the runs execute, and picking up an interrupted experiment."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="run the tasks in N local processes (results identical to a serial run)")
    where.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                       help="run the tasks as Ray tasks on the cluster at ADDRESS (HOST:PORT), or on a local "
                            "instance started for the command when no ADDRESS is given")
    p.add_argument("--resume", action="store_true", help=f"skip {resume} and finish the rest")


def engine_from(args: argparse.Namespace) -> Engine:
    from dmptamp.experiments.engines.parallel import engine_for

    return engine_for(args.workers, args.ray)


def viewer_speed(text: str) -> float:
    from dmptamp.cli.common import finite_float

    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"the viewer's speed is a factor of real time ≥ 0, got {value:g}")
    return value


class _Watched:
    """--viewer: the runs one after the other in this process, each shown in MuJoCo's viewer as it
    executes (an `experiments.engines.parallel.Engine`); the window closes after the last run."""

    name = "serial"

    def __init__(self, viewer: LiveViewer) -> None:
        self.viewer = viewer

    def runs(self, policy: Policy, jobs: list[Job], video: str | Path | None) -> Iterator[tuple[Hashable, Run]]:
        from dmptamp.experiments.rearrangement import run_one

        with self.viewer:
            for n, (key, spec, k, run_seed) in enumerate(jobs):
                yield key, run_one(policy, spec, k, run_seed, video=video if n == 0 else None, viewer=self.viewer)


def watched_engine(args: argparse.Namespace) -> Engine | None:
    """The engine of --viewer (None without it); `InputError` (exit code 2) where no display is usable."""
    if args.viewer is None:
        return None
    if args.workers or args.ray is not None:
        raise InputError("--viewer shows runs that execute in this process; leave out --workers and --ray")
    from dmptamp.sim.viewer import LiveViewer
    from dmptamp.world.robots import robot

    return _Watched(LiveViewer(speed=args.viewer, azimuth=robot(args.robot).camera_azimuth))


def spec_from(args: argparse.Namespace) -> ExperimentSpec:
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.sim.faults import RECOVERABLE, parse_kinds

    options: dict[str, Any] = dict(seed=args.seed, vary_sizes=args.vary_sizes, planner=args.planner, robot=args.robot,
                                   faults=args.faults, fault_kinds=parse_kinds(args.fault_kinds or RECOVERABLE),
                                   grasp=args.grasp, dynamic=tuple(args.dynamic or ()),
                                   dynamic_rate=0.5 if args.dynamic_rate is None else args.dynamic_rate,
                                   reactive=args.reactive != "off", detour=args.detour != "off",
                                   feedback=args.feedback != "off")
    if args.task:
        if args.pitch is not None:
            raise InputError("--pitch: the task file gives the cell spacing (its [grid] pitch)")
        from dmptamp.task.files import read_any_task
        from dmptamp.task.rearrangement import min_moves
        from dmptamp.world.stacks import StackTask

        if args.cubes is not None:
            raise InputError("--cubes: the task file says which cubes there are")
        task = read_any_task(args.task, rows=args.rows, cols=args.cols)
        if isinstance(task, StackTask):
            raise InputError(f"{args.task} is a stacking task: 'dmptamp run --task' runs it, not this command")
        check_grid_size(task.grid.rows, task.grid.cols)
        # a full grid whose goal differs: no plan (exit code 3), before the simulator
        if not task.partial:
            min_moves(task.initial, task.goal)
        if (args.rows, args.cols) not in ((None, None), (task.grid.rows, task.grid.cols)):
            raise InputError(f"--rows/--cols: {args.task} is a {task.grid.rows}×{task.grid.cols} task")
        spec = ExperimentSpec.of_task(task, runs=args.runs or 1, task_file=str(args.task), **options)
        solvable(spec)   # no plan with the grasps' requirements: exit code 3, before the simulator
        return spec
    rows, cols = args.rows or 3, args.cols or 3
    check_grid_size(rows, cols)
    cells = rows * cols
    cubes = args.cubes if args.cubes is not None else cells - 1
    if cubes >= cells:
        raise InputError(f"a {rows}×{cols} grid holds at most {cells - 1} cubes (one cell must stay free), got {cubes}")
    pitch = tuple(args.pitch) if args.pitch is not None else PITCH
    return ExperimentSpec.of(runs=args.runs or args.default_runs, rows=rows, cols=cols, cubes=cubes, pitch=pitch,
                          **options)


def solvable(spec: ExperimentSpec) -> None:
    """Plan a given task once with the grasps' requirements of its pitch and hand (`NoPlanError` if none)."""
    from dmptamp.config import GroundingConfig
    from dmptamp.task.rearrangement import plan_task
    from dmptamp.world.grasps import grasp_rules
    from dmptamp.world.robots import robot

    if spec.source.task is None or spec.grasp == "fixed":
        return
    hand, layout = robot(spec.robot).geometry(), spec.source.task.layout
    rules = grasp_rules(hand, layout.grid, layout.cube, hand.grasp_height(layout.cube),
                        margin=GroundingConfig().footprint_margin)
    plan_task(layout.grid, spec.source.task.initial, spec.source.task.goal, planner=spec.planner, rules=rules)


def distance(text: str) -> float:
    from dmptamp.cli.common import finite_float

    value = finite_float(text)
    if not 0 < value <= MAX_PITCH:
        raise argparse.ArgumentTypeError(f"a cell spacing in m must lie in (0, {MAX_PITCH:g}], got {value:g}")
    return value


def engine_label(engine: Engine) -> str:
    from dmptamp.experiments.engines.parallel import label

    return label(engine)


@contextmanager
def progress(total: int) -> Iterator[tqdm[None]]:
    """One progress bar over all runs, on stderr; lines printed meanwhile go above it (`bar.write`)."""
    with tqdm(total=total, desc="runs", unit="run", file=sys.stderr, leave=False, disable=None) as bar:
        yield bar


def print_run(k: int, total: int, run: Run, *, write: Callable[[str], None] | None = None) -> None:
    rec = run.record
    ok = sum(a.success for a in rec.actions)
    size = (f"  L {run.layout.cube.L * 100:.1f} cm H {run.layout.cube.H * 100:.1f} cm"
            if run.layout.cube.H != 0.04 or run.layout.cube.L != 0.04 else "")
    status = ("done" if rec.completed else f"unsolvable, not attempted: {rec.reason}" if rec.unsolvable
              else f"FAILED: {rec.reason}")
    faults = ""
    if run.faults:
        from dmptamp.sim.faults import assess

        seen = assess(run.faults, rec.anomalies)
        faults = f"  faults {len(seen)} ({sum(f.detected for f in seen)} detected)"
    worst = max((a.tracking.max for a in rec.actions if a.tracking is not None), default=None)
    tracking = f"  tracking ≤ {worst * 1000:.1f} mm" if worst is not None else ""
    (write or info)(f"run {k + 1:>3}/{total}  plan {rec.plan_length:>2}  actions {ok}/{len(rec.actions)} ok  "
                    f"replans {rec.replans}{faults}{tracking}  {run.seconds:5.1f} s{size}  {status}")


def summary(spec: ExperimentSpec, totals: Totals) -> str:
    source = spec.source
    as_thesis = (source.task is None and source.pitch == PITCH
                 and thesis_numbers.same_setup(spec.runs, source.rows, source.cols, source.cubes))
    reported = thesis_numbers.RUN[source.vary_sizes]
    t, shapes = totals.actions, totals.shapes.distinct_shapes
    thesis = ({"actions": reported["actions"], "shapes": reported["distinct_shapes"]} if as_thesis
              else {"actions": "—", "shapes": "—"})
    section = ""
    if (source.rows, source.cols) == (3, 3):
        section = ", varying sizes (§3.5)" if source.vary_sizes else " (§3.4)"
    if source.pitch != PITCH:
        section = f", pitch {source.pitch[0]:g} × {source.pitch[1]:g} m"
    if source.task_file:
        section = f": the task of {source.task_file}"
    lines = [
        f"seed {spec.seed}, {t.runs} run{'s' if t.runs != 1 else ''} on a {source.rows}×{source.cols} grid "
        f"with {source.cubes} cubes{section}",
        f"{'':<34}{'this run':>10}{'thesis':>10}",
        f"  {'pickplace actions':<32}{t.actions:>10}{thesis['actions']:>10}",
        f"  {'succeeded':<32}{t.succeeded:>10}{thesis['actions']:>10}",
        f"  {'succeeded at the first attempt':<32}{t.first_attempt:>10}{thesis['actions']:>10}",
        f"  {'collisions':<32}{t.collisions:>10}{0 if as_thesis else '—':>10}",
        f"  {'tasks completed':<32}{t.tasks_completed:>10}{20 if as_thesis else '—':>10}",
        f"  {'distinct (r_c, r_L) shapes':<32}{shapes:>10}{thesis['shapes']:>10}",
    ]
    return "\n".join([*lines, *totals.notes(spec)])


def execute(args: argparse.Namespace, policy: Policy) -> Totals:
    from dmptamp.experiments.engines.execution import execute as execute_runs
    from dmptamp.experiments.engines.journal import journal_path

    spec = spec_from(args)
    output = JsonOutput(args.json)
    check_options(args)
    journal = journal_path(args.json) if args.json not in (None, "-") else None
    if args.video:
        check_writable(args.video)
        check_holds(args.video, "video", "--video")
    engine = watched_engine(args) or engine_from(args)
    what = f"the task of {spec.source.task_file}" if spec.source.task_file else "random tasks"
    info(f"dmptamp run: seed {spec.seed}, {spec.runs} run(s) of {what} ({engine_label(engine)})")
    with progress(spec.runs) as bar:
        def finished(k: int, run: Run) -> None:
            bar.update(1)
            print_run(k, spec.runs, run, write=lambda line: bar.write(line, file=sys.stderr))

        outcome = execute_runs(policy, spec, engine=engine, journal=journal, resume=args.resume, video=args.video,
                               on_run=finished)
    if outcome.resumed:
        info(f"{outcome.resumed} run(s) taken from {journal}")
    done = outcome.totals
    output.say(summary(spec, done) + f"\n  elapsed: {outcome.elapsed_s:.1f} s ({engine_label(engine)})")
    output.write(outcome.data)
    if args.figures:
        from dmptamp.experiments.reporting.run_figures import run_figures
        from dmptamp.world.robots import robot

        for fig in run_figures(outcome.fresh, args.figures, vary_sizes=spec.source.vary_sizes,
                               hand=robot(spec.robot).geometry()):
            output.say(f"figure written to {fig}")
    if args.video:
        output.say(f"video of run 1 written to {Path(args.video)}")
    return done


def check_options(args: argparse.Namespace) -> None:
    """What can be refused before the policy is loaded and any run starts."""
    if args.resume and args.json in (None, "-"):
        raise InputError("--resume needs --json PATH: the finished runs are journaled in PATH.jsonl")
    if args.resume and args.figures:
        raise InputError("--figures needs every run's paths, which the journal does not keep; "
                         "draw them in a run without --resume")
    if args.figures:
        check_folder(args.figures, "--figures")
    if args.ray not in (None, "local"):
        from dmptamp.experiments.engines.parallel import reachable

        reachable(args.ray)


def idle_options(args: argparse.Namespace) -> list[str]:
    """The options given that change nothing, each as a warning."""
    idle = ["--feedback does nothing with --planner pyperplan (Table 3.1's PDDL carries no constraints)"] \
        if args.planner == "pyperplan" and args.feedback == "on" else []
    idle += [f"--{name} does nothing without --dynamic" for name, value in
            (("reactive", args.reactive), ("detour", args.detour), ("dynamic-rate", args.dynamic_rate))
            if value is not None and not args.dynamic]
    if args.fault_kinds and not args.faults:
        idle.append("--fault-kinds does nothing without --faults RATE")
    if args.detour is not None and args.reactive == "off":
        idle.append("--detour does nothing with --reactive off (the hand never stops for the forearm)")
    return idle


def run(args: argparse.Namespace) -> int:
    towers = stacking(args)
    if towers is not False:
        return run_towers(args, towers)
    check_options(args)
    for line in idle_options(args):   # once, before the policy is loaded
        info(f"dmptamp: warning: {line}")
    policy = Policy.load(args.policy or default_policy_path())
    totals = execute(args, policy)
    # with faults, failed actions are expected; every fault must be seen and every task completed
    # random tasks that no plan solves (dense pitches) are reported and never attempted: they fail nothing
    t, faults = totals.actions, totals.faults
    if totals.feedback.no_grounded_plan and t.tasks_completed + totals.feedback.no_grounded_plan == t.runs:
        return 3   # the planner proved that no plan avoids what motion refused (the constraints are in the JSON)
    actions_ok = t.succeeded == t.actions or args.faults > 0
    completed = t.tasks_completed == t.runs - t.unsolvable
    return 0 if actions_ok and completed and faults.faults_detected == faults.faults_injected else 1

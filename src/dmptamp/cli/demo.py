"""`dmptamp demo`: the main job on built-in defaults — train (if no policy is cached), then §3.4's 20 runs."""

from __future__ import annotations

import argparse
import os
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from dmptamp import config as config_mod
from dmptamp.api import default_policy_path
from dmptamp.children import die_with
from dmptamp.cli.common import info
from dmptamp.cli.run import add_experiment_options, execute
from dmptamp.cli.train import DEFAULT_SEED, demonstration_table, run_training, summary_table
from dmptamp.errors import PolicyError
from dmptamp.io import check_folder, write_json
from dmptamp.motion.demonstration import recorded
from dmptamp.motion.policy import Policy
from dmptamp.threads import single_blas_thread


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("demo",
                       help="train if needed, run the 20-task experiment, write results, figures, a video, a report",
                       description=__doc__)
    add_experiment_options(p, outputs=False)
    p.add_argument("--out", metavar="DIR", default="results/demo",
                   help="results folder (default results/demo): run.json, figures/, the videos, report.html")
    p.add_argument("--demo", metavar="FILE", action="append",
                   help="train from this recorded demonstration (as `train --demo`; the policy goes to DIR/policy.npz, "
                        "the cached one stays untouched)")
    p.set_defaults(func=run)


def matching_policy(path: Path) -> Policy | None:
    """The policy at `path` if it exists and was trained with the default settings."""
    if not path.exists():
        info(f"no policy at {path}: training one (seed {DEFAULT_SEED})")
        return None
    try:
        policy = Policy.load(path, expect=config_mod.Config())
    except PolicyError as exc:
        info(f"not using {path} ({exc}); training a new policy")
        return None
    info(f"using the trained policy {path}")
    return policy


DENSE_PITCH = (0.10, 0.065)   # too tight along Y for the jaws: grasps turn to X (docs/results.md: Two grasp yaws)


def dense_run(policy: Policy, out: Path, *, seed: int, robot: str) -> None:
    """One run at a dense pitch, for the report: its JSON, video and grasp-yaw figure beside the main run."""
    from dmptamp.experiments.rearrangement import run_experiment, to_json
    from dmptamp.experiments.reporting.run_figures import grasp_yaws
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.world.robots import robot as robot_of

    spec = ExperimentSpec.of(runs=1, seed=seed, robot=robot, pitch=DENSE_PITCH)
    info(f"a dense layout for the report: 1 run at a pitch of {DENSE_PITCH[0]} × {DENSE_PITCH[1]} m")
    runs = run_experiment(policy, spec, video=out / "dense.mp4")
    write_json(out / "dense.json", to_json(spec, runs))
    grasp_yaws(runs[0], robot_of(robot).geometry(), out / "figures" / "dense_grasp_yaws.png")
    info(f"dense run: {'completed' if runs[0].record.completed else runs[0].record.reason}; "
         f"video {out / 'dense.mp4'}")


def intrusion_runs(policy: Policy, out: Path, *, seed: int, robot: str) -> None:
    """One run with an intruding forearm, reactive and the same episode open loop, for the report: both
    videos, the separation and phase rate over time of the closest intrusion, and a detour around the
    forearm at rest if the run took one."""
    from dmptamp.control.separation import SeparationMonitoring
    from dmptamp.experiments.rearrangement import run_experiment, to_json
    from dmptamp.experiments.reporting.run_figures import detour, intrusion, nearest_detour
    from dmptamp.experiments.spec import ExperimentSpec

    runs = {}
    for reactive, name in ((True, "intrusion"), (False, "intrusion_open_loop")):
        spec = ExperimentSpec.of(runs=1, seed=seed, robot=robot, dynamic=("intruder",), reactive=reactive)
        info(f"an intruding forearm for the report: 1 run, reactive {'on' if reactive else 'off'}")
        runs[reactive] = run_experiment(policy, spec, video=out / f"{name}.mp4")[0]
        write_json(out / f"{name}.json", to_json(spec, [runs[reactive]]))
    events = [e for e in runs[True].events if e.trace]
    if events:
        closest = min(events, key=lambda e: e.min_separation_m or 0.0)
        blind = next((e for e in runs[False].events if e.action == closest.action and e.trace), None)
        intrusion(closest, blind, SeparationMonitoring(), out / "figures" / "intrusion.png")
    nearest = nearest_detour(runs[True].events)
    if nearest is not None:
        detour(nearest, SeparationMonitoring(), out / "figures" / "detour.png")


def tower_run(policy: Policy, out: Path, *, seed: int, robot: str) -> None:
    """Six blocks spread on the table built into one tower, for the report: its JSON (`tower.json`) and video."""
    from dmptamp.experiments.stacking import StackSpec, experiment
    from dmptamp.world.stacks import BlockSize, On, Scene, StackTask, row_places

    blocks = [f"b{i}" for i in range(1, 7)]
    scene = Scene(row_places(len(blocks)), dict.fromkeys(blocks, BlockSize()))
    goal = tuple(On(upper, lower) for upper, lower in zip(blocks, blocks[1:], strict=False))   # b1 on b2 … on b6
    task = StackTask(scene, {p: (b,) for p, b in zip(scene.place_names, blocks, strict=True)}, goal, "tower")
    spec = StackSpec(runs=1, seed=seed, robot=robot, task=task, task_file="built in: six blocks into one tower")
    info("a tower for the report: six blocks spread on the table built into one")
    record = (outcome := experiment(policy, spec, video=out / "tower.mp4")).runs[0].record
    write_json(out / "tower.json", outcome.data)
    info(f"tower: {'completed' if record.completed else record.reason}; video {out / 'tower.mp4'}")


def arm_clip(policy: Policy, arm: str, out: Path, seed: int) -> str:
    """One pick-and-place of §3.4's scene by a built-in arm, for the report: `arm_NAME.mp4` and its JSON.
    Returns the line to print."""
    from dmptamp.experiments.rearrangement import run_experiment, to_json
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.world.task import Task

    task = Task.on_grid(3, 3, initial={"cell11": "cube1", "cell14": "cube2"},
                        goal={"cell17": "cube1", "cell14": "cube2"})
    spec = ExperimentSpec.of(runs=1, seed=seed, robot=arm, rows=3, cols=3, cubes=2, task=task,
                             task_file="built in: one pick-and-place")
    [done] = run_experiment(policy, spec, video=out / f"arm_{arm}.mp4")
    write_json(out / f"arm_{arm}.json", to_json(spec, [done]))
    return f"{arm}: {'completed' if done.record.completed else done.record.reason}; video {out / f'arm_{arm}.mp4'}"


def arm_clips(policy: Policy, out: Path, seed: int) -> Future[list[str]]:
    """Every built-in arm's clip (`arm_clip`), in one worker process beside the main experiment (the machine
    has a core for it: the clips add no wall time); the worker ends with this process, however it ends."""
    from dmptamp.world.robots import ARM_NAMES

    pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"), initializer=_start_clips,
                               initargs=(os.getpid(),))
    clips = pool.submit(_clips, policy, ARM_NAMES, out, seed)
    pool.shutdown(wait=False)
    return clips


def _start_clips(parent: int) -> None:
    die_with(parent)
    single_blas_thread()


def _clips(policy: Policy, arms: tuple[str, ...], out: Path, seed: int) -> list[str]:
    return [arm_clip(policy, arm, out, seed) for arm in arms]


def run(args: argparse.Namespace) -> int:
    if args.viewer is not None:   # no display: exit code 2 now, not after the training
        from dmptamp.sim.viewer import check_display

        check_display()
    out = check_folder(args.out, "--out")
    policy_path = Path(args.policy) if args.policy else default_policy_path()
    cfg = config_mod.Config()
    demonstration = None if not args.demo else recorded(args.demo, cfg.dmp)   # exit 2 before any work
    policy = matching_policy(policy_path) if demonstration is None else None
    if policy is None:
        if demonstration is not None:
            print(demonstration_table(demonstration) + "\n")
        result = run_training(cfg, DEFAULT_SEED, demonstration)
        # a policy that is there but does not fit stays untouched; the new one goes beside the results
        target = out / "policy.npz" if policy_path.exists() or demonstration is not None else policy_path
        result.policy.save(target)
        info(f"policy written to {target}")
        print(summary_table(result))
        write_json(out / "train.json", result.summary())
        from dmptamp.experiments.reporting.figures import training_figures

        training_figures(result, out / "figures")
        policy = result.policy
    args.json, args.figures, args.video = str(out / "run.json"), str(out / "figures"), str(out / "run1.mp4")
    clips = arm_clips(policy, out, args.seed) if args.robot == "gripper" else None
    if clips is not None:
        info("each built-in arm's pick-and-place is filmed in a process beside the runs below (said at the end)")
    execute(args, policy)
    dense_run(policy, out, seed=args.seed, robot=args.robot)
    intrusion_runs(policy, out, seed=args.seed, robot=args.robot)
    tower_run(policy, out, seed=args.seed, robot=args.robot)
    if clips is not None:
        if not clips.done():
            info("waiting for the built-in arms' clips …")
        info("each built-in arm's pick-and-place for the report:\n  " + "\n  ".join(clips.result()))
    from dmptamp.experiments.reporting.report import write_report

    print(f"report written to {write_report(out)}")
    print(f"\nresults in {out}/")
    return 0

"""The few calls a user of the library needs: a policy, a plan, the hand paths of a plan, a simulated run
(of a grid task, or of a stacking task), and the command line's experiments and sweeps (`experiment`, `sweep`).

Each is a thin composition of the library's layers (see the package docstring); none imports
MuJoCo unless it simulates (`simulate`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dmptamp.config import Config
from dmptamp.errors import InputError, PolicyError
from dmptamp.grounding import GroundedAction, Grounder
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.io import cache_dir
from dmptamp.motion.policy import Policy
from dmptamp.tamp import LoopLimits, RunRecord, run_task
from dmptamp.tamp.stacking import StackRunRecord, run_stacks
from dmptamp.task.planner import PlanResult
from dmptamp.task.rearrangement import apply, plan_task
from dmptamp.task.stacking import plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.grasps import start_grasp
from dmptamp.world.hands import HandGeometry
from dmptamp.world.stacks import StackTask
from dmptamp.world.task import Task

if TYPE_CHECKING:
    from dmptamp.experiments.engines.execution import Outcome
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.sweep_run import SweepResult
    from dmptamp.motion.recording import Recording
    from dmptamp.sim.hand import HandSpec


def default_policy_path() -> Path:
    """Where `dmptamp train` writes the policy and every command looks for it: ``$DMPTAMP_CACHE/policy.npz``."""
    return cache_dir() / "policy.npz"


def load_policy(path: str | Path | None = None) -> Policy:
    """The policy file at `path` (default: the cached one); `PolicyError` when it is missing or corrupt."""
    return Policy.load(default_policy_path() if path is None else path)


def train_policy(config: Config | None = None, *, seed: int = 0,
                 demo: str | Path | Recording | Sequence[str | Path | Recording] | None = None) -> Policy:
    """Build the shape library and train a policy (thesis §3.2–3.3; a few seconds with the thesis' settings).

    `demo`: learn the DMP from recorded movements instead of the thesis' generated one (`dmptamp train
    --demo`): recording files (CSV, NPZ, robomimic HDF5, LeRobot; `motion.recording_files`) or `Recording`s,
    several of one action combined (`motion.demonstration`)."""
    from dmptamp.experiments.training import train
    from dmptamp.motion.demonstration import recorded
    from dmptamp.motion.recording import Recording

    config = config or Config()
    if demo is None:
        return train(config, seed).policy
    sources = [demo] if isinstance(demo, (str, Path, Recording)) else list(demo) if isinstance(demo, (list, tuple)) \
        else None
    if not sources or not all(isinstance(s, (str, Path, Recording)) for s in sources):
        raise InputError(f"demo is a recording file, a Recording, or a list of them, got {demo!r:.60}")
    return train(config, seed, demonstration=recorded(sources, config.dmp)).policy


def cached_policy(path: str | Path | None = None, *, seed: int = 0) -> Policy:
    """The policy at `path` (default: the cache) if it was trained with the thesis' settings; otherwise one
    trained now with `seed` and saved there — unless a policy of other settings is there: that file
    stays untouched and the new policy is only returned."""
    target = Path(default_policy_path() if path is None else path)
    if target.exists():
        try:
            return Policy.load(target, expect=Config())
        except PolicyError:
            return train_policy(seed=seed)
    policy = train_policy(seed=seed)
    policy.save(target)
    return policy


def plan(task: Task | StackTask, *, planner: str = "fd", time_limit: float | None = None) -> PlanResult:
    """A validated plan of `pickplace` actions from the task's initial to its goal arrangement (a grid task),
    or to a state where its goal's `On` facts hold (a stacking task)."""
    if isinstance(task, StackTask):
        return plan_stacks(task, planner, time_limit=time_limit)
    return plan_task(task.grid, task.initial, task.goal, planner=planner, time_limit=time_limit)


def ground_plan(task: Task, actions: list[Action], policy: Policy, *, hand: HandGeometry | None = None,
                seed: int = 0) -> list[GroundedAction]:
    """The pick and place paths of every action, as a robot would execute them open loop: each action
    starts where the previous one released its cube, with every cube where the plan has put it.

    `hand` is the geometry the paths must clear (default: the floating gripper's); `seed` draws the
    steepness of moves with nothing in the way (§3.4.2)."""
    grounder = Grounder(policy, task.layout, hand=hand, rng=np.random.default_rng(seed))
    state = dict(task.initial)
    tcp, yaw = start_grasp(grounder.hand, task.layout, task.initial, grounder.grasp_height)
    blocks = task.block_positions()
    grounded = []
    for action in actions:
        paths = grounder.ground(action, blocks, tcp, hand_yaw=yaw)
        grounded.append(paths)
        state = apply(state, action)
        blocks[action.cube] = task.layout.xy(action.target)
        tcp, yaw = paths.place.positions[-1], paths.place.yaw_end
    return grounded


def simulate(task: Task | StackTask, policy: Policy, *, robot: str = "gripper", planner: str = "fd", seed: int = 0,
             max_actions: int = 100, feedback: bool | None = None) -> RunRecord | StackRunRecord:
    """Run the task end to end in MuJoCo with the online loop of Fig. 2.1 (plan, ground, execute,
    observe, replan), with the floating gripper or the Franka Panda (`robot`): a grid task gives a
    `RunRecord`, a stacking task a `StackRunRecord`.  `feedback` (`run --feedback`; None: on for towers):
    moves that grounding refuses become constraints of the task planner, which plans around them; the
    grid's loop does not feed back, so True is refused for a grid task.  `seed`: a non-negative integer."""
    from dmptamp.sim.robots import hand_spec, sim_settings
    from dmptamp.sim.simulation import Simulation

    if feedback is not None and not isinstance(feedback, bool):
        raise InputError(f"feedback is True, False or None, got {feedback!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"the seed is a non-negative integer, got {seed!r}")
    hand = hand_spec(robot)
    if isinstance(task, StackTask):
        return _simulate_stacks(task, policy, hand, planner=planner, seed=seed, max_actions=max_actions,
                                feedback=feedback is not False)
    if feedback:
        raise InputError("feedback: towers only (the grid's loop does not feed motion back to the planner yet)")
    settings = sim_settings(hand, task.layout.cube)
    world = Simulation(task.layout, task.initial, settings=settings)
    grounder = Grounder(policy, task.layout, hand=hand, grasp_height=settings.grasp_height,
                        rng=np.random.default_rng(seed))
    return run_task(world, grounder, task.goal, planner=planner, limits=LoopLimits(max_actions=max_actions))


def _simulate_stacks(task: StackTask, policy: Policy, hand: HandSpec, *, planner: str, seed: int,
                     max_actions: int, feedback: bool) -> StackRunRecord:
    from dmptamp.sim.stack_simulation import StackSimulation, stack_settings

    world = StackSimulation(task.scene, task.initial, settings=stack_settings(hand, task.scene))
    grounder = StackGrounder(policy, task.scene, hand=hand, rng=np.random.default_rng(seed))
    return run_stacks(world, grounder, task, planner=planner, limits=LoopLimits(max_actions=max_actions),
                      feedback=feedback)


def experiment(policy: Policy, spec: ExperimentSpec, *, workers: int | None = None, ray: str | None = None,
               json: str | Path | None = None, figures: str | Path | None = None, video: str | Path | None = None,
               resume: bool = False) -> Outcome:
    """`dmptamp run` from Python: the runs of `spec` (`ExperimentSpec.of(runs=…, seed=…, faults=…, …)`, the run
    options by their command-line names, '-' as '_') on `workers` local processes or on Ray (`ray`: "local" for
    an instance of its own, or HOST:PORT), serially without either; `json`: write the results there as
    `run --json` does, journaled beside it (PATH.jsonl) so that `resume` finishes an interrupted experiment;
    `figures`: a folder for Fig. 3.7, 3.8/3.9 equivalents and trajectory plots; `video`: an MP4 of the first run.
    The `Outcome` holds the JSON (`data`), the `totals` and the runs.  Worker processes start by importing the
    calling script again: call this under ``if __name__ == "__main__":`` in a script that uses `workers`."""
    from dmptamp.experiments.engines.execution import execute
    from dmptamp.experiments.engines.journal import journal_path
    from dmptamp.experiments.engines.parallel import engine_for
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.io import check_distinct, check_folder, check_writable, write_json

    if not isinstance(policy, Policy) or not isinstance(spec, ExperimentSpec):
        raise InputError("experiment takes a Policy (load_policy, cached_policy) and an ExperimentSpec "
                         f"(ExperimentSpec.of(runs=…, …)), got {type(policy).__name__} and {type(spec).__name__}")
    if resume and json is None:
        raise InputError("resume needs json=PATH: the finished runs are journaled in PATH.jsonl")
    if resume and figures is not None:
        raise InputError("figures need every run's paths, which the journal does not keep; draw them in an "
                         "experiment without resume")
    outputs = {"json": json, "its journal": None if json is None else _journal_of(json), "video": video,
               "figures": figures}
    odd = [name for name, path in outputs.items() if path is not None and not isinstance(path, (str, Path))]
    if odd:
        raise InputError(f"{odd[0]} is a path, got {outputs[odd[0]]!r}")
    check_distinct([("output", name, path) for name, path in outputs.items() if path is not None])
    for path in (json, video):
        if path is not None:
            check_writable(path)
    if figures is not None:
        check_folder(figures, "figures")
    engine = engine_for(workers, ray)
    outcome = execute(policy, spec, engine=engine, journal=None if json is None else journal_path(Path(json)),
                      resume=resume, video=video)
    if json is not None:
        write_json(json, outcome.data)
    if figures is not None:
        from dmptamp.experiments.reporting.run_figures import run_figures
        from dmptamp.world.robots import robot

        run_figures(outcome.fresh, figures, vary_sizes=spec.source.vary_sizes, hand=robot(spec.robot).geometry())
    return outcome


def sweep(file: str | Path, policy: Policy, *, out: str | Path = "results/sweep", workers: int | None = None,
          ray: str | None = None, resume: bool = False) -> SweepResult:
    """`dmptamp sweep FILE` from Python: every cell of the sweep file (`examples/sweep_faults.toml`) on one
    engine (`workers`, `ray` as in `experiment`), written into `out` (cell-NN.json, summary.json and .md,
    rates.png); the `SweepResult` holds each cell's `Outcome`, the summary, its table and the figure.  As for
    `experiment`, a script with `workers` calls it under ``if __name__ == "__main__":``."""
    from dmptamp.experiments.engines.parallel import engine_for
    from dmptamp.experiments.sweep import read_sweep
    from dmptamp.experiments.sweep_run import run_sweep

    if not isinstance(file, (str, Path)) or not isinstance(out, (str, Path)) or not isinstance(policy, Policy):
        raise InputError("sweep takes the sweep file's path, a Policy and the folder out as a path")
    return run_sweep(read_sweep(file), policy, out, engine=engine_for(workers, ray), source=str(file), resume=resume)


def _journal_of(json: str | Path) -> Path:
    return Path(json).with_name(Path(json).name + ".jsonl")

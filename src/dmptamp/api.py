"""The few calls a user of the library needs, each a thin composition of the library's layers.

A policy, a plan, the hand paths of a plan, a simulated run (of a grid task, or of a stacking task), and the
command line's experiments and sweeps (`experiment`, `sweep`).

Each is a thin composition of the library's layers (see the package docstring); none imports
MuJoCo unless it simulates (`simulate`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dmptamp.api_checks import check_config, check_ground_plan, check_outputs, check_path, check_simulate, check_task
from dmptamp.config import Config
from dmptamp.errors import InputError, PolicyError
from dmptamp.grounding import GroundedAction, Grounder
from dmptamp.io import cache_dir
from dmptamp.motion.policy import Policy
from dmptamp.tamp import LoopLimits, RunRecord
from dmptamp.tamp.stack_world import StackRunRecord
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
    from dmptamp.experiments.engines.parallel import Engine
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.stacking import StackOutcome, StackSpec
    from dmptamp.experiments.sweep_run import SweepResult
    from dmptamp.motion.recording import Recording


def default_policy_path() -> Path:
    """Where `dmptamp train` writes the policy and every command looks for it: ``$DMPTAMP_CACHE/policy.npz``.

    Returns:
        The path (its folder is created; the file may not exist yet).
    """
    return cache_dir() / "policy.npz"


def load_policy(path: str | Path | None = None) -> Policy:
    """The policy saved at `path`.

    Args:
        path: a policy file (`dmptamp train --out`); None: the cached one (`default_policy_path`).

    Returns:
        The policy, checked (its arrays' shapes, finite values, its training settings).

    Raises:
        PolicyError: the file is missing, corrupt or not a policy (exit code 2 on the command line).
    """
    check_path(path, "path")
    return Policy.load(default_policy_path() if path is None else path)


def train_policy(config: Config | None = None, *, seed: int = 0,
                 demo: str | Path | Recording | Sequence[str | Path | Recording] | None = None) -> Policy:
    """Build the shape library and train a policy (thesis §3.2–3.3; a few seconds with the thesis' settings).

    Args:
        config: the settings (`Config`, or `dmptamp train --config FILE`'s TOML); None: the thesis'.
        seed: the seed of every random draw of the training (exploration noise, the network's start).
        demo: learn the DMP from recorded movements instead of the thesis' generated one (`dmptamp train
            --demo`): recording files (CSV, NPZ, robomimic HDF5, LeRobot; `motion.recording_files`) or
            `Recording`s, several of one action combined (`motion.demonstration`).

    Returns:
        The trained policy (not saved: `Policy.save`).

    Raises:
        InputError: a bad `demo` (not a recording, unreadable, no transfer in it).
        PolicyError: a policy from a recording that misses Fig. 3.5's extremes twice over.
    """
    from dmptamp.experiments.training import train
    from dmptamp.motion.demonstration import recorded
    from dmptamp.motion.recording import Recording

    check_config(config)
    config = config or Config()
    if demo is None:
        return train(config, seed).policy
    sources = [demo] if isinstance(demo, (str, Path, Recording)) else list(demo) if isinstance(demo, (list, tuple)) \
        else None
    if not sources or not all(isinstance(s, (str, Path, Recording)) for s in sources):
        raise InputError(f"demo is a recording file, a Recording, or a list of them, got {demo!r:.60}")
    return train(config, seed, demonstration=recorded(sources, config.dmp)).policy


def cached_policy(path: str | Path | None = None, *, seed: int = 0) -> Policy:
    """The policy at `path` if it was trained with the thesis' settings, else one trained now.

    A policy trained now is saved at `path` — unless a policy of other settings is there: that file stays
    untouched and the new policy is only returned.

    Args:
        path: the policy file; None: the cache (`default_policy_path`).
        seed: the training's seed where one is trained.

    Returns:
        The policy.
    """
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
    """A validated plan of `pickplace` actions, shortest with `fd` (Fast Downward, thesis §2.2).

    Args:
        task: a grid `Task` (planned from its initial to its goal arrangement) or a `StackTask` (to a state
            where its goal's `On` facts hold).
        planner: "fd" (optimal, A* + LM-cut; on grids larger than 3 × 3 the closed form's plan first), "fd-lama"
            (satisficing), "pyperplan" or "closed-form" (grid tasks; the closed form: an optimal plan without
            search, "fd" where it does not apply).
        time_limit: the search's bound in s; None: no bound.

    Returns:
        The `PlanResult`: its `actions`, the `planner` and the time it took (`seconds`).

    Raises:
        NoPlanError: no plan exists (exit code 3 on the command line).
        InputError: an unknown planner.
    """
    check_task(task, "plan")
    if isinstance(task, StackTask):
        return plan_stacks(task, planner, time_limit=time_limit)
    return plan_task(task.grid, task.initial, task.goal, planner=planner, time_limit=time_limit)


def ground_plan(task: Task, actions: list[Action], policy: Policy, *, hand: HandGeometry | str | None = None,
                seed: int = 0) -> list[GroundedAction]:
    """The pick and place paths of every action of a plan, as a robot would execute them open loop.

    Each action starts where the previous one released its cube, with every cube where the plan has put it.

    Args:
        task: the grid task the plan solves.
        actions: the plan (`plan(task).actions`).
        policy: the action policy.
        hand: the geometry the paths must clear, or a robot by its `--robot` name; None: the floating gripper's.
        seed: draws the steepness of moves with nothing in the way (§3.4.2).

    Returns:
        One `GroundedAction` (a `pick` and a `place` `Motion`) per action.

    Raises:
        OutOfRangeError: an action beyond the policy's trained range (r_c > r_c*), or whose grasp no yaw fits.
        InvalidPlanError: an action that is not applicable where the plan has come (its cube not on its source,
            its target not free).
    """
    check_ground_plan(task, actions, policy)
    if isinstance(hand, str):
        from dmptamp.sim.robots import hand_spec

        hand = hand_spec(hand)   # a user's arm file is measured (cached) on the way
    grounder = Grounder(policy, task.layout, hand=hand, rng=np.random.default_rng(seed))
    state = dict(task.initial)
    tcp, yaw = start_grasp(grounder.hand, task.layout, task.initial, grounder.grasp_height)
    blocks = task.block_positions()
    grounded = []
    for action in actions:
        after = apply(state, action)   # first: an action not applicable here is said so, not refused by its r_c
        paths = grounder.ground(action, blocks, tcp, hand_yaw=yaw)
        grounded.append(paths)
        state = after
        blocks[action.cube] = task.layout.xy(action.target)
        tcp, yaw = paths.place.positions[-1], paths.place.yaw_end
    return grounded


def simulate(task: Task | StackTask, policy: Policy, *, seed: int = 0, max_actions: int = 100,
             feedback: bool | None = None, video: str | Path | None = None,
             **options: object) -> RunRecord | StackRunRecord:
    """Run one task end to end in MuJoCo with the online loop of Fig. 2.1 (plan, ground, execute, observe, replan).

    The run is the one `dmptamp run --task FILE` makes for a run of this seed: `simulate(task, policy, seed=s)`
    repeats the run of that file whose `seed` its `run --json` lists (a random task's run draws its task from
    the seed first, so a task rebuilt from its JSON is grounded with other draws).

    Args:
        task: a grid `Task`, or a stacking `StackTask`.
        policy: the action policy (`cached_policy`, `load_policy`, `train_policy`).
        seed: the run's seed, a whole number ≥ 0: the steepness of free moves (§3.4.2), the faults and the
            dynamic events are drawn from it.
        max_actions: the loop's bound on executed actions (`LoopLimits.max_actions`).
        feedback: `run --feedback`: moves that grounding refuses become constraints of the task planner, which
            plans around them; None or True: on, False: the thesis' one-way connection.
        video: write an MP4 of the run there (`run --video`).
        **options: the run options of `dmptamp run` by their command-line names, '-' written '_', with the same
            defaults: `robot` ("gripper", "panda" or a built-in arm), `planner` ("fd", "fd-lama", "pyperplan",
            "closed-form"), `grasp` ("auto", "fixed"), `faults` (a probability per action), `fault_kinds`, `dynamic`
            (scenario kinds), `dynamic_rate`, `reactive`, `detour`; towers take `robot`, `planner`, `faults` and
            `fault_kinds`.

    Returns:
        A `RunRecord` (`completed`, `reason`, `replans`, `actions`, `anomalies`, `to_json()`) for a grid task, a
        `StackRunRecord` for a stacking task.  The faults injected and their assessment come with
        `experiment(policy, ExperimentSpec.of_task(task, faults=…))`.

    Raises:
        InputError: an option that is not a run option, a value it does not take, or one towers do not take.
    """
    check_simulate(task, policy, max_actions=max_actions, feedback=feedback, video=video, options=options)
    limits = LoopLimits(max_actions=max_actions)
    if isinstance(task, StackTask):
        return _simulate_stacks(task, policy, seed=seed, limits=limits, feedback=feedback is not False, video=video,
                                options=options)
    from dmptamp.experiments.rearrangement import run_one
    from dmptamp.experiments.spec import ExperimentSpec

    spec = ExperimentSpec.of_task(task, runs=1, seed=seed, feedback=feedback is not False, **options)
    return run_one(policy, spec, 0, seed, video=video, limits=limits).record


def _simulate_stacks(task: StackTask, policy: Policy, *, seed: int, limits: LoopLimits, feedback: bool,
                     video: str | Path | None, options: dict[str, object]) -> StackRunRecord:
    from dmptamp.experiments.spec import checked_options
    from dmptamp.experiments.stacking import StackSpec, run_stack

    checked = checked_options({**options, "seed": seed})
    spec = StackSpec(runs=1, task=task, feedback=feedback, **checked)
    return run_stack(policy, spec, seed, video=video, limits=limits).record


def experiment(policy: Policy, spec: ExperimentSpec | StackSpec, *, workers: int | None = None, ray: str | None = None,
               json: str | Path | None = None, figures: str | Path | None = None, video: str | Path | None = None,
               resume: bool = False) -> Outcome | StackOutcome:
    """`dmptamp run` from Python: the runs of an experiment, serially, on local processes or on Ray.

    Worker processes start by importing the calling script again: call this under
    ``if __name__ == "__main__":`` in a script that uses `workers`.

    Args:
        policy: the action policy.
        spec: what to run: `ExperimentSpec.of(runs=…, seed=…, faults=…, …)` (the run options by their
            command-line names, '-' written '_'; `ExperimentSpec.of_task(task, …)` for a given grid task), or
            towers: `StackSpec(runs=…, places=…, blocks=…, task=…, faults=…, feedback=…)` (`run --scene stacks`,
            `run --task` of a stacking task), which take neither `resume` nor `figures` yet.
        workers: run on this many local processes (`run --workers`).
        ray: run as Ray tasks (`run --ray`): "local" for an instance of its own, or a cluster's HOST:PORT.
        json: write the results there as `run --json` does, journaled beside it (PATH.jsonl).
        figures: a folder for Fig. 3.7, 3.8/3.9 equivalents and trajectory plots (`run --figures`).
        video: an MP4 of the first run (`run --video`).
        resume: take the runs already journaled beside `json` and run the rest (`run --resume`).

    Returns:
        An `Outcome` (its JSON `data`, the `totals`, the runs executed now as `fresh`), or for towers a
        `StackOutcome` (`data`, `totals`, `runs`).

    Raises:
        InputError: a bad option, an output path that cannot be written, or two outputs on one path.
        ClusterLost: the Ray cluster went away mid-experiment (exit code 1; what was journaled is kept).
    """
    from dmptamp.experiments.engines.execution import execute
    from dmptamp.experiments.engines.journal import journal_path
    from dmptamp.experiments.engines.parallel import engine_for
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.stacking import StackSpec
    from dmptamp.io import write_json

    if not isinstance(policy, Policy) or not isinstance(spec, (ExperimentSpec, StackSpec)):
        raise InputError("experiment takes a Policy (load_policy, cached_policy) and an ExperimentSpec "
                         f"(ExperimentSpec.of(runs=…, …)) or a StackSpec, got {type(policy).__name__} and "
                         f"{type(spec).__name__}")
    check_outputs(json=json, figures=figures, video=video, resume=resume)
    engine = engine_for(workers, ray)
    if isinstance(spec, StackSpec):
        return _stack_experiment(policy, spec, json=json, video=video, engine=engine,
                                 others=dict(resume=resume, figures=figures))
    outcome = execute(policy, spec, engine=engine, journal=None if json is None else journal_path(Path(json)),
                      resume=resume, video=video)
    if json is not None:
        write_json(json, outcome.data)
    if figures is not None:
        from dmptamp.experiments.reporting.run_figures import run_figures
        from dmptamp.world.robots import robot

        run_figures(outcome.fresh, figures, vary_sizes=spec.source.vary_sizes, hand=robot(spec.robot).geometry())
    return outcome


def _stack_experiment(policy: Policy, spec: StackSpec, *, json: str | Path | None, video: str | Path | None,
                      engine: Engine, others: dict[str, object]) -> StackOutcome:
    """The towers' experiment (`run --scene stacks`, `run --task` of a stacking task) on `engine`."""
    from dmptamp.experiments.stacking import experiment as stack_experiment
    from dmptamp.io import write_json

    given = [name for name, value in others.items() if value not in (None, False)]
    if given:
        raise InputError(f"{given[0]}: not for towers (yet); a StackSpec runs with json, video, workers and ray")
    outcome = stack_experiment(policy, spec, video=video, engine=engine)
    if json is not None:
        write_json(json, outcome.data)
    return outcome


def sweep(file: str | Path, policy: Policy, *, out: str | Path = "results/sweep", workers: int | None = None,
          ray: str | None = None, resume: bool = False) -> SweepResult:
    """`dmptamp sweep FILE` from Python: every cell of a sweep file on one engine, written into a folder.

    As for `experiment`, a script with `workers` calls it under ``if __name__ == "__main__":``.

    Args:
        file: the sweep file (TOML, `examples/sweep_faults.toml`).
        policy: the action policy.
        out: the folder of the results: cell-NN.json, summary.json and .md, rates.png (`sweep --out`).
        workers: run on this many local processes (`sweep --workers`).
        ray: run as Ray tasks: "local", or a cluster's HOST:PORT (`sweep --ray`).
        resume: take the runs already journaled in each cell's `out/cell-NN.json.jsonl` and run the rest
            (`sweep --resume`).

    Returns:
        The `SweepResult`: each cell's `Outcome`, the summary, its table and the figure.

    Raises:
        InputError: a bad sweep file or option, or a folder `out` that cannot be written.
    """
    from dmptamp.experiments.engines.parallel import engine_for
    from dmptamp.experiments.sweep import read_sweep
    from dmptamp.experiments.sweep_run import run_sweep

    if not isinstance(file, (str, Path)) or not isinstance(out, (str, Path)) or not isinstance(policy, Policy):
        raise InputError("sweep takes the sweep file's path, a Policy and the folder out as a path")
    return run_sweep(read_sweep(file), policy, out, engine=engine_for(workers, ray), source=str(file), resume=resume)


def report(run_dir: str | Path, *, out: str | Path | None = None) -> Path:
    """`dmptamp report RUN_DIR` from Python: one self-contained HTML page of a run or sweep directory.

    Args:
        run_dir: a folder with run.json (and train.json, figures/, *.mp4, tower.json), as `dmptamp demo` writes,
            or a `dmptamp sweep --out` folder.
        out: where to write the page; None: RUN_DIR/report.html.

    Returns:
        The page's path (written atomically; every value taken from the files is escaped).

    Raises:
        InputError: no such folder, or files in it that are not dmptamp's results.
    """
    from dmptamp.experiments.reporting.report import write_report

    if not isinstance(run_dir, (str, Path)) or (out is not None and not isinstance(out, (str, Path))):
        raise InputError("report takes the run directory and out as paths")
    return write_report(run_dir, out)

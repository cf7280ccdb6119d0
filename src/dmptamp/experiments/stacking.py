"""Stacking experiments: a given stacking task, or random towers on free places, executed in MuJoCo.

Each run k draws from its own seed, (experiment seed, k): the random task (`world.stacks.random_stack_task`:
`blocks` 0.04 m cubes on `places` places laid out by `row_places`, whole initial and goal arrangements)
and the steepness of moves with nothing in the way (§3.4.2).  A run is the loop between stacks
(`tamp.stacking.run_stacks`) with the floating gripper or the Panda; its JSON is `StackRunRecord`'s.

Totals: runs, tasks completed, actions, succeeded (at the first attempt), collisions, refusals, runs
that ended with a block fallen (`fell`), the worst offset of a placed block from its support's
centre, the time per run, the constraints fed back from motion (`tamp.stacking`), the runs that
ended with no plan that grounds under them, the planning time per run (grounding ahead included), and with
`faults` (`sim.stack_faults`, on their own stream of the run's seed) the faults injected, detected
(the loop noted an anomaly of the fault's block at its action) and recovered.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmptamp.errors import InputError
from dmptamp.experiments.engines.parallel import RAY_VIDEO, Engine, Ray, Serial, map_items
from dmptamp.experiments.rearrangement import video_recording
from dmptamp.experiments.spec import FAULT_STREAM, checked_options, known_robot
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.motion.policy import Policy
from dmptamp.sim.faults import Assessment, assess
from dmptamp.sim.robots import hand_spec
from dmptamp.sim.stack_faults import STACK_FAULT_KINDS, StackFaultInjector
from dmptamp.sim.stack_simulation import StackSimulation, stack_settings
from dmptamp.tamp import LoopLimits
from dmptamp.tamp.stack_world import StackRunRecord
from dmptamp.tamp.stacking import run_stacks
from dmptamp.task.fast_downward import SEARCH_OPTIONS
from dmptamp.task.planner import searched
from dmptamp.world.robots import robot
from dmptamp.world.stacks import (
    MAX_BLOCKS,
    MAX_PLACES,
    StackTask,
    cube_scene,
    random_stack_task,
)

MIN_RANDOM_PLACES = 3   # random whole arrangements on two places have almost never a plan
STACK_PLANNERS = tuple(SEARCH_OPTIONS)   # Fast Downward's: the stacking domain needs :equality


@dataclass(frozen=True)
class StackSpec:
    """What a stacking experiment runs (`dmptamp run --scene stacks`, or `run --task` of a stacking task).

    A given task (`task`, read from `task_file`) or random ones of `blocks` cubes on `places` places; `runs`
    runs from `seed`, planned by `planner`, executed by `robot`; `faults` and `fault_kinds` as `run --faults`
    and `--fault-kinds`; `feedback` as `run --feedback on|off`.
    """

    runs: int = 1
    seed: int = 0
    planner: str = "fd"
    robot: str = "gripper"
    task: StackTask | None = None
    task_file: str | None = None
    places: int = 4
    blocks: int = 6
    faults: float = 0.0                       # the probability of a fault per action (`sim.stack_faults`)
    fault_kinds: tuple[str, ...] = STACK_FAULT_KINDS
    feedback: bool = True                     # refused moves become constraints of the planner (`tamp.stacking`)

    def __post_init__(self) -> None:
        self._check_types()
        if searched(self.planner) not in STACK_PLANNERS:   # closed-form: fd, as for every task it does not apply to
            why = " (pyperplan reads no :equality)" if self.planner == "pyperplan" else ""
            raise InputError(f"towers are planned by Fast Downward: --planner {' or '.join(STACK_PLANNERS)}, got "
                             f"{self.planner!r}{why}")
        sized = MIN_RANDOM_PLACES <= self.places <= MAX_PLACES and 1 <= self.blocks <= MAX_BLOCKS
        if self.task is None and not sized:
            raise InputError(f"random stacking tasks take {MIN_RANDOM_PLACES} to {MAX_PLACES} places and 1 to "
                             f"{MAX_BLOCKS} blocks, got {self.places} and {self.blocks} (with two places, moving "
                             "top blocks keeps their order: a random arrangement is rarely reachable)")
        if not 0.0 <= self.faults <= 1.0:
            raise InputError(f"the fault rate is a probability in [0, 1], got {self.faults}")

    def _check_types(self) -> None:
        """Each field what it takes, as the command line and `ExperimentSpec.of` check them (InputError)."""
        checked_options({"runs": self.runs, "seed": self.seed, "planner": self.planner, "robot": self.robot,
                         "faults": self.faults, "fault_kinds": self.fault_kinds, "feedback": self.feedback,
                         "task_file": self.task_file})
        if self.task is not None and not isinstance(self.task, StackTask):
            raise InputError(f"a StackSpec runs a StackTask (dmptamp.read_task of a stacking file), got "
                             f"{type(self.task).__name__}; a grid Task runs with ExperimentSpec.of_task")
        if not all(isinstance(n, int) and not isinstance(n, bool) for n in (self.places, self.blocks)):
            raise InputError(f"places and blocks are whole numbers, got {self.places!r} and {self.blocks!r}")
        StackFaultInjector.check_kinds(self.fault_kinds)
        known_robot(self.robot)   # InputError for an unknown name or a model that lacks a part

    def task_of(self, rng: np.random.Generator) -> StackTask:
        """The run's task: the given one, or random towers drawn from `rng`."""
        if self.task is not None:
            return self.task
        return random_stack_task(cube_scene(self.places, self.blocks), rng)

    def to_json(self) -> dict[str, Any]:
        """The experiment's settings, as the top of `dmptamp run --json` has them for towers."""
        source: dict[str, Any] = ({"task_file": self.task_file, "task": _task_json(self.task)} if self.task is not None
                                  else {"places": self.places, "blocks": self.blocks})
        return {"experiment": {"scene": "stacks", "runs": self.runs, "seed": self.seed, "planner": self.planner,
                               "robot": self.robot, "feedback": "on" if self.feedback else "off", **source},
                "faults": {"rate": self.faults, "kinds": list(self.fault_kinds)}}


def _task_json(task: StackTask) -> dict[str, Any]:
    return {"places": [{"name": p.name, "x": p.x, "y": p.y, "yaw": p.yaw} for p in task.scene.places],
            "blocks": {b: [s.L, s.W, s.H] for b, s in task.scene.blocks.items()},
            "initial": {p: list(t) for p, t in task.initial.items()}, "goal": [str(f) for f in task.goal]}


@dataclass(frozen=True)
class StackRun:
    """One run: its seed, task, record and wall time (its rendering apart)."""

    seed: int
    task: StackTask
    record: StackRunRecord
    seconds: float
    faults: tuple[Assessment, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The run's JSON: its seed, wall time, record, task and the faults injected."""
        return {"seed": self.seed, "seconds": self.seconds, **self.record.to_json(), "task": _task_json(self.task),
                "faults": [f.to_json() for f in self.faults]}


def run_seed(spec: StackSpec, k: int) -> int:
    """The seed of run k, drawn from the experiment's seed."""
    return int(np.random.default_rng([spec.seed, k]).integers(2**31))


def run_stack(policy: Policy, spec: StackSpec, seed: int, *, video: str | Path | None = None,
              limits: LoopLimits | None = None) -> StackRun:
    """The run of seed `seed` (module docstring): its task, grounding and faults all drawn from that seed."""
    rng = np.random.default_rng(seed)
    task = spec.task_of(rng)
    hand = hand_spec(spec.robot)
    recording = video_recording(video, robot(spec.robot).camera_azimuth) if video is not None else nullcontext(None)
    start = time.perf_counter()
    with recording as recorder:
        sim = StackSimulation(task.scene, task.initial, settings=stack_settings(hand, task.scene), recorder=recorder)
        grounder = StackGrounder(policy, task.scene, hand=hand, rng=rng)
        injector = (StackFaultInjector(spec.faults, spec.fault_kinds, np.random.default_rng((seed, FAULT_STREAM)))
                    if spec.faults > 0 else None)
        record = run_stacks(sim, grounder, task, planner=spec.planner, disturbance=injector, feedback=spec.feedback,
                            limits=limits)
        seconds = time.perf_counter() - start - sim.render_s
    faults = tuple(assess(injector.faults, record.anomalies)) if injector is not None else ()
    return StackRun(seed, task, record, seconds, faults)


@dataclass(frozen=True)
class StackTotals:
    """An experiment's runs added up (the module docstring's totals)."""

    runs: int
    tasks_completed: int
    unsolvable: int
    actions: int
    succeeded: int
    first_attempt: int
    collisions: int
    refused: int
    fell: int
    worst_offset_mm: float | None
    seconds_per_run: float
    faults_injected: int = 0
    faults_detected: int = 0
    faults_recovered: int = 0
    constraints: int = 0              # fed back from motion to the planner, all runs
    no_grounded_plan: int = 0         # runs that ended because no plan grounds under the constraints
    planning_s_per_run: float = 0.0   # s: planning and grounding ahead
    feedback_iterations: int = 0      # rounds of feedback, all runs

    @classmethod
    def of(cls, runs: list[StackRun]) -> StackTotals:
        """The totals of `runs`."""
        actions = [a for r in runs for a in r.record.actions]
        executed = [a for a in actions if a.grounded is not None]
        offsets = [o * 1000 for r in runs for o in r.record.offsets]
        return cls(len(runs), sum(r.record.completed for r in runs), sum(r.record.unsolvable for r in runs),
                   len(actions), sum(a.success for a in actions), sum(a.success and a.first_attempt for a in actions),
                   sum(a.collision for a in actions), len(actions) - len(executed),
                   sum(bool(r.record.fallen) for r in runs),
                   round(max(offsets), 3) if offsets else None,
                   float(np.mean([r.seconds for r in runs])) if runs else 0.0,
                   sum(len(r.faults) for r in runs), sum(f.detected for r in runs for f in r.faults),
                   sum(f.recovered for r in runs for f in r.faults), sum(len(r.record.constraints) for r in runs),
                   sum(r.record.no_grounded_plan for r in runs),
                   float(np.mean([r.record.planning_s for r in runs])) if runs else 0.0,
                   sum(r.record.feedback_iterations for r in runs))

    def to_json(self) -> dict[str, Any]:
        """Every total by its field's name (the `totals` of `dmptamp run --json` for towers)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class StackOutcome:
    """An executed stacking experiment: its JSON (`dmptamp run --json`), totals and runs."""

    data: dict[str, Any]
    totals: StackTotals
    runs: list[StackRun]


def experiment(policy: Policy, spec: StackSpec, *, video: str | Path | None = None,
               on_run: Callable[[int, StackRun], None] | None = None, engine: Engine | None = None) -> StackOutcome:
    """Every run of `spec`, the first one filmed to `video`.

    Serially (`on_run` after each), or on `engine`'s local processes or Ray tasks (`on_run` for each once
    all are done).  Run k depends on its own seed alone, so every engine gives the same runs.
    """
    if video is not None and isinstance(engine, Ray):
        raise InputError(RAY_VIDEO)
    items = [(spec, k, video if k == 0 else None) for k in range(spec.runs)]
    if engine is None or isinstance(engine, Serial):
        runs = []
        for k, item in enumerate(items):
            runs.append(_stack_job(policy, item))
            if on_run is not None:
                on_run(k, runs[-1])
    else:
        runs = map_items(engine, _stack_job, policy, items)
        for k, run in enumerate(runs):
            if on_run is not None:
                on_run(k, run)
    totals = StackTotals.of(runs)
    return StackOutcome(experiment_json(spec, runs, totals, policy), totals, runs)


def _stack_job(policy: Policy, item: tuple[StackSpec, int, str | Path | None]) -> StackRun:
    """Run k of the experiment (module level: a worker process or a Ray task imports it)."""
    spec, k, video = item
    return run_stack(policy, spec, run_seed(spec, k), video=video)


def experiment_json(spec: StackSpec, runs: list[StackRun], totals: StackTotals, policy: Policy) -> dict[str, Any]:
    """The JSON of `dmptamp run --json` for towers (a public interface)."""
    return {**spec.to_json(), "policy_sha256": policy.fingerprint, "runs": [r.to_json() for r in runs],
            "totals": totals.to_json()}

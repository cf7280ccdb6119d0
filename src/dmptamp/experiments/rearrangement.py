"""The thesis' rearrangement experiments: §3.4 (20 random tasks) and §3.5 (varying block sizes).

Each run draws (from its own seed) the initial and goal configurations and, with `vary_sizes`, one
block height Ĥ ∈ [0.8, 2.8]·h_cube and length L̂ ∈ [0.6, 1.2]·h_cube for all blocks and a
perturbation of every cell centre by at most e_v = v_X/2 − L̂ − 0.001 (Table 3.4); then the online
loop (`tamp.run_task`) plans and executes it in the simulator.  With `faults` > 0, a `FaultInjector`
acts on the world during the run, drawing from its own stream of the run's seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmptamp.control.settings import ReactiveSettings
from dmptamp.errors import InputError
from dmptamp.experiments.run import Run
from dmptamp.experiments.totals import RunSummary, Totals
from dmptamp.grounding import Grounder
from dmptamp.io import atomic_path
from dmptamp.motion.policy import Policy
from dmptamp.sim.dynamic import DynamicSettings, Scenario
from dmptamp.sim.faults import RECOVERABLE, FaultInjector, parse_kinds
from dmptamp.sim.render import VideoRecorder
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Recorder, Simulation
from dmptamp.sim.viewer import tee
from dmptamp.tamp import ActionRecord, run_task
from dmptamp.world.grasps import GRASP_MODES, grasp_rules
from dmptamp.world.grid import PITCH, CubeSize, GridSpec, Layout, cell_noise, perturbed_layout, random_task
from dmptamp.world.observation import SuccessCriteria
from dmptamp.world.robots import robot
from dmptamp.world.task import Task

H_CUBE = 0.04  # h_cube (Table 3.2)
FAULT_STREAM = 1  # the injector's generator: seeded (run seed, FAULT_STREAM), apart from the task draw
DYNAMIC_STREAM = 2  # the dynamic scenario's generator: seeded (run seed, DYNAMIC_STREAM)


@dataclass(frozen=True)
class ExperimentSpec:
    """What `dmptamp run` runs: random tasks on a rows × cols grid, or `task` (a user's) `runs` times."""

    runs: int = 20
    seed: int = 0
    vary_sizes: bool = False
    rows: int = 3
    cols: int = 3
    cubes: int = 8
    planner: str = "fd"
    robot: str = "gripper"
    faults: float = 0.0                         # probability of a fault per action (`sim.faults`)
    fault_kinds: tuple[str, ...] = RECOVERABLE
    task: Task | None = None                    # a given task instead of random ones (its grid and cubes)
    task_file: str | None = None                # where `task` was read from, for the JSON
    pitch: tuple[float, float] = PITCH          # cell spacing v_X, v_Y (m, Table 3.2) of random tasks
    grasp: str = "auto"                         # grasp yaw: "auto" (0° or 90°) or "fixed" (the thesis' 0°)
    dynamic: tuple[str, ...] = ()               # what moves during actions (`sim.dynamic`); () nothing
    dynamic_rate: float = 0.5                   # the probability that an action gets a dynamic event
    reactive: bool = True                       # react to it (False: the same episodes open loop)
    detour: bool = True                         # go around an intruder at rest in the way (False: wait for it)

    def __post_init__(self) -> None:
        if self.runs < 1 or self.seed < 0:
            raise InputError("an experiment needs at least one run and a seed ≥ 0, "
                             f"got {self.runs} runs, seed {self.seed}")
        robot(self.robot)   # InputError for an unknown name
        if not 0.0 <= self.faults <= 1.0:
            raise InputError(f"the fault rate is a probability in [0, 1], got {self.faults}")
        parse_kinds(self.fault_kinds)
        if self.dynamic:
            DynamicSettings(self.dynamic, self.dynamic_rate)   # checks the kinds and the rate
        if self.grasp not in GRASP_MODES:
            raise InputError(f"unknown grasp mode '{self.grasp}'; choose one of {', '.join(GRASP_MODES)}")
        if not (len(self.pitch) == 2 and all(np.isfinite(self.pitch)) and min(self.pitch) > 0):
            raise InputError(f"the pitch is two positive distances v_X v_Y in m, got {self.pitch}")
        width = SuccessCriteria().cell_width
        if min(self.pitch) < width:
            raise InputError(f"a pitch of {self.pitch[0]:g} × {self.pitch[1]:g} m is below the success check's "
                             f"cell width w_g = {width:g} m: the cells' squares would overlap")
        if self.task is not None:
            if self.vary_sizes:
                raise InputError("--vary-sizes draws random blocks; a given task has its own")
            grid = self.task.grid
            if (self.rows, self.cols, self.cubes) != (grid.rows, grid.cols, len(self.task.cubes)):
                raise InputError("rows, cols and cubes of an experiment on a given task are the task's")
            hand, cube = robot(self.robot).geometry(), self.task.layout.cube
            hand.check_blocks(cube, hand.grasp_height(cube))   # before any simulation starts
        elif not 1 <= self.cubes < self.rows * self.cols:
            raise InputError(f"a {self.rows}×{self.cols} grid holds 1 to {self.rows * self.cols - 1} cubes "
                             f"(one cell must stay free), got {self.cubes}")

    @classmethod
    def of_task(cls, task: Task, **options: Any) -> ExperimentSpec:
        """An experiment that runs `task` (grid and cubes taken from it)."""
        return cls(rows=task.grid.rows, cols=task.grid.cols, cubes=len(task.cubes), task=task, **options)


def draw_layout(spec: ExperimentSpec, rng: np.random.Generator) -> Layout:
    grid = GridSpec(rows=spec.rows, cols=spec.cols, v_x=spec.pitch[0], v_y=spec.pitch[1])
    if not spec.vary_sizes:
        return Layout(grid=grid, cube=CubeSize(H_CUBE, H_CUBE))
    cube = CubeSize(L=float(rng.uniform(0.6, 1.2)) * H_CUBE, H=float(rng.uniform(0.8, 2.8)) * H_CUBE)
    return perturbed_layout(grid, cube, rng)


def run_seeds(spec: ExperimentSpec) -> list[int]:
    """The seed of each run, drawn from `spec.seed`."""
    return [int(s) for s in np.random.default_rng(spec.seed).integers(0, 2**31 - 1, size=spec.runs)]


def run_experiment(
    policy: Policy,
    spec: ExperimentSpec,
    *,
    on_action: Callable[[int, ActionRecord], None] | None = None,
    on_run: Callable[[int, Run], None] | None = None,
    video: str | Path | None = None,
    viewer: Recorder | None = None,
) -> list[Run]:
    """All runs of one experiment, here and in order (`execution.execute` runs them in parallel); `viewer`
    (`sim.viewer.LiveViewer`) watches every run."""
    runs = []
    for k, run_seed in enumerate(run_seeds(spec)):
        run = run_one(policy, spec, k, run_seed, on_action=on_action, video=video if k == 0 else None, viewer=viewer)
        runs.append(run)
        if on_run:
            on_run(k, run)
    return runs


def run_one(policy: Policy, spec: ExperimentSpec, k: int, run_seed: int, *,
            on_action: Callable[[int, ActionRecord], None] | None = None, video: str | Path | None = None,
            viewer: Recorder | None = None) -> Run:
    """Run k: its task, layout, grounding and faults all drawn from `run_seed` alone; `viewer` watches it."""
    rng = np.random.default_rng(run_seed)
    if spec.task is None:
        layout = draw_layout(spec, rng)
        initial, goal = random_task(layout.grid, spec.cubes, rng)
    else:
        layout, initial, goal = spec.task.layout, spec.task.initial, spec.task.goal
    hand = hand_spec(spec.robot)
    recording = _video(video, robot(spec.robot).camera_azimuth) if video is not None else nullcontext(None)
    start = time.perf_counter()
    injector = (FaultInjector(spec.faults, spec.fault_kinds, np.random.default_rng((run_seed, FAULT_STREAM)))
                if spec.faults > 0 else None)
    scenario = (Scenario(DynamicSettings(spec.dynamic, spec.dynamic_rate),
                         np.random.default_rng((run_seed, DYNAMIC_STREAM))) if spec.dynamic else None)
    reaction = ReactiveSettings(reactive=spec.reactive, detour=spec.detour,
                                dmp=policy.trained.dmp)
    with recording as recorder:
        settings = sim_settings(hand, layout.cube, reaction)
        sim = Simulation(layout, initial, settings=settings, recorder=tee(recorder, viewer), dynamic=scenario)
        grounder = Grounder(policy, layout, hand=hand, grasp_height=settings.grasp_height, rng=rng,
                            grasp=spec.grasp)
        rules = None if spec.grasp == "fixed" else grasp_rules(
            hand, layout.grid, layout.cube, settings.grasp_height, margin=grounder.cfg.footprint_margin,
            noise=cell_noise(layout.grid, layout.cube) if spec.vary_sizes else 0.0)
        record = run_task(sim, grounder, goal, planner=spec.planner, on_action=_numbered(on_action, k),
                          disturbance=injector, rules=rules)
    return Run(run_seed, layout, record, time.perf_counter() - start, injector.faults if injector else [],
               scenario.events if scenario else [])


def _numbered(on_action: Callable[[int, ActionRecord], None] | None, k: int) -> Callable[[ActionRecord], None] | None:
    """`on_action` told which run (k) each action belongs to."""
    if on_action is None:
        return None
    return lambda action: on_action(k, action)


@contextmanager
def _video(path: str | Path, azimuth: float) -> Iterator[VideoRecorder]:
    """A VideoRecorder whose MP4 replaces `path` only once complete (`io.atomic_path`)."""
    with atomic_path(path, suffix=".mp4") as tmp, VideoRecorder(tmp, azimuth=azimuth) as recorder:
        yield recorder


def totals(runs: list[Run]) -> Totals:
    """Add up the runs of an experiment."""
    return Totals.of([RunSummary.of(r) for r in runs])


def spec_json(spec: ExperimentSpec) -> dict[str, Any]:
    """The experiment's settings, as the top of `dmptamp run --json` has them."""
    return {"seed": spec.seed, "robot": spec.robot, "vary_sizes": spec.vary_sizes,
            "grid": {"rows": spec.rows, "cols": spec.cols, "cubes": spec.cubes}, "task": spec.task_file,
            "pitch": list(spec.pitch) if spec.task is None else [spec.task.grid.v_x, spec.task.grid.v_y],
            "grasp": spec.grasp,
            "planner": spec.planner, "faults": {"rate": spec.faults, "kinds": list(spec.fault_kinds)},
            **({"dynamic": {"kinds": list(spec.dynamic), "rate": spec.dynamic_rate, "reactive": spec.reactive,
                            "detour": spec.detour}}
               if spec.dynamic else {})}


def experiment_json(spec: ExperimentSpec, runs: list[dict[str, Any]], summaries: list[RunSummary]) -> dict[str, Any]:
    """The JSON of `dmptamp run --json` (a public interface) from the runs' JSON and summaries, in seed order."""
    return {**spec_json(spec), "runs": runs, "totals": Totals.of(summaries).to_json()}


def to_json(spec: ExperimentSpec, runs: list[Run]) -> dict[str, Any]:
    """The JSON of `dmptamp run --json` (a public interface)."""
    return experiment_json(spec, [r.to_json() for r in runs], [RunSummary.of(r) for r in runs])

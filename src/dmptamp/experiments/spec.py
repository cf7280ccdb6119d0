"""What an experiment runs (`ExperimentSpec`), built from parts that each check themselves.

Each part writes its own keys of `dmptamp run --json` and makes what a run needs of it:

    TaskSource     random tasks on a rows × cols grid (§3.4; with `vary_sizes` the blocks of §3.5,
                   Table 3.4), or a given task; draws each run's layout, initial and goal
    FaultSpec      injected faults (`sim.faults`): their rate and kinds; makes each run's injector
    ScenarioSpec   what moves during actions (`sim.dynamic`) and how the robot reacts; makes each run's
                   scenario and reactive settings

A new capability adds its part here.  `ExperimentSpec.of` takes the flat run options of the command line
and of sweep files (`--faults`, `fault_kinds`, `--dynamic`, …), a public interface.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmptamp.control.settings import ReactiveSettings
from dmptamp.errors import InputError
from dmptamp.motion.policy import Policy
from dmptamp.sim.dynamic import DynamicSettings, Scenario
from dmptamp.sim.faults import RECOVERABLE, FaultInjector, parse_kinds
from dmptamp.world.grasps import GRASP_MODES
from dmptamp.world.grid import (
    PITCH,
    CubeSize,
    GridSpec,
    Layout,
    State,
    check_grid_size,
    perturbed_layout,
    random_task,
)
from dmptamp.world.observation import SuccessCriteria
from dmptamp.world.robots import robot
from dmptamp.world.task import Task
from dmptamp.world.user_arms import is_model_path

H_CUBE = 0.04  # h_cube (Table 3.2)
FAULT_STREAM = 1  # the injector's generator: seeded (run seed, FAULT_STREAM), apart from the task draw
DYNAMIC_STREAM = 2  # the dynamic scenario's generator: seeded (run seed, DYNAMIC_STREAM)



def known_robot(name: str) -> None:
    """InputError unless `name` is a robot's name or an arm's MJCF file.

    The file is found and measured now (cached, `sim.user_arm`) so that planning finds its hand.
    """
    robot(name)
    if is_model_path(name):
        from dmptamp.sim.robots import hand_spec

        hand_spec(name)

@dataclass(frozen=True)
class TaskSource:
    """Random tasks on a rows × cols grid spaced by `pitch`, or `task` (a user's, with its grid and cubes)."""

    rows: int = 3
    cols: int = 3
    cubes: int = 8
    vary_sizes: bool = False                    # §3.5: blocks and cell centres drawn per run (Table 3.4)
    pitch: tuple[float, float] = PITCH          # cell spacing v_X, v_Y (m, Table 3.2) of random tasks
    task: Task | None = None                    # a given task instead of random ones (its grid and cubes)
    task_file: str | None = None                # where `task` was read from, for the JSON

    def __post_init__(self) -> None:
        check_grid_size(self.rows, self.cols)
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
        elif not 1 <= self.cubes < self.rows * self.cols:
            raise InputError(f"a {self.rows}×{self.cols} grid holds 1 to {self.rows * self.cols - 1} cubes "
                             f"(one cell must stay free), got {self.cubes}")

    @property
    def fingerprint(self) -> str | None:
        """A SHA-256 of the given task's content (grid, pitch, blocks, arrangements), None for random tasks.

        A task file edited since is another task, whatever its name.
        """
        if self.task is None:
            return None
        grid, cube = self.task.grid, self.task.layout.cube
        content = {"grid": [grid.rows, grid.cols, grid.v_x, grid.v_y, *grid.origin], "cube": [cube.L, cube.H],
                   "initial": self.task.initial, "goal": self.task.goal}
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()

    @classmethod
    def of_task(cls, task: Task, task_file: str | None = None) -> TaskSource:
        """The source of one given task: its grid's rows and cols and its cube count, `task_file` for the JSON."""
        return cls(rows=task.grid.rows, cols=task.grid.cols, cubes=len(task.cubes), task=task, task_file=task_file)

    def draw(self, rng: np.random.Generator) -> tuple[Layout, State, State]:
        """A run's layout, initial and goal arrangement (the given task's, or drawn from `rng`)."""
        if self.task is not None:
            return self.task.layout, self.task.initial, self.task.goal
        layout = self._layout(rng)
        initial, goal = random_task(layout.grid, self.cubes, rng)
        return layout, initial, goal

    def _layout(self, rng: np.random.Generator) -> Layout:
        grid = GridSpec(rows=self.rows, cols=self.cols, v_x=self.pitch[0], v_y=self.pitch[1])
        if not self.vary_sizes:
            return Layout(grid=grid, cube=CubeSize(H_CUBE, H_CUBE))
        cube = CubeSize(L=float(rng.uniform(0.6, 1.2)) * H_CUBE, H=float(rng.uniform(0.8, 2.8)) * H_CUBE)
        return perturbed_layout(grid, cube, rng)

    def to_json(self) -> dict[str, Any]:
        """Its keys of the experiment's JSON (`vary_sizes`, `grid`, `task`, `pitch`)."""
        pitch = list(self.pitch) if self.task is None else [self.task.grid.v_x, self.task.grid.v_y]
        return {"vary_sizes": self.vary_sizes, "grid": {"rows": self.rows, "cols": self.cols, "cubes": self.cubes},
                "task": self.task_file, "pitch": pitch}


@dataclass(frozen=True)
class FaultSpec:
    """Faults injected into actions (`sim.faults`): each action gets one with probability `rate`."""

    rate: float = 0.0
    kinds: tuple[str, ...] = RECOVERABLE

    def __post_init__(self) -> None:
        if not 0.0 <= self.rate <= 1.0:
            raise InputError(f"the fault rate is a probability in [0, 1], got {self.rate}")
        parse_kinds(self.kinds)

    def injector(self, run_seed: int) -> FaultInjector | None:
        """The run's injector, on its own stream of the run's seed (None: no faults)."""
        if self.rate <= 0:
            return None
        return FaultInjector(self.rate, self.kinds, np.random.default_rng((run_seed, FAULT_STREAM)))

    def to_json(self) -> dict[str, Any]:
        """Its key of the experiment's JSON (`faults`: the rate and the kinds)."""
        return {"faults": {"rate": self.rate, "kinds": list(self.kinds)}}


@dataclass(frozen=True)
class ScenarioSpec:
    """What moves during actions (`sim.dynamic`; `kinds` empty: nothing), how often, and how the robot reacts.

    `reactive` False runs the same episodes open loop, `detour` False waits for an obstacle at rest.
    """

    kinds: tuple[str, ...] = ()
    rate: float = 0.5
    reactive: bool = True
    detour: bool = True

    def __post_init__(self) -> None:
        if self.kinds:
            DynamicSettings(self.kinds, self.rate)   # checks the kinds and the rate

    def scenario(self, run_seed: int) -> Scenario | None:
        """The run's scenario, on its own stream of the run's seed (None: nothing moves)."""
        if not self.kinds:
            return None
        return Scenario(DynamicSettings(self.kinds, self.rate), np.random.default_rng((run_seed, DYNAMIC_STREAM)))

    def reaction(self, policy: Policy) -> ReactiveSettings:
        """The robot's reactive controller, for paths that are rollouts of `policy`'s DMP."""
        return ReactiveSettings(reactive=self.reactive, detour=self.detour, dmp=policy.trained.dmp)

    def to_json(self) -> dict[str, Any]:
        """Its key of the experiment's JSON (`dynamic`: kinds, rate, reactive, detour), none when nothing moves."""
        if not self.kinds:
            return {}
        return {"dynamic": {"kinds": list(self.kinds), "rate": self.rate, "reactive": self.reactive,
                            "detour": self.detour}}


MAX_RUNS = 100_000   # runs of one experiment


def _whole(low: int, high: int) -> Any:
    return lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool) and low <= v <= high


def _number(low: float, high: float) -> Any:
    return lambda v: isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and low <= v <= high


def _names(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and all(isinstance(k, str) for k in v)


# each flat run option's check and what it takes (the command line's `dmptamp run --help`, in Python types)
OPTION_CHECKS: dict[str, tuple[Any, str]] = {
    "runs": (_whole(1, MAX_RUNS), f"a whole number of runs, 1 to {MAX_RUNS:,}"),
    "seed": (_whole(0, 2**63 - 1), "a whole number ≥ 0"),
    "planner": (lambda v: isinstance(v, str), "a planner's name"),
    "robot": (lambda v: isinstance(v, str), "a robot's name"),
    "grasp": (lambda v: isinstance(v, str), "auto or fixed"),
    "rows": (_whole(1, 100), "a whole number of rows, 1 to 100"),
    "cols": (_whole(1, 100), "a whole number of columns, 1 to 100"),
    "cubes": (_whole(1, 99), "a whole number of cubes, 1 to 99"),
    "vary_sizes": (lambda v: isinstance(v, bool), "True or False"),
    "pitch": (lambda v: isinstance(v, (list, tuple)) and len(v) == 2 and all(_number(1e-6, 10.0)(x) for x in v),
              "two distances (v_X, v_Y) in m, each in (0, 10]"),
    "task": (lambda v: v is None or isinstance(v, Task), "a grid Task (dmptamp.read_task or Task.on_grid)"),
    "task_file": (lambda v: v is None or isinstance(v, str), "a file name or None"),
    "faults": (_number(0.0, 1.0), "a probability in [0, 1]"),
    "fault_kinds": (_names, "a list of fault kinds (slip, nudge, move, remove, turn)"),
    "dynamic": (_names, "a list of scenario kinds (intruder, moved-target, occupied-target)"),
    "dynamic_rate": (_number(0.0, 1.0), "a probability in [0, 1]"),
    "reactive": (lambda v: isinstance(v, bool), "True or False"),
    "detour": (lambda v: isinstance(v, bool), "True or False"),
    "feedback": (lambda v: isinstance(v, bool), "True or False"),
}


def checked_options(options: dict[str, Any]) -> dict[str, Any]:
    """`options` checked as the command line checks them, the sequences as tuples.

    Every name must be a run option and every value what it takes (InputError otherwise).
    """
    unknown = sorted(set(options) - set(OPTION_CHECKS))
    if unknown:
        raise InputError(f"unknown experiment option {unknown[0]!r}; the options are {', '.join(OPTION_CHECKS)} "
                         "(the command line's, '-' written '_')")
    for name, value in options.items():
        test, wanted = OPTION_CHECKS[name]
        if not test(value):
            raise InputError(f"{name} must be {wanted}, got {value!r:.60}")
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in options.items()}


# the flat run options (the command line's and sweep files') each part takes, by its own field name
_PARTS = {
    "source": (TaskSource, {"rows": "rows", "cols": "cols", "cubes": "cubes", "vary_sizes": "vary_sizes",
                            "pitch": "pitch", "task": "task", "task_file": "task_file"}),
    "faults": (FaultSpec, {"faults": "rate", "fault_kinds": "kinds"}),
    "scenario": (ScenarioSpec, {"dynamic": "kinds", "dynamic_rate": "rate", "reactive": "reactive",
                                "detour": "detour"}),
}


@dataclass(frozen=True)
class ExperimentSpec:
    """What `dmptamp run` runs: its runs, their seed, planner, robot and grasp mode, tasks, faults and scenario.

    `runs` runs from `seed`, planned by `planner`, executed by `robot` grasping in `grasp` mode ("auto": 0° or
    90°; "fixed": the thesis' 0°), on the tasks of `source`, with `faults` and `scenario`; `feedback` False is
    the thesis' one-way connection (a refused move ends the run).
    """

    runs: int = 20
    seed: int = 0
    planner: str = "fd"
    robot: str = "gripper"
    grasp: str = "auto"
    feedback: bool = True     # refused moves become constraints of the task planner (`tamp.grid_feedback`)
    source: TaskSource = field(default_factory=TaskSource)
    faults: FaultSpec = field(default_factory=FaultSpec)
    scenario: ScenarioSpec = field(default_factory=ScenarioSpec)

    def __post_init__(self) -> None:
        if self.runs < 1 or self.seed < 0:
            raise InputError("an experiment needs at least one run and a seed ≥ 0, "
                             f"got {self.runs} runs, seed {self.seed}")
        known_robot(self.robot)   # InputError for an unknown name or a model that lacks a part
        if self.grasp not in GRASP_MODES:
            raise InputError(f"unknown grasp mode '{self.grasp}'; choose one of {', '.join(GRASP_MODES)}")
        task = self.source.task
        if task is not None:
            hand, cube = robot(self.robot).geometry(), task.layout.cube
            hand.check_blocks(cube, hand.grasp_height(cube))   # before any simulation starts

    @classmethod
    def of(cls, **options: Any) -> ExperimentSpec:
        """An experiment from the flat run options of the command line and of sweep files.

        Each option is checked as the command line checks it (InputError, one line).

        Args:
            **options: the run options by name, '-' written '_' (`OPTION_CHECKS`): runs, seed, planner, robot,
                grasp; rows, cols, cubes, vary_sizes, pitch (v_X, v_Y in m), task, task_file; faults (a
                probability), fault_kinds; dynamic, dynamic_rate (a probability), reactive, detour.  Those left
                out keep their defaults.

        Returns:
            The experiment, its parts (`TaskSource`, `FaultSpec`, `ScenarioSpec`) built from the options.

        Raises:
            InputError: an unknown option, a value of the wrong type or out of range, an unknown robot or grasp
                mode, or a given task whose blocks the robot's hand cannot grasp (exit code 2).
        """
        options = checked_options(options)
        parts = {}
        for name, (part, keys) in _PARTS.items():
            parts[name] = part(**{keys[k]: options.pop(k) for k in list(options) if k in keys})
        return cls(**options, **parts)

    @classmethod
    def of_task(cls, task: Task, **options: Any) -> ExperimentSpec:
        """An experiment that runs `task` (grid and cubes taken from it), with the other flat run options.

        Args:
            task: the grid task every run executes (`Task.on_grid`, or `dmptamp.read_task` of a grid task).
            **options: the other flat run options, as `of` takes them (not rows, cols, cubes or task).

        Returns:
            The experiment, its `source` the given task.

        Raises:
            InputError: `task` is not a grid `Task` (towers run with `dmptamp.simulate`), or an option is
                refused as in `of` (exit code 2).
        """
        if not isinstance(task, Task):
            raise InputError(f"an experiment runs a grid Task, got {type(task).__name__} (towers: dmptamp.simulate, or "
                             "dmptamp run --task FILE)")
        return cls.of(rows=task.grid.rows, cols=task.grid.cols, cubes=len(task.cubes), task=task, **options)

    @property
    def fed_back(self) -> bool:
        """Whether motion feeds back to the planner: `feedback`, and a planner whose task carries constraints.

        pyperplan reads Table 3.1's PDDL, which cannot.
        """
        return self.feedback and self.planner != "pyperplan"

    def run_seeds(self) -> list[int]:
        """The seed of each run, drawn from `seed`."""
        return [int(s) for s in np.random.default_rng(self.seed).integers(0, 2**31 - 1, size=self.runs)]

    def to_json(self) -> dict[str, Any]:
        """The experiment's settings, as the top of `dmptamp run --json` has them."""
        return {"seed": self.seed, "robot": self.robot, **self.source.to_json(), "grasp": self.grasp,
                "planner": self.planner, "feedback": "on" if self.fed_back else "off", **self.faults.to_json(),
                **self.scenario.to_json()}

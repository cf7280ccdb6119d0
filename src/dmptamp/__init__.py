"""dmptamp: task and motion planning with DMPs shaped by PI^BB and a learned action policy.

The public API (README, "Python API"), by what a user does:

- a policy: `cached_policy` (the cached one, trained in seconds when missing), `load_policy`,
  `train_policy` (from the thesis' generated demonstration, or from recorded ones: `demo=` files or
  `Recording`s); `Policy.theta(r_c, r_L)` gives the DMP weights of a situation;
- a task: `Task.on_grid(rows, cols, initial=…, goal=…, pitch=…, cube=…)`, towers as
  `StackTask(Scene(places, blocks), initial_stacks, goal_facts)` (`Place`, `BlockSize`, `On`), or
  `read_task(FILE)` (TOML, a PDDL problem of the grid domain or of the competitions' blocks world);
- a plan: `plan(task)` → `PlanResult` of `Action`s (Fast Downward);
- hand paths: `Grounder(policy, layout, hand=…).ground(action, blocks, tcp)` → `GroundedAction`
  with a `pick` and a `place` `Motion`, or `ground_plan(task, actions, policy)` for a whole plan;
  the hands' geometry is `GripperGeometry` or `PandaGeometry` (any `HandGeometry` will do), or a robot's
  whole description by its `--robot` name: `hand_spec("ur5e")`;
- trajectories in time: `GroundedAction.trajectories()` → the pick's and place's `Trajectory` (time stamps,
  velocities, accelerations), and an arm's `joint_trajectory(arm, layout, trajectory)` → `JointTrajectory`;
- a simulated run: `simulate(task, policy, robot=…)` → `RunRecord`; the online loop itself is
  `run_task(world, grounder, goal)` on any `World` (`Simulation` is MuJoCo's);
- the command line's experiments and sweeps: `experiment(policy, ExperimentSpec.of(runs=…, faults=…, …),
  workers=…)` (`dmptamp run`; towers: `experiment(policy, StackSpec(places=…, blocks=…, …))`),
  `sweep(FILE, policy, out=…, workers=…)` (`dmptamp sweep`), and their results as pandas DataFrames:
  `results.load(PATH)`, and the page of a run's folder: `report(RUN_DIR)` (`dmptamp report`);
- Gymnasium environments: ``gymnasium.make("dmptamp/Rearrange-v0")`` (the task level) and
  ``"dmptamp/Shape-v0"`` (the motion level), registered by this import as soon as Gymnasium is
  loaded (`dmptamp.registration`), or by ``gymnasium.make("dmptamp:dmptamp/Rearrange-v0")``.

Results are typed dataclasses with `to_json()`.  This import loads nothing but itself: each name is
imported from its module on first use (`_LAZY`), so ``import dmptamp`` or ``import dmptamp.task``
loads neither MuJoCo, Gymnasium, Ray nor Fast Downward.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from dmptamp.registration import register_environments_with_gymnasium as _register_environments

if TYPE_CHECKING:
    from dmptamp import results
    from dmptamp.api import (
        cached_policy,
        default_policy_path,
        experiment,
        ground_plan,
        load_policy,
        plan,
        report,
        simulate,
        sweep,
        train_policy,
    )
    from dmptamp.config import Config
    from dmptamp.errors import DmptampError, InputError, NoPlanError, OutOfRangeError, PolicyError
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.stacking import StackSpec
    from dmptamp.grounding import GroundedAction, Grounder, Motion
    from dmptamp.motion.policy import Policy
    from dmptamp.motion.recording import Recording
    from dmptamp.motion.trajectory import Trajectory
    from dmptamp.sim.joint_trajectory import JointTrajectory, joint_trajectory
    from dmptamp.sim.robots import hand_spec
    from dmptamp.sim.settings import SimSettings
    from dmptamp.sim.simulation import Simulation
    from dmptamp.tamp import ActionRecord, Anomaly, LoopLimits, RunRecord, World, run_task
    from dmptamp.tamp.stack_world import StackRunRecord
    from dmptamp.task.files import read_any_task as read_task
    from dmptamp.task.planner import PlanResult
    from dmptamp.task.strips import Action
    from dmptamp.world.grid import CubeSize, GridSpec, Layout
    from dmptamp.world.hands import GripperGeometry, HandGeometry, grasp_pose, start_pose
    from dmptamp.world.jaw_hand import PandaGeometry
    from dmptamp.world.observation import ActionReport, CubePose, Observation
    from dmptamp.world.stacks import BlockSize, On, Place, Scene, StackTask
    from dmptamp.world.task import Task

__version__ = "0.1.0"

# Where each public name lives: imported from there on first use (`__getattr__`).
_LAZY = {
    **dict.fromkeys(["cached_policy", "default_policy_path", "experiment", "ground_plan", "load_policy", "plan",
                     "report", "simulate", "sweep", "train_policy"], "dmptamp.api"),
    "ExperimentSpec": "dmptamp.experiments.spec",
    "StackSpec": "dmptamp.experiments.stacking",
    "Config": "dmptamp.config",
    **dict.fromkeys(["DmptampError", "InputError", "NoPlanError", "OutOfRangeError", "PolicyError"], "dmptamp.errors"),
    **dict.fromkeys(["GroundedAction", "Grounder", "Motion"], "dmptamp.grounding"),
    "Policy": "dmptamp.motion.policy",
    "Recording": "dmptamp.motion.recording",
    "Trajectory": "dmptamp.motion.trajectory",
    **dict.fromkeys(["JointTrajectory", "joint_trajectory"], "dmptamp.sim.joint_trajectory"),
    "hand_spec": "dmptamp.sim.robots",
    "SimSettings": "dmptamp.sim.settings",
    "Simulation": "dmptamp.sim.simulation",
    **dict.fromkeys(["ActionRecord", "Anomaly", "LoopLimits", "RunRecord", "World", "run_task"], "dmptamp.tamp"),
    "read_task": "dmptamp.task.files",
    "PlanResult": "dmptamp.task.planner",
    "Action": "dmptamp.task.strips",
    **dict.fromkeys(["CubeSize", "GridSpec", "Layout"], "dmptamp.world.grid"),
    **dict.fromkeys(["GripperGeometry", "HandGeometry", "grasp_pose", "start_pose"], "dmptamp.world.hands"),
    "PandaGeometry": "dmptamp.world.jaw_hand",
    **dict.fromkeys(["ActionReport", "CubePose", "Observation"], "dmptamp.world.observation"),
    "Task": "dmptamp.world.task",
    **dict.fromkeys(["BlockSize", "On", "Place", "Scene", "StackTask"], "dmptamp.world.stacks"),
    "StackRunRecord": "dmptamp.tamp.stacking",
}
_RENAMED = {"read_task": "read_any_task"}   # the public name → its name in its module

__all__ = [
    "Action", "ActionRecord", "ActionReport", "Anomaly", "BlockSize", "Config", "CubePose", "CubeSize",
    "DmptampError", "ExperimentSpec", "GridSpec", "GripperGeometry", "GroundedAction", "Grounder", "HandGeometry",
    "InputError", "JointTrajectory", "Layout", "LoopLimits", "Motion", "NoPlanError", "Observation", "On",
    "OutOfRangeError", "PandaGeometry", "Place", "PlanResult", "Policy", "PolicyError", "Recording", "RunRecord",
    "Scene", "SimSettings", "Simulation", "StackRunRecord", "StackSpec", "StackTask", "Task", "Trajectory", "World",
    "cached_policy", "default_policy_path", "grasp_pose", "ground_plan", "experiment", "hand_spec",
    "joint_trajectory", "load_policy", "plan", "read_task", "report", "results", "run_task", "simulate",
    "start_pose", "sweep", "train_policy",
]

_register_environments()   # dmptamp/Rearrange-v0, dmptamp/Shape-v0, once Gymnasium is loaded


def __getattr__(name: str) -> object:
    """A public name, imported from its module on first use."""
    if name == "results":   # a module of its own
        module = importlib.import_module("dmptamp.results")
        globals()[name] = module
        return module
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), _RENAMED.get(name, name))
        globals()[name] = value
        return value
    raise AttributeError(f"module 'dmptamp' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

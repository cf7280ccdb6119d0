"""dmptamp: task and motion planning with DMPs shaped by PI^BB and a learned action policy.

The public API (README, "Python API"), by what a user does:

- a policy: `cached_policy` (the cached one, trained in seconds when missing), `load_policy`,
  `train_policy`; `Policy.theta(r_c, r_L)` gives the DMP weights of a situation;
- a task: `Task.on_grid(rows, cols, initial=…, goal=…, pitch=…, cube=…)` or `read_task(FILE)`
  (TOML, or a PDDL problem of the grid domain);
- a plan: `plan(task)` → `PlanResult` of `Action`s (Fast Downward);
- hand paths: `Grounder(policy, layout, hand=…).ground(action, blocks, tcp)` → `GroundedAction`
  with a `pick` and a `place` `Motion`, or `ground_plan(task, actions, policy)` for a whole plan;
  the hands' geometry is `GripperGeometry` or `PandaGeometry` (any `HandGeometry` will do);
- a simulated run: `simulate(task, policy, robot=…)` → `RunRecord`; the online loop itself is
  `run_task(world, grounder, goal)` on any `World` (`Simulation` is MuJoCo's).
- Gymnasium environments: ``gymnasium.make("dmptamp/Rearrange-v0")`` (the task level) and
  ``"dmptamp/Shape-v0"`` (the motion level), registered by this import (`dmptamp.envs`).

Results are typed dataclasses with `to_json()`.  Everything imports without MuJoCo except
`Simulation` and `SimSettings`, which load it when first used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from dmptamp.api import cached_policy, default_policy_path, ground_plan, load_policy, plan, simulate, train_policy
from dmptamp.config import Config
from dmptamp.envs import register as _register_envs
from dmptamp.errors import DmptampError, InputError, NoPlanError, OutOfRangeError, PolicyError
from dmptamp.grounding import GroundedAction, Grounder, Motion
from dmptamp.motion.policy import Policy
from dmptamp.tamp import ActionRecord, Anomaly, RunRecord, World, run_task
from dmptamp.task.files import read_task
from dmptamp.task.planner import PlanResult
from dmptamp.task.strips import Action
from dmptamp.world.grid import CubeSize, GridSpec, Layout
from dmptamp.world.hands import GripperGeometry, HandGeometry, PandaGeometry, grasp_pose, start_pose
from dmptamp.world.observation import ActionReport, CubePose, Observation
from dmptamp.world.task import Task

if TYPE_CHECKING:
    from dmptamp.sim.settings import SimSettings
    from dmptamp.sim.simulation import Simulation

__version__ = "0.1.0"

_register_envs()   # dmptamp/Rearrange-v0, dmptamp/Shape-v0: string entry points, no simulator loaded

_SIMULATOR = {"Simulation": "dmptamp.sim.simulation", "SimSettings": "dmptamp.sim.settings"}

__all__ = [
    "Action", "ActionRecord", "ActionReport", "Anomaly", "Config", "CubePose", "CubeSize", "DmptampError",
    "GridSpec", "GripperGeometry", "GroundedAction", "Grounder", "HandGeometry", "InputError", "Layout", "Motion",
    "NoPlanError", "Observation", "OutOfRangeError", "PandaGeometry", "PlanResult", "Policy", "PolicyError",
    "RunRecord", "SimSettings", "Simulation", "Task", "World", "cached_policy", "default_policy_path",
    "grasp_pose", "ground_plan", "load_policy", "plan", "read_task", "run_task", "simulate", "start_pose",
    "train_policy",
]


def __getattr__(name: str) -> object:
    """The simulator's classes load MuJoCo, so they are imported on first use only."""
    if name in _SIMULATOR:
        value = getattr(importlib.import_module(_SIMULATOR[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'dmptamp' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

"""dmptamp.sim: the MuJoCo world of the grid benchmark, its hands (the floating gripper and the
Franka Panda, `sim.robots`), and action monitoring.

``MUJOCO_GL=egl`` is set here, before MuJoCo is imported, so offscreen rendering works headless.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.monitor import ActionOutcome, CubePose, Observation, SuccessCriteria, Touch, observe
from dmptamp.sim.paths import trapezoid_path, trapezoid_pickplace
from dmptamp.sim.simulation import (
    GRASP_HEIGHT,
    ActionReport,
    SimSettings,
    Simulation,
    grasp_pose,
    start_pose,
)

__all__ = [
    "GRASP_HEIGHT", "ActionOutcome", "ActionReport", "CubePose", "GripperSpec", "Observation", "SimSettings",
    "Simulation", "SuccessCriteria", "Touch", "grasp_pose", "observe", "start_pose", "trapezoid_path",
    "trapezoid_pickplace",
]

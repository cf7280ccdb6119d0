"""dmptamp.sim: the MuJoCo world of the grid benchmark, its hands (the floating gripper and the
Franka Panda, `sim.robots`), and action monitoring.

``MUJOCO_GL=egl`` is set here, before MuJoCo is imported, so offscreen rendering works headless.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.paths import trapezoid_path, trapezoid_pickplace
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.simulation import Simulation

__all__ = ["GripperSpec", "SimSettings", "Simulation", "trapezoid_path", "trapezoid_pickplace"]

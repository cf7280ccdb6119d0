"""The simulator's settings (`SimSettings`).

Time steps, phase durations, the grasp height, the hand, the success criteria, and the robot's reactive
controller (`control.settings.ReactiveSettings`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dmptamp.control.settings import ReactiveSettings
from dmptamp.errors import InputError
from dmptamp.motion.trajectory import MOTION_TIME
from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.hand import HandSpec
from dmptamp.world.hands import GRASP_HEIGHT
from dmptamp.world.observation import SuccessCriteria


@dataclass(frozen=True)
class SimSettings:
    """How the simulator runs: time steps, phases, the grasp height, the hand, the success check, the reactions.

    Time steps and phase durations (s), the grasp height (m), the hand, the success criteria, the
    reactive controller, and whether blocks at rest sleep (MuJoCo skips them until touched or moved: the
    physics step in less than half the time, every count of the experiments the same; `sim.hand_world`).  The grasp
    height must suit the hand and the blocks: `HandSpec.grasp_height` gives it.
    """

    timestep: float = 0.002         # 5 ms lets a 0.2 kg block creep 2–6 mm down the pads
    motion_time: float = MOTION_TIME   # per pick or place path (1.5 s)
    settle_time: float = 0.1        # holding a path's end before closing or opening
    close_time: float = 0.25
    open_time: float = 0.25
    grasp_height: float = GRASP_HEIGHT
    path_tolerance: float = 0.005   # how far a path may start from where the hand stands
    lift: float = 0.012             # straight up after closing, before the place path (m; > slip tolerance)
    lift_time: float = 0.1          # s for the lift; the grasp is checked after it
    hand: HandSpec = field(default_factory=GripperSpec)
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)
    reaction: ReactiveSettings = field(default_factory=ReactiveSettings)   # while something moves near the robot
    sleep: bool = True              # blocks at rest sleep: MuJoCo skips them until touched or moved (`sim.hand_world`)

    def __post_init__(self) -> None:
        times = [self.timestep, self.motion_time, self.settle_time, self.close_time, self.open_time]
        if not all(np.isfinite(times)) or min(times) <= 0:
            raise InputError(f"time step and phase durations must be positive, got {times}")
        if not (self.lift > self.criteria.slip_tolerance and self.lift_time > 0):
            raise InputError(f"the lift before the place path ({self.lift} m in {self.lift_time} s) must rise more "
                             f"than the slip tolerance ({self.criteria.slip_tolerance} m)")
        self.hand.check(self.timestep, self.grasp_height)

    @property
    def nominal_action_s(self) -> float:
        """The duration (s) of a pick-and-place that nothing slows: its five phases' own."""
        return 2 * (self.motion_time + self.settle_time) + self.close_time + self.lift_time + self.open_time

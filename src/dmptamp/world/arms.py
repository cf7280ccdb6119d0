"""The built-in arms that carry the Franka hand, as planning sees them: names, labels and wrists.

Each arm's kinematics and collision meshes are those of its MJCF in the `robosuite` wheel
(``models/assets/robots/NAME/robot.xml``, installed for its files only, never imported); `sim.arms`
mounts the Franka hand of `sim.panda` on its flange (``right_hand``).  Planning sees the hand as
the Panda's (`PandaGeometry`: the same palm, fingers and TCP) and the arm's last link as its
wrist box, measured on the composed model hand down (`sim.arm_geometry`, which
`tests/test_sim_arms.py` runs again), so that planning and grounding need no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from dmptamp.errors import InputError
from dmptamp.world.jaw_hand import PandaGeometry, lowered
from dmptamp.world.obstacles import Box


@dataclass(frozen=True)
class BuiltInArm:
    """An arm of the `robosuite` wheel, and where and how it stands to reach the grid."""

    label: str                    # as errors and the README name it
    directory: str                # under robosuite/models/assets/robots
    home: tuple[float, ...]       # rad: a posture with the hand down above the grid, which the IK is drawn to
    base_distance: float          # m: its base behind the grid's first column (X), on the centre line
    wrist: Box                    # its last link's collision box relative to the TCP, hand down (m)
    velocity_limits: tuple[float, ...] = ()       # rad/s per joint, the maker's figures
    acceleration_limits: tuple[float, ...] = ()   # rad/s² per joint where the maker gives them; (): ACCELERATION
    kp_per_torque: float = 1000.0  # rad⁻¹: its servos' k_p per N m of torque limit (`sim.arms`)

    def limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Each joint's velocity (rad/s) and acceleration (rad/s²) limit."""
        return self.velocity_limits, self.acceleration_limits or (ACCELERATION,) * len(self.velocity_limits)


ACCELERATION = 5.0   # rad/s²: a joint's acceleration limit where its maker publishes none (conservative)
DEG = math.pi / 180

# velocity limits: UR5e and xArm 7 180°/s every joint; iiwa 14 R820 85, 85, 100, 75, 130, 135, 135°/s; Kinova Gen3
# 80°/s (large actuators), 70°/s (small), its accelerations 5.2 and 10 rad/s²; Sawyer's from its robot description
# wrist: (centre x, y), (half x, y), bottom, top of the last link, m relative to the TCP, hand down, measured
# by `sim.hand_geometry.measure_arm` (rounded to 0.1 µm); home: from mink's IK, the TCP 0.25 m above the
# grid's centre with the hand down, the robosuite posture convention as the seed; base distance: every cell in
# reach, hand down, at 0, 0.15 and 0.3 m above the grasp height, its joints 0.3 rad or more inside their limits
# (the iiwa's elbow at 0.40 m came within 0.01 rad of its limit over the near row, and lagged 4.9 mm)
ARMS: dict[str, BuiltInArm] = {
    "ur5e": BuiltInArm("UR5e", "ur5e", (-0.271, -1.563, 1.826, -1.834, -1.571, -1.056), 0.40,
                         Box((-0.0005701, -0.0003134), (0.0376171, 0.0374462), 0.1370406, 0.1828547),
                         velocity_limits=(180 * DEG,) * 6),
    "iiwa": BuiltInArm("KUKA LBR iiwa 14", "iiwa", (0.086, 0.618, -0.132, -1.351, 0.083, 1.178, 0.731), 0.50,
                         Box((-0.0000114, -0.000031), (0.0519177, 0.0519063), 0.1375025, 0.1825026),
                         velocity_limits=tuple(v * DEG for v in (85, 85, 100, 75, 130, 135, 135))),
    "kinova3": BuiltInArm("Kinova Gen3", "kinova3", (-0.112, 0.499, 3.327, -1.398, -0.093, -1.254, 0.866), 0.40,
                         Box((0.0209793, -0.0209766), (0.0584748, 0.0584722), 0.135075, 0.197),
                         velocity_limits=(80 * DEG,) * 4 + (70 * DEG,) * 3,
                         acceleration_limits=(5.2,) * 4 + (10.0,) * 3),
    "sawyer": BuiltInArm("Rethink Sawyer", "sawyer", (-0.003, -1.282, -0.421, 1.828, 0.134, 1.053, -1.086), 0.40,
                         Box((0.0106066, -0.0106066), (0.055, 0.055), 0.092, 0.252),
                         velocity_limits=(1.74, 1.328, 1.957, 1.957, 3.485, 3.485, 4.545)),
    "xarm7": BuiltInArm("UFactory xArm 7", "xarm7", (0.051, -0.047, -0.049, 1.0, -0.003, 1.047, -2.353), 0.35,
                         Box((-0.0380429, 0.0100662), (0.0755372, 0.0475495), 0.1394797, 0.2455031),
                         velocity_limits=(180 * DEG,) * 7,
                         kp_per_torque=600.0),   # its 80 N m wrist at 1000: a carried block slipped 2.1 mm
}


def built_in_arm(name: str) -> BuiltInArm:
    """The built-in arm `name`; InputError for any other name."""
    if name not in ARMS:
        raise InputError(f"unknown arm '{name}'; built in: {', '.join(ARMS)}")
    return ARMS[name]


@dataclass(frozen=True)
class ArmGeometry(PandaGeometry):
    """An arm carrying the Franka hand: the Panda's hand, the arm's own wrist (m, relative to the TCP); or a user's
    arm with its own hand, `measured` on its model (`arm` is then the model's path)."""

    arm: str = "ur5e"

    def __post_init__(self) -> None:
        PandaGeometry.__post_init__(self)   # not the next class's: an ArmSpec's gains are checked there
        if self.measured is None:           # a user's arm (`--robot PATH.xml`) comes with its measured hand
            built_in_arm(self.arm)

    @property
    def name(self) -> str:
        """The arm's name, as `--robot` gives it."""
        return self.arm

    @property
    def label(self) -> str:
        """The arm's name in messages: a built-in arm's, or a user's model file's name."""
        return Path(self.arm).name if self.measured is not None else built_in_arm(self.arm).label

    @property
    def wrist(self) -> Box:
        """The arm's last link as a box relative to the TCP (m), as measured on the composed model."""
        if self.measured is not None:
            return self.measured.wrist
        return lowered(built_in_arm(self.arm).wrist, self._dz)

"""The default hand: the floating parallel-jaw gripper's MJCF and its controller.

Its geometry (fingers, palm, the TCP midway between the pads) is `world.hands.GripperGeometry`,
which the grounding sweeps; `GripperSpec` adds what only the simulator needs: masses, gains and
forces.

The hand body carries three world-aligned slide joints x, y, z whose values *are* the TCP
position, and a hinge about the vertical through the TCP whose value is the hand's yaw, each
with a position actuator k_p (u − q), joint damping −k_v q̇ (which MuJoCo integrates implicitly) and
gravity compensation.  Commanding u = p + (k_v / k_p) ṗ turns the
pair into the tracking servo f = k_p (p − q) + k_v (ṗ − q̇), so a path followed at constant
speed has no steady lag (see `GripperController.command`).

`GripperSpec` is a `hand.HandSpec` and `GripperController` a `hand.HandController`.

The two finger slides are tied by an equality q_left = q_right (the jaws stay centred on the
TCP, so a grasp centres the cube in Y) and each has a force-limited position servo: closing
commands q = 0, the servo saturates and each finger presses with `grip_force`.
Finger pads have geom priority 1 so that pad–cube contacts use the pad friction alone; this
is what `set_pad_friction` changes to simulate a slippery grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.hand import HandMJCF
from dmptamp.world.grid import Layout
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.stacks import Scene

HAND_BODY = "hand"
FINGER_BODIES = ("finger_left", "finger_right")
PAD_GEOMS = ("pad_left", "pad_right")
TCP_JOINTS = ("tcp_x", "tcp_y", "tcp_z")
YAW_JOINT = "tcp_yaw"
FINGER_JOINTS = ("jaw_left", "jaw_right")


@dataclass(frozen=True)
class GripperSpec(GripperGeometry):
    """The floating gripper: its geometry (`GripperGeometry`, m), masses (kg), gains and forces (N)."""

    palm_mass: float = 0.4
    finger_mass: float = 0.05
    grip_force: float = 15.0         # per finger
    pad_friction: float = 1.0
    pad_solref: float = 0.004        # contact time constant of the pads (s); ≥ 2 time steps
    kp: float = 4000.0               # TCP servo stiffness, N/m
    kv: float = 150.0                # TCP joint damping, N s/m
    jaw_kp: float = 1500.0           # saturates at grip_force 10 mm before closing
    jaw_damping: float = 30.0
    yaw_kp: float = 10.0             # yaw servo stiffness, N m/rad: ≈ 100 rad/s on the hand's ≈ 1e-3 kg m²
    yaw_kv: float = 0.2              # yaw joint damping, N m s/rad (critical)

    def mjcf(self, layout: Layout | Scene) -> HandMJCF:
        body, equality, actuator = gripper_mjcf(self)
        return HandMJCF(worldbody=body, actuator=actuator, equality=equality)

    def controller(self, model: mujoco.MjModel, timestep: float) -> GripperController:
        return GripperController(model, self)

    def check(self, timestep: float, grasp_height: float) -> None:
        if self.pad_solref < 2 * timestep:
            raise InputError(f"the pads' contact time constant ({self.pad_solref} s) must be at least "
                             f"two time steps ({2 * timestep} s)")
        if not self.finger_reach < grasp_height:
            raise InputError(f"at a grasp height of {grasp_height} m the fingertips "
                             f"({self.finger_reach} m below the TCP) would touch the table")

    def check_layout(self, layout: Layout, grasp_height: float) -> None:
        """The blocks fit between the jaws and under the palm (a floating hand reaches every cell)."""
        self.check_blocks(layout.cube, grasp_height)


def gripper_mjcf(spec: GripperSpec) -> tuple[str, str, str]:
    """MJCF fragments (worldbody, equality, actuator) of the hand; `GripperController.place` poses it."""
    s = spec
    half_open = s.open_gap / 2
    palm_half = (s.finger_width, s.palm_half_width, s.palm_height / 2)
    finger_half_z = (s.finger_length + s.finger_reach) / 2
    finger_z = (s.finger_length - s.finger_reach) / 2

    def finger(side: str, sign: int) -> str:
        return f"""
      <body name="finger_{side}" gravcomp="1">
        <joint name="jaw_{side}" type="slide" axis="0 {sign} 0" range="0.0015 {half_open + 0.005}"
               damping="{s.jaw_damping}"/>
        <geom name="pad_{side}" type="box" mass="{s.finger_mass}" priority="1" condim="3" solref="{s.pad_solref} 1"
              friction="{s.pad_friction} 0.005 0.0001" rgba="0.25 0.25 0.28 1"
              size="{s.finger_width / 2} {s.finger_thickness / 2} {finger_half_z}"
              pos="0 {sign * s.finger_thickness / 2} {finger_z}"/>
      </body>"""

    body = f"""
    <body name="{HAND_BODY}" pos="0 0 0" gravcomp="1">
      <joint name="tcp_x" type="slide" axis="1 0 0" damping="{s.kv}"/>
      <joint name="tcp_y" type="slide" axis="0 1 0" damping="{s.kv}"/>
      <joint name="tcp_z" type="slide" axis="0 0 1" damping="{s.kv}"/>
      <joint name="tcp_yaw" type="hinge" axis="0 0 1" damping="{s.yaw_kv}"/>
      <site name="tcp" size="0.004" rgba="1 0 0 0.6"/>
      <geom name="palm" type="box" mass="{s.palm_mass}" rgba="0.55 0.56 0.6 1"
            size="{palm_half[0]} {palm_half[1]} {palm_half[2]}"
            pos="0 0 {s.finger_length + s.palm_height / 2}"/>{finger("left", 1)}{finger("right", -1)}
    </body>"""
    equality = '\n    <joint joint1="jaw_left" joint2="jaw_right" polycoef="0 1 0 0 0"/>'
    actuator = f"""
    <position name="tcp_x" joint="tcp_x" kp="{s.kp}"/>
    <position name="tcp_y" joint="tcp_y" kp="{s.kp}"/>
    <position name="tcp_z" joint="tcp_z" kp="{s.kp}"/>
    <position name="tcp_yaw" joint="tcp_yaw" kp="{s.yaw_kp}"/>
    <position name="jaw_left" joint="jaw_left" kp="{s.jaw_kp}" forcerange="{-s.grip_force} {s.grip_force}"/>
    <position name="jaw_right" joint="jaw_right" kp="{s.jaw_kp}" forcerange="{-s.grip_force} {s.grip_force}"/>"""
    return body, equality, actuator


def _entries(ids: list[int]) -> slice:
    """The consecutive entries `ids` of a MuJoCo array as a slice (read or written without numpy's fancy
    indexing); `gripper_mjcf` declares the TCP's slides and their actuators one after the other."""
    first = int(ids[0])
    assert [int(i) for i in ids] == list(range(first, first + len(ids))), ids
    return slice(first, first + len(ids))


class GripperController:
    """Reads and commands the gripper of a compiled model."""

    def __init__(self, model: mujoco.MjModel, spec: GripperSpec) -> None:
        self.spec = spec
        # the three slides' entries as slices (they are consecutive): a step's command and reading ~2 µs sooner
        self._tcp_qpos = _entries([model.joint(j).qposadr[0] for j in TCP_JOINTS])
        self._tcp_qvel = _entries([model.joint(j).dofadr[0] for j in TCP_JOINTS])
        self._jaw_qpos = np.array([model.joint(j).qposadr[0] for j in FINGER_JOINTS])
        self._tcp_act = _entries([model.actuator(j).id for j in TCP_JOINTS])
        self._yaw_qpos, self._yaw_qvel = model.joint(YAW_JOINT).qposadr[0], model.joint(YAW_JOINT).dofadr[0]
        self._yaw_act = model.actuator(YAW_JOINT).id
        self._jaw_act = np.array([model.actuator(j).id for j in FINGER_JOINTS])
        self.pad_geoms = np.array([model.geom(g).id for g in PAD_GEOMS])
        self.geoms = np.array([g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name
                               in (HAND_BODY, *FINGER_BODIES)])
        self._lead = spec.kv / spec.kp
        self._yaw_lead = spec.yaw_kv / spec.yaw_kp

    def place(self, data: mujoco.MjData, tcp: np.ndarray, yaw: float = 0.0) -> None:
        """Put the hand, open and at rest, with its TCP at `tcp` and turned by `yaw` degrees (only for resets)."""
        data.qpos[self._tcp_qpos] = tcp
        data.qvel[self._tcp_qvel] = 0.0
        data.qpos[self._yaw_qpos], data.qvel[self._yaw_qvel] = np.radians(yaw), 0.0
        data.qpos[self._jaw_qpos] = self.spec.open_gap / 2
        self.command(data, tcp, np.zeros(3), yaw)
        self.open(data)

    def command(self, data: mujoco.MjData, position: np.ndarray, velocity: np.ndarray,
                yaw: float | None = None, yaw_rate: float = 0.0) -> None:
        """Servo the TCP towards `position`, moving at `velocity`, and the yaw towards `yaw` degrees
        (None: as before), turning at `yaw_rate` degrees/s (feed-forward, see module doc)."""
        data.ctrl[self._tcp_act] = position + self._lead * velocity
        if yaw is not None:
            data.ctrl[self._yaw_act] = np.radians(yaw + self._yaw_lead * yaw_rate)

    def yaw(self, data: mujoco.MjData) -> float:
        return float(np.degrees(data.qpos[self._yaw_qpos]))

    def open(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = self.spec.open_gap / 2

    def close(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = 0.0

    def tcp(self, data: mujoco.MjData) -> np.ndarray:
        """The measured TCP position."""
        tcp: np.ndarray = data.qpos[self._tcp_qpos].copy()
        return tcp

    def gap(self, data: mujoco.MjData) -> float:
        """The measured distance between the pads."""
        return float(data.qpos[self._jaw_qpos].sum())

    def set_pad_friction(self, model: mujoco.MjModel, friction: float) -> None:
        """Sliding friction coefficient of both pads (pad–cube contacts use it alone)."""
        if not (np.isfinite(friction) and friction >= 0):
            raise InputError(f"pad friction must be finite and non-negative, got {friction}")
        model.geom_friction[self.pad_geoms, 0] = friction

"""The Franka Emika Panda: its MJCF (from the `gymnasium-robotics` wheel) and IK controller (its hand's
boxes measured on the model: `sim.hand_geometry`).

Model.  The arm's kinematic chain, collision meshes and hand are those of the Franka model that
ships inside `gymnasium-robotics` (``envs/assets/kitchen_franka/franka_assets``: ``chain.xml``,
``assets.xml``, the STL meshes); nothing is downloaded.  Changed on load, as measured to work
(DESIGN.md): gravity compensation on every link; the stock joint damping (100 N m s/rad, which
alone makes the hand lag ~34 mm) replaced by the position servos' own implicit damping k_v, with
much stiffer gains k_p; a TCP site `tcp_offset` below link7's origin, midway between the finger pads'
lower halves; the two fingers coupled by an equality (the jaws stay centred on the TCP) and closed
by force-limited servos; the pads made the only friction on a grasped block (geom priority), as on
the floating gripper.  The base stands `base_distance` behind the grid's first column, on its
centre line, facing +X.

Orientation and control are `sim.arm_control`'s.  In this model q = (0, 0, 0, −1.57, 0, 0, 0)
already points the hand down (joint 6 follows a different convention from the usual Panda home
pose), which makes it the posture the IK is drawn to.
"""

from __future__ import annotations

import functools
import importlib.util
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.arm_control import ArmController, ArmIK, Chain, IKSettings
from dmptamp.sim.hand import HandMJCF
from dmptamp.world.grid import Layout
from dmptamp.world.jaw_hand import PANDA_FINGER_TRAVEL as FINGER_TRAVEL
from dmptamp.world.jaw_hand import PandaGeometry
from dmptamp.world.stacks import Scene

ASSETS = Path("envs/assets/kitchen_franka/franka_assets")   # inside the gymnasium_robotics package
PREFIX = "panda0_"
BASE_BODY, WRIST_BODY = f"{PREFIX}link0", f"{PREFIX}link7"
FINGER_BODIES = (f"{PREFIX}leftfinger", f"{PREFIX}rightfinger")
ARM_JOINTS = tuple(f"robot:{PREFIX}joint{i}" for i in range(1, 8))
FINGER_JOINTS = (f"robot:{PREFIX}finger_joint1", f"robot:{PREFIX}finger_joint2")
TCP_SITE = "tcp"
HOME = (0.0, 0.0, 0.0, -1.57, 0.0, 0.0, 0.0)
REACH_CHECK_HEIGHT = 0.3                 # m above the grasp height that every cell must be reachable at


@dataclass(frozen=True)
class PandaSpec(PandaGeometry):
    """The Panda: its hand's geometry (`PandaGeometry`, with `tcp_offset`), gains, forces and placement
    (m, kg, N, N m, s)."""

    base_distance: float = 0.40      # base behind the grid's first column (X)
    arm_kp: tuple[float, ...] = (20000.0, 20000.0, 16000.0, 16000.0, 8000.0, 8000.0, 4000.0)   # N m/rad
    arm_damping_ratio: float = 1.0   # k_v = ratio · 2√k_p (N m s/rad)
    arm_armature: float = 0.1        # reflected rotor inertia per arm joint (kg m²)
    arm_torque: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)   # the Panda's limits
    grip_force: float = 15.0         # per finger
    jaw_kp: float = 1500.0
    jaw_damping: float = 30.0
    pad_friction: float = 1.0
    pad_solref: float = 0.004
    posture_cost: float = 1e-3       # c_p: pull of the home posture in the IK
    ik_damping: float = 1e-6         # λ
    ik_period: int = 2               # time steps per IK solve (4 ms at 2 ms)
    velocity_limits: tuple[float, ...] = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)   # rad/s: Franka's datasheet
    acceleration_limits: tuple[float, ...] = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)     # rad/s²: the same

    def __post_init__(self) -> None:
        super().__post_init__()
        values = [self.ik_period, self.tcp_offset, self.base_distance, *self.arm_kp, self.arm_damping_ratio,
                  self.arm_armature, *self.arm_torque, self.grip_force, self.jaw_kp, self.jaw_damping,
                  self.pad_friction, self.pad_solref, self.posture_cost, self.ik_damping]
        if len(self.arm_kp) != 7 or len(self.arm_torque) != 7:
            raise InputError("the Panda has seven arm joints: give seven gains and seven torque limits")
        if not all(np.isfinite(values)) or min(values) <= 0:
            raise InputError(f"Panda gains, forces and dimensions must be positive and finite: {self}")

    def mjcf(self, layout: Layout | Scene) -> HandMJCF:
        return panda_mjcf(self, base_position(self, layout))

    def controller(self, model: mujoco.MjModel, timestep: float) -> ArmController:
        return panda_controller(model, self, timestep)

    def ik(self, layout: Layout | Scene) -> ArmIK:
        """The arm's IK, its base where a scene of `layout` puts it."""
        return panda_ik(self, np.array(base_position(self, layout)))

    def joint_limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Each arm joint's velocity (rad/s) and acceleration (rad/s²) limit."""
        return self.velocity_limits, self.acceleration_limits

    def check(self, timestep: float, grasp_height: float) -> None:
        if self.pad_solref < 2 * timestep:
            raise InputError(f"the pads' contact time constant ({self.pad_solref} s) must be at least "
                             f"two time steps ({2 * timestep} s)")
        if not self.fingertip_reach < grasp_height:
            raise InputError(f"at a grasp height of {grasp_height} m the {self.name}'s fingertips "
                             f"({self.fingertip_reach:.3f} m below the TCP) would touch the table")

    def check_layout(self, layout: Layout, grasp_height: float) -> None:
        """The blocks fit the hand, and every cell's grasp pose and a point `REACH_CHECK_HEIGHT` above it are
        in reach."""
        self.check_blocks(layout.cube, grasp_height)
        ik = panda_ik(self, np.array(base_position(self, layout)))
        for cell, (x, y) in layout.cell_xy.items():
            for z in (grasp_height, grasp_height + REACH_CHECK_HEIGHT):
                if ik.solve(np.array([x, y, z])) is None:
                    raise InputError(f"{cell} lies out of the Panda's reach (at {z:.2f} m, with its hand down): "
                                     f"use a smaller grid or pitch")


def assets_dir() -> Path:
    """The Franka model inside the installed `gymnasium-robotics` package (which is never imported)."""
    found = importlib.util.find_spec("gymnasium_robotics")
    path = Path(found.origin).parent / ASSETS if found is not None and found.origin else None
    if path is None or not (path / "chain.xml").exists():
        raise InputError("the Panda's model comes with gymnasium-robotics: pip install gymnasium-robotics==1.4.2")
    return path


def base_position(spec: PandaSpec, layout: Layout | Scene) -> tuple[float, float, float]:
    """The arm's base: `base_distance` behind the nominal first column, on the grid's centre line, on the table plane
    (for a stacking scene: behind its places' smallest X, on the centre line of their Y).

    Taken from the grid, not the (perturbed) cell centres, so that every task on one grid shares it."""
    if isinstance(layout, Scene):
        xs, ys = [p.x for p in layout.places], [p.y for p in layout.places]
        return (min(xs) - spec.base_distance, (min(ys) + max(ys)) / 2, 0.0)
    grid = layout.grid
    return (-spec.base_distance, (grid.rows - 1) * grid.v_y / 2, 0.0)


def franka_parts(spec: PandaSpec) -> tuple[ET.Element, ET.Element, ET.Element]:
    """The Franka model's meshes, default classes and arm body, changed as the module docstring says (but for
    the base's placement, the TCP site and the actuators)."""
    root = assets_dir()
    assets = ET.parse(root / "assets.xml").getroot()
    meshes = assets.find("asset")
    defaults = assets.find("default")
    body = ET.parse(root / "chain.xml").getroot().find("body")
    assert meshes is not None and defaults is not None and body is not None
    for mesh in meshes:
        mesh.set("file", str(root / "meshes" / mesh.get("file", "")))
    for cls in defaults.iter("default"):
        joint, geom = cls.find("joint"), cls.find("geom")
        name = cls.get("class")
        if name in ("panda_arm", "panda_forearm") and joint is not None:
            joint.set("damping", "0")
            joint.set("armature", f"{spec.arm_armature}")
        if name == "panda_finger":
            assert joint is not None and geom is not None
            joint.set("damping", f"{spec.jaw_damping}")
            joint.set("armature", "0.001")
            for key, value in (("priority", "1"), ("condim", "3"), ("friction", f"{spec.pad_friction} 0.005 0.0001"),
                               ("solref", f"{spec.pad_solref} 1"), ("solimp", "0.9 0.95 0.001"), ("margin", "0")):
                geom.set(key, value)
    return meshes, defaults, body


def jaw_actuators(spec: PandaSpec, joints: tuple[str, str], travel: float = FINGER_TRAVEL) -> str:
    """The two fingers' force-limited position servos (MJCF), named after their joints, from 0 (closed) to
    `travel` (m, open)."""
    return "".join(f'\n    <position name="{j}" joint="{j}" kp="{spec.jaw_kp}" ctrlrange="0 {travel}" '
                   f'forcerange="{-spec.grip_force} {spec.grip_force}"/>' for j in joints)


def panda_mjcf(spec: PandaSpec, base: tuple[float, float, float]) -> HandMJCF:
    """The Panda's MJCF fragments, from the wheel's files with the changes of the module docstring."""
    meshes, defaults, body = franka_parts(spec)
    body.set("pos", " ".join(f"{v:.6g}" for v in base))
    for link in body.iter("body"):
        link.set("gravcomp", "1")
    wrist = next(b for b in body.iter("body") if b.get("name") == WRIST_BODY)
    ET.SubElement(wrist, "site", name=TCP_SITE, pos=f"0 0 {spec.tcp_offset}", euler="0 0 -0.785398",
                  size="0.004", rgba="1 0 0 0.6", group="3")
    stand = (f'\n    <geom name="panda_stand" type="cylinder" size="0.11 0.03" pos="{base[0]} {base[1]} -0.03" '
             'contype="0" conaffinity="0" rgba="0.3 0.3 0.32 1"/>')
    kv = [spec.arm_damping_ratio * 2 * np.sqrt(kp) for kp in spec.arm_kp]
    arm = "".join(f'\n    <position name="{j}" joint="{j}" kp="{kp}" kv="{v:.1f}" forcerange="{-t} {t}"/>'
                  for j, kp, v, t in zip(ARM_JOINTS, spec.arm_kp, kv, spec.arm_torque, strict=True))
    jaws = jaw_actuators(spec, FINGER_JOINTS)
    return HandMJCF(
        worldbody=stand + "\n    " + ET.tostring(body, encoding="unicode"),
        actuator=arm + jaws,
        equality=f'\n    <joint joint1="{FINGER_JOINTS[0]}" joint2="{FINGER_JOINTS[1]}" polycoef="0 1 0 0 0"/>',
        asset="".join(f"\n    {ET.tostring(m, encoding='unicode').strip()}" for m in meshes),
        default="\n    " + "\n    ".join(ET.tostring(d, encoding="unicode").strip() for d in defaults),
    )


@functools.lru_cache(maxsize=4)
def arm_model(spec: PandaSpec) -> mujoco.MjModel:
    """The arm alone with its base at the origin (no table, no blocks): the kinematic model of the IK,
    of the TCP readings and of the hand's geometry."""
    parts = panda_mjcf(spec, (0.0, 0.0, 0.0))
    return mujoco.MjModel.from_xml_string(f"""<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <default>{parts.default}
  </default>
  <asset>{parts.asset}
  </asset>
  <worldbody>{parts.worldbody}
  </worldbody>
  <equality>{parts.equality}
  </equality>
</mujoco>""")


def panda_chain() -> Chain:
    """The Panda's names in its model, and its home posture."""
    return Chain(ARM_JOINTS, FINGER_JOINTS, FINGER_BODIES, BASE_BODY, TCP_SITE, HOME, FINGER_TRAVEL, "Panda")


def ik_settings(spec: PandaSpec) -> IKSettings:
    return IKSettings(spec.posture_cost, spec.ik_damping, spec.ik_period, spec.pad_inset)


def panda_ik(spec: PandaSpec, base: np.ndarray) -> ArmIK:
    """The IK of the Panda alone, its base standing at `base` in the world."""
    return ArmIK(arm_model(spec), panda_chain(), ik_settings(spec), base)


def panda_controller(model: mujoco.MjModel, spec: PandaSpec, timestep: float) -> ArmController:
    """Reads and commands the Panda of a compiled scene (`sim.arm_control`)."""
    ik = panda_ik(spec, model.body(BASE_BODY).pos.copy())
    return ArmController(model, ik, ik_settings(spec), timestep)

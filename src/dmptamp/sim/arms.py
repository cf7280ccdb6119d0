"""Built-in arms carrying the Franka hand: an arm's MJCF from the `robosuite` wheel, the hand mounted
with MuJoCo's own model editing (`MjSpec` attach), and the Panda's IK and control (`sim.arm_control`).

Model.  The arm's ``robot.xml`` (its kinematic chain, inertias, collision and visual meshes) is read
as it ships; its torque motors are replaced by position servos with k_p = `kp_per_torque` × the
motor's torque limit and implicit damping k_v = 2√k_p, limited to the same torques (stiffer than the
Panda's 230 rad⁻¹: the Kinova's trapezoid carry lagged 1.9 mm at 230, 0.74 mm at 1000, measured);
every link is gravity-compensated, its joint damping and friction loss set to zero and its rotor
armature to `arm_armature`.  The Franka hand of `sim.panda` (its palm, fingers, pads and TCP,
exactly as on the Panda) is attached to the arm's flange body ``right_hand``, whose Z axis points
out of the flange as link7's does on the Panda.  The base stands `base_distance` behind the grid's
first column, on its centre line, facing +X.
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
from dmptamp.sim.panda import (
    FINGER_BODIES,
    FINGER_JOINTS,
    REACH_CHECK_HEIGHT,
    TCP_SITE,
    WRIST_BODY,
    PandaSpec,
    base_position,
    franka_parts,
    jaw_actuators,
)
from dmptamp.world.arms import ArmGeometry, built_in_arm
from dmptamp.world.grid import Layout
from dmptamp.world.jaw_hand import PANDA_FINGER_TRAVEL as FINGER_TRAVEL
from dmptamp.world.stacks import Scene

ROBOTS_DIR = Path("models/assets/robots")   # inside the robosuite package
FLANGE_BODY, BASE_BODY = "right_hand", "base"
HAND = "hand_"                              # the prefix of the attached hand's names
FLANGE = 0.107                              # m: the Franka hand's mount below link7's origin (its geoms' pos)


@dataclass(frozen=True)
class ArmSpec(ArmGeometry, PandaSpec):
    """A built-in arm (`arm`, `world.arms`) with the Franka hand: the hand's settings are the Panda's."""

    arm_kp: tuple[float, ...] = ()         # N m/rad per joint; () derives them from the torque limits
    arm_torque: tuple[float, ...] = ()     # N m per joint; () takes the model's motors' limits
    kp_per_torque: float = 0.0             # k_p / torque limit (rad⁻¹; the Panda's is 20000 / 87 = 230); 0: the arm's
    base_distance: float = -1.0            # m; negative: the arm's own (`world.arms`)
    velocity_limits: tuple[float, ...] = ()       # rad/s per joint; (): the arm's own (`world.arms`)
    acceleration_limits: tuple[float, ...] = ()   # rad/s² per joint; (): the arm's own

    def __post_init__(self) -> None:
        ArmGeometry.__post_init__(self)
        if not (np.isfinite(self.kp_per_torque) and self.kp_per_torque >= 0):
            raise InputError(f"kp_per_torque must be positive (or 0: the arm's own), got {self.kp_per_torque}")

    @property
    def distance(self) -> float:
        """The base's distance behind the grid's first column (m)."""
        return self.base_distance if self.base_distance > 0 else built_in_arm(self.arm).base_distance

    def composed(self, base: tuple[float, float, float]) -> mujoco.MjSpec:
        """The arm with its hand, servoed, its base at `base`."""
        return compose(self, base)

    def chain(self) -> Chain:
        """The arm's names in the composed model, and its home posture."""
        return arm_chain(self)

    def mjcf(self, layout: Layout | Scene) -> HandMJCF:
        chain = self.chain()
        return fragments(self.composed(base_position(_placed(self), layout)),
                         jaw_actuators(self, chain.fingers, travel=chain.finger_travel))

    def controller(self, model: mujoco.MjModel, timestep: float) -> ArmController:
        ik = arm_ik(self, model.body(self.chain().base_body).pos.copy())
        return ArmController(model, ik, _ik_settings(self), timestep)

    def ik(self, layout: Layout | Scene) -> ArmIK:
        """The arm's IK, its base where a scene of `layout` puts it."""
        return arm_ik(self, np.array(base_position(_placed(self), layout)))

    def joint_limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Each arm joint's velocity (rad/s) and acceleration (rad/s²) limit (`world.arms`)."""
        velocity, acceleration = built_in_arm(self.arm).limits()
        return self.velocity_limits or velocity, self.acceleration_limits or acceleration

    def check_layout(self, layout: Layout, grasp_height: float) -> None:
        """The blocks fit the hand, and every cell's grasp pose and a point above it are in reach."""
        self.check_blocks(layout.cube, grasp_height)
        ik = arm_ik(self, np.array(base_position(_placed(self), layout)))
        for cell, (x, y) in layout.cell_xy.items():
            for z in (grasp_height, grasp_height + REACH_CHECK_HEIGHT):
                if ik.solve(np.array([x, y, z])) is None:
                    raise InputError(f"{cell} lies out of the {self.label}'s reach (at {z:.2f} m, "
                                     f"with its hand down): use a smaller grid or pitch")


def _placed(spec: ArmSpec) -> PandaSpec:
    return PandaSpec(base_distance=spec.distance)


def _ik_settings(spec: ArmSpec) -> IKSettings:
    return IKSettings(spec.posture_cost, spec.ik_damping, spec.ik_period, spec.pad_inset)


def robot_file(arm: str) -> Path:
    """The arm's MJCF inside the installed `robosuite` package (which is never imported)."""
    found = importlib.util.find_spec("robosuite")
    path = (Path(found.origin).parent / ROBOTS_DIR / built_in_arm(arm).directory / "robot.xml"
            if found is not None and found.origin else None)
    if path is None or not path.exists():
        raise InputError(f"the {built_in_arm(arm).label}'s model comes with robosuite's files: "
                         f"pip install --no-deps robosuite==1.5.2 (make install does)")
    return path


def franka_hand(spec: PandaSpec) -> mujoco.MjSpec:
    """The Franka hand alone, its mount at the origin: link7's hand geoms, the two fingers and the TCP site."""
    meshes, defaults, chain = franka_parts(spec)
    link7 = next(b for b in chain.iter("body") if b.get("name") == WRIST_BODY)
    hand = ET.Element("body", name="hand")
    for child in link7:
        if child.tag == "geom" and child.get("pos") == f"0 0 {FLANGE}":
            child.set("pos", "0 0 0")
            hand.append(child)
        elif child.tag == "body":
            x, y, z = (float(v) for v in child.get("pos", "0 0 0").split())
            child.set("pos", f"{x} {y} {z - FLANGE}")
            hand.append(child)
    ET.SubElement(hand, "site", name=TCP_SITE, pos=f"0 0 {spec.tcp_offset - FLANGE}", euler="0 0 -0.785398",
                  size="0.004", rgba="1 0 0 0.6", group="3")
    used = {g.get("mesh") for g in hand.iter("geom")}
    return mujoco.MjSpec.from_string(f"""<mujoco model="franka hand">
  <compiler angle="radian" autolimits="true"/>
  <default>{"".join(ET.tostring(d, encoding="unicode") for d in defaults)}</default>
  <asset>{"".join(ET.tostring(m, encoding="unicode") for m in meshes if m.get("name") in used)}</asset>
  <worldbody>{ET.tostring(hand, encoding="unicode")}</worldbody>
</mujoco>""")


def compose(spec: ArmSpec, base: tuple[float, float, float]) -> mujoco.MjSpec:
    """The arm with the Franka hand on its flange, servoed, its base at `base` (the module docstring)."""
    path = robot_file(spec.arm)
    arm = mujoco.MjSpec.from_file(str(path))
    torque = {a.target: float(a.ctrlrange[1]) for a in arm.actuators}
    for item in [*arm.actuators, *arm.sensors]:
        arm.delete(item)
    for mesh in arm.meshes:
        mesh.file = str(path.parent / mesh.file)
    for texture in arm.textures:
        if texture.file:
            texture.file = str(path.parent / texture.file)
    arm.body(BASE_BODY).pos = base
    for body in arm.bodies:
        body.gravcomp = 1.0
    joints = [j.name for j in arm.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    for joint in arm.joints:
        joint.damping, joint.frictionloss, joint.armature = np.zeros(3), 0.0, spec.arm_armature
    arm.body(FLANGE_BODY).add_frame().attach_body(franka_hand(spec).body("hand"), HAND, "")
    limits = spec.arm_torque or tuple(torque[j] for j in joints)
    per_torque = spec.kp_per_torque or built_in_arm(spec.arm).kp_per_torque
    gains = spec.arm_kp or tuple(per_torque * t for t in limits)
    if len(limits) != len(joints) or len(gains) != len(joints):
        raise InputError(f"the {built_in_arm(spec.arm).label} has {len(joints)} joints: give as many gains and "
                         "torque limits")
    for name, kp, t in zip(joints, gains, limits, strict=True):
        servo = arm.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        servo.set_to_position(kp=kp, kv=spec.arm_damping_ratio * 2 * np.sqrt(kp))
        servo.forcerange, servo.forcelimited = [-t, t], mujoco.mjtLimited.mjLIMITED_TRUE
    arm.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=HAND + FINGER_JOINTS[0], name2=HAND + FINGER_JOINTS[1],
                     data=[0, 1, 0, 0, 0] + [0] * 7)
    return arm


def fragments(spec: mujoco.MjSpec, jaws: str) -> HandMJCF:
    """The composed model as the MJCF fragments the scene splices in (its worldbody, assets, defaults, servos),
    the hand's two jaw servos (`jaws`, MJCF) added."""
    spec.compile()
    root = ET.fromstring(spec.to_xml())

    def inner(tag: str) -> str:
        section = root.find(tag)
        return "" if section is None else "".join("\n    " + ET.tostring(e, encoding="unicode").strip()
                                                  for e in section)

    return HandMJCF(worldbody=inner("worldbody"), actuator=inner("actuator") + jaws, equality=inner("equality"),
                    asset=inner("asset"), default=inner("default"))


def arm_chain(spec: ArmSpec) -> Chain:
    """The arm's names in the composed model, and its home posture."""
    arm = built_in_arm(spec.arm)
    model = arm_model(spec)
    joints = tuple(model.joint(j).name for j in range(model.njnt)
                   if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and not model.joint(j).name.startswith(HAND))
    return Chain(joints, (HAND + FINGER_JOINTS[0], HAND + FINGER_JOINTS[1]),
                 (HAND + FINGER_BODIES[0], HAND + FINGER_BODIES[1]), BASE_BODY, HAND + TCP_SITE, arm.home,
                 FINGER_TRAVEL, arm.label)


@functools.lru_cache(maxsize=8)
def arm_model(spec: ArmSpec) -> mujoco.MjModel:
    """The arm and hand alone with the base at the origin: the kinematic model of the IK and the TCP readings."""
    model: mujoco.MjModel = spec.composed((0.0, 0.0, 0.0)).compile()
    return model


def arm_ik(spec: ArmSpec, base: np.ndarray) -> ArmIK:
    """The IK of the arm alone, its base standing at `base` in the world."""
    return ArmIK(arm_model(spec), spec.chain(), _ik_settings(spec), base)

"""The Franka Emika Panda: its MJCF (from the `gymnasium-robotics` wheel) and IK controller (its hand's
boxes measured on the model: `sim.panda_geometry`).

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

Orientation.  The hand points down with its jaws closing along world Y at yaw 0: the TCP frame's
target rotation is R_z(ψ) diag(1, −1, −1) for a hand yaw ψ (`world.grasps`; 90°: jaws along X).
In this model q = (0, 0, 0, −1.57, 0, 0, 0) already points the hand down (joint 6 follows a
different convention from the usual Panda home
pose), which makes it the posture the IK is drawn to.

Control (`PandaController.command`, once per time step dt).  Differential inverse kinematics
(`mink`): the QP  min ‖J v − e/dt‖² + c_p ‖q + v dt − q_home‖² + λ‖v‖²  under the joint limits
(FrameTask on the TCP site, PostureTask, ConfigurationLimit) gives the joint velocity v that
takes the reference configuration q_ref onto the Cartesian target; q_ref ← q_ref + v dt.  The
joint servos track (q_ref, v) as the gripper's do: u = q_ref + (k_v / k_p) v gives
τ = k_p (q_ref − q) + k_v (v − q̇).  The IK runs on the reference, not on the measured joints,
so the arm's dynamic lag is not hidden: it is what `Simulation` records as the tracking error.
"""

from __future__ import annotations

import functools
import importlib.util
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mink
import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.hand import HandMJCF
from dmptamp.world.grid import Layout
from dmptamp.world.hands import PANDA_FINGER_TRAVEL as FINGER_TRAVEL
from dmptamp.world.hands import PandaGeometry
from dmptamp.world.stacks import Scene

ASSETS = Path("envs/assets/kitchen_franka/franka_assets")   # inside the gymnasium_robotics package
PREFIX = "panda0_"
BASE_BODY, WRIST_BODY = f"{PREFIX}link0", f"{PREFIX}link7"
FINGER_BODIES = (f"{PREFIX}leftfinger", f"{PREFIX}rightfinger")
ARM_JOINTS = tuple(f"robot:{PREFIX}joint{i}" for i in range(1, 8))
FINGER_JOINTS = (f"robot:{PREFIX}finger_joint1", f"robot:{PREFIX}finger_joint2")
TCP_SITE = "tcp"
HOME = (0.0, 0.0, 0.0, -1.57, 0.0, 0.0, 0.0)
HAND_DOWN = np.diag([1.0, -1.0, -1.0])   # TCP frame in world: jaws along ±Y, fingers pointing down
REACH_CHECK_HEIGHT = 0.3                 # m above the grasp height that every cell must be reachable at
IK_TOLERANCE = 1e-4                      # m: a reset pose or reach check must be met this closely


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

    def controller(self, model: mujoco.MjModel, timestep: float) -> PandaController:
        return PandaController(model, self, timestep)

    def check(self, timestep: float, grasp_height: float) -> None:
        if self.pad_solref < 2 * timestep:
            raise InputError(f"the pads' contact time constant ({self.pad_solref} s) must be at least "
                             f"two time steps ({2 * timestep} s)")
        if not self.fingertip_reach < grasp_height:
            raise InputError(f"at a grasp height of {grasp_height} m the Panda's fingertips "
                             f"({self.fingertip_reach:.3f} m below the TCP) would touch the table")

    def check_layout(self, layout: Layout, grasp_height: float) -> None:
        """The blocks fit the hand, and every cell's grasp pose and a point `REACH_CHECK_HEIGHT` above it are
        in reach."""
        self.check_blocks(layout.cube, grasp_height)
        ik = ArmIK(self, np.array(base_position(self, layout)))
        for cell, (x, y) in layout.cell_xy.items():
            for z in (grasp_height, grasp_height + REACH_CHECK_HEIGHT):
                if ik.solve(np.array([x, y, z])) is None:
                    raise InputError(f"{cell} lies out of the Panda's reach (at {z:.2f} m, with its hand down): "
                                     f"use a smaller grid")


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


def panda_mjcf(spec: PandaSpec, base: tuple[float, float, float]) -> HandMJCF:
    """The Panda's MJCF fragments, from the wheel's files with the changes of the module docstring."""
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
    jaws = "".join(f'\n    <position name="{j}" joint="{j}" kp="{spec.jaw_kp}" ctrlrange="0 {FINGER_TRAVEL}" '
                   f'forcerange="{-spec.grip_force} {spec.grip_force}"/>' for j in FINGER_JOINTS)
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


class ArmIK:
    """Differential IK of the arm alone (`mink`): the TCP onto a world position with the hand down, near home.

    The arm's model has its base at the origin; `base` is where the base stands in the world."""

    def __init__(self, spec: PandaSpec, base: np.ndarray) -> None:
        self.model = arm_model(spec)
        self.base = np.asarray(base, dtype=float)
        self.configuration = mink.Configuration(self.model)
        self._damping = spec.ik_damping
        self._target = mink.FrameTask(TCP_SITE, "site", position_cost=1.0, orientation_cost=1.0)
        self._posture = mink.PostureTask(self.model, cost=spec.posture_cost)
        self.home = np.zeros(self.model.nq)
        self.home[: len(HOME)] = HOME
        self.home[len(HOME):] = FINGER_TRAVEL
        self._posture.set_target(self.home)
        self._limits = [mink.ConfigurationLimit(self.model)]

    @property
    def q(self) -> np.ndarray:
        return self.configuration.q

    def step(self, position: np.ndarray, dt: float, yaw: float = 0.0) -> np.ndarray:
        """Move the configuration one step of `dt` towards the TCP at `position`, the hand turned by `yaw`
        degrees; the joint velocity taken."""
        self._target.set_target(_pose(position - self.base, yaw))
        v = mink.solve_ik(self.configuration, [self._target, self._posture], dt, "daqp", damping=self._damping,
                          limits=self._limits)
        self.configuration.integrate_inplace(v, dt)
        return v

    def solve(self, position: np.ndarray, yaw: float = 0.0) -> np.ndarray | None:
        """Joint values from home that put the TCP at `position` with the hand down, the posture settled
        (so that no self-motion of the elbow is left for the first step), or None if out of reach."""
        self.configuration.update(self.home)
        for _ in range(200):
            moved = np.abs(self.step(position, 1.0, yaw)).max()
            error = self._target.compute_error(self.configuration)
            if moved < 1e-6 and np.linalg.norm(error[:3]) < IK_TOLERANCE and np.linalg.norm(error[3:]) < 1e-3:
                return self.configuration.q.copy()
        return None


class PandaController:
    """Reads and commands the Panda of a compiled scene (see the module docstring for the control law)."""

    def __init__(self, model: mujoco.MjModel, spec: PandaSpec, timestep: float) -> None:
        self.dt = timestep
        self._arm_qpos = np.array([model.joint(j).qposadr[0] for j in ARM_JOINTS])
        self._arm_qvel = np.array([model.joint(j).dofadr[0] for j in ARM_JOINTS])
        self._jaw_qpos = np.array([model.joint(j).qposadr[0] for j in FINGER_JOINTS])
        self._jaw_qvel = np.array([model.joint(j).dofadr[0] for j in FINGER_JOINTS])
        self._arm_act = np.array([model.actuator(j).id for j in ARM_JOINTS])
        self._jaw_act = np.array([model.actuator(j).id for j in FINGER_JOINTS])
        self._lead = -model.actuator_biasprm[self._arm_act, 2] / model.actuator_gainprm[self._arm_act, 0]   # k_v / k_p
        robot = [b for b in range(model.nbody) if _in_subtree(model, b, model.body(BASE_BODY).id)]
        self.geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in robot
                               and (model.geom_contype[g] or model.geom_conaffinity[g])])
        fingers = [model.body(f).id for f in FINGER_BODIES]
        self.pad_geoms = np.array([g for g in self.geoms if model.geom_bodyid[g] in fingers])
        self._pad_inset = spec.pad_inset
        self._ik = ArmIK(spec, model.body(BASE_BODY).pos.copy())
        self._fk = mujoco.MjData(self._ik.model)
        self._period = spec.ik_period
        self._phase = 0
        self._start = self._velocity = np.zeros(len(ARM_JOINTS))
        self._yaw = 0.0

    def place(self, data: mujoco.MjData, tcp: np.ndarray, yaw: float = 0.0) -> None:
        self._yaw = float(yaw)
        q = self._ik.solve(tcp, self._yaw)
        if q is None:
            raise InputError(f"the Panda cannot reach {np.round(tcp, 3).tolist()} with its hand down")
        n = len(ARM_JOINTS)
        data.qpos[self._arm_qpos] = q[:n]
        data.qpos[self._jaw_qpos] = FINGER_TRAVEL
        data.qvel[self._arm_qvel] = 0.0
        data.qvel[self._jaw_qvel] = 0.0
        data.ctrl[self._arm_act] = q[:n]
        self._phase = 0
        self.open(data)

    def command(self, data: mujoco.MjData, position: np.ndarray, velocity: np.ndarray,
                yaw: float | None = None, yaw_rate: float = 0.0) -> None:
        """Every `ik_period` steps the IK solves for the target one period ahead, position + velocity·period
        (and yaw + yaw_rate·period; `yaw` None keeps the last one), and the joint reference moves there
        linearly; a zero `velocity` and `yaw_rate` (hold still) is solved at once."""
        n = len(ARM_JOINTS)
        if yaw is not None:
            self._yaw = float(yaw)
        if not np.any(velocity) and not yaw_rate:
            self._ik.step(position, self.dt, self._yaw)
            self._phase, self._start, self._velocity = 0, self._ik.q[:n].copy(), np.zeros(n)
        elif self._phase == 0:
            horizon = self.dt * self._period
            self._start = self._ik.q[:n].copy()
            ahead = self._yaw + yaw_rate * horizon
            self._velocity = self._ik.step(position + velocity * horizon, horizon, ahead)[:n]
        reference = self._start + self._velocity * (self._phase * self.dt)
        self._phase = (self._phase + 1) % self._period
        data.ctrl[self._arm_act] = reference + self._lead * self._velocity

    def open(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = FINGER_TRAVEL

    def close(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = 0.0

    def tcp(self, data: mujoco.MjData) -> np.ndarray:
        """Forward kinematics of the measured joints (on the arm-only model, leaving `data` alone)."""
        n = len(ARM_JOINTS)
        self._fk.qpos[:n] = data.qpos[self._arm_qpos]
        self._fk.qpos[n:] = data.qpos[self._jaw_qpos]
        mujoco.mj_kinematics(self._ik.model, self._fk)
        tcp: np.ndarray = self._fk.site(TCP_SITE).xpos + self._ik.base
        return tcp

    def gap(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self._jaw_qpos].sum() - 2 * self._pad_inset)

    def yaw(self, data: mujoco.MjData) -> float:
        """The TCP frame's turn about the vertical from R_z(0) diag(1, −1, −1) (forward kinematics)."""
        self.tcp(data)
        rot = self._fk.site(TCP_SITE).xmat.reshape(3, 3)
        return float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0])))

    def set_pad_friction(self, model: mujoco.MjModel, friction: float) -> None:
        if not (np.isfinite(friction) and friction >= 0):
            raise InputError(f"pad friction must be finite and non-negative, got {friction}")
        model.geom_friction[self.pad_geoms, 0] = friction


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return False


def _pose(position: np.ndarray, yaw: float = 0.0) -> mink.SE3:
    rotation = HAND_DOWN if yaw == 0.0 else _rz(yaw) @ HAND_DOWN
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), np.asarray(position, float))


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(np.radians(yaw)), np.sin(np.radians(yaw))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

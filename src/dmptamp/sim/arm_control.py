"""An arm's IK and controller, for any arm whose hand is the Franka hand (`sim.panda`, `sim.arms`).

A `Chain` names what the IK and the controller use in a compiled model: the arm's joints, the two
finger joints and bodies, the base body, the TCP site and a home posture that points the hand down.

Control (`ArmController.command`, once per time step dt).  Differential inverse kinematics
(`mink`): the QP  min ‖J v − e/dt‖² + c_p ‖q + v dt − q_home‖² + λ‖v‖²  under the joint limits
(FrameTask on the TCP site, PostureTask, ConfigurationLimit, and CollisionAvoidanceLimit between the
arm's own links: `self_collision_limit`) gives the joint velocity v that
takes the reference configuration q_ref onto the Cartesian target; q_ref ← q_ref + v dt.  The
joint servos track (q_ref, v): u = q_ref + (k_v / k_p) v gives τ = k_p (q_ref − q) + k_v (v − q̇).
The IK runs on the reference, not on the measured joints, so the arm's dynamic lag is not hidden:
it is what `Simulation` records as the tracking error.

Orientation.  The hand points down with its jaws closing along world Y at yaw 0: the TCP frame's
target rotation is R_z(ψ) diag(1, −1, −1) for a hand yaw ψ (`world.grasps`; 90°: jaws along X).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from dmptamp.errors import InputError

HAND_DOWN = np.diag([1.0, -1.0, -1.0])   # TCP frame in world: jaws along ±Y, fingers pointing down
IK_TOLERANCE = 1e-4                      # m: a reset pose or reach check must be met this closely


@dataclass(frozen=True)
class Chain:
    """The names in an arm's compiled model that its IK and controller use, and its home posture (rad)."""

    joints: tuple[str, ...]             # the arm's joints, base to hand
    fingers: tuple[str, str]            # the two finger joints (slides, 0 closed .. travel open)
    finger_bodies: tuple[str, str]
    base_body: str                      # the root of the arm's subtree: every geom under it is the robot's
    tcp_site: str
    home: tuple[float, ...]             # hand down: the posture the IK is drawn to
    finger_travel: float                # m: each finger joint's range is [0, travel]
    label: str = "arm"                  # how errors name it ("the Panda")


@dataclass(frozen=True)
class IKSettings:
    """The IK's weights and rate (`ArmIK`, `ArmController`)."""

    posture_cost: float = 1e-3       # c_p: pull of the home posture
    damping: float = 1e-6            # λ
    period: int = 2                  # time steps per IK solve
    pad_inset: float = 0.0           # m: how far the pads reach past a finger's joint origin


class ArmIK:
    """Differential IK of the arm alone (`mink`): the TCP onto a world position with the hand down, near home.

    `model` is the arm alone with its base at the origin; `base` is where the base stands in the world."""

    def __init__(self, model: mujoco.MjModel, chain: Chain, settings: IKSettings, base: np.ndarray) -> None:
        self.model, self.chain = model, chain
        self.base = np.asarray(base, dtype=float)
        self.configuration = mink.Configuration(self.model)
        self._damping = settings.damping
        self._target = mink.FrameTask(chain.tcp_site, "site", position_cost=1.0, orientation_cost=1.0)
        self._posture = mink.PostureTask(self.model, cost=settings.posture_cost)
        self.home = np.zeros(self.model.nq)
        self.home[: len(chain.home)] = chain.home
        self.home[len(chain.home):] = chain.finger_travel
        self._posture.set_target(self.home)
        self.self_collision = self_collision_limit(self.model, self.home)
        self._limits = [mink.ConfigurationLimit(self.model), self.self_collision]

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


SELF_CLEARANCE = 0.005   # m: the least gap the IK leaves between two of the arm's links (mink's minimum distance)
SELF_DETECTION = 0.01    # m: a pair of links nearer than this constrains the IK's step


def self_collision_limit(model: mujoco.MjModel, home: np.ndarray) -> mink.CollisionAvoidanceLimit:
    """mink's collision limit over the pairs of the arm's collision geoms that can touch: not on one body,
    welded, or parent and child (mink leaves those out), nor already within SELF_DETECTION at `home` (meshes
    that touch by design, as the Sawyer's turntable on its base link, would hold the IK still).  The
    constraint  n·(J₂ − J₁) v ≤ γ (d − d_min) / dt  per pair within the detection distance keeps the gap d
    from closing below d_min (mink's gain γ)."""
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    every = mink.CollisionAvoidanceLimit(model, [(geoms, geoms)])
    data = mujoco.MjData(model)
    data.qpos[:] = home
    mujoco.mj_kinematics(model, data)
    apart = [(a, b) for a, b in every.geom_id_pairs
             if mujoco.mj_geomDistance(model, data, a, b, SELF_DETECTION, None) >= SELF_DETECTION]
    return mink.CollisionAvoidanceLimit(model, [([a], [b]) for a, b in apart],
                                        collision_detection_distance=SELF_DETECTION,
                                        minimum_distance_from_collisions=SELF_CLEARANCE)


class ArmController:
    """Reads and commands an arm of a compiled scene (see the module docstring for the control law)."""

    def __init__(self, model: mujoco.MjModel, ik: ArmIK, settings: IKSettings, timestep: float) -> None:
        chain = ik.chain
        self.dt, self.chain = timestep, chain
        self._arm_qpos = np.array([model.joint(j).qposadr[0] for j in chain.joints])
        self._arm_qvel = np.array([model.joint(j).dofadr[0] for j in chain.joints])
        self._jaw_qpos = np.array([model.joint(j).qposadr[0] for j in chain.fingers])
        self._jaw_qvel = np.array([model.joint(j).dofadr[0] for j in chain.fingers])
        self._arm_act = np.array([model.actuator(j).id for j in chain.joints])
        self._jaw_act = np.array([model.actuator(j).id for j in chain.fingers])
        self._lead = -model.actuator_biasprm[self._arm_act, 2] / model.actuator_gainprm[self._arm_act, 0]   # k_v / k_p
        robot = [b for b in range(model.nbody) if _in_subtree(model, b, model.body(chain.base_body).id)]
        self.geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in robot
                               and (model.geom_contype[g] or model.geom_conaffinity[g])])
        fingers = [model.body(f).id for f in chain.finger_bodies]
        self.pad_geoms = np.array([g for g in self.geoms if model.geom_bodyid[g] in fingers])
        self._pad_inset = settings.pad_inset
        self.ik, self.ik_settings = ik, settings
        self._ik = ik
        self._fk = mujoco.MjData(self._ik.model)
        self._period = settings.period
        self._phase = 0
        self._start = self._velocity = np.zeros(len(chain.joints))
        self._yaw = 0.0

    def place(self, data: mujoco.MjData, tcp: np.ndarray, yaw: float = 0.0) -> None:
        self._yaw = float(yaw)
        q = self._ik.solve(tcp, self._yaw)
        if q is None:
            raise InputError(f"the {self.chain.label} cannot reach {np.round(tcp, 3).tolist()} with its hand down")
        n = len(self.chain.joints)
        data.qpos[self._arm_qpos] = q[:n]
        data.qpos[self._jaw_qpos] = self.chain.finger_travel
        data.qvel[self._arm_qvel] = 0.0
        data.qvel[self._jaw_qvel] = 0.0
        data.ctrl[self._arm_act] = q[:n]
        self._phase = 0
        self.open(data)

    def command(self, data: mujoco.MjData, position: np.ndarray, velocity: np.ndarray,
                yaw: float | None = None, yaw_rate: float = 0.0) -> None:
        """Every `period` steps the IK solves for the target one period ahead, position + velocity·period
        (and yaw + yaw_rate·period; `yaw` None keeps the last one), and the joint reference moves there
        linearly; a zero `velocity` and `yaw_rate` (hold still) is solved at once."""
        n = len(self.chain.joints)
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

    @property
    def current_yaw(self) -> float:
        """The yaw (degrees) the IK holds the hand at now."""
        return self._yaw

    def set_arm(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Write the arm's joint values `q` into `data` (a scratch copy: for kinematics, not for control)."""
        data.qpos[self._arm_qpos] = q[:len(self.chain.joints)]

    def open(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = self.chain.finger_travel

    def close(self, data: mujoco.MjData) -> None:
        data.ctrl[self._jaw_act] = 0.0

    def tcp(self, data: mujoco.MjData) -> np.ndarray:
        """Forward kinematics of the measured joints (on the arm-only model, leaving `data` alone)."""
        n = len(self.chain.joints)
        self._fk.qpos[:n] = data.qpos[self._arm_qpos]
        self._fk.qpos[n:] = data.qpos[self._jaw_qpos]
        mujoco.mj_kinematics(self._ik.model, self._fk)
        tcp: np.ndarray = self._fk.site(self.chain.tcp_site).xpos + self._ik.base
        return tcp

    def gap(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self._jaw_qpos].sum() - 2 * self._pad_inset)

    def yaw(self, data: mujoco.MjData) -> float:
        """The TCP frame's turn about the vertical from R_z(0) diag(1, −1, −1) (forward kinematics)."""
        self.tcp(data)
        rot = self._fk.site(self.chain.tcp_site).xmat.reshape(3, 3)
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

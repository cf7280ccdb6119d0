"""A user's MJCF arm with its own two-finger gripper (`--robot PATH.xml`): its parts found, normalised,
its hand measured, and what was found cached beside the policy (`world.user_arms`).

Found in the model as it is (`find_parts`, each missing part an `InputError` that names it):

* the fingers: the model's two slide joints, their bodies children of one body, the palm;
* the arm: the hinge joints from the world to the palm (at least six, to point the hand down anywhere),
  the base the topmost body of that chain; the wrist the palm's nearest ancestor with collision geoms;
* each finger's closed end: the end of its joint range where the two fingers stand nearest;
* the TCP: on the jaws' centre line, a quarter of the fingers' length above their tips, its Y axis
  the second finger's opening direction and its Z axis pointing from the palm along the fingers.

Normalised as the Panda's hand is (`sim.arm_control`): each finger joint runs from 0 (closed) to its
travel (open), by reversing its axis where it opened the other way and setting its reference; the two
are coupled by an equality and closed by force-limited servos; its collision geoms are the only
friction on a grasped block (geom priority).  The user's actuators give way to stiff position servos
(k_p = `kp_per_torque` × the torque limit of the joint's actuator, 100 N m where it has none), every link
is gravity-compensated.  The home posture is the IK's solution with the hand down 0.25 m above the
grid's centre; the base stands at the first of 0.30, 0.35, … 0.70 m behind the grid from where every
cell is in reach (hand down, at 0, 0.15 and 0.3 m above the grasp height, both grasp yaws) with its
joints 0.1 rad inside their limits.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import mink
import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.io import JSONValue, write_json
from dmptamp.sim.arm_control import ArmIK, Chain, IKSettings, _pose
from dmptamp.sim.arms import ArmSpec
from dmptamp.sim.hand_geometry import geom_points, measure_chain
from dmptamp.sim.panda import PandaSpec, base_position
from dmptamp.world.grid import Layout
from dmptamp.world.hands import grasp_pose
from dmptamp.world.jaw_hand import MeasuredHand
from dmptamp.world.user_arms import CACHE_VERSION, cache_path, content_check, digest, read_measurement

TCP_SITE = "dmptamp_tcp"
MIN_ARM_JOINTS = 6
DEFAULT_TORQUE = 100.0                      # N m: a joint whose actuator gives no limit
BASE_DISTANCES = tuple(np.round(np.arange(0.30, 0.701, 0.05), 2))
JOINT_MARGIN = 0.1                          # rad inside a limited joint's range at every reach check pose
HOME_ABOVE = 0.25                           # m: the home posture's TCP above the grid's centre
FINGER_ARMATURE = 0.1                       # kg: a finger drive's reflected inertia (a 16 g test finger pressed 1.7 mm
                                            # into a block at 0.001, as soft as its contact scales with its mass)
DEFAULT_VELOCITY, DEFAULT_ACCELERATION = np.pi, 5.0   # rad/s, rad/s²: joint limits where the user gives none


@dataclass(frozen=True)
class Found:
    """What was found in a user's model (names as the model spells them) and where its base stands."""

    joints: tuple[str, ...]
    fingers: tuple[str, str]
    finger_bodies: tuple[str, str]
    palm: str
    base: str
    torque: tuple[float, ...]              # N m per arm joint
    opens: tuple[float, float]             # +1: a finger's joint opens as it grows; −1: as it shrinks
    closed: tuple[float, float]            # each finger joint's closed end, as the model counts it
    travel: float                          # m: both fingers' common travel from closed
    tcp: tuple[float, ...]                 # the TCP site in the palm's frame: position (3), quaternion (4)
    home: tuple[float, ...] = ()
    base_distance: float = 0.0


@dataclass(frozen=True)
class UserArmSpec(ArmSpec):
    """A user's arm from its MJCF file (`arm`: the path), as `find_parts` found it (`found`)."""

    found: Found = field(default_factory=lambda: Found((), ("", ""), ("", ""), "", "", (), (1.0, 1.0), (0.0, 0.0),
                                                        0.0, ()))

    def __post_init__(self) -> None:
        if not self.found.joints:
            raise InputError("a user's arm is made by user_arm_spec(PATH), which finds and measures its parts")

    @property
    def distance(self) -> float:
        """The base's distance behind the grid's first column (m)."""
        return self.base_distance if self.base_distance > 0 else self.found.base_distance

    @property
    def label(self) -> str:
        """The arm's name in errors: its file's name."""
        return Path(self.arm).name

    def composed(self, base: tuple[float, float, float]) -> mujoco.MjSpec:
        """The user's model, normalised and servoed, its base at `base`."""
        return compose_user(self, base)

    def chain(self) -> Chain:
        """The names the IK and the controller use, and the home posture."""
        f = self.found
        return Chain(f.joints, f.fingers, f.finger_bodies, f.base, TCP_SITE, f.home, f.travel, self.label)

    def joint_limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The joints' velocity and acceleration limits: the spec's, else π rad/s and 5 rad/s²."""
        n = len(self.found.joints)
        return (self.velocity_limits or (DEFAULT_VELOCITY,) * n,
                self.acceleration_limits or (DEFAULT_ACCELERATION,) * n)


def user_arm_spec(arm: str) -> UserArmSpec:
    """The user's arm of the MJCF file `arm`: found and measured once, then read from the cache.

    Args:
        arm: the path of an MJCF file with an arm and a two-finger gripper.

    Returns:
        The arm's description for the simulator, its hand measured.

    Raises:
        InputError: the file cannot be read or compiled, or lacks a part the module docstring lists (exit code 2).
    """
    path = str(Path(arm).expanduser().resolve())
    cached = read_measurement(path)
    if cached is not None:
        try:
            return _from_cache(path, cached)
        except (KeyError, TypeError, ValueError):
            pass   # written by another version: measured again below
    spec = measure_user_arm(path)
    hand, found = spec.measured.numbers() if spec.measured else [], json.loads(json.dumps(asdict(spec.found)))
    write_json(cache_path(path), {"version": CACHE_VERSION, "file": path, "sha256": digest(path), "found": found,
                                  "hand": hand, "check": content_check(found, hand)})
    return spec


def _from_cache(path: str, cached: Mapping[str, JSONValue]) -> UserArmSpec:
    """The spec that `user_arm_spec` cached (KeyError, TypeError or ValueError for anything else)."""
    found = cached["found"]
    if not isinstance(found, Mapping):
        raise TypeError("no parts")

    def floats(value: JSONValue) -> tuple[float, ...]:
        if not isinstance(value, Sequence) or isinstance(value, str):
            raise TypeError("not a list")
        return tuple(float(v) for v in value if isinstance(v, (int, float)))

    def names(key: str) -> tuple[str, ...]:
        value = found[key]
        if not isinstance(value, Sequence) or isinstance(value, str):
            raise TypeError(f"{key} is not a list")
        return tuple(str(v) for v in value)

    fingers, bodies = names("fingers"), names("finger_bodies")
    opens, closed = floats(found["opens"]), floats(found["closed"])
    parts = Found(names("joints"), (fingers[0], fingers[1]), (bodies[0], bodies[1]), str(found["palm"]),
                  str(found["base"]), floats(found["torque"]), (opens[0], opens[1]), (closed[0], closed[1]),
                  float(floats([found["travel"]])[0]), floats(found["tcp"]), floats(found["home"]),
                  float(floats([found["base_distance"]])[0]))
    return UserArmSpec(arm=path, measured=MeasuredHand.of_numbers(floats(cached["hand"])), found=parts)


def _load(path: str) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    if not path.endswith(".xml"):
        raise InputError(f"{path}: MuJoCo reads MJCF files by their '.xml' ending: rename it to end in lowercase .xml")
    try:
        raw = mujoco.MjSpec.from_file(path)
        return raw, raw.compile()
    except ValueError as err:
        reason = "; ".join(line.strip() for line in str(err).strip().splitlines() if line.strip())
        raise InputError(f"{path}: MuJoCo cannot load it: {reason}") from err


def check_loads(path: str) -> None:
    """InputError unless MuJoCo compiles the model at `path` (with its meshes) as it stands now."""
    _load(str(Path(path).expanduser().resolve()))


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    return [b for b in range(model.nbody) if _below(model, b, root)]


def _below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0 and body != root:
        body = model.body_parentid[body]
    return body == root


def _collision_geoms(model: mujoco.MjModel, bodies: list[int]) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


def find_parts(path: str) -> Found:
    """The arm's joints, fingers, palm and base, each finger's closed end and the TCP (the module docstring).

    Raises:
        InputError: a part is missing, named in the message (exit code 2).
    """
    _, model = _load(path)
    kinds = model.jnt_type
    if any(k == mujoco.mjtJoint.mjJNT_FREE for k in kinds):
        raise InputError(f"{path}: a fixed arm has no free joint: remove it (the base stands beside the grid)")
    balls = [model.joint(j).name or f"joint {j}" for j in range(model.njnt) if kinds[j] == mujoco.mjtJoint.mjJNT_BALL]
    if balls:
        raise InputError(f"{path}: the arm's joints must be hinges (and the fingers' slides); "
                         f"{', '.join(balls)} is a ball joint")
    slides = [j for j in range(model.njnt) if kinds[j] == mujoco.mjtJoint.mjJNT_SLIDE]
    if len(slides) != 2:
        names = ", ".join(model.joint(j).name or f"joint {j}" for j in slides)
        raise InputError(f"{path}: the gripper needs two slide joints, one per finger, and the arm none; "
                         f"found {len(slides)}{': ' + names if names else ''}")
    finger_bodies = [int(model.jnt_bodyid[j]) for j in slides]
    palm = int(model.body_parentid[finger_bodies[0]])
    if finger_bodies[0] == finger_bodies[1] or int(model.body_parentid[finger_bodies[1]]) != palm:
        raise InputError(f"{path}: each finger's slide joint must move its own body, both children of one palm body")
    for j in slides:
        if not model.jnt_limited[j] or not model.jnt_range[j][0] < model.jnt_range[j][1]:
            raise InputError(f"{path}: the finger joint '{model.joint(j).name}' needs a range (its travel)")
    chain, base = _arm_joints(model, palm)
    if len(chain) < MIN_ARM_JOINTS:
        raise InputError(f"{path}: the arm needs at least {MIN_ARM_JOINTS} hinge joints between its base and its "
                         f"palm to point the hand down anywhere; found {len(chain)}")
    for body in (*finger_bodies, palm):
        if not _collision_geoms(model, _subtree(model, body) if body != palm else [palm]):
            raise InputError(f"{path}: the body '{model.body(body).name}' has no collision geom")
    opens, closed = _closed_ends(model, slides, finger_bodies)
    travel = float(min(model.jnt_range[j][1] - model.jnt_range[j][0] for j in slides))
    return Found(tuple(model.joint(j).name for j in chain), (model.joint(slides[0]).name, model.joint(slides[1]).name),
                 (model.body(finger_bodies[0]).name, model.body(finger_bodies[1]).name), model.body(palm).name,
                 model.body(base).name, tuple(_torque(model, j) for j in chain), opens, closed, travel,
                 _tcp(model, slides, finger_bodies, palm, opens, closed))


def _arm_joints(model: mujoco.MjModel, palm: int) -> tuple[list[int], int]:
    """The hinge joints from the world to the palm (base first), and the chain's topmost body."""
    joints: list[int] = []
    body = base = palm
    while body > 0:
        start, count = model.body_jntadr[body], model.body_jntnum[body]
        joints = [j for j in range(start, start + count) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE] + joints
        base, body = body, model.body_parentid[body]
    return joints, base


def _torque(model: mujoco.MjModel, joint: int) -> float:
    """The joint's torque limit: its actuator's force range, or its motor's control range times its gain."""
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a][0] != joint:
            continue
        if model.actuator_forcelimited[a]:
            return float(np.abs(model.actuator_forcerange[a]).max())
        if model.actuator_ctrllimited[a] and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
            gain = abs(model.actuator_gear[a][0] * model.actuator_gainprm[a][0])
            return float(np.abs(model.actuator_ctrlrange[a]).max() * gain)
    if model.jnt_actfrclimited[joint]:
        return float(np.abs(model.jnt_actfrcrange[joint]).max())
    return DEFAULT_TORQUE


def _finger_centres(model: mujoco.MjModel, data: mujoco.MjData, finger_bodies: list[int]) -> list[np.ndarray]:
    mujoco.mj_kinematics(model, data)
    return [np.concatenate([geom_points(model, data, g) for g in _collision_geoms(model, _subtree(model, b))])
            .mean(axis=0) for b in finger_bodies]


def _closed_ends(model: mujoco.MjModel, slides: list[int], finger_bodies: list[int]
                 ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Each finger's opening sign and closed end: the end of its range where the fingers stand nearest."""
    data = mujoco.MjData(model)
    opens, closed = [], []
    for i, j in enumerate(slides):
        other = slides[1 - i]
        data.qpos[model.jnt_qposadr[other]] = model.jnt_range[other].mean()
        gaps = []
        for end in model.jnt_range[j]:
            data.qpos[model.jnt_qposadr[j]] = end
            a, b = _finger_centres(model, data, finger_bodies)
            gaps.append(float(np.linalg.norm(a - b)))
        low_is_closed = gaps[0] < gaps[1]
        opens.append(1.0 if low_is_closed else -1.0)
        closed.append(float(model.jnt_range[j][0 if low_is_closed else 1]))
    return (opens[0], opens[1]), (closed[0], closed[1])


def _tcp(model: mujoco.MjModel, slides: list[int], finger_bodies: list[int], palm: int,
         opens: tuple[float, float], closed: tuple[float, float]) -> tuple[float, ...]:
    """The TCP in the palm's frame: between the closed fingers, a quarter of their length above the tips; Y the
    second finger's opening direction, Z from the palm along the fingers."""
    data = mujoco.MjData(model)
    for j, end in zip(slides, closed, strict=True):
        data.qpos[model.jnt_qposadr[j]] = end
    centres = _finger_centres(model, data, finger_bodies)
    body = finger_bodies[1]
    y = opens[1] * (data.xmat[body].reshape(3, 3) @ model.jnt_axis[slides[1]])
    y /= np.linalg.norm(y)
    middle = (centres[0] + centres[1]) / 2
    z = middle - data.xpos[palm]
    z -= (z @ y) * y
    if np.linalg.norm(z) < 1e-6:
        raise InputError("the fingers stand beside the palm's origin, not ahead of it: cannot tell where they point")
    z /= np.linalg.norm(z)
    points = np.concatenate([geom_points(model, data, g) for b in finger_bodies
                             for g in _collision_geoms(model, _subtree(model, b))])
    along = (points - middle) @ z
    tcp = middle + (along.max() - 0.25 * (along.max() - along.min())) * z
    rotation = np.column_stack([np.cross(y, z), y, z])
    palm_rot = data.xmat[palm].reshape(3, 3)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (palm_rot.T @ rotation).ravel())
    return (*(palm_rot.T @ (tcp - data.xpos[palm])).tolist(), *quat.tolist())


def compose_user(spec: UserArmSpec, base: tuple[float, float, float]) -> mujoco.MjSpec:
    """The user's model with the arm alone in its world body, normalised and servoed (the module docstring)."""
    f = spec.found
    model_spec, _ = _load(spec.arm)
    folder = Path(spec.arm).parent
    mesh_dir = folder / (model_spec.meshdir or "")
    for mesh in model_spec.meshes:
        if mesh.file and not Path(mesh.file).is_absolute():
            mesh.file = str(mesh_dir / mesh.file)
    for item in [*model_spec.actuators, *model_spec.sensors, *model_spec.equalities, *model_spec.worldbody.geoms,
                 *(b for b in model_spec.worldbody.bodies if b.name != f.base)]:
        model_spec.delete(item)
    model_spec.body(f.base).pos = base
    for body in model_spec.bodies:
        body.gravcomp = 1.0
    for name in f.joints:
        joint = model_spec.joint(name)
        joint.damping, joint.frictionloss, joint.armature = np.zeros(3), 0.0, spec.arm_armature
    _normalise_fingers(spec, model_spec)
    tcp = f.tcp
    model_spec.body(f.palm).add_site(name=TCP_SITE, pos=tcp[:3], quat=tcp[3:], size=[0.004] * 3, group=3)
    per_torque = spec.kp_per_torque or 1000.0
    for name, t in zip(f.joints, spec.arm_torque or f.torque, strict=True):
        kp = per_torque * t
        servo = model_spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        servo.set_to_position(kp=kp, kv=spec.arm_damping_ratio * 2 * np.sqrt(kp))
        servo.forcerange, servo.forcelimited = [-t, t], mujoco.mjtLimited.mjLIMITED_TRUE
    model_spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=f.fingers[0], name2=f.fingers[1],
                            data=[0, 1, 0, 0, 0] + [0] * 7)
    return model_spec


def _normalise_fingers(spec: UserArmSpec, model_spec: mujoco.MjSpec) -> None:
    """Each finger joint from 0 (closed) to the travel (open); its geoms the pads (`sim.panda`'s contact)."""
    f = spec.found
    for name, body, sign, end in zip(f.fingers, f.finger_bodies, f.opens, f.closed, strict=True):
        joint = model_spec.joint(name)
        joint.ref = -sign * (end - joint.ref)
        joint.axis = sign * np.asarray(joint.axis)
        joint.range = [0.0, f.travel]
        joint.damping, joint.armature, joint.frictionloss = np.array([spec.jaw_damping, 0.0, 0.0]), FINGER_ARMATURE, 0.0
        for geom in model_spec.body(body).find_all(mujoco.mjtObj.mjOBJ_GEOM):
            if geom.contype or geom.conaffinity:
                geom.priority, geom.condim, geom.margin = 1, 3, 0.0
                geom.friction = [spec.pad_friction, 0.005, 0.0001]
                geom.solref, geom.solimp = [spec.pad_solref, 1.0], [0.9, 0.95, 0.001, 0.5, 2.0]


def measure_user_arm(path: str) -> UserArmSpec:
    """Find the parts, place the base, settle a home posture and measure the hand (the module docstring)."""
    found = find_parts(path)
    provisional = UserArmSpec(arm=path, found=found)
    model = provisional.composed((0.0, 0.0, 0.0)).compile()
    layout, hand = Layout(), PandaSpec()
    for distance in BASE_DISTANCES:
        base = np.array(base_position(PandaSpec(base_distance=float(distance)), layout))
        home = _home(model, provisional.chain(), np.array([*layout.cell_xy["cell15"], 0.0]) - base)
        if home is None:
            continue
        placed = dataclasses.replace(found, home=home, base_distance=float(distance))
        chain = UserArmSpec(arm=path, found=placed).chain()
        ik = ArmIK(model, chain, IKSettings(hand.posture_cost, hand.ik_damping), base)
        if _reaches(ik, layout):
            measured = measure_chain(ArmIK(model, chain, IKSettings(), np.zeros(3)), found.palm)
            return UserArmSpec(arm=path, measured=measured, found=placed)
    raise InputError(f"{path}: from no base distance in {BASE_DISTANCES[0]}–{BASE_DISTANCES[-1]} m does the arm "
                     "reach every cell of the default 3 × 3 grid with its hand down")


def _home(model: mujoco.MjModel, chain: Chain, above: np.ndarray) -> tuple[float, ...] | None:
    """The arm's joints with the hand down HOME_ABOVE over `above` (relative to the base), near the model's q0."""
    configuration = mink.Configuration(model)
    target = mink.FrameTask(chain.tcp_site, "site", position_cost=1.0, orientation_cost=1.0)
    target.set_target(_pose(above + [0.0, 0.0, HOME_ABOVE]))
    posture = mink.PostureTask(model, cost=1e-2)
    posture.set_target(model.qpos0)
    limits = [mink.ConfigurationLimit(model)]
    for _ in range(400):
        v = mink.solve_ik(configuration, [target, posture], 0.2, "daqp", damping=1e-3, limits=limits)
        configuration.integrate_inplace(v, 0.2)
    error = target.compute_error(configuration)
    if np.linalg.norm(error[:3]) > 0.005 or np.linalg.norm(error[3:]) > 0.01:
        return None
    return tuple(round(float(q), 4) for q in configuration.q[: len(chain.joints)])


def _reaches(ik: ArmIK, layout: Layout) -> bool:
    """Every cell in reach, hand down, both yaws, at three heights, every limited joint JOINT_MARGIN inside."""
    model, n = ik.model, len(ik.chain.joints)
    ids = [model.joint(j).id for j in ik.chain.joints]
    limited = np.array([model.jnt_limited[j] for j in ids], bool)
    low, high = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    for cell in layout.grid.cells:
        for dz in (0.0, 0.15, 0.3):
            for yaw in (0.0, 90.0):
                q = ik.solve(grasp_pose(layout, cell) + [0.0, 0.0, dz], yaw)
                if q is None:
                    return False
                inside = np.minimum(q[:n] - low, high - q[:n])
                if (inside[limited] < JOINT_MARGIN).any():
                    return False
    return True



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
from dmptamp.sim.arm_parts import Found, find_parts, load
from dmptamp.sim.arms import ArmSpec
from dmptamp.sim.hand_geometry import measure_chain
from dmptamp.sim.panda import PandaSpec, base_position
from dmptamp.world.grid import Layout
from dmptamp.world.hands import grasp_pose
from dmptamp.world.jaw_hand import MeasuredHand
from dmptamp.world.user_arms import CACHE_VERSION, cache_path, content_check, digest, read_measurement

TCP_SITE = "dmptamp_tcp"
BASE_DISTANCES = tuple(np.round(np.arange(0.30, 0.701, 0.05), 2))
JOINT_MARGIN = 0.1                          # rad inside a limited joint's range at every reach check pose
HOME_ABOVE = 0.25                           # m: the home posture's TCP above the grid's centre
FINGER_ARMATURE = 0.1                       # kg: a finger drive's reflected inertia (a 16 g test finger pressed 1.7 mm
                                            # into a block at 0.001, as soft as its contact scales with its mass)
DEFAULT_VELOCITY, DEFAULT_ACCELERATION = np.pi, 5.0   # rad/s, rad/s²: joint limits where the user gives none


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


def compose_user(spec: UserArmSpec, base: tuple[float, float, float]) -> mujoco.MjSpec:
    """The user's model with the arm alone in its world body, normalised and servoed (the module docstring)."""
    f = spec.found
    model_spec, _ = load(spec.arm)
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



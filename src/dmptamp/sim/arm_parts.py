"""Finding the parts of a user's MJCF arm (`--robot PATH.xml`, `sim.user_arm`): its fingers, palm, arm joints
and base, each finger's closed end, the joints' torque limits and the TCP between the fingers.

What is looked for, and what a missing part's `InputError` says, is `sim.user_arm`'s docstring.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.hand_geometry import geom_points

MIN_ARM_JOINTS = 6
DEFAULT_TORQUE = 100.0                      # N m: a joint whose actuator gives no limit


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



def load(path: str) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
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
    load(str(Path(path).expanduser().resolve()))


def subtree(model: mujoco.MjModel, root: int) -> list[int]:
    return [b for b in range(model.nbody) if _below(model, b, root)]


def _below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0 and body != root:
        body = model.body_parentid[body]
    return body == root


def collision_geoms(model: mujoco.MjModel, bodies: list[int]) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


def find_parts(path: str) -> Found:
    """The arm's joints, fingers, palm and base, each finger's closed end and the TCP (the module docstring).

    Raises:
        InputError: a part is missing, named in the message (exit code 2).
    """
    _, model = load(path)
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
        if not collision_geoms(model, subtree(model, body) if body != palm else [palm]):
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
    return [np.concatenate([geom_points(model, data, g) for g in collision_geoms(model, subtree(model, b))])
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
                             for g in collision_geoms(model, subtree(model, b))])
    along = (points - middle) @ z
    tcp = middle + (along.max() - 0.25 * (along.max() - along.min())) * z
    rotation = np.column_stack([np.cross(y, z), y, z])
    palm_rot = data.xmat[palm].reshape(3, 3)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (palm_rot.T @ rotation).ravel())
    return (*(palm_rot.T @ (tcp - data.xpos[palm])).tolist(), *quat.tolist())

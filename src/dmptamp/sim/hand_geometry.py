"""The Franka hand's collision boxes, measured on a compiled model, hand down: what `world.hands.PandaGeometry`
and `world.arms` hold as numbers (so that planning needs no MuJoCo), and what the tests check them against."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.arm_control import HAND_DOWN, ArmIK, _in_subtree
from dmptamp.sim.arms import HAND, ArmSpec, arm_ik
from dmptamp.sim.panda import FINGER_BODIES, HOME, TCP_SITE, WRIST_BODY, PandaSpec, arm_model
from dmptamp.world.jaw_hand import MeasuredHand
from dmptamp.world.obstacles import Box


def measure_hand(spec: PandaSpec) -> MeasuredHand:
    """The Panda's hand, at its home posture (which points the hand down)."""
    model = arm_model(spec)
    data = mujoco.MjData(model)
    data.qpos[: len(HOME)] = HOME
    return _measure(model, data, TCP_SITE, WRIST_BODY, FINGER_BODIES)


def measure_arm(spec: ArmSpec) -> MeasuredHand:
    """A built-in arm with the Franka hand, hand down above its home's TCP: its last link is the wrist."""
    return measure_chain(arm_ik(spec, np.zeros(3)), HAND + "hand")


def measure_chain(ik: ArmIK, palm: str) -> MeasuredHand:
    """An arm's hand (`palm`: its body), hand down above the home posture's TCP; the wrist is the palm's nearest
    ancestor with collision geoms, each finger its body's subtree."""
    data = mujoco.MjData(ik.model)
    data.qpos[:] = ik.home
    mujoco.mj_kinematics(ik.model, data)
    q = ik.solve(data.site(ik.chain.tcp_site).xpos.copy())
    if q is None:
        raise InputError(f"the {ik.chain.label}'s home posture cannot be made to point its hand down")
    data.qpos[:] = q
    data.qpos[len(ik.chain.joints):] = 0.0                    # the jaws closed
    wrist = ik.model.body_parentid[ik.model.body(palm).id]   # the first link above it with collision geoms
    while wrist > 0 and not any(_collides(ik.model, g) for g in range(ik.model.ngeom)
                                if ik.model.geom_bodyid[g] == wrist):
        wrist = ik.model.body_parentid[wrist]
    if wrist == 0:
        raise InputError(f"the {ik.chain.label} has no link with collision geoms above its hand")
    measured = _measure(ik.model, data, ik.chain.tcp_site, ik.model.body(wrist).name, ik.chain.finger_bodies,
                        palm=palm)
    return dataclasses.replace(measured, finger_travel=ik.chain.finger_travel)


def _measure(model: mujoco.MjModel, data: mujoco.MjData, tcp_site: str, wrist_body: str,
             finger_bodies: tuple[str, str], palm: str | None = None) -> MeasuredHand:
    """Every vertex of the hand's meshes, exact extents of its capsules and boxes; the palm is the lowest mesh
    of the wrist body (the Panda's link7 carries the hand) unless it has a body of its own."""
    mujoco.mj_kinematics(model, data)
    tcp = data.site(tcp_site)
    if not np.allclose(tcp.xmat.reshape(3, 3), HAND_DOWN, atol=2e-3):
        raise InputError("the arm's home posture does not point the hand down: unexpected model version")
    origin = tcp.xpos.copy()

    def extent(geoms: list[int]) -> tuple[np.ndarray, np.ndarray]:
        points = np.concatenate([geom_points(model, data, g) for g in geoms]) - origin
        return points.min(axis=0), points.max(axis=0)

    def box(geoms: list[int]) -> Box:
        (x0, y0, z0), (x1, y1, z1) = (v.tolist() for v in extent(geoms))
        return Box(((x0 + x1) / 2, (y0 + y1) / 2), ((x1 - x0) / 2, (y1 - y0) / 2), z0, z1)

    def collision(body: str, subtree: bool = False) -> list[int]:
        b = model.body(body).id
        return [g for g in range(model.ngeom) if _collides(model, g)
                and (model.geom_bodyid[g] == b or subtree and _in_subtree(model, model.geom_bodyid[g], b))]

    wrist_geoms = collision(wrist_body)
    if palm is None:
        meshes = [g for g in wrist_geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
        # of the wrist's two meshes, the hand is the lower one (link7's own mesh sits above it)
        palm_geoms = [min(meshes, key=lambda g: extent([g])[0][2])]
        wrist_geoms = [g for g in wrist_geoms if g not in palm_geoms]
    else:
        palm_geoms = collision(palm)
    fingers = tuple(box(collision(f, subtree=True)) for f in finger_bodies)
    axis = tuple(float(np.sign(f.centre[1])) for f in fingers)

    def reach_past_centre(body: str, sign: float) -> float:   # the innermost pad point at zero opening
        lo, hi = extent(collision(body, subtree=True))
        return float(-lo[1] if sign > 0 else hi[1])

    inset = max(reach_past_centre(f, s) for f, s in zip(finger_bodies, axis, strict=True))
    return MeasuredHand(wrist=box(wrist_geoms), palm=box(palm_geoms),
                        finger_closed=(fingers[0], fingers[1]), finger_axis=(axis[0], axis[1]), pad_inset=inset)


def _collides(model: mujoco.MjModel, g: int) -> bool:
    return bool(model.geom_contype[g] or model.geom_conaffinity[g])


def geom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """World points that bound geom g exactly: a mesh's vertices, a box's corners, a capsule's end spheres."""
    pos, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
    size = model.geom_size[g]
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        m = model.geom_dataid[g]
        local = model.mesh_vert[model.mesh_vertadr[m]: model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        vertices: np.ndarray = pos + local @ rot.T
        return vertices
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
        box: np.ndarray = pos + corners @ rot.T
        return box
    # a cylinder lies within the capsule of its radius and length
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE or kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        ends = pos + np.outer([-size[1], size[1]], rot[:, 2])
        ball = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size[0]
        capsule: np.ndarray = (ends[:, None, :] + ball[None]).reshape(-1, 3)   # the bounding cube of each end sphere
        return capsule
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        cube = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size[0]
        sphere: np.ndarray = pos + cube
        return sphere
    raise InputError(f"unexpected geom type {kind} in the arm's hand")

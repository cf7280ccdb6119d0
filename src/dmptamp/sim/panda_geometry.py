"""The Panda hand's collision boxes, measured on its compiled model: what `world.hands.PandaGeometry` holds
as numbers (so that planning needs no MuJoCo), and what `tests/test_sim_panda.py` checks it against."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.panda import FINGER_BODIES, HAND_DOWN, HOME, TCP_SITE, WRIST_BODY, PandaSpec, arm_model
from dmptamp.world.obstacles import Box


@dataclass(frozen=True)
class MeasuredHand:
    """The Panda hand's collision boxes relative to the TCP, hand down, measured on the compiled model
    (`world.hands.PandaGeometry` holds the same numbers, which planning uses without MuJoCo)."""

    wrist: Box
    palm: Box
    finger_closed: tuple[Box, Box]
    finger_axis: tuple[float, float]
    pad_inset: float


def measure_hand(spec: PandaSpec) -> MeasuredHand:
    """Measured on the compiled model: every vertex of the hand's meshes, exact extents of its capsules and boxes."""
    model = arm_model(spec)
    data = mujoco.MjData(model)
    data.qpos[: len(HOME)] = HOME
    mujoco.mj_kinematics(model, data)
    tcp = data.site(TCP_SITE)
    if not np.allclose(tcp.xmat.reshape(3, 3), HAND_DOWN, atol=2e-3):
        raise InputError("the Panda model's home posture does not point the hand down: unexpected model version")
    origin = tcp.xpos.copy()

    def extent(geoms: list[int]) -> tuple[np.ndarray, np.ndarray]:
        points = np.concatenate([_geom_points(model, data, g) for g in geoms]) - origin
        return points.min(axis=0), points.max(axis=0)

    def box(geoms: list[int]) -> Box:
        (x0, y0, z0), (x1, y1, z1) = (v.tolist() for v in extent(geoms))
        return Box(((x0 + x1) / 2, (y0 + y1) / 2), ((x1 - x0) / 2, (y1 - y0) / 2), z0, z1)

    def collision(body: str) -> list[int]:
        b = model.body(body).id
        return [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and model.geom_contype[g]]

    wrist_geoms = collision(WRIST_BODY)
    meshes = [g for g in wrist_geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    # of the wrist's two meshes, the hand is the lower one (link7's own mesh sits above it)
    palm_geom = min(meshes, key=lambda g: extent([g])[0][2])
    fingers = tuple(box(collision(f)) for f in FINGER_BODIES)
    axis = tuple(float(np.sign(f.centre[1])) for f in fingers)

    def reach_past_centre(body: str, sign: float) -> float:   # the innermost pad point at zero opening
        lo, hi = extent(collision(body))
        return float(-lo[1] if sign > 0 else hi[1])

    inset = max(reach_past_centre(f, s) for f, s in zip(FINGER_BODIES, axis, strict=True))
    return MeasuredHand(wrist=box([g for g in wrist_geoms if g != palm_geom]), palm=box([palm_geom]),
                        finger_closed=(fingers[0], fingers[1]), finger_axis=(axis[0], axis[1]), pad_inset=inset)


def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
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
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        ends = pos + np.outer([-size[1], size[1]], rot[:, 2])
        ball = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size[0]
        capsule: np.ndarray = (ends[:, None, :] + ball[None]).reshape(-1, 3)   # the bounding cube of each end sphere
        return capsule
    raise InputError(f"unexpected geom type {kind} in the Panda's hand")

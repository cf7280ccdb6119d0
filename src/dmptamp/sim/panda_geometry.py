"""The Panda hand's collision boxes, measured on its compiled model: what `world.hands.PandaGeometry` holds
as numbers (so that planning needs no MuJoCo), and what `tests/test_sim_panda.py` checks it against; and
the bounds of its links above the wrist over the postures of the IK (`measure_arm`: `PandaGeometry.arm`)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.panda import FINGER_BODIES, HAND_DOWN, HOME, TCP_SITE, WRIST_BODY, ArmIK, PandaSpec, arm_model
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


ARM_LINKS = ("panda0_link5", "panda0_link6")   # the links above the wrist that tall towers can meet


def measure_arm(spec: PandaSpec, tcps: Sequence[tuple[float, float, float]]) -> dict[str, Box]:
    """Each of `ARM_LINKS` as the bound, relative to the TCP, of its collision meshes' vertices over the IK's
    postures with the hand down and the TCP at each of `tcps` (relative to the base, m); unreachable ones skipped."""
    ik = ArmIK(spec, np.zeros(3))
    model, data = ik.model, mujoco.MjData(ik.model)
    geoms = {link: [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body(link).id
                    and (model.geom_contype[g] or model.geom_conaffinity[g])] for link in ARM_LINKS}
    low = {link: np.full(3, np.inf) for link in ARM_LINKS}
    high = {link: np.full(3, -np.inf) for link in ARM_LINKS}
    for tcp in tcps:
        q = ik.solve(np.asarray(tcp, float))
        if q is None:
            continue
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        origin = data.site(TCP_SITE).xpos
        for link, found in geoms.items():
            points = np.concatenate([_geom_points(model, data, g) for g in found]) - origin
            low[link] = np.minimum(low[link], points.min(axis=0))
            high[link] = np.maximum(high[link], points.max(axis=0))
    return {link: Box((float(low[link][0] + high[link][0]) / 2, float(low[link][1] + high[link][1]) / 2),
                      (float(high[link][0] - low[link][0]) / 2, float(high[link][1] - low[link][1]) / 2),
                      float(low[link][2]), float(high[link][2])) for link in ARM_LINKS}


def arm_workspace(n: tuple[int, int, int] = (7, 9, 8)) -> list[tuple[float, float, float]]:
    """TCP positions relative to the base where `world.hands.PANDA_LINK5` and `PANDA_LINK6` were measured: 0.35–0.65 m
    in front of it, ±0.2 m beside it, 0.02–0.45 m above the table, on a grid of `n` points per axis."""
    axes = (np.linspace(0.35, 0.65, n[0]), np.linspace(-0.2, 0.2, n[1]), np.linspace(0.02, 0.45, n[2]))
    return [(float(x), float(y), float(z)) for x, y, z in itertools.product(*axes)]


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

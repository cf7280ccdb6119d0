"""A user's arm that is not built in, made with MuJoCo's model editing (`MjSpec`): six hinge joints, a
spherical wrist and a two-finger gripper whose second finger opens towards negative joint values."""

from __future__ import annotations

from pathlib import Path

import mujoco


def six_joint_arm(path: Path, *, fingers: int = 2, joints: int = 6, scale: float = 1.0) -> Path:
    """Write the arm's MJCF to `path` (with `fingers` slide joints and `joints` hinges, for the malformed ones; its
    links `scale` times as long and thick)."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    world.add_light(pos=[0, 0, 2])
    base = world.add_body(name="base")
    base.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.06, 0.025, 0], pos=[0, 0, 0.025])
    links = [("link1", [0, 0, 0.1], [0, 0, 1], 0.2), ("link2", [0, 0, 0.2], [0, 1, 0], 0.35),
             ("link3", [0, 0, 0.35], [0, 1, 0], 0.3), ("link4", [0, 0, 0.3], [0, 0, 1], 0.08),
             ("link5", [0, 0, 0.08], [0, 1, 0], 0.06), ("link6", [0, 0, 0.06], [0, 0, 1], 0.0)]
    parent = base
    for i, (name, pos, axis, length) in enumerate(links[:joints]):
        body, length = parent.add_body(name=name, pos=[scale * p for p in pos]), scale * length
        body.add_joint(name=f"j{i + 1}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, range=[-2.8, 2.8])
        if length:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.03 * scale, 0, 0], fromto=[0, 0, 0, 0, 0, length])
        else:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.005, 0], pos=[0, 0, 0.005])
        spec.add_actuator(name=f"m{i + 1}", target=f"j{i + 1}", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrlrange=[-80 if i < 3 else -40, 80 if i < 3 else 40], ctrllimited=True)
        parent = body
    palm = parent.add_body(name="palm", pos=[0, 0, 0.01])
    palm.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.055, 0.015], pos=[0, 0, 0.015])
    for side, name, low, high in ((1, "left", -0.03, 0.01), (-1, "right", -0.01, 0.03))[:fingers]:
        finger = palm.add_body(name=f"finger_{name}", pos=[0, side * 0.035, 0.03])
        finger.add_joint(name=f"{name}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0], range=[low, high])
        finger.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.005, 0.04], pos=[0, 0, 0.04])
    spec.compile()
    path.write_text(spec.to_xml(), encoding="utf-8")
    return path


if __name__ == "__main__":   # python tests/arm_model.py my_arm.xml
    import sys

    six_joint_arm(Path(sys.argv[1]))

"""`dmptamp trajectory`: the hand path the policy gives for a situation (r_c, r_L), start and goal, in time.

The JSON holds the positions and, played over `--duration` s (the simulator's 1.5 s), their time stamps,
velocities and accelerations (`motion.trajectory`); with `--robot` an arm's joint trajectory at the
control rate within its joints' limits (`sim.joint_trajectory`), its base where it stands beside the
default 3 × 3 grid."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, cast

import numpy as np

from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, add_json_option, finite_float, robot_option
from dmptamp.io import JSONObject
from dmptamp.motion.dmp import DMP
from dmptamp.motion.policy import Policy
from dmptamp.motion.trajectory import MOTION_TIME, Trajectory, timed
from dmptamp.world.robots import ARM_NAMES

if TYPE_CHECKING:
    from dmptamp.sim.joint_trajectory import ArmDescription, JointTrajectory


def coordinate(text: str) -> float:
    """A position's coordinate in m: finite and within ±10 m (a robot's workspace, generously)."""
    value = finite_float(text)
    if abs(value) > 10.0:
        raise argparse.ArgumentTypeError(f"a coordinate in m must lie within ±10 m, got {value:g}")
    return value


def duration(text: str) -> float:
    """A motion's duration in s: from 0.1 s (a few dozen control periods) to 10 minutes."""
    value = finite_float(text)
    if not 0.1 <= value <= 600.0:
        raise argparse.ArgumentTypeError(f"a motion's duration lies within 0.1–600 s, got {value:g}")
    return value


def arm_option(text: str) -> str:
    """A robot with joints: `--robot`'s values but the floating gripper."""
    if text == "gripper":
        raise argparse.ArgumentTypeError(f"the floating gripper has no joints; an arm: {', '.join(ARM_NAMES)}, "
                                         "or an arm's MJCF file (PATH.xml)")
    return robot_option(text)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("trajectory", help="roll out the policy's DMP for (r_c, r_L) between a start and a goal",
                       description=__doc__)
    p.add_argument("--rc", type=finite_float, required=True, metavar="X", help="height ratio r_c (eq. 2.12)")
    p.add_argument("--rl", type=finite_float, required=True, metavar="Y", help="steepness r_L (eq. 3.3)")
    p.add_argument("--start", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), help="start y0 in m (default 0 0 0)")
    p.add_argument("--goal", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), help="goal g in m (default l_D 0 0)")
    p.add_argument("--policy", metavar="PATH", help=f"policy file (default: {default_policy_path()})")
    p.add_argument("--duration", type=duration, default=MOTION_TIME, metavar="S",
                   help=f"how long the hand takes along the path (s, default {MOTION_TIME}: the simulator's)")
    p.add_argument("--robot", type=arm_option, metavar="ARM",
                   help=f"an arm whose joint trajectory to add ({', '.join(ARM_NAMES)}, or an arm's MJCF PATH.xml)")
    add_json_option(p, "{r_c, r_L, start, goal, positions, duration_s, time_s, velocities, accelerations[, joints]}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    output = JsonOutput(args.json)
    policy = Policy.load(args.policy or default_policy_path())
    dmp = DMP(policy.trained.dmp)
    start = np.array(args.start if args.start else dmp.demo_start, float)
    goal = np.array(args.goal if args.goal else dmp.demo_goal, float)
    positions = dmp.rollout_between(policy.theta(args.rc, args.rl), start, goal)
    timed_path = timed(positions, args.duration)
    lines = ["# x y z (m), one line per time step", *(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in positions)]
    result: JSONObject = {"r_c": args.rc, "r_L": args.rl, "start": start.tolist(), "goal": goal.tolist(),
                          **timed_path.to_json()}
    if args.robot:
        joints = arm_trajectory(args.robot, timed_path)
        result["joints"] = joints.to_json()
        lines.append(f"# {args.robot}: {len(joints.joints)} joints, {len(joints.time)} samples, "
                     f"{joints.duration:.2f} s (time scale {joints.time_scale:.2f}), TCP within "
                     f"{joints.tcp_error * 1000:.3f} mm")
    output.say("\n".join(lines))
    output.write(result, "trajectory")
    return 0


def arm_trajectory(robot: str, path: Trajectory) -> JointTrajectory:
    """The arm `robot`'s joint trajectory along `path`, its base beside the default grid."""
    from dmptamp.sim.joint_trajectory import joint_trajectory
    from dmptamp.sim.robots import hand_spec
    from dmptamp.world.grid import Layout

    return joint_trajectory(cast("ArmDescription", hand_spec(robot)), Layout(), path)

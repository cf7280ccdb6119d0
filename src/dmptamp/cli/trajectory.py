"""`dmptamp trajectory`: the hand path the policy gives for a situation (r_c, r_L), start and goal."""

from __future__ import annotations

import argparse

import numpy as np

from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, add_json_option, finite_float
from dmptamp.motion.dmp import DMP
from dmptamp.motion.policy import Policy


def coordinate(text: str) -> float:
    """A position's coordinate in m: finite and within ±10 m (a robot's workspace, generously)."""
    value = finite_float(text)
    if abs(value) > 10.0:
        raise argparse.ArgumentTypeError(f"a coordinate in m must lie within ±10 m, got {value:g}")
    return value


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("trajectory", help="roll out the policy's DMP for (r_c, r_L) between a start and a goal",
                       description=__doc__)
    p.add_argument("--rc", type=finite_float, required=True, metavar="X", help="height ratio r_c (eq. 2.12)")
    p.add_argument("--rl", type=finite_float, required=True, metavar="Y", help="steepness r_L (eq. 3.3)")
    p.add_argument("--start", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), help="start y0 in m (default 0 0 0)")
    p.add_argument("--goal", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), help="goal g in m (default l_D 0 0)")
    p.add_argument("--policy", metavar="PATH", help=f"policy file (default: {default_policy_path()})")
    add_json_option(p, "{r_c, r_L, start, goal, positions}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    output = JsonOutput(args.json)
    policy = Policy.load(args.policy or default_policy_path())
    dmp = DMP(policy.trained.dmp)
    start = np.array(args.start if args.start else dmp.demo_start, float)
    goal = np.array(args.goal if args.goal else dmp.demo_goal, float)
    positions = dmp.rollout_between(policy.theta(args.rc, args.rl), start, goal)
    lines = ["# x y z (m), one line per time step", *(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in positions)]
    output.say("\n".join(lines))
    output.write({"r_c": args.rc, "r_L": args.rl, "start": start.tolist(), "goal": goal.tolist(),
                  "positions": positions.round(9).tolist()}, "trajectory")
    return 0

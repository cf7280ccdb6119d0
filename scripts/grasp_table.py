"""The README's table of grasp yaws on dense layouts: both hands, three pitches, `--grasp fixed` against `auto`.

    .venv/bin/python scripts/grasp_table.py [--runs 20] [--seed 0] [--workers 2] [--out results/grasps]

Each row is one `dmptamp run --pitch VX VY --grasp G --robot R --runs N --seed S` (the same seed, so the
same tasks in both grasp modes); its JSON goes to OUT/ROBOT-VX-VY-G.json.  Prints the Markdown table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dmptamp.api import cached_policy
from dmptamp.experiments.engines.execution import execute
from dmptamp.experiments.engines.parallel import engine_for
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.io import write_json

PITCHES = (((0.10, 0.15), 8), ((0.10, 0.065), 8), ((0.065, 0.065), 6))   # (v_X, v_Y), cubes


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--robots", nargs="+", default=["gripper", "panda"])
    p.add_argument("--out", default="results/grasps")
    args = p.parse_args(argv)
    policy, engine, out = cached_policy(), engine_for(args.workers, None, use_ray=False), Path(args.out)
    rows = ["| hand | pitch v_X × v_Y (m) | cubes | grasp | tasks completed | unsolvable | actions executed | "
            "refused | failed | collisions | mean plan length | picks with jaws along Y / X |",
            "|" + "---|" * 12]
    for robot in args.robots:
        for pitch, cubes in PITCHES:
            for grasp in ("fixed", "auto"):
                spec = ExperimentSpec.of(runs=args.runs, seed=args.seed, robot=robot, pitch=pitch, cubes=cubes,
                                         grasp=grasp)
                outcome = execute(policy, spec, engine=engine)
                write_json(out / f"{robot}-{pitch[0]:g}-{pitch[1]:g}-{grasp}.json", outcome.data)
                t = outcome.totals.actions
                executed = t.actions - t.refused
                length = "—" if t.plan_length_mean is None else f"{t.plan_length_mean:.2f}"
                rows.append(f"| {robot} | {pitch[0]:g} × {pitch[1]:g} | {cubes} | {grasp} | "
                            f"{t.tasks_completed}/{t.runs - t.unsolvable} | {t.unsolvable} | {executed} | "
                            f"{t.refused} | "
                            f"{t.failed} | {t.collisions} | {length} | {t.yaws['0']} / {t.yaws['90']} |")
                print(rows[-1], file=sys.stderr, flush=True)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

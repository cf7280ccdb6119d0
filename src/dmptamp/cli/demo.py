"""`dmptamp demo`: the main job on built-in defaults — train (if no policy is cached), then §3.4's 20 runs."""

from __future__ import annotations

import argparse
from pathlib import Path

from dmptamp import config as config_mod
from dmptamp.cli.common import default_policy_path, info
from dmptamp.cli.run import add_experiment_options, execute
from dmptamp.cli.train import DEFAULT_SEED, run_training, summary_table
from dmptamp.experiments.figures import training_figures
from dmptamp.io import write_json
from dmptamp.motion.policy import Policy


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="train if needed, run the 20-task experiment, write results, figures, a video",
                       description=__doc__)
    add_experiment_options(p)
    p.add_argument("--out", metavar="DIR", default="results/demo", help="results folder (default results/demo)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    policy_path = Path(args.policy) if args.policy else default_policy_path()
    if policy_path.exists():
        policy = Policy.load(policy_path, expect=config_mod.Config())
        info(f"using the trained policy {policy_path}")
    else:
        info(f"no policy at {policy_path}: training one (seed {DEFAULT_SEED})")
        result = run_training(config_mod.Config(), DEFAULT_SEED)
        result.policy.save(policy_path)
        print(summary_table(result))
        write_json(out / "train.json", result.summary())
        training_figures(result, out / "figures")
        policy = result.policy
    args.json = args.json or str(out / "run.json")
    args.figures = args.figures or str(out / "figures")
    args.video = args.video or str(out / "run1.mp4")
    execute(args, policy)
    print(f"\nresults in {out}/")
    return 0

"""`dmptamp sweep SPEC.toml`: a grid of `run` settings × runs per cell, with 95 % confidence intervals."""

from __future__ import annotations

import argparse
from pathlib import Path

from dmptamp.api import default_policy_path
from dmptamp.cli.common import info
from dmptamp.cli.run import add_parallel_options, engine_from, engine_label, progress
from dmptamp.motion.policy import Policy


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("sweep", help="run a grid of experiment settings, with confidence intervals",
                       description=__doc__ + " The file's format: examples/sweep_faults.toml.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep: [sweep] runs, seed; [base] options; [vary] lists")
    p.add_argument("--out", metavar="DIR", default="results/sweep", help="results folder (default results/sweep)")
    p.add_argument("--policy", metavar="PATH", help=f"policy file (default: {default_policy_path()})")
    add_parallel_options(p, resume="the runs already journaled in each cell's DIR/cell-NN.json.jsonl")
    p.set_defaults(func=run, json=None, figures=None, video=None)


def run(args: argparse.Namespace) -> int:
    from dmptamp.experiments.sweep import read_sweep
    from dmptamp.experiments.sweep_run import run_sweep

    sweep = read_sweep(args.spec)
    out = Path(args.out)
    policy = Policy.load(args.policy or default_policy_path())
    engine = engine_from(args)
    total = sum(cell.spec.runs for cell in sweep.cells)
    info(f"dmptamp sweep: {len(sweep.cells)} cells × {sweep.runs} runs, seed {sweep.seed} ({engine_label(engine)})")
    with progress(total) as bar:
        def finished(*_: object) -> None:
            bar.update(1)

        result = run_sweep(sweep, policy, out, engine=engine, source=str(args.spec), resume=args.resume,
                           on_run=finished)
    print(result.table)
    print(f"\n{len(result.summary['cells'])} cells in {out}/ (cell-NN.json, summary.json, summary.md); "
          f"figure written to {result.figure}")
    resumed = sum(o.resumed for o in result.outcomes)
    if resumed:
        info(f"{resumed} run(s) taken from the cells' journals")
    return 0

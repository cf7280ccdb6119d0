"""`dmptamp train`: the shape library, the action policy and its precision (thesis §3.2–3.3)."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from tqdm import tqdm

from dmptamp import config as config_mod
from dmptamp import thesis as thesis_numbers
from dmptamp.api import default_policy_path
from dmptamp.cli.common import JsonOutput, add_json_option, info, positive_int, seed
from dmptamp.experiments.training import TrainingResult, train
from dmptamp.io import check_folder, check_writable
from dmptamp.motion.demonstration import Demonstration, recorded
from dmptamp.motion.shaping import library_jobs

DEFAULT_SEED = 0

THESIS = {k: thesis_numbers.TRAINING[k] for k in thesis_numbers.PRECISION_KEYS}  # Fig. 3.5, percent


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("train", help="build the PI^BB shape library and train the action policy",
                       description=__doc__)
    p.add_argument("--out", metavar="PATH", help=f"policy file to write (default: {default_policy_path()})")
    p.add_argument("--repeats", type=positive_int, metavar="N", help="optimizations per steepness n_P (default 10)")
    p.add_argument("--continuous", type=positive_int, metavar="N",
                   help="N optimizations over a continuum of r_L instead of the ten shapes (try 300): "
                        "the policy then takes any r_L in [0.1, 1]")
    p.add_argument("--seed", type=seed, default=DEFAULT_SEED, metavar="S", help=f"random seed (default {DEFAULT_SEED})")
    add_json_option(p, "the training summary")
    p.add_argument("--figures", metavar="DIR", help="write Fig. 2.3, 3.4, 3.5, 3.6 equivalents as PNG")
    p.add_argument("--config", metavar="FILE", help="TOML file overriding the thesis parameters")
    p.add_argument("--demo", metavar="FILE", action="append",
                   help="learn the DMP from a recorded movement instead of the generated one: a .csv, .npz, "
                        ".hdf5 (robomimic) or .parquet file or a LeRobot dataset folder; repeat for several "
                        "recordings of the action (they are combined)")
    p.set_defaults(func=run)


def run_training(cfg: config_mod.Config, seed_value: int, demonstration: Demonstration | None = None) -> TrainingResult:
    """Train with progress bars on stderr."""
    n_opt = len(library_jobs(cfg.shaping))
    with tqdm(total=n_opt, desc="PI^BB optimizations", unit="opt", file=sys.stderr, leave=False, disable=None) as bar:
        def on_pi2(j: int, active: int) -> None:
            bar.n = n_opt - active
            if j % 25 == 0 or active == 0:
                bar.set_postfix(iteration=j, refresh=False)
                bar.refresh()

        epochs = tqdm(total=cfg.policy.max_epochs, desc="policy (LM)", unit="epoch", file=sys.stderr, leave=False,
                      disable=None)
        with epochs:
            def on_epoch(epoch: int, mse: float) -> None:
                epochs.update(1)
                epochs.set_postfix(mse=f"{mse:.3g}", refresh=False)

            return train(cfg, seed_value, on_pi2=on_pi2, on_epoch=on_epoch, demonstration=demonstration)


def summary_table(result: TrainingResult) -> str:
    s = result.summary()
    its = sorted(o["iterations"] for o in s["optimizations"])
    conv = sum(o["converged"] for o in s["optimizations"])
    restarts = sum(o["restarts"] for o in s["optimizations"])
    ours = {"d_g mean": s["d_g"]["mean"], "d_g max": s["d_g"]["max"], "d_H mean": s["d_H"]["mean"],
            "d_H max": s["d_H"]["max"], "d_H min": s["d_H"]["min"]}
    lines = [
        f"seed {s['seed']}",
        f"PI^BB        {conv}/{len(its)} optimizations reached r_c* (restarts: {restarts}); "
        f"iterations median {its[len(its) // 2]}, range {its[0]}–{its[-1]}; sigma {s['sigma']:.3f}",
        f"policy       {s['samples']} samples, {s['epochs']} Levenberg-Marquardt epochs, "
        f"MSE {s['mse']:.3g} (scaled units)",
        *([f"             r_c from {s['rc_range'][0]:g}: the demonstration clears that much by itself, and "
           "grounding asks no less"] if s["rc_range"][0] > 0 else []),
        "",
        f"{'precision (Fig. 3.5)':<22}{'this run':>10}{'thesis':>10}",
    ]
    lines += [f"  {k:<20}{100 * ours[k]:>9.2f}%{v:>9.2f}%" for k, v in THESIS.items()]
    if "held_out" in s:
        h = s["held_out"]
        held = {"d_g mean": h["d_g"]["mean"], "d_g max": h["d_g"]["max"], "d_H mean": h["d_H"]["mean"],
                "d_H max": h["d_H"]["max"], "d_H min": h["d_H"]["min"]}
        lines.append(f"{'  held-out r_L (0.15 … 0.95)':<22}")
        lines += [f"  {k:<20}{100 * held[k]:>9.2f}%{v:>9.2f}%" for k, v in THESIS.items()]
    lines += [
        "",
        f"{'time (s)':<22}{'this run':>10}{'thesis':>10}",
        f"  {'PI^BB optimizations':<20}{s['pi2_seconds']:>10.2f}{thesis_numbers.TRAINING['pi2_seconds']:>10.0f}",
        f"  {'policy training':<20}{s['policy_seconds']:>10.2f}{thesis_numbers.TRAINING['policy_seconds']:>10.0f}",
        f"  {'total':<20}{s['total_seconds']:>10.2f}{thesis_numbers.TRAINING['total_seconds']:>10.0f}",
    ]
    if conv < len(its):
        lines.append(f"WARNING: {len(its) - conv} optimizations hit the iteration cap "
                     "and were left out of the training data")
    return "\n".join(lines)


def demonstration_table(demo: Demonstration) -> str:
    """How each recording became the demonstration, and the DMP's fit to it."""
    lines = [f"demonstration  {len(demo.fits)} recording(s) combined by their mean (N = {len(demo.theta)} basis "
             "functions); the DMP's reproduction error against each planar transfer:"]
    for f in demo.fits:
        if f.movements > 1 and f.cut == "rest":
            lines.append(f"  note: {f.source} holds {f.movements} movements between rests; the one that goes "
                         "farthest is taken as the transfer (give a gripper signal to say which)")
        if f.rests_cut_s > 0.0:
            lines.append(f"  note: {f.rests_cut_s:.2f} s of rests of 0.5 s or longer cut out of {f.source}'s transfer")
        lines.append(f"  {f.source}: transfer cut by {'the gripper' if f.cut == 'gripper' else 'rest'}, "
                     f"{f.duration_s:.2f} s, {f.samples} samples, {f.length_m * 1000:.0f} mm at heading "
                     f"{round(f.heading_deg)}°, pitch {round(f.pitch_deg, 1) + 0.0:.1f}°; "   # + 0.0: no "-0.0"
                     f"lateral {f.lateral_max_mm:.2f} mm dropped; "
                     f"fit RMS {f.rms_mm:.2f} mm, max {f.max_mm:.2f} mm")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    cfg = config_mod.load(args.config)
    if args.repeats:
        cfg = dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=args.repeats))
    if args.continuous:
        cfg = dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, continuous=args.continuous))
    demonstration = None if not args.demo else recorded(args.demo, cfg.dmp)   # exit 2 before anything is written
    out = check_writable(args.out or default_policy_path())
    if args.figures:
        check_folder(args.figures, "--figures")
    output = JsonOutput(args.json)
    shapes = (f"{cfg.shaping.continuous} steepness values in [0.1, 1]" if cfg.shaping.continuous
              else f"{cfg.shaping.repeats} repeats × {cfg.shaping.n_borders // 2} shapes")
    info(f"dmptamp train: seed {args.seed}, {shapes}" + ("" if demonstration is None else ", recorded demonstration"))
    if demonstration is not None:
        output.say(demonstration_table(demonstration) + "\n")
    result = run_training(cfg, args.seed, demonstration)
    figures = []
    if args.figures:   # first: a figure that cannot be written (a full disk) leaves the policy and JSON as they were
        from dmptamp.experiments.reporting.figures import training_figures

        figures = training_figures(result, args.figures)
    path = result.policy.save(out)
    output.say(summary_table(result))
    output.say(f"\npolicy written to {path}")
    output.write(result.summary(), "summary")
    for fig in figures:
        output.say(f"figure written to {fig}")
    return 0

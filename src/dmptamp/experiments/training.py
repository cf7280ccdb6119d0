"""Offline training (red part of thesis Fig. 2.1): shape library → policy → precision of Fig. 3.5.

Steps (§3.2–3.3):
  1. one demonstration (a straight minimum-jerk move of l_D along X, or a recorded one brought into that
     frame by `motion.demonstration`) encoded as a DMP;
  2. PI^BB shapes it for the ten symmetric border pairs L̃ × n_P repeats (`motion.shaping`);
  3. the same number of iterations is drawn uniformly from every optimization — the smallest J
     (§3.3), capped so that the set has `policy.samples` samples — as (r_c, r_L) → θ samples;
  4. the MLP is trained on them by Levenberg–Marquardt (`motion.policy`), over r_c ∈ [r_c,min, r_c*]:
     r_c,min = 0 for the straight demonstration; a recorded one that already lifts the block clears some
     height by itself, and r_c,min is the largest of the optimizations' smallest r_c (below it some r_L has
     no sample; grounding asks at least r_c,min, a path that clears more than it needs);
  5. precision (§3.3, Fig. 3.5): for each r_L, uniformly spaced r_c ∈ [0, r_c*] → θ → trajectory,
     d_g = S_prec / l_D (eq. 3.4) and d_H = r_c − H / l_D (eq. 3.5).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmptamp.config import Config
from dmptamp.errors import ExecutionError, InputError
from dmptamp.motion.demonstration import Demonstration, dmp_of
from dmptamp.motion.dmp import DMP, X, Z
from dmptamp.motion.policy import Policy, fit_policy
from dmptamp.motion.shaping import (
    ObservationPoints,
    ShapeLibrary,
    build_library,
    library_pairs,
    pair_for_steepness,
    precision_cost,
    steepness,
    trajectory_height,
)
from dmptamp.thesis import TRAINING


@dataclass
class Precision:
    """Fig. 3.5 data for one r_L: requested r_c and the resulting deviations (fractions of l_D)."""

    r_L: float
    pair: tuple[float, float]
    r_c: np.ndarray
    d_g: np.ndarray
    d_H: np.ndarray
    held_out: bool = False   # an r_L between the thesis' ten, not among a continuous policy's trained values


@dataclass
class TrainingResult:
    seed: int
    config: Config
    library: ShapeLibrary
    policy: Policy
    mse: list[float]
    precision: list[Precision]
    n_samples: int
    pi2_seconds: float
    policy_seconds: float
    total_seconds: float
    demonstration: Demonstration | None = None   # a recorded demonstration (`train --demo`); None: the thesis'

    @property
    def dmp(self) -> DMP:
        """The DMP of the training, with its demonstration."""
        return dmp_of(self.config.dmp, self.demonstration)

    def summary(self) -> dict[str, Any]:
        """The JSON of `dmptamp train --json` (a public interface; fractions, 0.0027 = 0.27 %).

        d_g and d_H cover the r_L values the policy was trained on; `held_out` (continuous policies)
        the r_L midway between the thesis' ten.
        """
        trained = [p for p in self.precision if not p.held_out]
        held = [p for p in self.precision if p.held_out]
        d_g = np.concatenate([p.d_g for p in trained])
        d_h = np.concatenate([p.d_H for p in trained])
        out = {
            "seed": self.seed,
            "optimizations": [
                {"pair": list(r.pair), "repeat": r.repeat, "r_L": r.r_L, "iterations": r.iterations,
                 "seconds": r.seconds, "converged": r.converged, "restarts": r.restarts}
                for r in self.library.runs
            ],
            "sigma": self.library.sigma,
            "samples": self.n_samples,
            "epochs": len(self.mse) - 1,
            "mse": self.mse[-1],
            "pi2_seconds": self.pi2_seconds,
            "policy_seconds": self.policy_seconds,
            "total_seconds": self.total_seconds,
            "d_g": {"mean": float(d_g.mean()), "max": float(d_g.max())},
            "d_H": {"mean": float(d_h.mean()), "max": float(d_h.max()), "min": float(d_h.min())},
            "continuous": self.policy.continuous,
            "rc_range": list(self.policy.rc_range),
            "per_r_L": [
                {"r_L": p.r_L, "held_out": p.held_out, "d_g_mean": float(p.d_g.mean()), "d_g_max": float(p.d_g.max()),
                 "d_H_mean": float(p.d_H.mean()), "d_H_max": float(p.d_H.max()), "d_H_min": float(p.d_H.min())}
                for p in self.precision
            ],
        }
        if self.demonstration is not None:
            out["demonstration"] = self.demonstration.summary()
        if held:
            hg = np.concatenate([p.d_g for p in held])
            hh = np.concatenate([p.d_H for p in held])
            out["held_out"] = {"d_g": {"mean": float(hg.mean()), "max": float(hg.max())},
                               "d_H": {"mean": float(hh.mean()), "max": float(hh.max()), "min": float(hh.min())}}
        return out


def sample_dataset(library: ShapeLibrary, cfg: Config,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r_c, r_L, θ) with the same number of uniformly drawn iterations from every optimization (§3.3)."""
    runs = [r for r in library.runs if r.converged]
    per_run = max(1, min(min(len(r.r_c) for r in runs), cfg.policy.samples // len(runs)))
    picks = [rng.choice(len(r.r_c), size=per_run, replace=False) for r in runs]
    r_c = np.concatenate([r.r_c[i] for r, i in zip(runs, picks, strict=True)])
    r_L = np.concatenate([np.full(per_run, r.r_L) for r in runs])
    theta = np.concatenate([r.thetas[i] for r, i in zip(runs, picks, strict=True)])
    return r_c, r_L, theta


def evaluation_steepness(policy: Policy, n_borders: int) -> list[tuple[float, bool]]:
    """(r_L, held out) to evaluate: the ten of the thesis; for a continuous policy also the nine midway."""
    if not policy.continuous:
        return [(r, False) for r in policy.r_L_values]
    grid = sorted(steepness(p, n_borders) for p in library_pairs(n_borders))   # 0.1, 0.2, … 1.0 for B = 20
    mids = [round((a + b) / 2, 9) for a, b in zip(grid, grid[1:], strict=False)]
    trained = np.array(policy.r_L_values)
    return [(r, False) for r in grid] + [(r, bool(np.abs(trained - r).min() > 1e-6)) for r in mids]


def evaluate_precision(policy: Policy, dmp: DMP, cfg: Config, n: int = 5000) -> list[Precision]:
    """Fig. 3.5: n uniformly spaced r_c ∈ [0, r_c*] for each r_L of `evaluation_steepness`."""
    b, length = cfg.shaping.n_borders, dmp.cfg.demo_length
    out = []
    for r_L, held_out in evaluation_steepness(policy, b):
        pair = pair_for_steepness(r_L, b)
        r_c = np.linspace(policy.rc_range[0], policy.rc_range[1], n)
        traj = dmp.rollout(policy.theta(r_c, np.full(n, r_L)))
        height = trajectory_height(traj, ObservationPoints.for_pair(pair, b, length))
        out.append(Precision(r_L=r_L, pair=pair, r_c=r_c, d_g=precision_cost(traj, dmp.demo_goal) / length,
                             d_H=r_c - height / length, held_out=held_out))
    return out


def train(
    cfg: Config,
    seed: int,
    *,
    on_pi2: Callable[[int, int], None] | None = None,
    on_epoch: Callable[[int, float], None] | None = None,
    precision_samples: int = 5000,
    demonstration: Demonstration | None = None,
) -> TrainingResult:
    """Steps 1–5 above, from `demonstration` (None: the thesis' straight one).  All randomness flows from `seed`."""
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    dmp = dmp_of(cfg.dmp, demonstration)
    library = build_library(dmp, cfg, rng, on_iteration=on_pi2)
    pi2_seconds = time.perf_counter() - start
    if not any(r.converged for r in library.runs):
        raise ExecutionError("no PI^BB optimization reached r_c*; "
                             "raise [pi2] max_iterations or lower [shaping] rc_star")

    t_policy = time.perf_counter()
    r_c, r_L, theta = sample_dataset(library, cfg, rng)
    rc_min = 0.0 if demonstration is None else lowest_clearance(library)
    policy, mse = fit_policy((r_c, r_L, theta), (X, Z), cfg, rng, (rc_min, cfg.shaping.rc_star), on_epoch=on_epoch,
                             continuous=cfg.shaping.continuous > 0)
    policy_seconds = time.perf_counter() - t_policy

    precision = evaluate_precision(policy, dmp, cfg, precision_samples)
    if demonstration is not None:
        check_learned(precision)
    total = time.perf_counter() - start
    policy.info = {"seed": seed, "samples": len(r_c), "pi2_seconds": pi2_seconds,
                   "policy_seconds": policy_seconds, "total_seconds": total}
    if demonstration is not None:
        fits = demonstration.fits
        policy.info |= {"demo_recordings": len(fits), "demo_rms_mm": max(f.rms_mm for f in fits),
                        "demo_max_mm": max(f.max_mm for f in fits)}
    return TrainingResult(seed=seed, config=cfg, library=library, policy=policy, mse=mse, precision=precision,
                          n_samples=len(r_c), pi2_seconds=pi2_seconds, policy_seconds=policy_seconds,
                          total_seconds=total, demonstration=demonstration)


LEARNED_BOUNDS = 2.0   # × the thesis' extremes of Fig. 3.5 that a policy from a recorded demonstration must keep


def check_learned(precision: list[Precision]) -> None:
    """InputError when a policy from a recorded demonstration misses its heights or goals by more than twice the
    thesis' extremes (Fig. 3.5: d_H ∈ [−3.4, 6.8] %, d_g ≤ 1.6 %): a demonstration the ten basis functions
    cannot follow, whose policy would be written only to bend paths wrongly."""
    d_h = np.concatenate([p.d_H for p in precision])
    d_g = np.concatenate([p.d_g for p in precision])
    worst = {"d_H max": 100 * d_h.max(), "d_H min": 100 * d_h.min(), "d_g max": 100 * d_g.max()}
    off = [k for k, v in worst.items() if abs(v) > LEARNED_BOUNDS * abs(TRAINING[k])]
    if off:
        raise InputError(f"the policy learned from this demonstration misses by {off[0]} = {worst[off[0]]:.1f} % "
                         f"of the move (the thesis' policy: {TRAINING[off[0]]:g} %); its transfer holds a movement "
                         "the DMP's basis functions cannot follow: record a smoother one, or raise [dmp] n_basis")


def lowest_clearance(library: ShapeLibrary) -> float:
    """r_c,min of step 4: the largest, over the converged optimizations, of their smallest r_c (at least 0),
    rounded up to 10⁻³."""
    lowest = max(float(r.r_c.min()) for r in library.runs if r.converged)
    return max(0.0, float(np.ceil(lowest * 1000.0) / 1000.0))

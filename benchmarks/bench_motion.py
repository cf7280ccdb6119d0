"""Motion learning speed: batched affine rollouts vs a plain Euler loop, the policy query, full training."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dmptamp.config import Config
from dmptamp.motion.dmp import DMP, euler_rollout
from dmptamp.motion.policy import Policy
from dmptamp.motion.shaping import ObservationPoints, Shaping


def per_call(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - start) / repeat)
    return best


def rollouts() -> None:
    dmp = DMP()
    rng = np.random.default_rng(0)
    # one PI^BB iteration of the default library is a batch of 100 optimizations × K = 10 rollouts
    batch = dmp.theta_demo + rng.normal(0, 0.15, (1000, dmp.cfg.n_basis, 3))
    euler_s = per_call(lambda: euler_rollout(dmp.cfg, batch[0], dmp.demo_start, dmp.demo_goal), 50)
    affine_s = per_call(lambda: dmp.rollout(batch), 20) / len(batch)
    pts = ObservationPoints.for_pair((8, 13), 20, dmp.cfg.demo_length)
    shaping = Shaping(dmp, Config().shaping, np.tile(pts.x, (100, 1)), pts.axis, np.ones((100, 2)))
    samples = batch.reshape(100, 10, dmp.cfg.n_basis, 3)
    cost_s = per_call(lambda: shaping.cost(samples, np.arange(100)), 10) / 1000
    print(f"{'rollout (T = 200, 3 dims, batches of 1000)':<38}{'per rollout':>14}{'rollouts/s':>14}")
    print(f"  {'plain Euler loop (baseline)':<36}{euler_s * 1e6:>11.1f} µs{1 / euler_s:>14,.0f}")
    print(f"  {'batched affine Y = Aθ + b':<36}{affine_s * 1e6:>11.3f} µs{1 / affine_s:>14,.0f}")
    print(f"  {'batched affine + shaping cost':<36}{cost_s * 1e6:>11.3f} µs{1 / cost_s:>14,.0f}")
    print(f"  speed-up of the affine rollout over the Euler loop: {euler_s / affine_s:,.0f}× (target ≥ 1000×)")


def policy_query(policy: Policy) -> None:
    dmp = DMP()
    y0, g = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.15, 0.02])
    query_s = per_call(lambda: policy.theta(0.4, 0.5), 2000)
    traj_s = per_call(lambda: dmp.rollout_between(policy.theta(0.4, 0.5), y0, g), 2000)
    print(f"  policy query (r_c, r_L) → θ: {query_s * 1e6:.1f} µs; "
          f"with the rolled-out, placed trajectory: {traj_s * 1e6:.1f} µs")


def training(seeds=(0, 1, 2)) -> None:
    print(f"\n{'dmptamp train (default: 100 optimizations + policy)':<52}")
    print(f"  {'seed':<6}{'wall s':>8}{'PI^BB s':>9}{'policy s':>10}{'conv.':>7}{'restarts':>9}"
          f"{'d_g max':>9}{'d_H max':>9}{'d_H min':>9}")
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            out, js = Path(tmp) / f"p{seed}.npz", Path(tmp) / f"s{seed}.json"
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "dmptamp.cli", "train", "--seed", str(seed), "--out", str(out),
                            "--json", str(js)], check=True, capture_output=True)
            walls.append(time.perf_counter() - start)
            s = json.loads(js.read_text())
            conv = sum(o["converged"] for o in s["optimizations"])
            restarts = sum(o["restarts"] for o in s["optimizations"])
            print(f"  {seed:<6}{walls[-1]:>8.2f}{s['pi2_seconds']:>9.2f}{s['policy_seconds']:>10.2f}"
                  f"{conv:>7}{restarts:>9}"
                  f"{100 * s['d_g']['max']:>8.2f}%{100 * s['d_H']['max']:>8.2f}%{100 * s['d_H']['min']:>8.2f}%")
        policy_query(Policy.load(Path(tmp) / f"p{seeds[0]}.npz"))
    print(f"  median wall {np.median(walls):.2f} s (target ≤ 10 s, aim ≤ 5 s; the thesis: 520 s on an i7-4790)")


def main() -> None:
    rollouts()
    training()

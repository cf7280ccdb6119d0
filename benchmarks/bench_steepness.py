"""Issue 8: a continuous-steepness policy against the thesis' ten shapes, on the §3.5 experiment."""

from __future__ import annotations

import dataclasses
import time

from dmptamp.config import Config
from dmptamp.experiments.steepness import compare
from dmptamp.experiments.training import train


def main() -> None:
    cfg = Config()
    start = time.perf_counter()
    discrete = train(cfg, seed=0)
    t_discrete = time.perf_counter() - start
    start = time.perf_counter()
    continuous = train(dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, continuous=300)), seed=0)
    t_continuous = time.perf_counter() - start
    print(f"training: ten shapes × 10 repeats {t_discrete:.1f} s; 300 steepness values {t_continuous:.1f} s "
          f"(ratio {t_continuous / t_discrete:.2f})")
    held = continuous.summary()["held_out"]
    print(f"held-out r_L precision: d_g mean {100 * held['d_g']['mean']:.2f} % max {100 * held['d_g']['max']:.2f} %; "
          f"d_H mean {100 * held['d_H']['mean']:.2f} % max {100 * held['d_H']['max']:.2f} % "
          f"min {100 * held['d_H']['min']:.2f} % (thesis bounds: 1.6 %; ±0.47 %, 6.8 %, −3.4 %)")
    a, b = compare(discrete.policy, continuous.policy, runs=20, seed=0)
    print("\n§3.5, 20 runs, seed 0: place motions that avoid an obstacle")
    print(f"  {'policy':<22}{'motions':>8}{'peak height':>14}{'path length':>14}{'actions ok':>12}")
    for name, s in (("ten shapes (thesis)", a), ("continuous r_L", b)):
        print(f"  {name:<22}{s.motions:>8}{s.peak_mm:>11.1f} mm{s.length_mm:>11.1f} mm{s.succeeded:>7}/{s.actions}")
    print(f"  continuous/discrete: peak {b.peak_mm / a.peak_mm:.3f}, length {b.length_mm / a.length_mm:.3f}")

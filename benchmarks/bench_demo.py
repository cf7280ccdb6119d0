"""Training from a recorded demonstration against the thesis' generated one (`train --demo`).

The default training (10 repeats × 10 shapes, seed 0) from the straight minimum-jerk demonstration, then
from each format's recording in tests/data/demos (reading, cutting and fitting included), timed in the
same run, three times in turn: the ratio of their medians is the cost of a recorded demonstration (the
issue's bound: at most 2×).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from dmptamp.config import Config
from dmptamp.experiments.training import train
from dmptamp.motion.demonstration import recorded

DEMOS = Path(__file__).resolve().parents[1] / "tests" / "data" / "demos"


NAMES = ("clean.csv", "clean.npz", "clean.hdf5", "clean_lerobot")
REPEATS = 3


def main() -> None:
    cfg = Config()
    times: dict[str, list[float]] = {name: [] for name in ("generated", *NAMES)}
    results = {}
    for _ in range(REPEATS):
        started = time.perf_counter()
        train(cfg, 0)
        times["generated"].append(time.perf_counter() - started)
        for name in NAMES:
            started = time.perf_counter()
            results[name] = train(cfg, 0, demonstration=recorded([DEMOS / name], cfg.dmp))
            times[name].append(time.perf_counter() - started)
    synthetic = statistics.median(times["generated"])
    print(f"generated demonstration: {synthetic:.2f} s (median of {REPEATS})")
    for name in NAMES:
        seconds = statistics.median(times[name])
        s = results[name].summary()
        print(f"{name + ':':<16}{seconds:6.2f} s = {seconds / synthetic:.2f}× the generated one; fit RMS "
              f"{s['demonstration']['rms_mm']:.2f} mm; d_g max {100 * s['d_g']['max']:.2f} %, d_H "
              f"[{100 * s['d_H']['min']:.2f}, {100 * s['d_H']['max']:.2f}] %")

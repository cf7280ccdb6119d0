"""Training from a recorded demonstration against the thesis' generated one (`train --demo`).

The default training (10 repeats × 10 shapes, seed 0) from the straight minimum-jerk demonstration, then
from each format's recording in tests/data/demos (reading, cutting and fitting included), timed in the
same run: their ratio is the cost of a recorded demonstration (the issue's bound: at most 2×).
"""

from __future__ import annotations

import time
from pathlib import Path

from dmptamp.config import Config
from dmptamp.experiments.training import train
from dmptamp.motion.demonstration import recorded

DEMOS = Path(__file__).resolve().parents[1] / "tests" / "data" / "demos"


def main() -> None:
    cfg = Config()
    started = time.perf_counter()
    train(cfg, 0)
    synthetic = time.perf_counter() - started
    print(f"generated demonstration: {synthetic:.2f} s")
    for name in ("clean.csv", "clean.npz", "clean.hdf5", "clean_lerobot"):
        started = time.perf_counter()
        result = train(cfg, 0, demonstration=recorded([DEMOS / name], cfg.dmp))
        seconds = time.perf_counter() - started
        s = result.summary()
        print(f"{name + ':':<16}{seconds:6.2f} s = {seconds / synthetic:.2f}× the generated one; fit RMS "
              f"{s['demonstration']['rms_mm']:.2f} mm; d_g max {100 * s['d_g']['max']:.2f} %, d_H "
              f"[{100 * s['d_H']['min']:.2f}, {100 * s['d_H']['max']:.2f}] %")

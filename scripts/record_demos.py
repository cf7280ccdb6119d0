"""Write the tests' recorded demonstrations (tests/data/demos/): the scripted operator of `sim.operator` in the
simulator, sampled by a tracker, in every format `train --demo` reads, and the hostile recordings.

    python scripts/record_demos.py [DIR]        (default tests/data/demos; deterministic: seeds below)

Recordings (each a pick-and-place of one block over 0.2 m: reach, close, transfer, open, withdraw):
  clean.csv, clean.npz       noise-free (no tremor), tracker at 60 Hz ± 30 %, with the gripper signal
  clean.hdf5                 robomimic layout, two demonstrations (3.0 s and 3.2 s transfers), 20 Hz evenly
  clean_lerobot/             LeRobot layout, the same two as episodes, 30 Hz ± 30 %
  tremor.csv                 with tremor (3 × 0.2 mm at 8–11 Hz), 60 Hz ± 30 %
  rest.csv                   with tremor, no gripper column: the transfer is cut at rest
Hostile ones, each refused with one line (exit 2):
  short.csv                  two samples
  nan.csv                    a tracker dropout written as NaN
  backwards.csv              time going backwards at one sample
  never_closes.csv           the gripper signal stays open
  brief.csv                  a tracker at 5 Hz: fewer samples in the transfer than the DMP's basis needs
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from dmptamp.motion.recording import Recording
from dmptamp.motion.recording_files import write_csv, write_lerobot, write_npz, write_robomimic
from dmptamp.sim.operator import Log, Operator, demonstrate

CLEAN = Operator(tremor=0.0)
SECOND = replace(CLEAN, duration=3.2, lift=0.028, seed=1)


def sample(log: Log, rate: float, jitter: float, seed: int, name: str, gripper: bool = True) -> Recording:
    rec = log.sample(rate, jitter, np.random.default_rng(seed), name)
    return rec if gripper else Recording(rec.t, rec.pos, None, name)


def main(out: Path) -> None:
    clean, second, shaky = demonstrate(CLEAN), demonstrate(SECOND), demonstrate(Operator())
    write_csv(out / "clean.csv", sample(clean, 60.0, 0.3, 1, "clean"))
    write_npz(out / "clean.npz", sample(clean, 60.0, 0.3, 2, "clean"))
    write_robomimic(out / "clean.hdf5", [sample(log, 20.0, 0.0, 3, "clean") for log in (clean, second)], 20.0)
    write_lerobot(out / "clean_lerobot", [sample(log, 30.0, 0.3, 4, "clean") for log in (clean, second)], 30.0)
    tremor = sample(shaky, 60.0, 0.3, 5, "tremor")
    write_csv(out / "tremor.csv", tremor)
    write_csv(out / "rest.csv", sample(shaky, 60.0, 0.3, 6, "rest", gripper=False))
    write_csv(out / "brief.csv", sample(clean, 5.0, 0.0, 7, "brief"))
    write_csv(out / "never_closes.csv", Recording(tremor.t, tremor.pos, np.zeros(len(tremor.t)), "never"))
    text = (out / "tremor.csv").read_text().splitlines()
    k = len(text) // 2
    nan = [*text[:k], ",".join(["nan" if i == 1 else v for i, v in enumerate(text[k].split(","))]), *text[k + 1:]]
    (out / "nan.csv").write_text("\n".join(nan) + "\n")
    back = [*text[:k], text[k + 1], text[k], *text[k + 2:]]
    (out / "backwards.csv").write_text("\n".join(back) + "\n")
    (out / "short.csv").write_text("\n".join(text[:3]) + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "tests" / "data" / "demos")

"""Discrete against continuous steepness on the §3.5 experiment: how much lower and shorter the paths get.

The thesis' policy knows ten steepness values, so the obstacle description rounds an obstacle's span
outward to a border (§3.1); a policy trained over a continuum of r_L takes the steepness the span
really needs.  Both grounded versions of the same tasks are executed; for the place motions that
avoid an obstacle this compares the peak height above the start plane and the path length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.experiments.rearrangement import run_experiment, totals
from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.motion.policy import Policy


@dataclass(frozen=True)
class PathStats:
    motions: int
    peak_mm: float          # mean peak TCP height above the start plane
    length_mm: float        # mean path length
    succeeded: int
    actions: int


def obstacle_places(runs: list[Run]) -> list[np.ndarray]:
    return [a.grounded.place.positions for r in runs for a in r.record.actions
            if a.grounded is not None and a.grounded.place.obstacles.pair is not None]


def path_stats(runs: list[Run]) -> PathStats:
    paths = obstacle_places(runs)
    peaks = [p[:, 2].max() - p[0, 2] for p in paths]
    lengths = [np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in paths]
    done = totals(runs)
    return PathStats(len(paths), 1000 * float(np.mean(peaks)), 1000 * float(np.mean(lengths)),
                     done.actions.succeeded, done.actions.actions)


def compare(discrete: Policy, continuous: Policy, runs: int = 20, seed: int = 0) -> tuple[PathStats, PathStats]:
    """The same §3.5 tasks (same seed) executed with each policy."""
    spec = ExperimentSpec.of(runs=runs, seed=seed, vary_sizes=True)
    return path_stats(run_experiment(discrete, spec)), path_stats(run_experiment(continuous, spec))

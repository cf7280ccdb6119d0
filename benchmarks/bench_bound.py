"""``fd`` where cubes swap places: A* + LM-cut alone against LAMA's plan proven optimal by the closed-form bound.

4 × 4 tasks of three two-cycles with 6 cubes (9 actions, `task_of_length`), seeds 0–2: the same optimal
length either way, the time of each as measured in the same run and their ratio (`task.bounds`).
"""

from __future__ import annotations

import time

import numpy as np

import dmptamp.task.rearrangement as rearrangement
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import plan_task
from dmptamp.world.grid import GridSpec


def main() -> None:
    grid = GridSpec(rows=4, cols=4)
    for seed in range(3):
        initial, goal = task_of_length(grid, 6, 9, np.random.default_rng(seed))
        started = time.perf_counter()
        proven = plan_task(grid, initial, goal, "fd")
        fast = time.perf_counter() - started
        kept, rearrangement.THESIS_CELLS = rearrangement.THESIS_CELLS, grid.rows * grid.cols   # A* alone
        try:
            started = time.perf_counter()
            searched = plan_task(grid, initial, goal, "fd", time_limit=120)
            slow = time.perf_counter() - started
        finally:
            rearrangement.THESIS_CELLS = kept
        assert len(proven.actions) == len(searched.actions) == 9
        print(f"seed {seed}: 9 actions — bound-proven LAMA {fast:.3f} s, A* + LM-cut {slow:.3f} s: {slow / fast:.0f}×")

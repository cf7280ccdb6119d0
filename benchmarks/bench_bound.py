"""Optimal plans where cubes swap places and on larger grids: A* + LM-cut alone, LAMA's plan proven optimal by
the closed-form bound (`task.bounds`; where it is longer, the closed form's: ``fd`` before this version took
these two steps), and ``fd`` (the plan built without search first, `task.closed_form`), on the same tasks in the
same run.

Rows: 4 × 4 tasks of three two-cycles with 6 cubes (9 actions, `task_of_length`); random 4 × 4 tasks with 6,
10 and 14 cubes; random 5 × 5 tasks with 20 and 24 cubes; 10 seeds each.  Columns: the median and largest
wall time of each planner (A* + LM-cut is stopped after `A_STAR_LIMIT`: "> limit"), and whether the three
plans' lengths are equal where A* finished.  ``closed-form`` is ``fd`` on these grids.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

import dmptamp.task.rearrangement as rearrangement
from dmptamp.errors import PlannerTimeout
from dmptamp.task.bounds import moves_lower_bound
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import goal_conditions, plan_task
from dmptamp.world.grid import GridSpec, State, random_task

SEEDS = range(10)
A_STAR_LIMIT = 20.0   # s: A* + LM-cut alone on a 5 × 5 task may take minutes (one took more than 11)
ROWS: list[tuple[str, int, Callable[[GridSpec, int], tuple[State, State]]]] = [
    ("4×4, three swaps", 4, lambda grid, seed: task_of_length(grid, 6, 9, np.random.default_rng(seed))),
    *[(f"4×4, {n} cubes", 4, lambda grid, seed, n=n: random_task(grid, n, np.random.default_rng(seed)))
      for n in (6, 10, 14)],
    *[(f"5×5, {n} cubes", 5, lambda grid, seed, n=n: random_task(grid, n, np.random.default_rng(seed)))
      for n in (20, 24)],
]


def _a_star(grid: GridSpec, initial: State, goal: State) -> tuple[float, int | None]:
    """A* + LM-cut alone (the thesis' grid rule widened to this grid): its wall time and plan length (None: stopped)."""
    kept, rearrangement.THESIS_CELLS = rearrangement.THESIS_CELLS, grid.n_cells
    started = time.perf_counter()
    try:
        length = len(plan_task(grid, initial, goal, "fd", time_limit=A_STAR_LIMIT).actions)
        return time.perf_counter() - started, length
    except PlannerTimeout:
        return time.perf_counter() - started, None
    finally:
        rearrangement.THESIS_CELLS = kept


def _lama_then_bound(grid: GridSpec, initial: State, goal: State) -> tuple[float, int]:
    """LAMA's plan where its length meets the bound, else the closed form's: ``fd`` of the version before."""
    started = time.perf_counter()
    plan = plan_task(grid, initial, goal, "fd-lama").actions
    if len(plan) != moves_lower_bound(initial, goal_conditions(grid, initial, goal)):
        plan = plan_task(grid, initial, goal, "closed-form").actions
    return time.perf_counter() - started, len(plan)


def _timed(grid: GridSpec, initial: State, goal: State, planner: str) -> tuple[float, int]:
    started = time.perf_counter()
    length = len(plan_task(grid, initial, goal, planner).actions)
    return time.perf_counter() - started, length


def _cell(times: list[float], stopped: int = 0) -> str:
    shown = f"{statistics.median(times) * 1e3:8.2f} {max(times) * 1e3:8.2f}"
    return shown + (f" ({stopped} > {A_STAR_LIMIT:g} s)" if stopped else "")


def main() -> None:
    print(f"wall ms, median and largest over seeds {SEEDS.start}–{SEEDS.stop - 1}; the lengths compared where A* "
          "finished")
    print(f"{'tasks':<18} | {'A* + LM-cut':>17} | {'LAMA + bound':>17} | {'fd':>17} | lengths")
    for name, side, make in ROWS:
        grid = GridSpec(rows=side, cols=side)
        a_star: list[float] = []
        fd: list[float] = []
        lama: list[float] = []
        stopped, equal = 0, True
        for seed in SEEDS:
            initial, goal = make(grid, seed)
            t_fd, n_fd = _timed(grid, initial, goal, "fd")
            t_lama, n_lama = _lama_then_bound(grid, initial, goal)
            t_star, n_star = _a_star(grid, initial, goal)
            fd.append(t_fd)
            lama.append(t_lama)
            a_star.append(t_star)
            stopped += n_star is None
            equal &= n_fd == n_lama and n_star in (None, n_fd)
        print(f"{name:<18} | {_cell(a_star, stopped)} | {_cell(lama)} | {_cell(fd)} | "
              f"{'equal' if equal else 'DIFFER'}")

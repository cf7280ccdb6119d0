"""Replanning latency: Fast Downward's search on a spare process started ahead (warm) against one started
per plan (cold), through `plan_task` on the thesis grid (3×3, 8 cubes, optimal A* + LM-cut, "fd").

Tasks of 1 … 10 actions (`task_of_length`); every task is planned cold and warm, in alternating order,
`REPEATS` times, with `PAUSE` between requests, as between the replans of a motion, which leaves the
spare the few milliseconds it needs to start.  Wall time is measured around `plan_task` (writing the
SAS task, the search, reading and validating the plan).  Both ways must give the same plan.
Then the same back to back (no pause), every task cold, then every task warm: the spare, started after
the previous search, may still be starting when the request comes.
"""

from __future__ import annotations

import time

import numpy as np

import dmptamp.task.planner as planner
from dmptamp.task import fast_downward
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import plan_task
from dmptamp.world.grid import GridSpec, State

TASKS_PER_LENGTH, REPEATS = 5, 3
PAUSE = 0.02      # s between requests
TARGET = 0.010    # s: the target of a replan during a motion (`bench_dynamic`), shown for comparison


def timed(grid: GridSpec, initial: State, goal: State, warm: bool) -> tuple[float, list[str]]:
    """Wall seconds of one `plan_task`, and its plan."""
    planner.WARM_SEARCH = warm
    started = time.perf_counter()
    result = plan_task(grid, initial, goal)
    return time.perf_counter() - started, [str(a) for a in result.actions]


def measure(grid: GridSpec, tasks: list[tuple[int, State, State]], pause: float,
            interleave: bool) -> dict[bool, list[tuple[int, float]]]:
    """(plan length, wall s) of every request, cold (False) and warm (True); the plans are compared.

    Interleaved: each task cold and warm in turn (a cold request gives the spare time to start too, so
    only with a pause).  Otherwise in blocks: every task cold, then every task warm (or the other way round).
    """
    walls: dict[bool, list[tuple[int, float]]] = {False: [], True: []}
    for repeat in range(REPEATS):
        plans: dict[bool, list[list[str]]] = {False: [], True: []}
        order = (False, True) if repeat % 2 == 0 else (True, False)
        runs = ([(n, warm) for n in range(len(tasks)) for warm in (order if n % 2 == 0 else order[::-1])]
                if interleave else [(n, warm) for warm in order for n in range(len(tasks))])
        for n, warm in runs:
            length, initial, goal = tasks[n]
            time.sleep(pause)
            wall, plan = timed(grid, initial, goal, warm)
            walls[warm].append((length, wall))
            plans[warm].append(plan)
            assert len(plan) == length, "fd returned a non-optimal plan"
        by_task = {warm: sorted(zip((n for n, w in runs if w == warm), plans[warm], strict=True)) for warm in order}
        assert by_task[True] == by_task[False], "warm and cold plans differ"
    return walls


def ms(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) * 1e3


def report(walls: dict[bool, list[tuple[int, float]]], title: str) -> float:
    """Print the per-length medians and the overall median/p95; return the warm median (s)."""
    print(f"\n{title}")
    print(f"{'actions':>7} {'cold ms':>8} {'warm ms':>8} {'warm/cold':>9}")
    for length in sorted({n for n, _ in walls[False]}):
        cold, warm = ([w for n, w in walls[k] if n == length] for k in (False, True))
        print(f"{length:>7} {ms(cold, 50):>8.2f} {ms(warm, 50):>8.2f} {ms(warm, 50) / ms(cold, 50):>9.2f}")
    cold, warm = ([w for _, w in walls[k]] for k in (False, True))
    for q, label in ((50, "median"), (95, "p95")):
        print(f"all, {label:<6}: cold {ms(cold, q):6.2f} ms, warm {ms(warm, q):6.2f} ms, "
              f"warm/cold {ms(warm, q) / ms(cold, q):.2f}")
    return ms(warm, 50) / 1e3


def main() -> None:
    rng = np.random.default_rng(2024)
    grid = GridSpec(3, 3)
    tasks = [(length, *task_of_length(grid, 8, length, rng)) for length in range(1, 11)
             for _ in range(TASKS_PER_LENGTH)]
    setting = planner.WARM_SEARCH
    try:
        timed(grid, tasks[0][1], tasks[0][2], False)  # imports, page cache
        fast_downward.warm_up("fd")
        count = len(tasks) * REPEATS
        warm = report(measure(grid, tasks, PAUSE, interleave=True),
                      f"3×3, 8 cubes, fd: {count} requests each way, {PAUSE * 1e3:g} ms apart, cold and warm in turn")
        report(measure(grid, tasks, 0.0, interleave=False),
               "the same back to back, in blocks (the spare has only the caller's own work to start in)")
    finally:
        planner.WARM_SEARCH = setting
    verdict = "within" if warm <= TARGET else "above"
    print(f"\nplan_task warm median {warm * 1e3:.2f} ms, {verdict} {TARGET * 1e3:g} ms ({PAUSE * 1e3:g} ms apart; "
          f"Table 3.1's encoding, 576 operators).  The replan during a motion is plan_holding (the split encoding, "
          f"144 operators): its ≤ {TARGET * 1e3:g} ms target is checked by bench_dynamic")


if __name__ == "__main__":
    main()

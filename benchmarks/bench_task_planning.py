"""Task-planning speed by plan length (thesis §2.1: Fast Downward searches in ≤ 0.01 s).

Tasks are drawn with a known shortest plan length (`task_of_length`, checked with `min_moves`).

3×3 grid, 8 cubes, optimal A* + LM-cut ("fd"): 1 … 10 actions, median of a few tasks per length.
The baseline is the same Fast Downward run the way its driver runs it — the translator as a Python
subprocess, then the search binary — so the ratio shows what the in-process translator saves.

5×5 grid, 24 cubes (one free cell), LAMA's first iteration ("fd-lama"): shortest plans of 4 … 36
actions, next to the length LAMA returns.  36 is the longest any 5×5 task with 24 cubes needs:
at most 24 misplaced cubes plus one action per cycle, in at most 12 two-cycles.

Then one `dmptamp plan` at the shell: a fresh interpreter, all imports included.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dmptamp.task import domain_text, plan_task, problem_text
from dmptamp.task.planner import SEARCH_OPTIONS, search_binary
from dmptamp.task.rearrangement import task_of_length
from dmptamp.world.grid import GridSpec, State, random_task

TASKS_PER_LENGTH = 5
TARGET_SEARCH, TARGET_WALL = 0.01, 0.1  # seconds, at 10 actions on 3×3


def driver_baseline(grid: GridSpec, initial: State, goal: State) -> float:
    """Wall seconds of translator subprocess + search subprocess on the same task."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "domain.pddl").write_text(domain_text())
        (folder / "problem.pddl").write_text(problem_text(grid, initial, goal))
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "fast_downward.translate", "domain.pddl", "problem.pddl"],
                       cwd=folder, check=True, capture_output=True)
        with open(folder / "output.sas") as sas:
            subprocess.run([str(search_binary()), *SEARCH_OPTIONS["fd"]], stdin=sas, cwd=folder, check=True,
                           capture_output=True)
        return time.perf_counter() - started


def bench_3x3(rng: np.random.Generator) -> None:
    grid = GridSpec(3, 3)
    plan_task(grid, *random_task(grid, 8, rng))  # first call imports the translator (~0.03 s)
    print(f"3×3 grid, 8 cubes, planner fd (A* + LM-cut), median of {TASKS_PER_LENGTH} tasks per length")
    print(f"{'actions':>7} {'translate s':>11} {'search s':>9} {'wall s':>7} {'driver-style s':>14} {'ratio':>6}")
    at_ten = None
    for length in range(1, 11):
        tasks = [task_of_length(grid, 8, length, rng) for _ in range(TASKS_PER_LENGTH)]
        results = [plan_task(grid, initial, goal) for initial, goal in tasks]
        assert all(len(r.actions) == length for r in results), "fd returned a non-optimal plan"
        translate, search, wall = (statistics.median(getattr(r.seconds, f) for r in results)
                                   for f in ("translate", "search", "wall"))
        baseline = driver_baseline(grid, *tasks[0])
        print(f"{length:>7} {translate:>11.4f} {search:>9.4f} {wall:>7.4f} {baseline:>14.3f} {baseline / wall:>5.1f}×")
        if length == 10:
            at_ten = (search, wall)
    search, wall = at_ten
    verdict = "met" if search <= TARGET_SEARCH and wall <= TARGET_WALL else "NOT met"
    print(f"target at 10 actions: search ≤ {TARGET_SEARCH} s, wall ≤ {TARGET_WALL} s — {verdict} "
          f"(search {search:.4f} s, wall {wall:.4f} s)")


def bench_5x5(rng: np.random.Generator) -> None:
    grid = GridSpec(5, 5)
    print("\n5×5 grid, 24 cubes, planner fd-lama (LAMA's first iteration), one task per row")
    print(f"{'shortest':>8} {'lama':>5} {'translate s':>11} {'search s':>9} {'wall s':>7}")
    for length in range(4, 37, 4):
        initial, goal = task_of_length(grid, 24, length, rng)
        result = plan_task(grid, initial, goal, "fd-lama")
        s = result.seconds
        print(f"{length:>8} {len(result.actions):>5} {s.translate:>11.3f} {s.search:>9.4f} {s.wall:>7.3f}")


def bench_shell() -> None:
    walls = []
    for _ in range(3):
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "dmptamp.cli", "plan", "--random", "--seed", "1"], check=True,
                       capture_output=True)
        walls.append(time.perf_counter() - started)
    print(f"\n`dmptamp plan --random` (3×3, 8 cubes) at the shell, fresh interpreter: "
          f"{statistics.median(walls):.2f} s median of 3 (interpreter start and imports included)")


def main() -> None:
    rng = np.random.default_rng(2024)
    bench_3x3(rng)
    bench_5x5(rng)
    bench_shell()


if __name__ == "__main__":
    main()

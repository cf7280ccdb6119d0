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
from dmptamp.task.fast_downward import SEARCH_OPTIONS, search_binary
from dmptamp.task.random_tasks import task_of_length
from dmptamp.world.grid import GridSpec, State, random_task

TASKS_PER_LENGTH = 5
TARGET_SEARCH, TARGET_WALL = 0.01, 0.1  # seconds, at 10 actions on 3×3
TARGET_FILES = 0.02                     # seconds for the same task given as PDDL files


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


def bench_files(rng: np.random.Generator) -> None:
    """`dmptamp plan DOMAIN PROBLEM` in-process on the grid domain: the SAS fast path, against the translator."""
    from dmptamp.task import check_problem, read_domain, read_problem, solve, solve_problem

    grid = GridSpec(3, 3)
    fast, slow = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "domain.pddl").write_text(domain_text())
        for _ in range(TASKS_PER_LENGTH):
            (folder / "problem.pddl").write_text(problem_text(grid, *task_of_length(grid, 8, 10, rng)))
            for plan, walls in ((solve_problem, fast), (solve, slow)):
                started = time.perf_counter()
                domain = read_domain(folder / "domain.pddl")
                problem = read_problem(folder / "problem.pddl", domain)
                check_problem(domain, problem)
                assert len(plan(domain, problem, "fd", started=started).actions) == 10
                walls.append(time.perf_counter() - started)
    wall, translator = statistics.median(fast), statistics.median(slow)
    verdict = "met" if wall <= TARGET_FILES else "NOT met"
    print(f"\ngrid-domain PDDL files, 3×3, 10 actions, fd, reading included (median of {TASKS_PER_LENGTH}): "
          f"{wall:.4f} s on the SAS fast path, {translator:.4f} s through the translator "
          f"({translator / wall:.1f}×); target ≤ {TARGET_FILES} s: {verdict}")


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
    bench_files(rng)
    bench_shell()
    bench_scaling()


if __name__ == "__main__":
    main()


# -- scaling: both SAS encodings on grids up to 10 × 10 ------------------------------------------

SCALING_GRIDS = (3, 5, 7, 10)
FREE_FRACTIONS = (0.01, 0.10, 0.40)   # of the cells left free (at least one)
OLD_ENCODING_LIMIT = 30.0             # s: Table 3.1's encoding beyond this is reported as "> limit"
FIGURE = Path(__file__).resolve().parents[1] / "docs" / "img" / "task_planning_scale.png"

_CHILD = """
import json, sys, time
import numpy as np
from dmptamp.errors import PlannerTimeout
from dmptamp.task.rearrangement import min_moves, plan_task
from dmptamp.world.grid import GridSpec, random_task
n, cubes, encoding, limit = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
grid = GridSpec(n, n)
initial, goal = random_task(grid, cubes, np.random.default_rng(1))
out = {"bound": min_moves(initial, goal)}
try:
    r = plan_task(grid, initial, goal, "fd-lama", time_limit=limit, encoding=encoding)
    out.update(length=len(r.actions), wall=r.seconds.wall, search=r.seconds.search)
except PlannerTimeout:
    out.update(length=None, wall=None, search=None)
print(json.dumps(out))
"""


def plan_in_child(n: int, cubes: int, encoding: str) -> dict[str, float | None]:
    """One plan in a fresh interpreter; its peak memory (MB) is the largest of the interpreter's and
    Fast Downward's resident sets (wait4's rusage covers the process and the children it waited for)."""
    import json
    import os

    with tempfile.TemporaryFile("w+") as out:
        child = subprocess.Popen([sys.executable, "-c", _CHILD, str(n), str(cubes), encoding, str(OLD_ENCODING_LIMIT)],
                                 stdout=out, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        if child.returncode != 0:
            raise RuntimeError(f"planning {n}×{n} with {cubes} cubes ({encoding}) failed")
        out.seek(0)
        result: dict[str, float | None] = json.loads(out.read())
    result["memory_mb"] = usage.ru_maxrss / 1024
    return result


def bench_scaling() -> None:
    print(f"\nscaling, fd-lama, seed-1 random tasks: the split encoding (2·cells·cubes operators) against "
          f"Table 3.1's (cells²·cubes), each in a fresh interpreter; the latter stopped at {OLD_ENCODING_LIMIT:g} s")
    head = (f"{'grid':>6} {'cubes':>5} {'free':>5} | {'bound':>5} | {'split: len':>10} {'search s':>8} {'wall s':>7} "
            f"{'MB':>5} | {'Table 3.1: len':>14} {'search s':>8} {'wall s':>7} {'MB':>5} | {'ratio':>6}")
    print(head + "\n" + "-" * len(head))
    rows = []
    for n in SCALING_GRIDS:
        cells, done = n * n, {}
        for fraction in FREE_FRACTIONS:   # one row per nominal fraction; a free-cell count is planned once
            free = max(1, round(fraction * cells))
            cubes = cells - free
            if free not in done:
                done[free] = plan_in_child(n, cubes, "split"), plan_in_child(n, cubes, "pickplace")
            new, old = done[free]
            rows.append((cells, fraction, new, old))
            ratio = (f"{old['wall'] / new['wall']:>5.1f}×" if old["wall"] is not None
                     else f"{'> ' + format(OLD_ENCODING_LIMIT / new['wall'], '.0f') + '×':>6}")
            print(f"{n}×{n:<4} {cubes:>5} {free / cells:>5.0%} | {new['bound']:>5} | {_cols(new, 10)} | "
                  f"{_cols(old, 14)} | {ratio}")
    _figure(rows)
    print(f"figure written to {FIGURE}")


def _cols(r: dict[str, float | None], width: int) -> str:
    if r["length"] is None:
        return f"{'> ' + format(OLD_ENCODING_LIMIT, 'g') + ' s':>{width}} {'':>8} {'':>7} {r['memory_mb']:>5.0f}"
    return f"{r['length']:>{width}.0f} {r['search']:>8.3f} {r['wall']:>7.3f} {r['memory_mb']:>5.0f}"


def _figure(rows: list[tuple[int, float, dict[str, float | None], dict[str, float | None]]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for fraction, marker in zip(FREE_FRACTIONS, "os^", strict=True):
        pts = [(c, new, old) for c, f, new, old in rows if f == fraction]
        label = f"{fraction:.0%} of the cells free"
        ax.plot([c for c, _, _ in pts], [new["wall"] for _, new, _ in pts], marker=marker, color="tab:blue",
                label=f"split, {label}")
        done = [(c, old["wall"]) for c, _, old in pts if old["wall"] is not None]
        ax.plot([c for c, _ in done], [w for _, w in done], marker=marker, ls="--", color="tab:red",
                label=f"Table 3.1, {label}")
    ax.axhline(OLD_ENCODING_LIMIT, color="gray", ls=":", lw=1, label=f"Table 3.1 stopped at {OLD_ENCODING_LIMIT:g} s")
    ax.set_xscale("log")
    ax.set_xticks([n * n for n in SCALING_GRIDS], [f"{n}×{n}" for n in SCALING_GRIDS])
    ax.minorticks_off()
    ax.set(yscale="log", xlabel="grid (cells, log scale)", ylabel="wall seconds (fd-lama)",
           title="Task planning by grid size: pick/place split vs Table 3.1's pickplace")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110, bbox_inches="tight")
    plt.close(fig)

"""Sweeps: a grid of `dmptamp run` settings × runs per cell, with 95 % confidence intervals.

A sweep file (``examples/sweep_faults.toml``)::

    [sweep]
    runs = 20            # per cell
    seed = 0             # cell i's seed is drawn from (seed, i): the cells' tasks differ, reproducibly
    [base]               # run options shared by every cell (as on the command line, '-' → '_')
    robot = "gripper"
    [vary]               # each a list of values; the cells are every combination, in order
    faults = [0.0, 0.1, 0.2, 0.3]

Options: robot, planner, vary_sizes, rows, cols, cubes, faults, fault_kinds, task, pitch ([v_X, v_Y]
in m), grasp ("auto" or "fixed"), dynamic (a list of scenario kinds), dynamic_rate, reactive and detour
(true/false).
Each cell is one experiment (`ExperimentSpec`), journaled and written as ``cell-NN.json``.

Every option is checked as the command line checks it (its type, its range, a grid of at most 100 cells), and
a sweep has at most `MAX_CELLS_PER_SWEEP` cells, counted before any is made.

Intervals (95 %), with the run as the unit (the actions of one run share its task and are not independent):
Wilson's score interval for the rate of tasks completed (one Bernoulli trial per run),

    p̂ ± …:  (p̂ + z²/2n ± z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n),   z = 1.96,

and a seeded percentile bootstrap of the runs (2,000 resamples, each run with all its actions: a cluster
bootstrap) for the rate of actions succeeded, Σ succeeded / Σ actions, and for the mean seconds per run.
A bootstrap needs at least `MIN_BOOTSTRAP_RUNS` runs; with fewer its interval is None ("—").
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmptamp.errors import InputError
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.totals import Totals
from dmptamp.io import UNPARSABLE, read_text, why_unparsable
from dmptamp.sim.faults import RECOVERABLE, parse_kinds
from dmptamp.task.planner import PLANNERS
from dmptamp.world.grid import MAX_CELLS, check_grid_size
from dmptamp.world.robots import ROBOT_NAMES
from dmptamp.world.user_arms import is_model_path

Z95 = 1.959963984540054
BOOTSTRAP = 2000
MIN_BOOTSTRAP_RUNS = 5          # runs a bootstrap interval needs (2 runs give 3 distinct resamples)
MAX_CELLS_PER_SWEEP = 10_000    # cells of one sweep (10⁷ once ran with no output and no end)
OPTIONS = ("robot", "planner", "vary_sizes", "rows", "cols", "cubes", "faults", "fault_kinds", "task", "pitch", "grasp",
           "dynamic", "dynamic_rate", "reactive", "detour")


@dataclass(frozen=True)
class Cell:
    """One cell of the sweep: its settings (the varied ones named) and its experiment."""

    index: int
    varied: dict[str, Any]
    spec: ExperimentSpec

    @property
    def name(self) -> str:
        return f"cell-{self.index + 1:02d}"


@dataclass(frozen=True)
class Sweep:
    runs: int
    seed: int
    base: dict[str, Any]
    vary: dict[str, list[Any]]
    cells: tuple[Cell, ...]


def read_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    try:
        data = tomllib.loads(read_text(path, "sweep file"))
    except UNPARSABLE as exc:
        raise InputError(f"{path} is not valid TOML: {why_unparsable(exc)}") from None
    try:
        return sweep_from(data)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def sweep_from(data: dict[str, Any]) -> Sweep:
    unknown = sorted(set(data) - {"sweep", "base", "vary"})
    if unknown:
        raise InputError(f"unknown section [{unknown[0]}]; a sweep has [sweep], [base] and [vary]")
    head, base, vary = data.get("sweep", {}), data.get("base", {}), data.get("vary", {})
    if set(head) - {"runs", "seed"}:
        raise InputError(f"unknown key '{sorted(set(head) - {'runs', 'seed'})[0]}' in [sweep]; known: runs, seed")
    runs, seed = head.get("runs", 20), head.get("seed", 0)
    if not (isinstance(runs, int) and runs >= 1 and isinstance(seed, int) and seed >= 0) or isinstance(runs, bool):
        raise InputError(f"[sweep] runs must be ≥ 1 and seed ≥ 0 (whole numbers), got runs={runs!r}, seed={seed!r}")
    for section, values in (("base", base), ("vary", vary)):
        bad = sorted(set(values) - set(OPTIONS))
        if bad:
            raise InputError(f"unknown option '{bad[0]}' in [{section}]; known: {', '.join(OPTIONS)}")
    both = sorted(set(base) & set(vary))
    if both:
        raise InputError(f"'{both[0]}' is both in [base] and in [vary]")
    for name, values in vary.items():
        if not isinstance(values, list) or not values:
            raise InputError(f"[vary] {name} must be a non-empty list of values")
    size = math.prod(len(v) for v in vary.values())
    if size > MAX_CELLS_PER_SWEEP:
        raise InputError(f"the sweep has {size:,} cells (the product of the [vary] lists); at most "
                         f"{MAX_CELLS_PER_SWEEP:,}: split it, or vary fewer options at once")
    for name, value in [*base.items(), *((n, v) for n, values in vary.items() for v in values)]:
        check_option(name, value)
    names = list(vary)
    cells = tuple(_cell(i, dict(zip(names, combo, strict=True)), base, runs, seed)
                  for i, combo in enumerate(itertools.product(*(vary[n] for n in names))))
    return Sweep(runs, seed, dict(base), {n: list(v) for n, v in vary.items()}, cells)


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _words(value: Any) -> bool:
    return isinstance(value, str) or (isinstance(value, list) and all(isinstance(v, str) for v in value))


# each option's check and what it takes, as the command line's (`dmptamp run --help`)
_CHECKS: dict[str, tuple[Any, str]] = {
    "robot": (lambda v: isinstance(v, str) and (v in ROBOT_NAMES or is_model_path(v)),
              f"one of {', '.join(ROBOT_NAMES)}, or an arm's MJCF file (PATH.xml)"),
    "planner": (lambda v: v in PLANNERS, f"one of {', '.join(PLANNERS)}"),
    "vary_sizes": (lambda v: isinstance(v, bool), "true or false"),
    "reactive": (lambda v: isinstance(v, bool), "true or false"),
    "detour": (lambda v: isinstance(v, bool), "true or false"),
    "rows": (lambda v: _whole(v) and 1 <= v <= MAX_CELLS, "a whole number of rows, 1 to 100"),
    "cols": (lambda v: _whole(v) and 1 <= v <= MAX_CELLS, "a whole number of columns, 1 to 100"),
    "cubes": (lambda v: _whole(v) and v >= 1, "a whole number of cubes, at least 1"),
    "faults": (lambda v: _number(v) and 0 <= v <= 1, "a probability in [0, 1]"),
    "dynamic_rate": (lambda v: _number(v) and 0 <= v <= 1, "a probability in [0, 1]"),
    "fault_kinds": (lambda v: isinstance(v, list) and all(isinstance(k, str) for k in v), "a list of fault kinds"),
    "dynamic": (_words, "a scenario kind or a list of them"),
    "task": (lambda v: isinstance(v, str), "a task file's path"),
    "pitch": (lambda v: isinstance(v, list) and len(v) == 2 and all(_number(x) and x > 0 for x in v),
              "two positive distances [v_X, v_Y] in m"),
    "grasp": (lambda v: v in ("auto", "fixed"), "auto or fixed"),
}


def check_option(name: str, value: Any) -> None:
    """InputError unless `value` is what option `name` takes (`vary_sizes = "false"` is not false)."""
    test, wanted = _CHECKS[name]
    if not test(value):
        raise InputError(f"{name} must be {wanted}, got {value!r}")


def cell_seed(seed: int, index: int) -> int:
    """Cell `index`'s experiment seed, drawn from the sweep's seed and the index."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] & 0x7FFFFFFF)


def _cell(index: int, varied: dict[str, Any], base: dict[str, Any], runs: int, seed: int) -> Cell:
    options = {**base, **varied}
    spec_seed = cell_seed(seed, index)
    try:
        kinds = parse_kinds(options.pop("fault_kinds", list(RECOVERABLE)))
        task_file = options.pop("task", None)
        if "pitch" in options:
            pitch = options.pop("pitch")
            if not (isinstance(pitch, list) and len(pitch) == 2 and all(isinstance(v, (int, float)) for v in pitch)):
                raise InputError(f"pitch must be a list of two distances [v_X, v_Y] in m, got {pitch!r}")
            options["pitch"] = (float(pitch[0]), float(pitch[1]))
        if "dynamic" in options:   # a list of scenario kinds, or one (not the fault kinds above)
            scenarios = options.pop("dynamic")
            options["dynamic"] = tuple(scenarios) if isinstance(scenarios, list) else (scenarios,)
        if task_file is not None:
            from dmptamp.task.files import read_any_task
            from dmptamp.world.task import Task

            task = read_any_task(task_file)
            if not isinstance(task, Task):   # a valid file, of another kind than a sweep takes
                raise InputError(f"task {task_file}: a stacking task; a sweep's cells are grid tasks (run a stacking "
                                 "task with 'dmptamp run --task')")
            spec = ExperimentSpec.of_task(task, runs=runs, seed=spec_seed, fault_kinds=kinds,
                                          task_file=str(task_file), **options)
        else:
            rows, cols = options.pop("rows", 3), options.pop("cols", 3)
            check_grid_size(rows, cols)
            cubes = options.pop("cubes", rows * cols - 1)
            spec = ExperimentSpec.of(runs=runs, seed=spec_seed, rows=rows, cols=cols, cubes=cubes, fault_kinds=kinds,
                                     **options)
    except TypeError as exc:
        raise InputError(f"cell {index + 1} ({varied}): {exc}") from None
    return Cell(index, varied, spec)


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval for a binomial rate (see the module docstring); (0, 1) when n = 0."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def bootstrap_mean(values: list[float], seed: int, resamples: int = BOOTSTRAP) -> tuple[float, float]:
    """Percentile bootstrap 95 % interval of the mean of `values` (seeded)."""
    data = np.asarray(values, dtype=float)
    if len(data) == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = data[rng.integers(0, len(data), size=(resamples, len(data)))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return (float(low), float(high))


def bootstrap_ratio(pairs: list[tuple[int, int]], seed: int, resamples: int = BOOTSTRAP) -> tuple[float, float] | None:
    """Cluster bootstrap 95 % interval of Σ a / Σ b over the runs' (a, b) pairs (seeded): each resample draws
    whole runs.  None with fewer than `MIN_BOOTSTRAP_RUNS` runs, or no b at all."""
    data = np.asarray(pairs, dtype=float).reshape(-1, 2)
    if len(data) < MIN_BOOTSTRAP_RUNS or data[:, 1].sum() == 0:
        return None
    rng = np.random.default_rng(seed)
    drawn = data[rng.integers(0, len(data), size=(resamples, len(data)))].sum(axis=1)    # (resamples, 2)
    ratios = drawn[:, 0] / np.maximum(drawn[:, 1], 1e-300)
    low, high = np.percentile(ratios[drawn[:, 1] > 0], [2.5, 97.5])
    return (float(low), float(high))


def cell_summary(cell: Cell, all_totals: Totals, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One row of the sweep's summary: the varied settings, the rates and times with their intervals
    (the run as the unit: see the module docstring)."""
    totals, faults = all_totals.actions, all_totals.faults
    seconds = [float(r["seconds"]) for r in runs]
    per_run = [(sum(bool(a.get("success")) for a in r["actions"]), len(r["actions"])) for r in runs]
    succeeded = bootstrap_ratio(per_run, cell_seed(cell.spec.seed, 2))
    completed = wilson(totals.tasks_completed, totals.runs)
    times = bootstrap_mean(seconds, cell_seed(cell.spec.seed, 1)) if len(seconds) >= MIN_BOOTSTRAP_RUNS else None
    return {
        "cell": cell.name, "settings": cell.varied, "seed": cell.spec.seed, "runs": totals.runs,
        "actions": totals.actions, "collisions": totals.collisions,
        "success_rate": totals.succeeded / totals.actions if totals.actions else None, "success_ci95": succeeded,
        "completion_rate": totals.tasks_completed / totals.runs, "completion_ci95": completed,
        "faults_injected": faults.faults_injected, "faults_detected": faults.faults_detected,
        "unsolvable": totals.unsolvable, "refused": totals.refused, "failed": totals.failed, "yaws": totals.yaws,
        "plan_length_mean": totals.plan_length_mean,
        "seconds_per_run": float(np.mean(seconds)) if seconds else None, "seconds_ci95": times,
    }


def table(rows: list[dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    head = ("| cell | settings | runs | actions | actions succeeded (95 % CI) | tasks completed (95 % CI) | "
            "collisions | faults detected | s per run (95 % CI) |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        settings = ", ".join(f"{k} = {v}" for k, v in r["settings"].items()) or "—"
        c_lo, c_hi = r["completion_ci95"]
        success = "—" if r["success_rate"] is None else f"{r['success_rate']:.1%} ({_span(r['success_ci95'], '.1%')})"
        lines.append(f"| {r['cell']} | {settings} | {r['runs']} | {r['actions']} | {success} | "
                     f"{r['completion_rate']:.0%} ({c_lo:.0%}–{c_hi:.0%}) | {r['collisions']} | "
                     f"{r['faults_detected']}/{r['faults_injected']} | "
                     f"{r['seconds_per_run']:.2f} ({_span(r['seconds_ci95'], '.2f')}) |")
    return "\n".join(lines)


def _span(interval: tuple[float, float] | None, fmt: str) -> str:
    return "—" if interval is None else f"{interval[0]:{fmt}}–{interval[1]:{fmt}}"


def rates_figure(rows: list[dict[str, Any]], path: Path) -> Path:
    """The success and completion rates of every cell with their 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dmptamp.experiments.reporting.figures import save

    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(rows) + 2), 4))
    x = np.arange(len(rows))
    for offset, key, label, color in ((-0.12, "success", "actions succeeded", "tab:blue"),
                                      (0.12, "completion", "tasks completed", "tab:green")):
        rate = [r[f"{key}_rate"] or 0.0 for r in rows]
        spans = [r[f"{key}_ci95"] or (rate[i], rate[i]) for i, r in enumerate(rows)]   # no interval: none drawn
        lo = [max(0.0, rate[i] - s[0]) for i, s in enumerate(spans)]   # ≥ 0: the bounds are
        hi = [max(0.0, s[1] - rate[i]) for i, s in enumerate(spans)]   # rounded at a rate of 1
        ax.errorbar(x + offset, rate, yerr=[lo, hi], fmt="o", capsize=4, color=color, label=label)
    labels = [", ".join(f"{v}" for v in r["settings"].values()) or r["cell"] for r in rows]
    names = ", ".join(rows[0]["settings"]) if rows and rows[0]["settings"] else "cell"
    ax.set_xticks(x, labels)
    ax.set(xlabel=names, ylabel="rate (95 % interval)", ylim=(0, 1.05),
           title="Sweep: rates per cell (95 % intervals: runs bootstrapped, Wilson for tasks)")
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, path)

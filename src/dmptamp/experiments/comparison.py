"""Our planner next to the IDTMP-style baseline, on the same tasks in the same process (thesis §3.4.1,
Fig. 3.7, ch. 4).

For every plan length 1 … max_length, random 3×3 tasks whose shortest plan has exactly that many
actions (`task.random_tasks.task_of_length`), and on each:

    ours       Fast Downward (`plan_task`), then each action grounded by the policy + DMP (`Grounder`)
    baseline   `baselines.idtmp.plan`: Z3 with iterative deepening, RRT-Connect for every action

Both see the same symbolic state and the same block geometry (the nominal cell centres) and start with
the hand at `world.hands.start_pose`.  Their times are split into task planning and motion planning as in
Fig. 3.7; the ratio is baseline / ours in total.  Both plans go through the same STRIPS validator
(`validate_plan`, which Fast Downward's plans pass too) and are executed in the simulator, which
judges every motion (contacts, grasp, placement).

Motion-only comparison: the actions of our plan are also given to RRT-Connect (+ simplification), in
the same situations; per action, both methods' seconds, path length (pick + place), smallest clearance
to the other blocks (the hand and the carried block, along the path at 1 mm steps) and whether it
succeeds in the simulator.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmptamp.baselines import idtmp
from dmptamp.baselines.collision import pick_scene, place_scene
from dmptamp.baselines.rrt import RRTConnectPlanner
from dmptamp.control.execution import PickPlace
from dmptamp.errors import InputError, InvalidPlanError, OutOfRangeError
from dmptamp.experiments.engines.parallel import Engine, Serial, map_items
from dmptamp.grounding import Grounder
from dmptamp.motion.policy import Policy
from dmptamp.sim.simulation import Simulation
from dmptamp.task.grid_domain import domain
from dmptamp.task.planner import MAX_TIME_LIMIT, PLANNERS
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import apply, grid_problem, min_moves, plan_task
from dmptamp.task.strips import Action, validate_plan
from dmptamp.world.grid import GridSpec, Layout, State, cube_cells
from dmptamp.world.hands import GRASP_HEIGHT, GripperGeometry, grasp_pose, start_pose

# (action, pick path, place path); a path is None when the method found none
Steps = list[tuple[Action, np.ndarray | None, np.ndarray | None]]


@dataclass(frozen=True)
class ComparisonSpec:
    max_length: int = 10
    tasks_per_length: int = 3
    seed: int = 0
    cubes: int = 8
    time_limit: float = 60.0    # s for one baseline call; a length it cannot finish is reported unsolved
    execute: bool = True        # run every plan in the simulator
    planner: str = "fd"         # ours: the task planner (`task.planner.PLANNERS`; "closed-form": no search)

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InputError(f"unknown planner '{self.planner}'; choose one of {', '.join(PLANNERS)}")
        grid = GridSpec()
        if not 1 <= self.cubes < grid.n_cells:
            raise InputError(f"the 3×3 grid holds 1 to {grid.n_cells - 1} cubes, got {self.cubes}")
        longest = self.cubes + self.cubes // 2  # every cube off its cell, in two-cycles
        if not 1 <= self.max_length <= longest:
            raise InputError(f"with {self.cubes} cubes, shortest plans have 1 to {longest} actions; "
                             f"got --max-length {self.max_length}")
        if self.tasks_per_length < 1 or not 0 < self.time_limit <= MAX_TIME_LIMIT:
            raise InputError(f"tasks per length must be positive, and the time limit a positive number of seconds up "
                             f"to {MAX_TIME_LIMIT:,.0f}")


@dataclass(frozen=True)
class MotionStats:
    """One action's pick + place by one method."""

    seconds: float
    path_length: float          # m, pick + place
    clearance: float            # m, smallest distance of hand or carried block to another block
    success: bool | None        # in the simulator; None when not executed


@dataclass(frozen=True)
class Side:
    """One planner's answer on one task."""

    task_s: float
    motion_s: float
    solved: bool
    plan_length: int
    valid: bool                 # passes the STRIPS validator and reaches the goal
    optimal: bool               # as short as the shortest plan
    executed: int | None        # actions that succeeded in the simulator (None: not executed)
    reason: str | None = None
    plan: tuple[str, ...] = ()  # the plan's actions, in order

    @property
    def total_s(self) -> float:
        return self.task_s + self.motion_s


@dataclass(frozen=True)
class TaskComparison:
    length: int
    initial: State
    goal: State
    ours: Side
    baseline: Side
    baseline_candidates: int
    motion_ours: tuple[MotionStats, ...]    # the actions of our plan, by policy + DMP
    motion_rrt: tuple[MotionStats, ...]     # the same actions, by RRT-Connect


def compare(policy: Policy, spec: ComparisonSpec, on_task: Callable[[TaskComparison], None] | None = None, *,
            engine: Engine | None = None) -> list[TaskComparison]:
    """All tasks of the comparison; the first calls of both planners are warmed up first, untimed (in
    each worker too, with an `engine` of worker processes or Ray)."""
    layout = Layout()
    rng = np.random.default_rng(spec.seed)
    tasks = []
    for length in range(1, spec.max_length + 1):
        for _ in range(spec.tasks_per_length):
            initial, goal = task_of_length(layout.grid, spec.cubes, length, rng)
            tasks.append((spec, initial, goal, int(rng.integers(2**31 - 1))))
    if engine is not None and not isinstance(engine, Serial):
        out = map_items(engine, _compare_in_worker, policy, tasks)
        for run in out:
            if on_task:
                on_task(run)
        return out
    _warm_up(policy, spec)
    out = []
    for task_spec, initial, goal, seed in tasks:
        run = compare_task(policy, layout, initial, goal, task_spec, seed)
        out.append(run)
        if on_task:
            on_task(run)
    return out


def _warm_up(policy: Policy, spec: ComparisonSpec) -> None:
    """The first call of each planner imports and compiles what it needs: made once, untimed."""
    layout = Layout()
    warm_initial, warm_goal = task_of_length(layout.grid, spec.cubes, 1, np.random.default_rng(spec.seed + 1))
    _ours(Grounder(policy, layout, grasp="fixed"), layout, (warm_initial, warm_goal), spec.planner)
    idtmp.plan(layout, warm_initial, warm_goal)


_WARM = False


def _compare_in_worker(policy: Policy, task: tuple[ComparisonSpec, State, State, int]) -> TaskComparison:
    global _WARM
    spec, initial, goal, seed = task
    if not _WARM:
        _warm_up(policy, spec)
        _WARM = True
    return compare_task(policy, Layout(), initial, goal, spec, seed)


def compare_task(policy: Policy, layout: Layout, initial: State, goal: State, spec: ComparisonSpec,
                 seed: int) -> TaskComparison:
    """Both planners on one task, then the motion-only comparison on our plan's actions."""
    length = min_moves(initial, goal)
    grounder = Grounder(policy, layout, rng=np.random.default_rng(seed), grasp="fixed")   # the thesis' grasp
    ours_side, ours_steps, ours_seconds = _ours(grounder, layout, (initial, goal), spec.planner)
    result = idtmp.plan(layout, initial, goal, settings=idtmp.IDTMPSettings(time_limit=spec.time_limit), seed=seed)
    baseline_steps: Steps = [(r.action, r.pick.path, r.place.path) for r in result.plan]
    rrt = RRTConnectPlanner(layout, seed=seed)
    rrt_steps, rrt_seconds = _rrt(rrt, layout, initial, [a for a, _, _ in ours_steps])

    ours_ok = execute(layout, initial, ours_steps) if spec.execute else None
    base_ok = execute(layout, initial, baseline_steps) if spec.execute and result.solved else None
    rrt_ok = execute(layout, initial, rrt_steps) if spec.execute else None
    ours_side = _with_execution(ours_side, ours_ok)
    baseline = Side(result.task_s, result.motion_s, result.solved, len(result.plan),
                    result.solved and _valid(layout.grid, initial, goal, result.actions),
                    result.solved and len(result.plan) == length, sum(base_ok) if base_ok is not None else None,
                    result.reason, tuple(str(a) for a in result.actions))
    return TaskComparison(length, initial, goal, ours_side, baseline, result.candidates,
                          _stats(layout, initial, ours_steps, ours_seconds, ours_ok),
                          _stats(layout, initial, rrt_steps, rrt_seconds, rrt_ok))


def _ours(grounder: Grounder, layout: Layout, task: tuple[State, State],
          planner: str) -> tuple[Side, Steps, list[float]]:
    """The task planner once (Fast Downward by default), then every action grounded in turn (blocks at their cells'
    centres)."""
    initial, goal = task
    planned = plan_task(layout.grid, initial, goal, planner)
    steps: Steps = []
    seconds: list[float] = []
    state, hand, reason = dict(initial), start_pose(layout, initial), None
    for action in planned.actions:
        blocks = {cube: layout.xy(cell) for cube, cell in cube_cells(state).items()}
        started = time.perf_counter()
        try:
            grounded = grounder.ground(action, blocks, hand)
        except OutOfRangeError as exc:
            seconds.append(time.perf_counter() - started)
            steps.append((action, None, None))
            reason = f"'{action}' refused: {exc}"
            break
        seconds.append(grounded.seconds)
        steps.append((action, grounded.pick.positions, grounded.place.positions))
        state, hand = apply(state, action), grasp_pose(layout, action.target)
    actions = list(planned.actions)
    side = Side(planned.seconds.wall, sum(seconds), reason is None, len(actions),
                _valid(layout.grid, initial, goal, actions), len(actions) == min_moves(initial, goal), None, reason,
                tuple(str(a) for a in actions))
    return side, steps, seconds


def _rrt(planner: RRTConnectPlanner, layout: Layout, initial: State,
         actions: list[Action]) -> tuple[Steps, list[float]]:
    """RRT-Connect paths for given actions, in the situations they are met in (stops at the first failure)."""
    steps: Steps = []
    seconds: list[float] = []
    state, hand = dict(initial), start_pose(layout, initial)
    for action in actions:
        pick = planner.pick(state, action.source, hand)
        place = planner.place(state, action.source, action.target)
        steps.append((action, pick.path, place.path))
        seconds.append(pick.seconds + place.seconds)
        if not (pick.solved and place.solved):
            break
        state, hand = apply(state, action), grasp_pose(layout, action.target)
    return steps, seconds


def execute(layout: Layout, initial: State, steps: Steps) -> list[bool]:
    """Run the steps in a fresh simulation, one verdict each; stop after the first failure."""
    sim = Simulation(layout, initial)
    verdicts = []
    for action, pick, place in steps:
        if pick is None or place is None:
            verdicts.append(False)
            break
        report = sim.execute_pickplace(PickPlace(pick, place, action.cube, action.source, action.target))
        verdicts.append(report.success)
        if not report.success:
            break
    return verdicts


def _valid(grid: GridSpec, initial: State, goal: State, actions: list[Action]) -> bool:
    try:
        validate_plan(domain(), grid_problem(grid, initial, goal), actions)
    except InvalidPlanError:
        return False
    return True


def _with_execution(side: Side, verdicts: list[bool] | None) -> Side:
    return side if verdicts is None else Side(**{**asdict(side), "executed": sum(verdicts)})


def _stats(layout: Layout, initial: State, steps: Steps, seconds: list[float],
           verdicts: list[bool] | None) -> tuple[MotionStats, ...]:
    gripper, state, out = GripperGeometry(), dict(initial), []
    for k, ((action, pick, place), s) in enumerate(zip(steps, seconds, strict=True)):
        if pick is None or place is None:
            out.append(MotionStats(s, float("nan"), float("nan"), False))
            break
        clearance = min(pick_scene(layout, state, gripper, GRASP_HEIGHT).clearance(pick),
                        place_scene(layout, state, action.cube, gripper, GRASP_HEIGHT).clearance(place))
        success = None if verdicts is None else (k < len(verdicts) and verdicts[k])
        out.append(MotionStats(s, path_length(pick) + path_length(place), clearance, success))
        state = apply(state, action)
    return tuple(out)


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


# -- summaries ----------------------------------------------------------------------------------------

def by_length(runs: list[TaskComparison]) -> list[dict[str, Any]]:
    """One row per plan length: medians over its tasks of each side's times; ratio of the total medians."""
    rows = []
    for length in sorted({r.length for r in runs}):
        group = [r for r in runs if r.length == length]
        row: dict[str, Any] = {"length": length, "tasks": len(group)}
        for name in ("ours", "baseline"):
            sides = [getattr(r, name) for r in group]
            row[name] = {
                "task_s": statistics.median(s.task_s for s in sides),
                "motion_s": statistics.median(s.motion_s for s in sides),
                "total_s": statistics.median(s.total_s for s in sides),
                "solved": all(s.solved for s in sides),
                "valid": all(s.valid for s in sides),
                "optimal": all(s.optimal for s in sides),
                "executed": None if any(s.executed is None for s in sides) else
                            f"{sum(s.executed for s in sides)}/{sum(s.plan_length for s in sides)}",
            }
        row["ratio"] = row["baseline"]["total_s"] / row["ours"]["total_s"] if row["baseline"]["solved"] else None
        rows.append(row)
    return rows


def growth(rows: list[dict[str, Any]], side: str, key: str = "task_s") -> float | None:
    """Factor by which `side`'s time grows per added action: exp(b) of the least-squares fit
    log t = a + b·length over the solved lengths of the longer half (where fixed start-up costs no
    longer hide the trend).  About 1: flat or linear; a constant well above 1: exponential.
    None when fewer than two lengths are solved there (JSON has no NaN)."""
    longest = max(r["length"] for r in rows)
    points = [(r["length"], r[side][key]) for r in rows
              if r["length"] > longest // 2 and r[side]["solved"] and r[side][key] > 0]
    if len(points) < 2:
        return None
    x, t = np.array(points).T
    return float(np.exp(np.polyfit(x, np.log(t), 1)[0]))


def motion_summary(runs: list[TaskComparison]) -> dict[str, Any]:
    """Per method over every action of the motion-only comparison: median seconds and path length,
    smallest and median clearance, and successes in the simulator."""
    out = {}
    for name, attr in (("ours", "motion_ours"), ("rrt", "motion_rrt")):
        stats = [m for r in runs for m in getattr(r, attr)]
        found = [m for m in stats if np.isfinite(m.path_length)]
        executed = [m for m in stats if m.success is not None]
        out[name] = {
            "actions": len(stats),
            "planned": len(found),
            "seconds_per_action": statistics.median(m.seconds for m in stats) if stats else None,
            "path_length_m": statistics.median(m.path_length for m in found) if found else None,
            "min_clearance_m": min(m.clearance for m in found) if found else None,
            "median_clearance_m": statistics.median(m.clearance for m in found) if found else None,
            "executed": f"{sum(bool(m.success) for m in executed)}/{len(executed)}" if executed else None,
        }
    return out


def to_json(spec: ComparisonSpec, runs: list[TaskComparison]) -> dict[str, Any]:
    """The JSON of `dmptamp bench planning --json`."""
    rows = by_length(runs)
    return {
        "spec": asdict(spec),
        "lengths": rows,
        "growth_per_action": {"ours_task": growth(rows, "ours"), "baseline_task": growth(rows, "baseline"),
                              "ours_total": growth(rows, "ours", "total_s"),
                              "baseline_total": growth(rows, "baseline", "total_s")},
        "motion": motion_summary(runs),
        "tasks": [{"length": r.length, "initial": _cells(r.initial), "goal": _cells(r.goal),
                   "ours": {**asdict(r.ours), "total_s": r.ours.total_s},
                   "baseline": {**asdict(r.baseline), "total_s": r.baseline.total_s,
                                "candidates": r.baseline_candidates}} for r in runs],
    }


def _cells(state: State) -> dict[str, str]:
    return {cell: cube for cell, cube in state.items() if cube is not None}


def times_figure(data: dict[str, Any], path: str | Path) -> Path:
    """Like Fig. 3.7: task- and motion-planning seconds of both planners over plan length, log scale."""
    import matplotlib.pyplot as plt

    from dmptamp.experiments.reporting.figures import save

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    series = (("ours", "task_s", "task planning, ours (Fast Downward)", "tab:blue", "-"),
              ("ours", "motion_s", "motion planning, ours (policy + DMP)", "tab:orange", "-"),
              ("baseline", "task_s", "task planning, IDTMP-style (Z3)", "tab:blue", "--"),
              ("baseline", "motion_s", "motion planning, IDTMP-style (RRT-Connect)", "tab:orange", "--"))
    for side, key, label, color, style in series:
        tasks = [t for t in data["tasks"] if t[side]["solved"]]
        ax.scatter([t["length"] for t in tasks], [t[side][key] for t in tasks], color=color, s=12, alpha=0.5,
                   marker="o" if side == "ours" else "x")
        rows = [r for r in data["lengths"] if r[side]["solved"]]
        ax.plot([r["length"] for r in rows], [r[side][key] for r in rows], color=color, ls=style, label=label)
    unsolved = [r["length"] for r in data["lengths"] if not r["baseline"]["solved"]]
    if unsolved:
        ax.axhline(data["spec"]["time_limit"], color="grey", lw=0.8, ls=":", label="baseline time limit")
    ax.set(yscale="log", xlabel="plan length (actions)", ylabel="seconds per task (median line)",
           title="Computation times per plan length: ours vs IDTMP-style (cf. Fig. 3.7)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return save(fig, path)

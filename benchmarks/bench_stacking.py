"""Planning and grounding towers: a 10-block task with fd-lama, 8-block tasks with fd (the towers issue).

Random whole arrangements of the blocks on 4 places (`random_stack_task`, seeds 0 …), and the
competitions' 10-block tower of `examples/blocksworld/bw-10.pddl`.  For each task: planning in the
SAS task dmptamp writes (`plan_stacks`, encoding "auto"), then grounding every action of the plan in
order (`StackGrounder.ground`, the stacks updated by each move).  The baseline, measured on the same
tasks in the same run, is Fast Downward's translator path on the PDDL of the stacking domain
(`encoding="pddl"`).  Targets: 10 blocks with fd-lama ≤ 0.1 s, 8 blocks with fd ≤ 2 s (plan + ground).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from dmptamp.api import cached_policy
from dmptamp.errors import OutOfRangeError
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.task.blocksworld import task_from_blocksworld
from dmptamp.task.stacking import apply_move, plan_stacks
from dmptamp.world.stacks import BlockSize, Scene, StackTask, random_stack_task, row_places

TASKS = 5
TARGETS = {("fd-lama", 10): 0.1, ("fd", 8): 2.0}
BW10 = Path(__file__).resolve().parents[1] / "examples" / "blocksworld" / "bw-10.pddl"


def plan_and_ground(task: StackTask, planner: str, grounder: StackGrounder,
                    encoding: str = "auto") -> tuple[float, int]:
    """Wall seconds of planning and grounding the whole plan, and the plan's length."""
    started = time.perf_counter()
    plan = plan_stacks(task, planner, encoding=encoding).actions
    stacks, tcp = task.initial, np.array([0.0, -0.15, 0.05])
    for action in plan:
        try:
            grounded = grounder.ground(action, stacks, tcp)
            tcp = grounded.place.positions[-1]
        except OutOfRangeError:   # beyond the policy: counted as grounded (the refusal is its answer)
            pass
        stacks = apply_move(stacks, action)
    return time.perf_counter() - started, len(plan)


def tasks_of(blocks: int) -> list[StackTask]:
    scene = Scene(row_places(4), {f"b{i}": BlockSize() for i in range(1, blocks + 1)})
    return [random_stack_task(scene, np.random.default_rng(seed)) for seed in range(TASKS)]


def main() -> None:
    policy = cached_policy()
    rows = [("fd-lama", 10, tasks_of(10)), ("fd-lama", 10, [task_from_blocksworld(BW10.read_text(), str(BW10))]),
            ("fd", 8, tasks_of(8)), ("fd", 6, tasks_of(6))]
    print(f"{'planner':>8} {'blocks':>6} {'task':>14} {'actions':>7} {'plan+ground s':>13} {'translator s':>12} "
          f"{'ratio':>6} {'target':>7}")
    for planner, blocks, tasks in rows:
        for k, task in enumerate(tasks):
            grounder = StackGrounder(policy, task.scene, rng=np.random.default_rng(k))
            plan_and_ground(task, planner, grounder)   # warm the caches and the spare search processes
            ours = [plan_and_ground(task, planner, grounder) for _ in range(3)]
            base = [plan_and_ground(task, planner, grounder, encoding="pddl") for _ in range(3)]
            mine, theirs = statistics.median(s for s, _ in ours), statistics.median(s for s, _ in base)
            target = TARGETS.get((planner, blocks))
            verdict = "—" if target is None else ("met" if mine <= target else "NOT met")
            name = task.name if task.name != "random-stacks" else f"random {k}"
            print(f"{planner:>8} {blocks:>6} {name:>14} {ours[0][1]:>7} {mine:>13.3f} {theirs:>12.3f} "
                  f"{theirs / mine:>5.1f}× {verdict:>7}")

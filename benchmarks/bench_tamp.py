"""The online loop: motion planning per action (obstacles + policy + DMP + check) and the §3.4 experiment."""

from __future__ import annotations

import time

import numpy as np

from dmptamp.config import Config
from dmptamp.experiments.rearrangement import run_experiment, to_json
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.training import train
from dmptamp.grounding import Grounder
from dmptamp.task.rearrangement import plan_task
from dmptamp.world.grid import Layout, random_task


def grounding_times(policy, n_tasks: int = 30) -> np.ndarray:
    """Seconds per action to ground every action of the optimal plans of random 3×3 tasks (no simulator)."""
    rng = np.random.default_rng(1)
    layout = Layout()
    grounder = Grounder(policy, layout, rng=rng)
    times = []
    for _ in range(n_tasks):
        initial, goal = random_task(layout.grid, 8, rng)
        state = dict(initial)
        hand = np.array([*layout.xy(next(c for c, v in state.items() if v is None)), 0.02])
        for action in plan_task(layout.grid, initial, goal).actions:
            blocks = {cube: layout.xy(cell) for cell, cube in state.items() if cube is not None}
            start = time.perf_counter()
            grounder.ground(action, blocks, hand)
            times.append(time.perf_counter() - start)
            state[action.target], state[action.source] = action.cube, None
            hand = np.array([*layout.xy(action.target), 0.02])
    return np.array(times)


def main() -> None:
    policy = train(Config(), seed=0).policy
    t = grounding_times(policy)
    verdict = "met" if np.median(t) <= 1e-3 else "NOT met"   # the unit tests hold no time bound (issue 16)
    print(f"motion planning per action ({len(t)} actions, pick + place): median {np.median(t) * 1e3:.3f} ms, "
          f"95th percentile {np.percentile(t, 95) * 1e3:.3f} ms (target ≤ 1 ms median: {verdict})")
    for vary in (False, True):
        spec = ExperimentSpec.of(runs=20, seed=0, vary_sizes=vary)
        start = time.perf_counter()
        data = to_json(spec, run_experiment(policy, spec))
        wall = time.perf_counter() - start
        tot = data["totals"]
        motion = sum(m["motion_s"] for r in data["runs"] for a in r["actions"] for m in (a["pick"], a["place"])
                     if m["motion_s"] is not None)
        print(f"\n§3.{5 if vary else 4} experiment, 20 runs{' (varying sizes)' if vary else ''}: wall {wall:.1f} s "
              f"(target ≤ 60 s); {tot['succeeded']}/{tot['actions']} actions succeeded, "
              f"{tot['first_attempt']} at the first attempt, {tot['distinct_shapes']} distinct shapes")
        print(f"  of the wall time: simulation {tot['exec_s']:.1f} s ({100 * tot['exec_s'] / wall:.0f} %), "
              f"task planning {tot['task_s']:.2f} s ({100 * tot['task_s'] / wall:.1f} %), "
              f"motion planning {motion:.3f} s ({100 * motion / wall:.2f} %)")

"""Tasks whose first plan does not ground: the planner without feedback, with feedback, and the IDTMP-style one.

Two sets of random 3×3 tasks, drawn as `dmptamp run` draws them (`ExperimentSpec.run_seeds`, seed 0), of
which only those whose first plan (Fast Downward, A* + LM-cut) has an action that grounding refuses are kept:

  tall    §3.5's blocks (`--vary-sizes`: Ĥ up to 0.112 m, Table 3.4) with a policy trained to r_c* = 0.5
          instead of 1 (`[shaping] rc_star = 0.5`): moves over tall blocks lie beyond its range;
  dense   3 cubes at a pitch of 0.10 × 0.065 m with the jaws along Y only (`--grasp fixed`): a grasp whose
          neighbours along Y are taken is refused, and the planner is told nothing of grasps.

For each task, planning only (no simulator; the cubes on their cells' centres, the hand at its start): ours
without feedback (the first plan, refused), ours with feedback (`tamp.grid_feedback`: plan, ground ahead,
constraints, plan again, until a plan grounds or Fast Downward proves none does), and the IDTMP-style
planner (Z3 + RRT-Connect, whose motion failures are fed back as its own constraints; 10 s each) on the
same task.  Reported: plans that ground (ours) or refine (theirs), proofs that none does, the rounds or
candidates, and the planning time, ours as the time with feedback against the first plan's.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np

from dmptamp.baselines import idtmp
from dmptamp.config import Config
from dmptamp.errors import NoPlanError
from dmptamp.experiments.spec import ExperimentSpec, TaskSource
from dmptamp.experiments.training import train
from dmptamp.grounding import Grounder
from dmptamp.motion.policy import Policy
from dmptamp.tamp.grid_feedback import GridFeedback, start_planned
from dmptamp.tamp.records import RunRecord
from dmptamp.task.rearrangement import plan_task
from dmptamp.world.grid import PITCH

TASKS = 8          # tasks per set whose first plan does not ground
MAX_DRAWS = 300    # random tasks drawn per set at most
SETS = {"tall": dict(vary_sizes=True), "dense": dict(pitch=(0.10, 0.065), cubes=3)}


def ours(policy: Policy, layout, initial, goal, grasp: str, seed: int) -> dict | None:
    """None where the first plan grounds; else what feedback made of the task."""
    grounder = Grounder(policy, layout, rng=np.random.default_rng(seed), grasp=grasp)
    start = start_planned(grounder, initial)

    def planner(constraints):
        return list(plan_task(layout.grid, initial, goal, constraints=constraints).actions)

    began = time.perf_counter()
    first = planner(())
    if grounder.check_ahead(first, start) is None:
        return None
    first_s = time.perf_counter() - began
    record = RunRecord(initial=dict(initial), goal=dict(goal))
    began = time.perf_counter()
    try:
        plan = GridFeedback(grounder, record, max_rounds=200).plan(planner, start, initial)
        grounds = grounder.check_ahead(plan, start) is None
    except NoPlanError:
        plan, grounds = [], False
    return {"first_s": first_s, "feedback_s": time.perf_counter() - began, "grounds": grounds,
            "proved_none": not plan, "rounds": record.feedback_iterations, "constraints": len(record.constraints),
            "length": len(plan), "first_length": len(first)}


def theirs(layout, initial, goal, seed: int) -> dict:
    result = idtmp.plan(layout, initial, goal, settings=idtmp.IDTMPSettings(time_limit=10.0), seed=seed)
    return {"solved": result.solved, "candidates": result.candidates, "seconds": result.total_s,
            "length": len(result.actions), "reason": result.reason}


def measure(name: str, policy: Policy, options: dict) -> None:
    grasp = "fixed" if name == "dense" else "auto"
    source = TaskSource(**{"pitch": PITCH, **options})
    seeds = ExperimentSpec(runs=MAX_DRAWS, seed=0).run_seeds()
    rows = []
    for seed in seeds:
        layout, initial, goal = source.draw(np.random.default_rng(seed))
        mine = ours(policy, layout, initial, goal, grasp, seed)
        if mine is not None:
            rows.append((seed, mine, theirs(layout, initial, goal, seed)))
        if len(rows) == TASKS:
            break
    print(f"\n{name}: {len(rows)} tasks whose first plan does not ground, of the first {seeds.index(seed) + 1} drawn")
    print(f"{'seed':>11} {'first':>5} | {'ours':>9} {'rounds':>6} {'len':>4} {'first s':>8} {'feedback s':>10} | "
          f"{'IDTMP':>9} {'cands':>5} {'len':>4} {'s':>7}")
    for seed, m, t in rows:
        mine_ok = "grounds" if m["grounds"] else "none" if m["proved_none"] else "no"
        print(f"{seed:>11} {m['first_length']:>5} | {mine_ok:>9} {m['rounds']:>6} {m['length']:>4} "
              f"{m['first_s']:>8.3f} {m['feedback_s']:>10.3f} | {'solved' if t['solved'] else 'no':>9} "
              f"{t['candidates']:>5} {t['length']:>4} {t['seconds']:>7.2f}")
    if rows:
        summarise(rows)


def summarise(rows: list[tuple[int, dict, dict]]) -> None:
    mine, them = [m for _, m, _ in rows], [t for _, _, t in rows]
    extra = statistics.mean(m["feedback_s"] for m in mine)
    rounds = statistics.mean(m["rounds"] for m in mine)
    print(f"ours without feedback: 0/{len(rows)} ground (each first plan is refused); with feedback: "
          f"{sum(m['grounds'] for m in mine)}/{len(rows)} ground, {sum(m['proved_none'] for m in mine)} proved to "
          f"have none, mean {rounds:.1f} rounds, {extra:.3f} s mean planning with feedback (the first plan: "
          f"{statistics.mean(m['first_s'] for m in mine):.3f} s)")
    theirs_s = statistics.mean(t["seconds"] for t in them)
    print(f"IDTMP-style: {sum(t['solved'] for t in them)}/{len(rows)} solved, mean "
          f"{statistics.mean(t['candidates'] for t in them):.1f} candidates, {theirs_s:.2f} s mean "
          f"({theirs_s / max(extra, 1e-9):.0f}× ours with feedback)")


def main() -> None:
    cfg = Config()
    low = train(dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, rc_star=0.5)), seed=0).policy
    default = train(cfg, seed=0).policy
    measure("tall", low, SETS["tall"])
    measure("dense", default, SETS["dense"])


if __name__ == "__main__":
    main()

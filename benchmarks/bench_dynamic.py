"""Reacting in the simulator (`sim.following.ReactiveFollowing`): the robot's own work per control step, a
detour, and a replan during a motion.

Per step, with the forearm near the hand (inside the slowdown band), everything the robot does besides
MuJoCo's physics step: the separation from the forearm to every watched geom (`Scenario.separation`,
MuJoCo's exact geom distances), whether the forearm has come to rest (`RestWatch`), the phase's rate and
command (`ReactivePhase.advance`, with the thresholds of an obstacle at rest), the yaw, and the command
itself — for the floating gripper (target: p99 ≤ 0.2 ms, a tenth of the 2 ms period) and the Panda
(every link; target: its separation alone p99 ≤ 0.1 ms, against the computation before, in the same
run).  The open-loop command (`follow`'s) is the baseline, in the same run.

A detour around a forearm at rest (`Grounder.detour`), against re-grounding the same rest without it
(`Grounder.reground`, the replan's motion), in the same run (no target: the hand stands still meanwhile).

A replan during a motion (`tamp`, occupied-target): `plan_holding` on 3×3 tasks with a cube in the
hand, with a search process started ahead (warm) against one per plan (cold), alternating, in the same
run (target: ≤ 10 ms wall, warm, median).
"""

from __future__ import annotations

import itertools
import time

import mujoco
import numpy as np

from benchmarks.bench_reactive import cached_policy_or_none
from dmptamp.control.detour import DetourRequest, RestWatch
from dmptamp.control.geometry import Capsule
from dmptamp.control.phase import ReactivePhase
from dmptamp.control.separation import SeparationMonitoring
from dmptamp.errors import OutOfRangeError
from dmptamp.grounding import Grounder
from dmptamp.motion.policy import Policy
from dmptamp.sim.dynamic import INTRUDER, Crossing, DynamicSettings, Event, Scenario
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Simulation
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import plan_holding
from dmptamp.world.grid import GridSpec, Layout, cube_cells

STEPS = 3000
TARGET_STEP_US = 200.0         # the gripper's whole reactive step
TARGET_SEPARATION_US = 100.0   # the Panda's separation from every link (issue 31)
TARGET_REPLAN_S = 0.010


def scene(robot: str) -> tuple[Simulation, Scenario, np.ndarray]:
    """A 3×3 scene with the forearm parked 0.15 m from the hand, inside the slowdown band."""
    layout = Layout()
    state = {c: None for c in layout.grid.cells} | {"cell11": "cube1", "cell13": "cube3"}
    hand = hand_spec(robot)
    scenario = Scenario(DynamicSettings(("intruder",)), np.random.default_rng(0))
    sim = Simulation(layout, state, settings=sim_settings(hand, layout.cube), dynamic=scenario)
    tcp = sim.tcp
    point = tcp + [0.15, 0.0, 0.05]
    direction = np.array([0.0, 1.0, 0.0])
    scenario._crossing = Crossing(point - 0.6 * direction, point, direction, -10.0, 1.0, 100.0)
    scenario._current = Event(1, "intruder", 0.0)   # an event under way: the separation is measured
    scenario.step(sim)
    mujoco.mj_forward(sim.model, sim.data)   # the forearm's geom where the step put it (as after a physics step)
    return sim, scenario, sim.robot_geoms


def separation_before(sim: Simulation, geoms: np.ndarray) -> float:
    """`Scenario.separation`'s distances as they were computed before (numpy ints, a generator): the baseline."""
    reach = sim.settings.reaction.monitoring.slowdown_m + 0.05
    g = sim.model.geom(INTRUDER).id
    return float(min(mujoco.mj_geomDistance(sim.model, sim.data, g, int(h), reach, None) for h in geoms))


def per_step_us(robot: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """µs per step of the open-loop command, of the separation alone (before and now, the same number), and
    of the reactive step (separation, phase, command)."""
    sim, scenario, geoms = scene(robot)
    path = np.linspace(sim.tcp, sim.tcp + [0.0, 0.1, 0.0], 201)
    yaws = np.zeros(len(path))
    phase = ReactivePhase(path, STEPS * 0.002, monitoring=sim.settings.reaction.monitoring, yaws=yaws)
    data, hand = sim.data, sim._hand
    open_loop, before, alone, reactive = (np.empty(STEPS) for _ in range(4))
    watch = RestWatch(0.002)
    for k in range(STEPS):
        t0 = time.perf_counter()
        d0 = separation_before(sim, geoms)
        before[k] = (time.perf_counter() - t0) * 1e6
        t0 = time.perf_counter()
        hand.command(data, path[k % len(path)], np.zeros(3))
        t1 = time.perf_counter()
        d = scenario.separation(sim, geoms)
        alone[k] = (time.perf_counter() - t1) * 1e6
        assert d == d0, (d, d0)
        watch.update(scenario.obstacle_ends(sim))   # whether it has come to rest (R.12), as `_detour_at_rest` asks
        target, velocity = phase.advance(max(d, 0.13), resting=watch.still)
        turn = phase.yaw_command()
        hand.command(data, target, velocity, *(turn if turn is not None else (None, 0.0)))
        t2 = time.perf_counter()
        open_loop[k], reactive[k] = (t1 - t0) * 1e6, (t2 - t1) * 1e6
    return open_loop, before, alone, reactive


def detour_ms(policy: Policy, repeats: int = 3) -> tuple[list[float], list[float], int]:
    """ms per `Grounder.detour` around a forearm at rest across a place (18 situations: the hand 0.25–0.3 m
    from the target, the forearm 0.12–0.2 m up, its wrist on either side of the way), and per `reground`
    of the same rest without it (the baseline); and how many situations have a way around."""
    layout = Layout()
    grounder, goal = Grounder(policy, layout), np.array([*layout.xy("cell17"), 0.02])
    monitoring = SeparationMonitoring()
    detours, regrounds, found = [], [], 0
    for y0, height, wrist in itertools.product((0.0, 0.05), (0.12, 0.16, 0.2), (-0.05, 0.0, 0.05)):
        hand = np.array([0.0, y0, 0.08])
        blocks = {"cube1": hand[:2], "cube3": layout.xy("cell14")}
        arm = Capsule.forearm(np.array([wrist, (y0 + 0.3) / 2, height]), np.array([1.0, 0.0, 0.0]))
        for k in range(repeats):
            started = time.perf_counter()
            try:
                request = DetourRequest("place", hand, goal, arm, monitoring, None, (90.0, 90.0), "cube1")
                grounder.detour(request, blocks)
                found += k == 0
            except OutOfRangeError:
                pass
            detours.append((time.perf_counter() - started) * 1e3)
            started = time.perf_counter()
            grounder.reground(hand, np.zeros(3), "cell17", blocks, cube="cube1", yaw=90.0, duration=1.5)
            regrounds.append((time.perf_counter() - started) * 1e3)
    return detours, regrounds, found


Held = tuple[GridSpec, dict[str, str | None], dict[str, str | None], str]   # grid, state, goal, cube in hand


def replan_s(warm: bool, tasks: list[Held]) -> list[float]:
    out = []
    for grid, state, goal, cube in tasks:
        time.sleep(0.02)   # as between control steps of a motion: the spare has time to start
        started = time.perf_counter()
        plan_holding(grid, state, goal, cube, warm=warm)
        out.append(time.perf_counter() - started)
    return out


def holding_tasks(n: int) -> list[Held]:
    """3×3 tasks of 8 cubes, one of which is in the hand (taken off its cell, as while carrying it)."""
    grid, rng, out = GridSpec(), np.random.default_rng(0), []
    for k in range(n):
        initial, goal = task_of_length(grid, 8, 1 + k % 10, rng)
        cube = sorted(cube_cells(initial))[k % 8]
        state = dict(initial, **{cube_cells(initial)[cube]: None})
        out.append((grid, state, goal, cube))
    return out


def main() -> None:
    print(f"the robot's work per control step (Δt = 2 ms; {STEPS} steps, forearm 0.15 m from the hand)")
    print(f"  {'':<52}{'p50 µs':>9}{'p99 µs':>9}{'vs open loop':>14}")
    verdicts = []
    for robot in ("gripper", "panda"):
        base, before, alone, step = per_step_us(robot)
        b50 = float(np.percentile(base, 50))
        for name, us in ((f"{robot}: open loop, follow's command", base),
                         (f"{robot}: separation alone, before (every geom)", before),
                         (f"{robot}: separation alone, now (every geom)", alone),
                         (f"{robot}: separation + phase + command", step)):
            p50, p99 = np.percentile(us, [50, 99])
            print(f"  {name:<52}{p50:9.1f}{p99:9.1f}{p50 / b50:13.1f}×")
        checked, target, what = (step, TARGET_STEP_US, "step") if robot == "gripper" else \
            (alone, TARGET_SEPARATION_US, "separation")
        p99 = float(np.percentile(checked, 99))
        verdicts.append(f"  {robot} {what} p99 {p99:.1f} µs: target ≤ {target:.0f} µs "
                        f"({'met' if p99 <= target else 'NOT met'})")
    print("\n".join(verdicts))
    print("  (the Panda's command is its IK, mink's QP, solved every other step while it moves and every step "
          "while it holds)")
    policy = cached_policy_or_none()
    if policy is not None:
        detours, regrounds, found = detour_ms(policy)
        d50, r50 = np.median(detours), np.median(regrounds)
        print(f"\na detour around a forearm at rest (Grounder.detour, 18 situations across a place, {found} "
              "with a way)")
        print(f"  detour: median {d50:.2f} ms, p95 {np.percentile(detours, 95):.2f} ms, max {np.max(detours):.2f} ms "
              f"({d50 / r50:.0f}× the same rest re-grounded without it, median {r50:.2f} ms)")
    tasks = holding_tasks(30)
    replan_s(True, tasks[:3])   # start the spare
    cold, warm = [], []
    for _ in range(2):
        cold += replan_s(False, tasks)
        warm += replan_s(True, tasks)
    c50, w50 = np.median(cold), np.median(warm)
    print("\na replan during a motion: plan_holding, 3×3, 8 cubes, one in the hand (60 each)")
    print(f"  cold (a search process per plan): median {c50 * 1e3:.2f} ms, p95 {np.percentile(cold, 95) * 1e3:.2f} ms")
    print(f"  warm (a process started ahead):   median {w50 * 1e3:.2f} ms, p95 {np.percentile(warm, 95) * 1e3:.2f} ms"
          f"  ({w50 / c50:.2f}× cold)")
    print(f"  target ≤ {TARGET_REPLAN_S * 1e3:.0f} ms warm median: {'met' if w50 <= TARGET_REPLAN_S else 'NOT met'}")


if __name__ == "__main__":
    main()

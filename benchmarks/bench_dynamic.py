"""Reacting in the simulator (`Simulation.follow_reactive`): the robot's own work per control step, and a
replan during a motion.

Per step, with the forearm near the hand (inside the slowdown band), everything the robot does besides
MuJoCo's physics step: the separation from the forearm to every watched geom (`Scenario.separation`,
MuJoCo's exact geom distances), the phase's rate and command (`ReactivePhase.advance`), the yaw, and
the command itself — for the floating gripper (target: p99 ≤ 0.2 ms, a tenth of the 2 ms period) and
the Panda (every link, for scale).  The open-loop command (`follow`'s) is the baseline, in the same run.

A replan during a motion (`tamp`, occupied-target): `plan_holding` on 3×3 tasks with a cube in the
hand, with a search process started ahead (warm) against one per plan (cold), alternating, in the same
run (target: ≤ 10 ms wall, warm, median).
"""

from __future__ import annotations

import time

import numpy as np

from dmptamp.motion.reactive import ReactivePhase
from dmptamp.sim.dynamic import Crossing, DynamicSettings, Event, Scenario
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Simulation
from dmptamp.task.rearrangement import plan_holding, task_of_length
from dmptamp.world.grid import GridSpec, Layout, cube_cells

STEPS = 3000
TARGET_STEP_US = 200.0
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
    return sim, scenario, sim.robot_geoms


def per_step_us(robot: str) -> tuple[np.ndarray, np.ndarray]:
    """µs per step of the open-loop command and of the reactive step (separation, phase, command)."""
    sim, scenario, geoms = scene(robot)
    path = np.linspace(sim.tcp, sim.tcp + [0.0, 0.1, 0.0], 201)
    yaws = np.zeros(len(path))
    phase = ReactivePhase(path, STEPS * 0.002, monitoring=scenario.settings.monitoring, yaws=yaws)
    data, hand = sim.data, sim._hand
    open_loop, reactive = np.empty(STEPS), np.empty(STEPS)
    for k in range(STEPS):
        t0 = time.perf_counter()
        hand.command(data, path[k % len(path)], np.zeros(3))
        t1 = time.perf_counter()
        d = scenario.separation(sim, geoms)
        target, velocity = phase.advance(max(d, 0.13))
        turn = phase.yaw_command()
        hand.command(data, target, velocity, *(turn if turn is not None else (None, 0.0)))
        t2 = time.perf_counter()
        open_loop[k], reactive[k] = (t1 - t0) * 1e6, (t2 - t1) * 1e6
    return open_loop, reactive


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
    verdict = ""
    for robot in ("gripper", "panda"):
        base, step = per_step_us(robot)
        b50 = float(np.percentile(base, 50))
        for name, us in ((f"{robot}: open loop, follow's command", base),
                         (f"{robot}: separation (every geom) + phase + command", step)):
            p50, p99 = np.percentile(us, [50, 99])
            print(f"  {name:<52}{p50:9.1f}{p99:9.1f}{p50 / b50:13.1f}×")
        if robot == "gripper":
            p99 = float(np.percentile(step, 99))
            met = "met" if p99 <= TARGET_STEP_US else "NOT met"
            verdict = f"  gripper step p99 {p99:.1f} µs: target ≤ {TARGET_STEP_US:.0f} µs ({met})"
    print(verdict)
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

"""Reacting while moving: the cost of one 2 ms control step of `control`, and of one re-grounding.

A forearm (capsule, radius 0.05 m, 0.35 m) sweeps at 1.0 m/s past a place path (DMP rollout over 1.5 s,
the gripper closed on a 0.04 m block: 4 boxes), so the phase runs at full speed, slows, stops and
resumes.  Per step: the separation (forearm vs the hand's boxes, exact), the phase update and the
command.  The baseline is the open-loop step of today (`Simulation.follow`'s commands, computed for the
whole path at once, per step); one MuJoCo step of the thesis scene is shown for scale.  Target: p99 of
the whole reactive step ≤ 0.2 ms, a tenth of the control period.  A goal that moves (filter, DMP
response, splice) is re-grounded every step while it moves, so it is a row of that table too; a new
rollout from the current state is timed once per call (with the policy where one is cached: `dmptamp
train` makes it; this benchmark trains none).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from dmptamp.api import default_policy_path
from dmptamp.config import Config
from dmptamp.control.geometry import Capsule, HandBoxes, separation
from dmptamp.control.phase import ReactivePhase
from dmptamp.control.regrounding import GoalFilter, moved_goal, reroll
from dmptamp.control.separation import CONTROL_PERIOD, SeparationMonitoring
from dmptamp.errors import PolicyError
from dmptamp.motion.dmp import DMP
from dmptamp.motion.policy import Policy
from dmptamp.world.grid import CubeSize
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.obstacles import Box, describe, sweeps

STEPS = 20_000
TARGET_P99_US = 200.0
START, GOAL = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.15, 0.02])


def per_call_us(fn: Callable[[int], object], n: int, warmup: int = 200) -> np.ndarray:
    """Wall µs of each of n calls fn(k), after `warmup` calls that are not counted."""
    for k in range(warmup):
        fn(k)
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        fn(k)
        out[k] = clock() - t0
    return out / 1e3


def place_path() -> tuple[DMP, np.ndarray, np.ndarray]:
    dmp = DMP()
    theta = dmp.theta_demo.copy()
    theta[3:7, 2] += 0.5     # a rise over a block
    return dmp, theta, dmp.rollout_between(theta, START, GOAL)


def forearm(k: int) -> Capsule:
    """The wrist sweeps along Y at 1.0 m/s, y ∈ [−0.45, 0.6] m, back and forth across the path's middle,
    the forearm pointing along +X, 0.1 m above the table."""
    s = abs(((k * CONTROL_PERIOD) / 1.05) % 2.0 - 1.0)                     # 0 … 1 … 0, 1.05 m each way
    return Capsule.forearm(np.array([0.1, -0.45 + 1.05 * s, 0.1]), np.array([1.0, 0.0, 0.0]))


def open_loop_us(path: np.ndarray) -> np.ndarray:
    """`follow`'s commands: all targets and velocities at once, then one indexing per step (amortised)."""
    steps = round(1.5 / CONTROL_PERIOD)

    def commands() -> tuple[np.ndarray, np.ndarray]:
        u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)
        i = u.astype(int)
        targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])
        return targets, (path[i + 1] - path[i]) / (1.5 / (len(path) - 1))

    whole = per_call_us(lambda k: commands(), 200, warmup=20)
    targets, velocities = commands()
    index = per_call_us(lambda k: (targets[k % steps], velocities[k % steps]), STEPS)
    return index + whole.mean() / steps


def reactive_us(path: np.ndarray, hand: HandBoxes) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Per step: separation alone, and the whole step (forearm, separation, phase, command); the rates seen."""
    state = {"phase": ReactivePhase(path, 1.5)}
    rates: list[float] = []

    def step(k: int) -> None:
        phase = state["phase"]
        if phase.done:
            phase = state["phase"] = ReactivePhase(path, 1.5)
        d = separation(forearm(k), hand, phase.position)
        phase.advance(d)
        rates.append(phase.rate)

    alone = per_call_us(lambda k: separation(forearm(k), hand, path[100]), STEPS)
    whole = per_call_us(step, STEPS)
    return alone, whole, rates


def nothing_near_us(path: np.ndarray) -> np.ndarray:
    state = {"phase": ReactivePhase(path, 1.5)}

    def step(k: int) -> None:
        if state["phase"].done:
            state["phase"] = ReactivePhase(path, 1.5)
        state["phase"].advance(math.inf)

    return per_call_us(step, STEPS)


def moving_goal_us(dmp: DMP, path: np.ndarray) -> np.ndarray:
    """While the goal moves: filter, DMP response from the next waypoint (R.7), splice, command."""
    f, moved = GoalFilter(), np.array([0.03, 0.02, 0.0])
    state = {"phase": ReactivePhase(path, 1.5), "g": np.zeros(3)}

    def step(k: int) -> None:
        phase = state["phase"]
        if phase.next_waypoint >= dmp.cfg.n_steps:
            phase = state["phase"] = ReactivePhase(path, 1.5)
            state["g"] = np.zeros(3)
        g = f.step(state["g"], moved, CONTROL_PERIOD)
        phase.splice(moved_goal(phase.path, phase.next_waypoint, g - state["g"], dmp.cfg))
        state["g"] = g
        phase.advance(math.inf)

    return per_call_us(step, 2000)


def regrounding_us(dmp: DMP, theta: np.ndarray, path: np.ndarray, policy: Policy | None) -> dict[str, np.ndarray]:
    phase = ReactivePhase(path, 1.5)
    for _ in range(300):
        phase.advance(math.inf)
    rows = {"re-roll θ from the current state + switch":
            per_call_us(lambda k: phase.switch(reroll(dmp, theta, phase.position, phase.path_velocity, GOAL, 1.0),
                                               1.0), 2000)}
    if policy is not None:
        parts = GripperGeometry().parts(CubeSize(), 0.02)
        blocks = [Box((0.12, 0.09), (0.025, 0.025), 0.0, 0.04)]

        def policy_reground(k: int) -> ReactivePhase:
            y0 = phase.position
            flat = np.array([y0[0], y0[1], GOAL[2]])     # §3.1's description wants start and goal at one height
            obst = describe(flat, GOAL, sweeps(flat, GOAL, parts, blocks), 20, clearance=0.1, margin=0.01)
            theta_new = policy.theta(obst.r_c, obst.r_L if obst.r_L is not None else 1.0)
            return phase.switch(reroll(dmp, theta_new, y0, phase.path_velocity, GOAL, 1.0), 1.0)

        rows["obstacles → policy θ → re-roll + switch"] = per_call_us(policy_reground, 2000)
    return rows


def cached_policy_or_none() -> Policy | None:
    """The cached policy if it has the thesis' settings; None (and a message) otherwise: nothing is trained."""
    try:
        return Policy.load(default_policy_path(), expect=Config())
    except (PolicyError, OSError) as exc:
        print(f"\n(no policy row, nothing is trained here: {exc})")
        return None


def mj_step_us() -> np.ndarray | None:
    try:
        import mujoco

        from dmptamp.sim import Simulation
        from dmptamp.world.grid import Layout, random_task
    except ImportError as exc:
        print(f"(no MuJoCo row: {exc})")
        return None
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(0))
    sim = Simulation(layout, state)
    return per_call_us(lambda k: mujoco.mj_step(sim.model, sim.data), 5000)


def row(name: str, us: np.ndarray, base: float) -> None:
    p50, p99 = np.percentile(us, [50, 99])
    print(f"  {name:<46}{p50:>9.1f}{p99:>9.1f}{p50 / base:>13.0f}×")


def main() -> None:
    dmp, theta, path = place_path()
    hand = HandBoxes.of(GripperGeometry().parts(CubeSize(), 0.02))
    base = open_loop_us(path)
    b50 = float(np.percentile(base, 50))
    alone, whole, rates = reactive_us(path, hand)
    print(f"one control step (Δt = {CONTROL_PERIOD * 1e3:.0f} ms; {STEPS} steps)  {'p50 µs':>9}{'p99 µs':>9}"
          f"{'vs open loop':>14}")
    row("open loop: follow's command (baseline)", base, b50)
    row("phase + command, nothing near", nothing_near_us(path), b50)
    row("separation: forearm vs 4 boxes (exact)", alone, b50)
    row("reactive step: forearm, separation, phase", whole, b50)
    row("… while the goal moves (filter, R.7, splice)", moving_goal_us(dmp, path), b50)
    mj = mj_step_us()
    if mj is not None:
        row("for scale: one mj_step of the 3×3 scene", mj, b50)
    r = np.array(rates)
    m = SeparationMonitoring()
    print(f"  the forearm's sweep: rate 1 in {np.mean(r == 1) * 100:.0f} % of the steps, slowed in "
          f"{np.mean((r > 0) & (r < 1)) * 100:.0f} %, stopped in {np.mean(r == 0) * 100:.0f} % "
          f"(S_p = {m.protective_m:.3f} m, S_w = {m.slowdown_m:.3f} m)")
    p99 = float(np.percentile(whole, 99))
    print(f"  reactive step p99 {p99:.1f} µs: target ≤ {TARGET_P99_US:.0f} µs "
          f"({'met' if p99 <= TARGET_P99_US else 'NOT met'}; {p99 / (CONTROL_PERIOD * 1e6) * 100:.1f} % of the period)")
    policy = cached_policy_or_none()
    print(f"\none re-grounding (2000 calls){'':<20}{'p50 µs':>9}{'p99 µs':>9}{'vs open loop':>14}")
    for name, us in regrounding_us(dmp, theta, path, policy).items():
        row(name, us, b50)

"""A scripted "human" operator who demonstrates one pick-and-place in the simulator, and its recording.

The project's own test data for `train --demo` (`motion.recording`): the operator guides the floating
gripper as a person would by hand, and a tracker samples the tool-centre point.  In order:

1. from above the block (5 cm) down to its grasp, a minimum-jerk reach, and a rest;
2. the gripper closes on the block (friction, as every grasp here), a rest;
3. the transfer to the place `goal` cells away: a minimum-jerk profile m(u) of a warped time
   u = s + w sin(2πs) / 2π (uneven speed: fast, then slow), a `pause` of hesitation 45 % into it, a curved
   lift z = `lift` · sin(π m) above the straight line, a bulge `sideways` · sin(π m) out of the vertical plane,
   and tremor — three sines of `tremor` amplitude at 8–11 Hz, random phases — on the commanded hand;
4. a rest, the gripper opens, a rest, and the hand withdraws upwards.

The servo's measured TCP at every physics step is the truth (`Log`); `Log.sample` gives what a tracker
records: at a mean `rate` with its spacing jittered by ±`jitter`, or evenly (robomimic's layout has no
time stamps).  Every random choice flows from `seed`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.motion.dmp import minimum_jerk_profile
from dmptamp.motion.recording import Recording
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.simulation import Simulation
from dmptamp.world.grid import GridSpec, Layout
from dmptamp.world.hands import grasp_pose

APPROACH = 0.05      # m above the grasp where the operator starts and ends
REACH_S = 1.0        # s of the reach down to the block, and of the withdrawal
REST_S = 0.3         # s of each rest
WAYPOINTS_PER_S = 250


@dataclass(frozen=True)
class Operator:
    """How the operator moves (see the module docstring); the defaults are the tests' noisy recording."""

    duration: float = 3.0      # s of the transfer's motion (without the pause)
    pause: float = 0.2         # s of hesitation
    warp: float = 0.3          # w of the warped time: the speed varies by ±w
    lift: float = 0.025        # m: the highest rise above the straight line
    sideways: float = 0.0      # m: the widest bulge out of the vertical plane through start and goal
    tremor: float = 0.0002     # m: the amplitude of each of three tremor sines
    goal: int = 2              # cells along the grid's first row from the block to its place
    seed: int = 0

    def transfer(self, start: FloatArray, end: FloatArray, rng: np.random.Generator) -> tuple[FloatArray, float]:
        """The commanded transfer (waypoints evenly spaced in time) and its duration (s)."""
        total = self.duration + self.pause
        n = max(2, round(total * WAYPOINTS_PER_S))
        t = np.linspace(0.0, total, n)
        at = 0.45 * self.duration
        moving = np.clip(np.where(t < at, t, np.maximum(at, t - self.pause)), 0.0, self.duration) / self.duration
        u = moving + self.warp * np.sin(2 * np.pi * moving) / (2 * np.pi)
        m = np.interp(u, np.linspace(0.0, 1.0, 2001), minimum_jerk_profile(2001))
        d = end - start
        side = np.array([-d[1], d[0], 0.0]) / np.hypot(d[0], d[1])
        path = start + m[:, None] * d + np.sin(np.pi * m)[:, None] * (self.lift * np.array([0.0, 0.0, 1.0])
                                                                       + self.sideways * side)
        hz, phase = rng.uniform(8.0, 11.0, (3, 3)), rng.uniform(0.0, 2 * np.pi, (3, 3))
        shake = self.tremor * np.sin(2 * np.pi * hz[None] * t[:, None, None] + phase[None]).sum(axis=1)
        return path + shake * np.sin(np.pi * m)[:, None] ** 0.25, total


@dataclass(frozen=True)
class Log:
    """The TCP at every physics step: times (S,) s, positions (S, 3) m, closed (S,) 1 while the gripper is."""

    t: FloatArray
    pos: FloatArray
    closed: FloatArray

    def sample(self, rate: float, jitter: float, rng: np.random.Generator, source: str) -> Recording:
        """What a tracker at a mean `rate` Hz records, each spacing jittered by ±`jitter` of it (0: evenly)."""
        spacing = (1.0 + jitter * rng.uniform(-1.0, 1.0, int(self.t[-1] * rate * 2) + 2)) / rate
        times = np.cumsum(np.concatenate([[0.0], spacing]))
        times = times[times <= self.t[-1]]
        k = np.searchsorted(self.t, times)
        return Recording(times, self.pos[k], self.closed[k], source)


def demonstrate(op: Operator) -> Log:
    """Let the operator demonstrate one pick-and-place on a 1 × (goal + 1) grid; the log of the TCP."""
    rng = np.random.default_rng(op.seed)
    layout = Layout(grid=GridSpec(rows=1, cols=op.goal + 1))
    settings = SimSettings(sleep=False)   # every body awake, as the recordings of tests/data/demos/ were made
    # (with blocks asleep they came out the same within the test's 1 µm; awake, they are made as they were)
    grasp, place = (grasp_pose(layout, c, settings.grasp_height) for c in ("cell11", f"cell1{op.goal + 1}"))
    above = np.array([0.0, 0.0, APPROACH])
    sim = Simulation(layout, {c: ("cube1" if c == "cell11" else None) for c in layout.grid.cells}, settings=settings,
                     tcp=grasp + above)
    log: list[tuple[float, FloatArray, float]] = []
    closed = 0.0

    class Tracker:
        def capture(self, model: object, data: object, caption: str) -> None:
            log.append((sim.data.time, sim.tcp.copy(), closed))

    sim.recorder = Tracker()
    reach = grasp + above + minimum_jerk_profile(round(REACH_S * WAYPOINTS_PER_S))[:, None] * -above
    sim.follow(reach, REACH_S)
    sim.hold(REST_S)
    closed = 1.0
    sim.close_jaws()
    sim.hold(REST_S)
    path, duration = op.transfer(grasp, place, rng)
    sim.follow(path, duration)
    sim.hold(REST_S)
    closed = 0.0
    sim.open_jaws()
    sim.hold(REST_S)
    sim.follow(place + minimum_jerk_profile(round(REACH_S * WAYPOINTS_PER_S))[:, None] * above, REACH_S)
    t, pos, grip = zip(*log, strict=True)
    return Log(np.array(t) - t[0], np.array(pos), np.array(grip))

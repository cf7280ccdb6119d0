"""Simulator speed and reliability: random pick-and-places along trapezoid paths.

Reports successes, wall seconds per action and actions per second for the thesis grid (3×3, 8 cubes),
Table 3.4's varied blocks and cell noise, and a 5×5 grid with 24 cubes; the baseline is bare
`mj_step` over the same number of steps in the same scene (what monitoring and control cost on top).
Then the offscreen rendering cost per frame, where EGL is available.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim import Simulation  # first: it sets MUJOCO_GL=egl before MuJoCo loads
from dmptamp.sim.render import VideoRecorder
from dmptamp.world.grid import CubeSize, GridSpec, Layout, cube_cells, perturbed_layout, random_task


def random_run(sim: Simulation, state: dict, rng: np.random.Generator, n: int) -> tuple[int, float, float]:
    """n random moves to the free cell; (successes, wall s, simulated s)."""
    ok, wall, simulated = 0, 0.0, 0.0
    for _ in range(n):
        free = next(c for c, v in state.items() if v is None)
        cube = str(rng.choice(sorted(cube_cells(state))))
        source = cube_cells(state)[cube]
        report = sim.execute_trapezoid(cube, source, free)
        ok += report.success
        wall += report.wall_time
        simulated += report.sim_time
        if report.success:
            state[source], state[free] = None, cube
        else:
            print(f"  failed: pickplace {source} {free} {cube}: {report.failure}")
            state = sim.observe().state
    return ok, wall, simulated


def bare_steps_seconds(sim: Simulation, simulated: float) -> float:
    """Wall time of plain mj_step over `simulated` seconds in the same scene."""
    data = mujoco.MjData(sim.model)
    steps = round(simulated / sim.model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(sim.model, data)
    return time.perf_counter() - start


def scenario(name: str, grid: GridSpec, n_cubes: int, sizes: bool, tasks: int, actions: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    ok = total = 0
    wall = simulated = bare = 0.0
    for _ in range(tasks):
        cube = CubeSize(rng.uniform(0.6, 1.2) * 0.04, rng.uniform(0.8, 2.8) * 0.04) if sizes else CubeSize()
        layout = perturbed_layout(grid, cube, rng) if sizes else Layout(grid=grid)
        state, _ = random_task(grid, n_cubes, rng)
        sim = Simulation(layout, state)
        k, w, s = random_run(sim, state, rng, actions)
        ok, total, wall, simulated = ok + k, total + actions, wall + w, simulated + s
        bare += bare_steps_seconds(sim, s)
    print(f"{name:34s} {ok:4d}/{total:<4d} ok   {wall / total:.3f} s/action   {total / wall:5.1f} actions/s   "
          f"real-time x{simulated / wall:4.1f}   vs bare mj_step x{wall / bare:.2f}")


def rendering() -> None:
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(0))
    start = time.perf_counter()
    with VideoRecorder("/tmp/dmptamp-bench-sim.mp4") as recorder:  # frames are rendered when it closes
        try:
            sim = Simulation(layout, state, recorder=recorder)
        except InputError as exc:
            print(f"rendering skipped: {exc}")
            return
        random_run(sim, state, np.random.default_rng(1), 2)
    elapsed = time.perf_counter() - start
    print(f"rendering 640x480, shadows off: {recorder.render_seconds / recorder.frames * 1000:.1f} ms/frame "
          f"rendered, {elapsed / recorder.frames * 1000:.1f} ms/frame with simulation, caption and encoding "
          f"({recorder.frames} frames)")


def main() -> None:
    scenario("3x3, 8 cubes of 0.04 m", GridSpec(), 8, sizes=False, tasks=5, actions=20, seed=0)
    scenario("3x3, 8 cubes, Table 3.4 variations", GridSpec(), 8, sizes=True, tasks=10, actions=10, seed=1)
    scenario("5x5, 24 cubes of 0.04 m", GridSpec(5, 5), 24, sizes=False, tasks=1, actions=20, seed=2)
    rendering()


if __name__ == "__main__":
    main()

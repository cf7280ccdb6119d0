"""The thesis' rearrangement experiments: §3.4 (20 random tasks) and §3.5 (varying block sizes).

Each run draws (from its own seed) the initial and goal configurations and, with `vary_sizes`, one
block height Ĥ ∈ [0.8, 2.8]·h_cube and length L̂ ∈ [0.6, 1.2]·h_cube for all blocks and a
perturbation of every cell centre by at most e_v = v_X/2 − L̂ − 0.001 (Table 3.4); then the online
loop (`tamp.run_task`) plans and executes it in the simulator.  With `faults` > 0, a `FaultInjector`
acts on the world during the run, drawing from its own stream of the run's seed.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.totals import RunSummary, Totals
from dmptamp.grounding import Grounder
from dmptamp.io import atomic_path
from dmptamp.motion.policy import Policy
from dmptamp.sim.render import VideoRecorder
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Recorder, Simulation
from dmptamp.sim.viewer import tee
from dmptamp.tamp import ActionRecord, LoopLimits, run_task
from dmptamp.world.grasps import grasp_rules
from dmptamp.world.grid import cell_noise
from dmptamp.world.robots import robot


def run_experiment(
    policy: Policy,
    spec: ExperimentSpec,
    *,
    on_action: Callable[[int, ActionRecord], None] | None = None,
    on_run: Callable[[int, Run], None] | None = None,
    video: str | Path | None = None,
    viewer: Recorder | None = None,
) -> list[Run]:
    """All runs of one experiment, here and in order (`execution.execute` runs them in parallel); `viewer`
    (`sim.viewer.LiveViewer`) watches every run."""
    runs = []
    for k, run_seed in enumerate(spec.run_seeds()):
        run = run_one(policy, spec, k, run_seed, on_action=on_action, video=video if k == 0 else None, viewer=viewer)
        runs.append(run)
        if on_run:
            on_run(k, run)
    return runs


def run_one(policy: Policy, spec: ExperimentSpec, k: int, run_seed: int, *,
            on_action: Callable[[int, ActionRecord], None] | None = None, video: str | Path | None = None,
            viewer: Recorder | None = None, limits: LoopLimits | None = None) -> Run:
    """Run k: its task, layout, grounding and faults all drawn from `run_seed` alone; `viewer` watches it."""
    rng = np.random.default_rng(run_seed)
    layout, initial, goal = spec.source.draw(rng)
    hand = hand_spec(spec.robot)
    recording = video_recording(video, robot(spec.robot).camera_azimuth) if video is not None else nullcontext(None)
    start = time.perf_counter()
    injector, scenario = spec.faults.injector(run_seed), spec.scenario.scenario(run_seed)
    with recording as recorder:
        settings = sim_settings(hand, layout.cube, spec.scenario.reaction(policy))
        sim = Simulation(layout, initial, settings=settings, recorder=tee(recorder, viewer), dynamic=scenario)
        grounder = Grounder(policy, layout, hand=hand, grasp_height=settings.grasp_height, rng=rng,
                            grasp=spec.grasp)
        rules = None if spec.grasp == "fixed" else grasp_rules(
            hand, layout.grid, layout.cube, settings.grasp_height, margin=grounder.cfg.footprint_margin,
            noise=cell_noise(layout.grid, layout.cube) if spec.source.vary_sizes else 0.0)
        record = run_task(sim, grounder, goal, planner=spec.planner, on_action=_numbered(on_action, k),
                          disturbance=injector, rules=rules, limits=_with_feedback(limits, spec.fed_back))
        seconds = time.perf_counter() - start - sim.render_s   # the run's own time: its rendering apart
    render_s = time.perf_counter() - start - seconds              # frames, and the video's encoding at its end
    return Run(run_seed, layout, record, seconds, injector.faults if injector else [],
               scenario.events if scenario else [], render_s=render_s if recorder or viewer else 0.0)


def _with_feedback(limits: LoopLimits | None, feedback: bool) -> LoopLimits:
    """The loop's limits, with no rounds of feedback where it is off (the thesis' one-way loop)."""
    limits = limits or LoopLimits()
    return limits if feedback else dataclasses.replace(limits, max_feedback=0)


def _numbered(on_action: Callable[[int, ActionRecord], None] | None, k: int) -> Callable[[ActionRecord], None] | None:
    """`on_action` told which run (k) each action belongs to."""
    if on_action is None:
        return None
    return lambda action: on_action(k, action)


@contextmanager
def video_recording(path: str | Path, azimuth: float) -> Iterator[VideoRecorder]:
    """A VideoRecorder whose MP4 replaces `path` only once complete (`io.atomic_path`)."""
    with atomic_path(path, suffix=".mp4") as tmp, VideoRecorder(tmp, azimuth=azimuth) as recorder:
        yield recorder


def totals(runs: list[Run]) -> Totals:
    """Add up the runs of an experiment."""
    return Totals.of([RunSummary.of(r) for r in runs])


def experiment_json(spec: ExperimentSpec, runs: list[dict[str, Any]], summaries: list[RunSummary]) -> dict[str, Any]:
    """The JSON of `dmptamp run --json` (a public interface) from the runs' JSON and summaries, in seed order."""
    return {**spec.to_json(), "runs": runs, "totals": Totals.of(summaries).to_json()}


def to_json(spec: ExperimentSpec, runs: list[Run]) -> dict[str, Any]:
    """The JSON of `dmptamp run --json` (a public interface)."""
    return experiment_json(spec, [r.to_json() for r in runs], [RunSummary.of(r) for r in runs])

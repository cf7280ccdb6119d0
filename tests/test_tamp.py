"""End to end: the online loop of Fig. 2.1 in MuJoCo with a (reduced) trained policy."""

import dataclasses
import time

import numpy as np
import pytest

from dmptamp.config import Config
from dmptamp.experiments.rearrangement import run_experiment, to_json
from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.training import train
from dmptamp.grounding import Grounder
from dmptamp.sim.faults import FaultInjector
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import LoopLimits, run_task
from dmptamp.world.grid import CubeSize, Layout
from test_faults import three_cubes_to_the_last_row


def reduced(**shaping):
    cfg = Config()
    return dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=2, **shaping))


@pytest.fixture(scope="module")
def policy(reduced_policy):
    return reduced_policy


@pytest.mark.parametrize("vary", [False, True])
def test_reduced_experiment_succeeds_end_to_end(policy, vary):
    spec = ExperimentSpec.of(runs=2, seed=3, vary_sizes=vary)
    runs = run_experiment(policy, spec)
    data = to_json(spec, runs)
    t = data["totals"]
    assert t["runs"] == 2 and t["actions"] > 0
    assert t["succeeded"] == t["first_attempt"] == t["actions"]
    assert t["collisions"] == 0 and t["tasks_completed"] == 2
    run = data["runs"][0]
    assert {"seed", "initial", "goal", "cube_size", "plan_length", "replans", "completed", "actions"} <= set(run)
    assert set(run["cube_size"]) == {"L", "H"} and "air" in run["initial"].values()
    a = run["actions"][0]
    assert {"action", "success", "first_attempt", "failure", "pick", "place", "task_s", "exec_s"} <= set(a)
    assert {"r_c", "r_L", "motion_s"} <= set(a["pick"]) and a["pick"]["r_L"] == 1.0
    if vary:
        assert run["cube_size"]["L"] != 0.04


def test_someone_moving_a_cube_between_actions_triggers_a_replan(policy):
    layout, initial, goal = three_cubes_to_the_last_row()
    sim = Simulation(layout, initial)
    moved = []

    def meddle(entry):
        if not moved:   # after the first action, carry cube3 to cell16 by hand (outside the planner's view)
            moved.append(entry.action)
            sim.execute_trapezoid("cube3", "cell13", "cell16")

    record = run_task(sim, Grounder(policy, layout), goal, on_action=meddle)
    assert record.completed and record.replans >= 1
    assert all(a.success for a in record.actions)


def test_a_changed_world_is_replanned_at_once_even_where_the_old_plan_still_applies(policy):
    """Someone puts the first cube back where it came from: the rest of the plan still applies, but would
    end short of the goal.  The loop notes the difference, believes it and replans before the next action."""
    layout, initial, goal = three_cubes_to_the_last_row()
    sim = Simulation(layout, initial)
    undone = []

    def undo(entry):
        if not undone:
            undone.append(entry.action)
            sim.execute_trapezoid(entry.action.cube, entry.action.target, entry.action.source)

    record = run_task(sim, Grounder(policy, layout), goal, on_action=undo)
    assert record.completed and record.replans == 1 and len(record.actions) == 4
    [anomaly] = record.anomalies
    assert anomaly.action == 1 and anomaly.cubes == (undone[0].cube,) and anomaly.recovered
    cube, source, target = undone[0].cube, undone[0].source, undone[0].target
    assert anomaly.what == f"before the next action: {cube} on {source} instead of {target}"
    assert record.actions[1].task_s > 0                  # the new plan was made before the second action
    assert all(a.success for a in record.actions) and undone[0] in [a.action for a in record.actions[1:]]


@pytest.fixture(scope="module")
def low_policy():
    """A policy trained to r_c* = 0.3 only: a place over a 0.112 m cube needs 0.68."""
    return train(reduced(rc_star=0.3), seed=0, precision_samples=20).policy


def over_the_tall_cube() -> tuple[Layout, dict, dict]:
    layout = Layout(cube=CubeSize(0.04, 0.112))
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2")   # cube1 must pass over the 0.112 m cube2 to cell13
    return layout, initial, dict(initial, cell11=None, cell13="cube1")


def test_a_situation_beyond_the_trained_range_is_refused_not_executed(low_policy):
    layout, initial, goal = over_the_tall_cube()
    sim = Simulation(layout, initial)
    before = {k: p.pos.copy() for k, p in sim.cube_poses().items()}
    record = run_task(sim, Grounder(low_policy, layout), goal, limits=LoopLimits(max_feedback=0))   # one-way
    assert not record.completed and record.constraints == [] and record.feedback_iterations == 0
    assert record.actions[-1].failure.startswith("refused") and "r_c" in record.reason
    assert all(np.allclose(p.pos, before[k], atol=1e-4) for k, p in sim.cube_poses().items())


def test_with_feedback_the_planner_goes_around_what_the_policy_cannot_pass(low_policy):
    """The one-move plan over cube2 is refused ahead, before the hand moves; its constraint names cube2's cell
    (the cube in the way) and the planner goes around it, by a cell from which each move grounds."""
    layout, initial, goal = over_the_tall_cube()
    sim = Simulation(layout, initial)
    record = run_task(sim, Grounder(low_policy, layout), goal)
    assert record.completed and all(a.success and a.first_attempt and not a.collision for a in record.actions)
    first = record.constraints[0]
    assert (first.move, first.cells) == (("cell11", "cell13", "cube1"), ("cell12",)) and "r_c = 0.68" in first.reason
    assert record.feedback_iterations >= 1 and len(record.actions) == 2 and record.plan_length == 2
    assert first.to_json() == {"kind": "forbidden-move", "action": "pickplace cell11 cell13 cube1",
                               "while": ["(occupied cell12)"], "reason": first.reason,
                               "from": "pickplace cell11 cell13 cube1"}


def test_a_large_grid_run_succeeds_end_to_end(policy):
    spec = ExperimentSpec.of(runs=1, seed=2, rows=4, cols=4, cubes=15, planner="fd-lama")
    data = to_json(spec, run_experiment(policy, spec))
    t = data["totals"]
    assert data["runs"][0]["plan_length"] >= 10
    assert t["succeeded"] == t["first_attempt"] == t["actions"] and t["tasks_completed"] == 1


class FlatPlaces:
    """A grounder whose place paths skim the table at the grasp height: straight through whatever stands between."""

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = grounder

    def __getattr__(self, name):   # the rest (the check ahead, its layout) is the grounder's
        return getattr(self.grounder, name)

    def ground(self, action, blocks, hand, **yaws):
        g = self.grounder.ground(action, blocks, hand, **yaws)
        flat = g.place.positions.copy()
        flat[:, 2] = flat[0, 2]
        return dataclasses.replace(g, place=dataclasses.replace(g.place, positions=flat))


def test_a_collision_is_recorded_on_the_action_that_made_it_with_what_it_touched(policy):
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2")
    goal = dict(initial, cell11=None, cell13="cube1")     # cube1 passes over cube2 on its way
    sim = Simulation(layout, initial)
    record = run_task(sim, FlatPlaces(Grounder(policy, layout)), goal, limits=LoopLimits(max_attempts=1))
    [action] = record.actions
    assert action.collision and not action.success
    assert "cube2" in action.contacts and set(action.contacts) <= {"cube2", "table"}
    assert all(t.other in action.contacts for t in action.touches)
    data = action.to_json()
    assert data["collision"] is True and data["contacts"] == action.contacts
    assert data["failure"] == action.failure and "cube2" in data["failure"]

    spec = ExperimentSpec.of(runs=1)
    run = Run(seed=0, layout=layout, record=record, seconds=1.0)
    totals = to_json(spec, [run])["totals"]
    assert totals["collisions"] == 1 == sum(a["collision"] for a in to_json(spec, [run])["runs"][0]["actions"])


def test_the_totals_add_up_every_action_of_every_run(policy):
    """A run with a real collision (refused, counted) and a run whose first grasp slipped (retried, counted
    as succeeded but not at the first attempt): each total is the count its README line defines."""
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2")
    collided = run_task(Simulation(layout, initial), FlatPlaces(Grounder(policy, layout)),
                        dict(initial, cell11=None, cell13="cube1"), limits=LoopLimits(max_attempts=1))
    injector = FaultInjector(1.0, ["slip"], np.random.default_rng(0))
    retried = run_task(Simulation(layout, initial), Grounder(policy, layout),
                       dict(initial, cell11=None, cell17="cube1"),
                       on_action=lambda _: setattr(injector, "rate", 0.0), disturbance=injector)
    assert [a.success for a in collided.actions] == [False] and collided.actions[0].collision
    assert [a.success for a in retried.actions] == [False, True] and retried.completed
    runs = [Run(seed=1, layout=layout, record=collided, seconds=2.5),
            Run(seed=2, layout=layout, record=retried, seconds=4.0, faults=injector.faults)]
    actions = collided.actions + retried.actions
    t = to_json(ExperimentSpec.of(runs=2), runs)["totals"]
    assert {k: t[k] for k in ("runs", "actions", "succeeded", "first_attempt", "collisions", "tasks_completed",
                              "faults_injected", "faults_detected", "faults_recovered")} == \
        {"runs": 2, "actions": 3, "succeeded": 1, "first_attempt": 0, "collisions": 1, "tasks_completed": 1,
         "faults_injected": 1, "faults_detected": 1, "faults_recovered": 1}
    assert {k: t[k] for k in ("unsolvable", "refused", "failed", "plan_length_mean")} == \
        {"unsolvable": 0, "refused": 0, "failed": 2, "plan_length_mean": 1.0}
    assert t["yaws"]["0"] + t["yaws"]["90"] == 3          # every executed pick, by its grasp yaw
    assert t["wall_s"] == 6.5 and t["task_s"] == sum(a.task_s for a in actions)
    assert t["exec_s"] == sum(a.exec_s for a in actions)
    assert t["motion_median_per_action_s"] == float(np.median([a.motion_s for a in actions]))
    assert t["motion_s_median_per_action"] == t["motion_median_per_action_s"]   # the older name, kept as an alias
    assert t["tracking_max_mm"] == max(a.tracking.max for a in actions) * 1000
    assert t["tracking_median_mm"] == float(np.median([a.tracking.median for a in actions])) * 1000
    shapes = {(round(m.r_c, 2), round(m.r_L, 2)) for a in actions for m in (a.pick, a.place) if m.kind != "turn"}
    assert t["distinct_shapes"] == len(shapes)


class SlowRecorder:
    """A recorder that takes 0.1 ms a frame, like a slow renderer (a second or so in a run)."""

    def __init__(self) -> None:
        self.frames = 0

    def capture(self, model, data, caption):
        self.frames += 1
        deadline = time.perf_counter() + 0.0001
        while time.perf_counter() < deadline:
            pass


@pytest.mark.slow
def test_the_runs_and_actions_times_leave_rendering_out(policy):
    """A Panda run with a video once recorded 103 s for 7 s of execution: the times now leave the recorder's
    time out, and the run says how long it rendered (`render_s`)."""
    spec = ExperimentSpec.of(runs=1, seed=3)
    slow = SlowRecorder()
    started = time.perf_counter()
    [run] = run_experiment(policy, spec, viewer=slow)
    total = time.perf_counter() - started
    rendered = slow.frames * 0.0001
    assert slow.frames > 1000 and run.render_s >= rendered
    assert run.seconds <= total - rendered + 0.05
    assert sum(a.exec_s for a in run.record.actions) <= run.seconds
    assert run.to_json()["render_s"] == run.render_s
    [plain] = run_experiment(policy, spec)
    assert "render_s" not in plain.to_json()

"""End to end: the online loop of Fig. 2.1 in MuJoCo with a (reduced) trained policy."""

import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config
from dmptamp.experiments.rearrangement import ExperimentSpec, Run, run_experiment, to_json
from dmptamp.experiments.training import train
from dmptamp.grounding import Grounder
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import run_task
from dmptamp.task.strips import Action
from dmptamp.world.grid import CubeSize, Layout


def reduced(**shaping):
    cfg = Config()
    return dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=2, **shaping))


@pytest.fixture(scope="module")
def policy(reduced_policy):
    return reduced_policy


@pytest.mark.parametrize("vary", [False, True])
def test_reduced_experiment_succeeds_end_to_end(policy, vary):
    spec = ExperimentSpec(runs=2, seed=3, vary_sizes=vary)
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
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2", cell13="cube3")
    goal = {c: None for c in layout.grid.cells}
    goal.update(cell17="cube1", cell18="cube2", cell19="cube3")
    sim = Simulation(layout, initial)
    moved = []

    def meddle(entry):
        if not moved:   # after the first action, carry cube3 to cell16 by hand (outside the planner's view)
            moved.append(entry.action)
            sim.execute_trapezoid("cube3", "cell13", "cell16")

    record = run_task(sim, Grounder(policy, layout), goal, on_action=meddle)
    assert record.completed and record.replans >= 1
    assert all(a.success for a in record.actions)


def test_a_situation_beyond_the_trained_range_is_refused_not_executed():
    low = train(reduced(rc_star=0.3), seed=0, precision_samples=20).policy
    layout = Layout(cube=CubeSize(0.04, 0.112))
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2", cell13="cube3")
    goal = dict(initial, cell11=None, cell17="cube1")
    sim = Simulation(layout, initial)
    before = {k: p.pos.copy() for k, p in sim.cube_poses().items()}
    record = run_task(sim, Grounder(low, layout), goal)
    assert not record.completed
    assert record.actions[-1].failure.startswith("refused") and "r_c" in record.reason
    assert all(np.allclose(p.pos, before[k], atol=1e-4) for k, p in sim.cube_poses().items())


def test_grounding_is_fast_and_collision_checked(policy):
    layout = Layout()
    blocks = {"cube1": layout.xy("cell11"), "cube2": layout.xy("cell12"), "cube3": layout.xy("cell13")}
    g = Grounder(policy, layout).ground(Action("pickplace", ("cell11", "cell13", "cube1")),
                                        {**blocks, "cube3": layout.xy("cell15")}, np.array([0.0, 0.15, 0.02]))
    assert g.place.obstacles.pair is not None          # cube2 lies between cell11 and cell13
    assert g.place.positions[:, 2].max() > 0.04 + 0.02  # the carried cube's bottom clears cube2's top
    assert g.pick.r_L == 1.0 and g.seconds < 0.05


def test_a_large_grid_run_succeeds_end_to_end(policy):
    spec = ExperimentSpec(runs=1, seed=2, rows=4, cols=4, cubes=15, planner="fd-lama")
    data = to_json(spec, run_experiment(policy, spec))
    t = data["totals"]
    assert data["runs"][0]["plan_length"] >= 10
    assert t["succeeded"] == t["first_attempt"] == t["actions"] and t["tasks_completed"] == 1
    assert t["task_s"] < 1.0


class FlatPlaces:
    """A grounder whose place paths skim the table at the grasp height: straight through whatever stands between."""

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = grounder

    def ground(self, action, blocks, hand):
        g = self.grounder.ground(action, blocks, hand)
        flat = g.place.positions.copy()
        flat[:, 2] = flat[0, 2]
        return dataclasses.replace(g, place=dataclasses.replace(g.place, positions=flat))


def test_a_collision_is_recorded_on_the_action_that_made_it_with_what_it_touched(policy):
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2")
    goal = dict(initial, cell11=None, cell13="cube1")     # cube1 passes over cube2 on its way
    sim = Simulation(layout, initial)
    record = run_task(sim, FlatPlaces(Grounder(policy, layout)), goal, max_attempts=1)
    [action] = record.actions
    assert action.collision and not action.success
    assert "cube2" in action.contacts and set(action.contacts) <= {"cube2", "table"}
    assert all(t.other in action.contacts for t in action.touches)
    data = action.to_json()
    assert data["collision"] is True and data["contacts"] == action.contacts
    assert data["failure"] == action.failure and "cube2" in data["failure"]

    spec = ExperimentSpec(runs=1)
    run = Run(seed=0, layout=layout, record=record, seconds=1.0)
    totals = to_json(spec, [run])["totals"]
    assert totals["collisions"] == 1 == sum(a["collision"] for a in to_json(spec, [run])["runs"][0]["actions"])

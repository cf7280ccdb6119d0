"""The IDTMP-style loop: a refined plan that is valid, shortest and succeeds in the simulator; motion
failures fed back to the solver; the time limit."""

import numpy as np

from dmptamp.baselines import idtmp
from dmptamp.baselines.rrt import MotionResult, RRTConnectPlanner
from dmptamp.experiments.comparison import execute
from dmptamp.task.grid_domain import domain
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import grid_problem, min_moves
from dmptamp.task.strips import validate_plan
from dmptamp.world.grid import Layout

LAYOUT = Layout()


def test_a_refined_plan_is_valid_shortest_and_collision_free_in_the_simulator():
    initial, goal = task_of_length(LAYOUT.grid, 8, 3, np.random.default_rng(7))
    result = idtmp.plan(LAYOUT, initial, goal, seed=3)
    assert result.solved and result.reason is None
    assert len(result.actions) == result.horizon == min_moves(initial, goal) == 3
    validate_plan(domain(), grid_problem(LAYOUT.grid, initial, goal), result.actions)
    assert result.task_s > 0 and result.motion_s > 0 and result.candidates == 1 and result.motion_failures == 0
    steps = [(r.action, r.pick.path, r.place.path) for r in result.plan]
    assert execute(LAYOUT, initial, steps) == [True, True, True]


class FailingPlaces:
    """RRT-Connect, except that every place from `source` to `target` fails."""

    def __init__(self, source: str, target: str) -> None:
        self.rrt = RRTConnectPlanner(LAYOUT)
        self.source, self.target = source, target
        self.failed = 0

    def pick(self, state, cell, hand, time_limit=None):
        return self.rrt.pick(state, cell, hand, time_limit)

    def place(self, state, source, target, time_limit=None):
        if (source, target) == (self.source, self.target):
            self.failed += 1
            return MotionResult("place", None, None, 0.0)
        return self.rrt.place(state, source, target, time_limit)


def test_a_motion_failure_makes_the_solver_find_another_plan():
    initial = {c: None for c in LAYOUT.grid.cells} | {"cell11": "cube1", "cell15": "cube2"}
    goal = {"cube1": "cell13"}
    planner = FailingPlaces("cell11", "cell13")
    result = idtmp.plan(LAYOUT, initial, goal, motion_planner=planner)
    assert result.solved
    assert [(a.source, a.target) for a in result.actions][0] != ("cell11", "cell13")
    assert len(result.actions) == 2 and result.actions[-1].target == "cell13"   # via another cell
    assert result.motion_failures == planner.failed >= 1
    assert result.candidates == result.motion_failures + 1


def test_the_time_limit_bounds_a_call_and_it_reports_itself_unsolved():
    initial, goal = task_of_length(LAYOUT.grid, 8, 10, np.random.default_rng(0))
    result = idtmp.plan(LAYOUT, initial, goal, settings=idtmp.IDTMPSettings(time_limit=0.3))
    assert not result.solved and result.plan == () and "time limit" in result.reason
    assert result.total_s < 0.3 + 0.2


def test_a_horizon_bound_ends_the_search():
    initial, goal = task_of_length(LAYOUT.grid, 8, 3, np.random.default_rng(1))
    result = idtmp.plan(LAYOUT, initial, goal, settings=idtmp.IDTMPSettings(max_horizon=2))
    assert not result.solved and result.horizon == 2 and "up to 2 actions" in result.reason

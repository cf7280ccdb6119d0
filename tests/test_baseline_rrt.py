"""RRT-Connect with simplification: paths from start to goal that keep their margin, reproducibly."""

import numpy as np
import pytest

from dmptamp.baselines.collision import pick_scene, place_scene
from dmptamp.baselines.rrt import RRTConnectPlanner, RRTSettings, timed_path
from dmptamp.errors import InputError
from dmptamp.sim.gripper import GripperSpec
from dmptamp.world.grid import Layout
from dmptamp.world.hands import GRASP_HEIGHT, grasp_pose

LAYOUT = Layout()
# a full middle row and column: every move from cell14 to cell16 must pass over blocks
STATE = {c: None for c in LAYOUT.grid.cells} | {
    "cell14": "cube1", "cell15": "cube2", "cell12": "cube3", "cell18": "cube4", "cell11": "cube5"}


def test_a_place_over_other_blocks_starts_up_ends_down_and_keeps_the_margin():
    planner = RRTConnectPlanner(LAYOUT, seed=1)
    result = planner.place(STATE, "cell14", "cell16")
    assert result.solved and result.seconds > 0
    start, goal = grasp_pose(LAYOUT, "cell14"), grasp_pose(LAYOUT, "cell16")
    assert np.allclose(result.path[0], start) and np.allclose(result.path[-1], goal)
    v = result.vertices
    assert np.allclose(v[1], start + [0, 0, 0.01]) and np.allclose(v[-2], goal + [0, 0, 0.01])
    scene = place_scene(LAYOUT, STATE, "cube1", GripperSpec(), GRASP_HEIGHT)
    margin = planner.settings.margin
    assert scene.clearance(v) >= margin - 1e-9
    assert result.path[:, 2].max() - 0.02 > LAYOUT.cube.H + margin   # the carried block clears cube2's top


def test_a_pick_reaches_the_grasp_pose_without_touching_anything():
    planner = RRTConnectPlanner(LAYOUT, seed=2)
    hand = grasp_pose(LAYOUT, "cell16") + [0, 0, 0.05]
    result = planner.pick(STATE, "cell12", hand)
    assert result.solved
    assert np.allclose(result.path[0], hand) and np.allclose(result.path[-1], grasp_pose(LAYOUT, "cell12"))
    scene = pick_scene(LAYOUT, STATE, GripperSpec(), GRASP_HEIGHT)
    assert scene.clearance(result.vertices) >= planner.settings.margin - 1e-9
    lowest = scene.moving[:, 0, 2].min()
    assert (result.path[:, 2] + lowest).min() > 0   # above the table


def test_the_same_seed_gives_the_same_paths():
    a = RRTConnectPlanner(LAYOUT, seed=5).place(STATE, "cell14", "cell16")
    b = RRTConnectPlanner(LAYOUT, seed=5).place(STATE, "cell14", "cell16")
    assert np.array_equal(a.path, b.path)


def test_no_path_onto_an_occupied_cell_or_from_inside_a_block():
    planner = RRTConnectPlanner(LAYOUT, seed=0)
    assert not planner.place(STATE, "cell14", "cell15").solved     # cube2 is there
    inside = grasp_pose(LAYOUT, "cell15") + [0.0, 0.03, 0.0]          # a finger in cube2
    result = planner.pick(STATE, "cell12", inside)
    assert not result.solved and result.path is None


def test_a_timed_path_starts_and_stops_at_rest_along_the_polyline():
    vertices = np.array([[0, 0, 0], [0, 0, 0.1], [0.2, 0, 0.1]], float)
    path = timed_path(vertices, 101)
    assert path.shape == (101, 3)
    assert np.allclose(path[0], vertices[0]) and np.allclose(path[-1], vertices[-1])
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert steps[0] < 0.01 * steps.max() and steps[-1] < 0.01 * steps.max()
    assert steps.sum() == pytest.approx(0.3)   # no corner cut
    assert np.allclose(timed_path(vertices[:1].repeat(2, axis=0), 5), vertices[0])


def test_settings_are_checked():
    with pytest.raises(InputError, match="resolution"):
        RRTSettings(margin=0.002, resolution=0.002)
    with pytest.raises(InputError):
        RRTSettings(time_limit=0.0)

"""The baseline's collision geometry: the same boxes as the MuJoCo scene, a validity test, clearances."""

import mujoco
import numpy as np
import pytest

from dmptamp.baselines.collision import block_bounds, pick_scene, place_scene, table_bounds
from dmptamp.sim.gripper import FINGER_BODIES, HAND_BODY, GripperSpec
from dmptamp.sim.simulation import Simulation
from dmptamp.world.grid import TABLE, Layout
from dmptamp.world.hands import GRASP_HEIGHT, grasp_pose

LAYOUT = Layout()
GRIPPER = GripperSpec()
STATE = {c: None for c in LAYOUT.grid.cells} | {"cell11": "cube1", "cell12": "cube2", "cell15": "cube3"}


def geom_bounds(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """World [lo, hi] of an axis-aligned box geom."""
    assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX
    assert np.allclose(np.abs(data.geom_xmat[geom].reshape(3, 3)), np.eye(3))
    return np.array([data.geom_xpos[geom] - model.geom_size[geom], data.geom_xpos[geom] + model.geom_size[geom]])


def test_the_open_hand_blocks_and_table_match_the_simulated_scene():
    sim = Simulation(LAYOUT, STATE)
    tcp = sim.tcp
    bodies = {sim.model.body(name).id for name in (HAND_BODY, *FINGER_BODIES)}
    hand = [geom_bounds(sim.model, sim.data, g) for g in range(sim.model.ngeom) if sim.model.geom_bodyid[g] in bodies]
    scene = pick_scene(LAYOUT, STATE, GRIPPER, GRASP_HEIGHT)
    expected = sorted(map(tuple, (scene.moving + tcp).reshape(-1, 6)))
    assert np.allclose(sorted(map(tuple, np.array(hand).reshape(-1, 6))), expected, atol=1e-4)
    for cube, cell in (("cube1", "cell11"), ("cube3", "cell15")):
        assert np.allclose(geom_bounds(sim.model, sim.data, sim.model.geom(cube).id), block_bounds(LAYOUT, cell),
                           atol=5e-4)  # the cubes have sunk ≈ 0.1 mm into the table
    assert np.allclose(geom_bounds(sim.model, sim.data, sim.model.geom(TABLE).id), table_bounds(LAYOUT))


def test_the_open_hand_straddles_the_block_to_grasp_but_not_from_the_side():
    scene = pick_scene(LAYOUT, STATE, GRIPPER, GRASP_HEIGHT)
    at = grasp_pose(LAYOUT, "cell15")
    assert scene.free(at, 0.005)
    assert not scene.free(at + [0.0, 0.03, 0.0], 0.0)   # a finger inside the block
    assert scene.free(at + [0.0, 0.0, 0.05], 0.005)      # above it
    assert not scene.free(at - [0.0, 0.0, 0.01], 0.0)    # fingertips in the table


def test_a_carried_block_rests_on_the_table_at_the_grasp_pose_and_is_free_just_above():
    scene = place_scene(LAYOUT, STATE, "cube2", GRIPPER, GRASP_HEIGHT)
    at = grasp_pose(LAYOUT, "cell12")
    assert not scene.free(at, 0.005)
    assert scene.free(at + [0.0, 0.0, 0.01], 0.005)
    assert not scene.free(grasp_pose(LAYOUT, "cell11") + [0.0, 0.0, 0.01], 0.005)   # into cube1


def test_forbidden_boxes_agree_with_a_direct_box_overlap_test():
    rng = np.random.default_rng(0)
    scene = place_scene(LAYOUT, STATE, "cube2", GRIPPER, GRASP_HEIGHT)
    margin = 0.004
    for tcp in rng.uniform([-0.1, -0.1, 0.0], [0.3, 0.4, 0.2], size=(2000, 3)):
        overlap = any(np.all(part[0] + tcp < obstacle[1] + margin) and np.all(obstacle[0] < part[1] + tcp + margin)
                      for part in scene.moving for obstacle in scene.obstacles)
        assert scene.free(tcp, margin) == (not overlap)


def test_clearances_are_the_gaps_between_boxes():
    pick = pick_scene(LAYOUT, STATE, GRIPPER, GRASP_HEIGHT)
    # open pads 0.04 m from the TCP, block faces 0.02 m: 0.02 m on either side
    assert pick.clearance(grasp_pose(LAYOUT, "cell15")[None]) == pytest.approx(0.02)
    place = place_scene(LAYOUT, STATE, "cube2", GRIPPER, GRASP_HEIGHT)
    # cube2 carried at cell12: its face 0.02 m from the centre, cube1's 0.08 m away in X
    assert place.clearance(grasp_pose(LAYOUT, "cell12")[None]) == pytest.approx(0.06)
    # a straight move from cell12 to cell11 at the grasp height runs into cube1; densified, not just the ends
    path = np.array([grasp_pose(LAYOUT, "cell12"), grasp_pose(LAYOUT, "cell12") + [-0.2, 0.0, 0.0]])
    assert place.clearance(path) == 0.0

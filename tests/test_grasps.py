"""Two grasp yaws (thesis ch. 4): turned boxes, neighbour requirements from each hand's geometry, the
planner that knows them, and the grounder that chooses a yaw from the observed surroundings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmptamp.errors import GraspError, InvalidPlanError, NoPlanError
from dmptamp.grounding import Grounder, block_boxes
from dmptamp.task.rearrangement import check_grasps, check_plan, plan_task
from dmptamp.task.sas import binding
from dmptamp.task.strips import Action
from dmptamp.world.grasps import (
    grasp_rules,
    nearest_turn,
    needs,
    overlap_matrix,
    path_overlaps,
    square_offset,
    start_grasp,
    turned,
    turning_parts,
    yaw_profile,
)
from dmptamp.world.grid import CubeSize, GridSpec, Layout, cell_noise, cube_cells
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.jaw_hand import PandaGeometry
from dmptamp.world.obstacles import Box

CUBE = CubeSize()
MARGIN = 0.003
BOX = Box((0.03, -0.01), (0.02, 0.005), -0.01, 0.1)
HANDS = [GripperGeometry(), PandaGeometry()]


def corners(box: Box, yaw: float) -> np.ndarray:
    """The four footprint corners of `box` turned by `yaw` degrees about the origin (exact)."""
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    pts = np.array([[box.centre[0] + sx * box.half[0], box.centre[1] + sy * box.half[1]]
                     for sx in (-1, 1) for sy in (-1, 1)])
    return pts @ np.array([[c, s], [-s, c]])


def inside(points: np.ndarray, box: Box, tol: float = 1e-12) -> bool:
    return bool((np.abs(points - box.centre) <= np.array(box.half) + tol).all())


@pytest.mark.parametrize("yaw", [0.0, 90.0, -90.0, 180.0])
def test_quarter_turns_are_exact(yaw):
    bound = turned(BOX, yaw)
    pts = corners(BOX, yaw)
    assert np.allclose([pts.min(axis=0), pts.max(axis=0)],
                       [np.subtract(bound.centre, bound.half), np.add(bound.centre, bound.half)], atol=1e-15)


@pytest.mark.parametrize("yaw", [17.0, 45.0, -63.0, 120.0])
def test_a_turned_box_is_bounded_tightly(yaw):
    bound, pts = turned(BOX, yaw), corners(BOX, yaw)
    assert inside(pts, bound)
    assert np.allclose(pts.max(axis=0) - pts.min(axis=0), 2 * np.array(bound.half))   # tight, not just inside


def test_the_turning_bound_holds_the_part_at_every_angle_between():
    bound = turning_parts([BOX], 10.0, -80.0)[0]
    for yaw in np.linspace(10.0, -80.0, 901):
        assert inside(corners(BOX, yaw), bound, tol=0.0), yaw


def test_yaws_wrap_to_the_nearest_turn_and_square_offsets():
    assert nearest_turn(90.0, 0.0) in (90.0, -90.0)
    assert nearest_turn(90.0, 60.0) == 90.0 and nearest_turn(-90.0, 60.0) == 90.0
    assert nearest_turn(0.0, 170.0) == 0.0          # never beyond ±135°
    assert square_offset(30.0) == 30.0 and square_offset(60.0) == -30.0 and square_offset(-95.0) == -5.0


def test_the_yaw_turns_only_in_the_middle_of_a_move():
    start, goal = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.0, 0.02])
    positions = np.linspace(start, goal, 101)
    yaws = yaw_profile(positions, start, goal, 0.0, 90.0)
    along = positions[:, 0] / 0.2
    assert (yaws[along <= 0.3] == 0.0).all() and (yaws[along >= 0.7] == 90.0).all()
    assert (np.diff(yaws) >= 0).all() and 0 < yaws[50] < 90


@pytest.mark.parametrize("hand", HANDS, ids=lambda h: h.name)
def test_neighbour_requirements_follow_the_hands_geometry(hand):
    h = hand.grasp_height(CUBE)
    free = GridSpec()
    assert needs(hand, free, CUBE, h, 0.0, margin=MARGIN) == () == needs(hand, free, CUBE, h, 90.0, margin=MARGIN)
    dense_y = GridSpec(v_x=0.10, v_y=0.065)
    assert needs(hand, dense_y, CUBE, h, 0.0, margin=MARGIN) == ((-1, 0), (1, 0))   # the jaw axis: Y
    assert needs(hand, dense_y, CUBE, h, 90.0, margin=MARGIN) == ()
    dense = GridSpec(v_x=0.065, v_y=0.065)
    assert needs(hand, dense, CUBE, h, 90.0, margin=MARGIN) == ((0, -1), (0, 1))   # the jaw axis: X
    # the boundary: the open fingers' outer faces against a neighbour's near face (margin included)
    low = [p for p in hand.parts(None, h) if h + p.bottom < CUBE.H]
    edges = [max(sign * p.centre[1] + p.half[1] for p in low) + CUBE.L / 2 + MARGIN for sign in (1, -1)]
    assert needs(hand, GridSpec(v_y=max(edges) + 1e-4), CUBE, h, 0.0, margin=MARGIN) == ()
    assert needs(hand, GridSpec(v_y=min(edges) - 1e-4), CUBE, h, 0.0, margin=MARGIN) == ((-1, 0), (1, 0))


def test_rules_that_a_free_yaw_satisfies_do_not_bind_the_planner():
    hand = GripperGeometry()
    assert binding(grasp_rules(hand, GridSpec(v_x=0.10, v_y=0.065), CUBE, 0.02, margin=MARGIN)) is None
    dense = grasp_rules(hand, GridSpec(v_x=0.065, v_y=0.065), CUBE, 0.02, margin=MARGIN)
    assert binding(dense) is dense
    assert binding(grasp_rules(hand, GridSpec(v_x=0.065, v_y=0.065), CUBE, 0.02, margin=MARGIN, mode="fixed")) \
        is not None


# -- the planner ---------------------------------------------------------------------------------

DENSE = GridSpec(v_x=0.065, v_y=0.065)
RULES = grasp_rules(GripperGeometry(), DENSE, CUBE, 0.02, margin=MARGIN)
#  cell11 cell12 cell13          .    cube2   .
#  cell14 cell15 cell16   =    cube3  cube4   .
#  cell17 cell18 cell19          .      .     .
INITIAL = {"cell11": None, "cell12": "cube2", "cell13": None, "cell14": "cube3", "cell15": "cube4",
           "cell16": None, "cell17": None, "cell18": None, "cell19": None}
GOAL = {"cube4": "cell19"}


def test_the_planner_makes_room_where_a_grasp_needs_it():
    # cube4 on cell15 has neighbours on both axes: a plain plan moves it at once, which no yaw allows
    plain = plan_task(DENSE, INITIAL, GOAL).actions
    assert len(plain) == 1
    with pytest.raises(InvalidPlanError, match="cannot be grasped"):
        check_grasps(RULES, INITIAL, plain)
    planned = plan_task(DENSE, INITIAL, GOAL, rules=RULES).actions
    assert len(planned) == 2 and planned[-1].cube == "cube4"
    check_plan(DENSE, INITIAL, GOAL, planned)
    check_grasps(RULES, INITIAL, planned)


def test_a_task_no_grasp_allows_is_unsolvable_with_the_reason():
    # with cube1 on cell11 as well, every cube has a neighbour on both of its axes: a deadlock
    with pytest.raises(NoPlanError, match="yaw 0° needs"):
        plan_task(DENSE, INITIAL | {"cell11": "cube1"}, GOAL, rules=RULES)
    assert len(plan_task(DENSE, INITIAL | {"cell11": "cube1"}, GOAL).actions) == 1   # without the rules: one move


@pytest.mark.parametrize("encoding", ["split", "pickplace"])
def test_both_encodings_know_the_grasps(encoding):
    planned = plan_task(DENSE, INITIAL, GOAL, rules=RULES, encoding=encoding).actions
    check_grasps(RULES, INITIAL, planned)
    assert len(planned) == 2


# -- grounding -----------------------------------------------------------------------------------

def dense_grounder(policy, grasp):
    return Grounder(policy, Layout(grid=GridSpec(v_x=0.10, v_y=0.065)), grasp=grasp, rng=np.random.default_rng(0))


def blocks_of(layout, state):
    return {c: layout.xy(cell) for c, cell in cube_cells(state).items()}


STATE = {"cell11": "cube1", "cell12": "cube2", "cell13": "cube3", "cell14": "cube4", "cell15": None,
         "cell16": "cube6", "cell17": "cube7", "cell18": "cube8", "cell19": None}
PICK = Action("pickplace", ("cell12", "cell19", "cube2"))    # cell12's neighbour along Y (cell15) is free


def test_fixed_grasps_refuse_what_their_neighbours_block(reduced_policy):
    grounder = dense_grounder(reduced_policy, "fixed")
    with pytest.raises(GraspError, match="yaw 0°: the open hand would touch cube6"):   # cube6 beside cell19
        grounder.ground(PICK, blocks_of(grounder.layout, STATE), np.array([*grounder.layout.xy("cell15"), 0.02]))


def test_auto_grasps_turn_the_jaws_where_the_neighbours_leave_room(reduced_policy):
    grounder = dense_grounder(reduced_policy, "auto")
    blocks = blocks_of(grounder.layout, STATE)
    # the hand stands open over cell15 with its jaws along X (along Y they would touch cube2 and cube8)
    grounded = grounder.ground(PICK, blocks, np.array([*grounder.layout.xy("cell15"), 0.02]), hand_yaw=90.0)
    assert grounded.pick.yaw_end == 90.0 and grounded.place.yaw_end == 90.0 and grounded.pick.yaw_start == 90.0
    assert_clear_at_every_waypoint(grounder, grounded, blocks)


def test_a_turned_block_is_grasped_at_its_own_yaw_and_placed_square(reduced_policy):
    grounder = Grounder(reduced_policy, Layout(), rng=np.random.default_rng(0))
    state = {c: None for c in grounder.layout.grid.cells} | {"cell11": "cube1", "cell15": "cube2"}
    action = Action("pickplace", ("cell11", "cell13", "cube1"))
    blocks = blocks_of(grounder.layout, state)
    grounded = grounder.ground(action, blocks, np.array([*grounder.layout.xy("cell12"), 0.02]),
                               block_yaws={"cube1": 25.0, "cube2": 0.0})
    assert square_offset(grounded.pick.yaw_end) == pytest.approx(25.0)
    assert square_offset(grounded.place.yaw_end) == pytest.approx(0.0)
    assert_clear_at_every_waypoint(grounder, grounded, blocks, {"cube1": 25.0})


def assert_clear_at_every_waypoint(grounder, grounded, blocks, yaws=None):
    """Each waypoint's hand, turned by that waypoint's yaw (its bound), clears every other block."""
    boxes = block_boxes(blocks, grounder.layout.cube, grounder.cfg.footprint_margin, yaws)
    for motion, parts, obstacles in ((grounded.pick, grounder.open_hand, list(boxes.values())),
                                     (grounded.place, grounder.loaded_hand,
                                      [b for n, b in boxes.items() if n != grounded.action.cube])):
        for point, yaw in zip(motion.positions, motion.yaws, strict=True):
            for part in (turned(p, float(yaw)) for p in parts):
                for block in obstacles:
                    apart = any(abs(point[i] + part.centre[i] - block.centre[i]) >= part.half[i] + block.half[i]
                                for i in (0, 1))
                    assert apart or point[2] + part.bottom >= block.top, (motion.kind, point, yaw)


def test_the_hand_starts_where_its_open_jaws_are_clear():
    dense = Layout(grid=GridSpec(v_x=0.065, v_y=0.065))
    hand = GripperGeometry()
    state = {c: None for c in dense.grid.cells} | {"cell11": "cube1", "cell13": "cube3", "cell15": "cube5",
                                                    "cell17": "cube7", "cell19": "cube9"}
    pose, yaw = start_grasp(hand, dense, state, 0.02)
    assert tuple(pose[:2]) not in [tuple(dense.xy(c)) for c in ("cell12",)] or yaw == 90.0
    # cell12 (the first free cell) has cube1 and cube3 beside it along X, cube5 below along Y: no yaw fits
    assert not np.allclose(pose[:2], dense.xy("cell12"))
    default = Layout()
    pose, yaw = start_grasp(hand, default, state, 0.02)
    assert np.allclose(pose[:2], default.xy("cell12")) and yaw == 0.0   # the thesis' start


def test_a_regrasp_in_another_yaw_turns_the_open_hand_in_place_when_its_ring_is_clear(reduced_policy):
    """The planner may place a cube with the jaws along X and pick it again along Y (a regrasp): the pick is
    then a turn in place over the block, allowed when no other block reaches into the fingers' ring."""
    grounder = Grounder(reduced_policy, Layout(grid=DENSE), rng=np.random.default_rng(0))
    layout = grounder.layout
    # cube1 goes down to cell14, whose neighbour along X (cube5 on cell15) rules out the jaws along X
    blocks = {"cube1": layout.xy("cell11"), "cube5": layout.xy("cell15")}   # cube5: diagonal to cell11
    over_cube1 = np.array([*layout.xy("cell11"), 0.02])
    action = Action("pickplace", ("cell11", "cell14", "cube1"))
    grounded = grounder.ground(action, blocks, over_cube1, hand_yaw=90.0)
    pick = grounded.pick
    assert pick.kind == "turn" and np.allclose(pick.positions, over_cube1)
    assert (pick.yaw_start, pick.yaw_end) == (90.0, 0.0) and grounded.place.yaw_end == 0.0
    assert pick.yaws[0] == 90.0 and pick.yaws[-1] == 0.0 and (np.diff(pick.yaws) <= 0).all()
    # a block within the fingers' reach (51 mm) on the diagonal, clear of them at 0° and 90° alike
    ringed = blocks | {"cube7": layout.xy("cell11") + [0.05, 0.05]}
    with pytest.raises(GraspError, match="cannot turn in place"):
        grounder.ground(action, ringed, over_cube1, hand_yaw=90.0)
    assert grounder.ground(action, ringed, over_cube1, hand_yaw=0.0).pick.kind == "turn"   # no turn: it stays


def test_parts_above_a_block_need_nothing_of_its_neighbours():
    """The Panda's palm, 0.205 m wide along the jaw axis, passes over the neighbours of small tall blocks
    (Table 3.4's range): heights are compared in the table's frame, the parts lifted by the grasp height."""
    hand, grid = PandaGeometry(), GridSpec()
    cube = CubeSize(0.028, 0.082)
    height = hand.grasp_height(cube)
    assert needs(hand, grid, cube, height, 0.0, margin=MARGIN, noise=cell_noise(grid, cube)) == ()
    # at v_Y = 0.11 m the palm reaches over the neighbours along Y, the fingers do not: only blocks as tall
    # as the palm's bottom above the table matter
    near = GridSpec(v_y=0.11)
    assert needs(hand, near, cube, height, 0.0, margin=MARGIN) == ()
    tall = CubeSize(0.028, height + hand.palm.bottom + 0.001)
    assert needs(hand, near, tall, height, 0.0, margin=MARGIN) == ((-1, 0), (1, 0))


def test_path_overlaps_is_the_overlap_matrix_at_every_waypoint():
    rng = np.random.default_rng(5)
    parts = GripperGeometry().parts(CubeSize(), 0.02)
    blocks = list(block_boxes({"a": np.array([0.0, 0.0]), "b": np.array([0.1, 0.15])}, CubeSize(), 0.003).values())
    path = rng.uniform([-0.1, -0.1, -0.05], [0.2, 0.25, 0.2], (2000, 3))
    expected = [bool(overlap_matrix(parts, blocks, tcp).any()) for tcp in path]
    assert path_overlaps(parts, blocks, path).tolist() == expected and 100 < sum(expected) < 1900
    assert not path_overlaps(parts, [], path).any() and path_overlaps([], blocks, path).shape == (2000,)

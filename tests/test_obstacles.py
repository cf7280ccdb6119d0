"""The obstacle description of §3.1 on hand-made scenes."""

import numpy as np
import pytest

from dmptamp.grounding import block_boxes
from dmptamp.world.grid import CubeSize
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.obstacles import Box, borders_for, describe, penetration, sweep_interval, sweeps

CUBE = CubeSize(0.04, 0.04)
LOADED = GripperGeometry().parts(CUBE, 0.02)
OPEN = GripperGeometry().parts(None, 0.02)
Y0 = np.array([0.0, 0.0, 0.02])


def scene(goal, blocks, parts=LOADED, size=CUBE):
    boxes = list(block_boxes({f"b{i}": np.array(p) for i, p in enumerate(blocks)}, size, 0.0).values())
    g = np.array([*goal, 0.02])
    return describe(Y0, g, sweeps(Y0, g, parts, boxes), 20, clearance=0.1, margin=0.005)


def test_nothing_in_the_way_gives_the_clearance_alone():
    o = scene((0.3, 0.0), [(0.15, 0.15), (0.0, -0.15)])
    assert o.pair is None and o.r_L is None and o.r_c == pytest.approx(0.1)


def test_one_obstacle_in_the_middle_gives_the_flattest_pair():
    o = scene((0.3, 0.0), [(0.15, 0.0)])
    # carried cube (±0.02) + block (±0.02): s ∈ [0.11, 0.19]; areas of 0.3/21 m: borders 7 … 14
    assert o.pair == (7, 14)
    assert o.r_L == pytest.approx(0.4)
    # the carried block's bottom hangs 0.02 below the TCP: H = Ĥ + margin = 0.045 over l = 0.3
    assert o.height == pytest.approx(0.045)
    assert o.r_c == pytest.approx(0.045 / 0.3 + 0.1)


def test_an_obstacle_near_the_start_or_the_goal_gives_a_steep_pair():
    near_start = scene((0.3, 0.0), [(0.06, 0.0)])
    near_goal = scene((0.3, 0.0), [(0.24, 0.0)])
    assert near_start.pair == near_goal.pair
    assert near_start.pair[0] <= 2 and near_start.r_L >= 0.9


def test_two_obstacles_take_the_border_closest_to_an_end():
    one = scene((0.4, 0.0), [(0.2, 0.0)])
    two = scene((0.4, 0.0), [(0.2, 0.0), (0.1, 0.0)])
    assert two.pair[0] < one.pair[0] and two.r_L > one.r_L
    assert len(two.blocked) >= 2


def test_a_tall_obstacle_needs_a_higher_trajectory():
    tall = CubeSize(0.04, 0.112)
    low = scene((0.3, 0.0), [(0.15, 0.0)])
    high = scene((0.3, 0.0), [(0.15, 0.0)], size=tall)
    assert high.pair == low.pair
    assert high.height == pytest.approx(0.112 + 0.005)
    assert high.r_c > low.r_c


def test_open_jaws_straddle_blocks_when_moving_along_x_but_not_along_y():
    # a pick from a released block at y0 to a block at g: along X the open fingers slide past both
    along_x = scene((0.1, 0.0), [(0.0, 0.0), (0.1, 0.0)], parts=OPEN)
    along_y = scene((0.0, 0.15), [(0.0, 0.0), (0.0, 0.15)], parts=OPEN)
    assert along_x.pair is None
    assert along_y.pair is not None and along_y.pair[0] <= 2
    # fingertips hang 0.012 below the TCP at 0.02: H = 0.04 + 0.012 + 0.005 − 0.02
    assert along_y.height == pytest.approx(0.037)


def test_sweep_interval_is_exact_for_axis_aligned_boxes():
    part = Box((0.0, 0.0), (0.01, 0.01), 0.0, 1.0)
    block = Box((0.1, 0.0), (0.02, 0.02), 0.0, 1.0)
    assert sweep_interval(part, block, np.zeros(3), np.array([1.0, 0.0, 0.0])) == pytest.approx((0.07, 0.13))
    assert sweep_interval(part, block, np.array([0.0, 0.05, 0.0]), np.array([1.0, 0.0, 0.0])) is None


def test_borders_cover_the_interval_symmetrically():
    step = 0.21 / 21
    assert borders_for([(7.5 * step, 12.5 * step)], 0.21, 20) == (7, 14)
    assert borders_for([(0.0, 0.5 * step)], 0.21, 20) == (1, 20)


def test_penetration_measures_how_deep_a_path_dips_into_a_block():
    boxes = list(block_boxes({"b": np.array([0.15, 0.0])}, CUBE, 0.0).values())
    g = np.array([0.3, 0.0, 0.02])
    sw = sweeps(Y0, g, LOADED, boxes)
    s = np.linspace(0, 0.3, 101)
    high = np.column_stack([s, np.zeros_like(s), 0.02 + 0.08 * np.sin(np.pi * s / 0.3)])
    low = high.copy()
    low[:, 2] = 0.02 + 0.03 * np.sin(np.pi * s / 0.3)
    assert penetration(high, Y0, g, sw) == 0.0
    inside = (s > 0.11) & (s < 0.19)                       # where the carried cube is over the block
    expected = 0.04 - (low[inside, 2] - 0.02).min()          # block top − lowest carried-cube bottom
    assert penetration(low, Y0, g, sw) == pytest.approx(expected)


def penetration_reference(path, start, goal, swept):
    """`penetration` as a plain loop over the sweeps (the vectorised one must give the same float)."""
    d = np.asarray(goal, float) - np.asarray(start, float)
    along = (path[:, :2] - start[:2]) @ (d[:2] / np.hypot(d[0], d[1]))
    depth = 0.0
    for sw in swept:
        for s, z in zip(along, path[:, 2], strict=True):
            bottom = z + sw.part.bottom
            if sw.s_a < s < sw.s_b and bottom < sw.block.top and z + sw.part.top > sw.block.bottom:
                depth = max(depth, sw.block.top - bottom)
    return depth


def test_penetration_is_its_plain_loop_exactly():
    rng = np.random.default_rng(5)
    for _ in range(40):
        blocks = rng.uniform(-0.05, 0.35, (4, 2))
        boxes = list(block_boxes({f"b{i}": b for i, b in enumerate(blocks)}, CUBE, 0.0).values())
        g = np.array([*rng.uniform(0.2, 0.3, 2), 0.02])
        sw = sweeps(Y0, g, LOADED if rng.random() < 0.5 else OPEN, boxes)
        s = np.linspace(0, 1, 51)[:, None]
        path = Y0 + s * (g - Y0) + np.array([0, 0, 1]) * rng.uniform(0, 0.06) * np.sin(np.pi * s)
        assert penetration(path, Y0, g, sw) == penetration_reference(path, Y0, g, sw)
        path[len(path) // 3, 2] = np.nan   # a NaN waypoint: the others are measured all the same
        assert penetration(path, Y0, g, sw) == penetration_reference(path, Y0, g, sw)
    assert penetration(np.empty((0, 3)), Y0, g, sw) == 0.0


def test_sweeps_are_sweep_interval_pair_by_pair_exactly():
    rng = np.random.default_rng(6)
    for _ in range(40):
        boxes = list(block_boxes({f"b{i}": b for i, b in enumerate(rng.uniform(-0.2, 0.2, (5, 2)))}, CUBE,
                                 0.0).values())
        axis = rng.integers(3)   # along X only, along Y only, or both
        g = np.array([*(rng.uniform(-0.3, 0.3, 2) * (np.arange(2) != axis)), 0.02])
        u = (g - Y0) / np.hypot(*(g - Y0)[:2])
        expected = [(p, b, *iv) for b in boxes for p in OPEN if (iv := sweep_interval(p, b, Y0, u)) is not None]
        assert [(sw.part, sw.block, sw.s_a, sw.s_b) for sw in sweeps(Y0, g, OPEN, boxes)] == expected


def test_continuous_steepness_is_no_steeper_than_the_obstacle_needs():
    boxes = list(block_boxes({"b": np.array([0.15, 0.0])}, CUBE, 0.0).values())
    g = np.array([0.3, 0.0, 0.02])
    sw = sweeps(Y0, g, LOADED, boxes)
    discrete = describe(Y0, g, sw, 20, clearance=0.1, margin=0.005)
    continuous = describe(Y0, g, sw, 20, clearance=0.1, margin=0.005, continuous=True)
    step = 0.3 / 21
    assert continuous.pair[0] == pytest.approx(0.11 / step)     # the blocked span starts at s = 0.11
    assert continuous.r_L < discrete.r_L and continuous.r_c == discrete.r_c
    wide = borders_for([(0.0, 0.3)], 0.3, 20, continuous=True)
    narrow = borders_for([(0.15, 0.15)], 0.3, 20, continuous=True)
    assert wide == (1.0, 20.0) and narrow == (10.0, 11.0)      # clamped to r_L ∈ [0.1, 1]


def test_the_sweeps_ends_are_numpy_s_maximum_and_minimum_signed_zeros_and_nan_alike():
    """`sweeps` takes its intervals' ends on Python floats as `np.maximum` and `np.minimum` take them (the array code
    before it): the same floats, down to the sign of a zero, in the JSON that the same seed gives."""
    import itertools
    import math
    import struct

    from dmptamp.world.obstacles import _larger, _smaller

    special = [0.0, -0.0, 1.5, -1.5, math.inf, -math.inf, math.nan, 1e-300]
    for a, b in itertools.product(special, repeat=2):
        for ours, theirs in ((_larger, np.maximum), (_smaller, np.minimum)):
            assert struct.pack("<d", ours(a, b)) == struct.pack("<d", float(theirs(np.array([a]), np.array([b]))[0]))

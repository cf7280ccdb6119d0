"""Trapezoid paths: up, across, down, stopping at the corners."""

import numpy as np
import pytest

from dmptamp.errors import InputError
from dmptamp.motion.dmp import minimum_jerk_profile
from dmptamp.sim.paths import trapezoid_path, trapezoid_pickplace


def test_minimum_jerk_runs_from_0_to_1_monotonically():
    s = minimum_jerk_profile(50)
    assert s[0] == 0 and s[-1] == pytest.approx(1) and np.all(np.diff(s) > 0)


def test_trapezoid_goes_up_across_and_down():
    start, goal = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.15, 0.02])
    path = trapezoid_path(start, goal, 0.1, n=120)
    assert path.shape == (120, 3)
    np.testing.assert_allclose(path[0], start)
    np.testing.assert_allclose(path[-1], goal)
    assert path[:, 2].max() == pytest.approx(0.1)
    # wherever the path is off the start and goal columns, it is at the top
    away = ((np.linalg.norm(path[:, :2] - start[:2], axis=1) > 1e-9)
            & (np.linalg.norm(path[:, :2] - goal[:2], axis=1) > 1e-9))
    np.testing.assert_allclose(path[away, 2], 0.1)


def test_trapezoid_stops_at_its_corners():
    path = trapezoid_path(np.zeros(3), np.array([0.3, 0.0, 0.0]), 0.1, n=200)
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    corner = np.argmin(np.linalg.norm(path - [0, 0, 0.1], axis=1))
    assert step[corner - 1] < 0.05 * step.max() and step[corner] < 0.05 * step.max()


def test_trapezoid_below_its_end_points_is_refused():
    with pytest.raises(InputError):
        trapezoid_path(np.array([0, 0, 0.05]), np.zeros(3), 0.02)


def test_pickplace_paths_clear_blocks_with_the_carried_block():
    hand, source, target = np.array([0, 0, 0.02]), np.array([0.1, 0, 0.02]), np.array([0.2, 0, 0.02])
    pick, place = trapezoid_pickplace(hand, source, target, block_height=0.08, grasp_height=0.02, clearance=0.01)
    assert pick[:, 2].max() == pytest.approx(0.09)
    assert place[:, 2].max() == pytest.approx(0.11)
    np.testing.assert_allclose(place[0], pick[-1])

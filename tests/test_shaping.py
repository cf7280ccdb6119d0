import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config
from dmptamp.motion.dmp import DMP, Y, Z
from dmptamp.motion.shaping import (
    ObservationPoints,
    border_position,
    heights,
    library_pairs,
    optimize_shapes,
    pair_for_steepness,
    precision_cost,
    scope_cost,
    steepness,
    trajectory_height,
)

L = 0.15


def polyline(*points):
    """A trajectory through the given (x, z) corners, 60 time steps per segment."""
    pts = np.array(points, float)
    n = 1 + 60 * (len(pts) - 1)
    seg = np.linspace(0, len(pts) - 1, n)
    x = np.interp(seg, np.arange(len(pts)), pts[:, 0])
    z = np.interp(seg, np.arange(len(pts)), pts[:, 1])
    return np.stack([x, np.zeros(n), z], axis=-1)


def test_borders_and_steepness_follow_eq_3_1_and_3_3():
    assert border_position(8, 20, L) == pytest.approx(L * 8 / 21)
    pairs = library_pairs(20)
    assert pairs[0] == (1, 20) and pairs[-1] == (10, 11) and len(pairs) == 10
    assert [steepness(p, 20) for p in pairs] == pytest.approx([1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1])
    for p in pairs:
        assert pair_for_steepness(steepness(p, 20), 20) == p
    assert pair_for_steepness(0.45, 20) == pytest.approx((6.5, 14.5))


def test_height_at_a_single_crossing_is_interpolated():
    traj = polyline((0, 0), (0.05, 0.1), (0.15, 0.1))
    z = heights(traj, np.array([0.025, 0.1]), np.array([Z, Z]), np.ones(2))
    assert z == pytest.approx([0.05, 0.1], abs=1e-9)


def test_worst_crossing_counts_when_x_goes_back():
    # forward to 0.1 high, back to 0.05 low, forward again: X = 0.07 is crossed three times
    traj = polyline((0, 0), (0.1, 0.2), (0.05, 0.01), (0.15, 0.0))
    z = heights(traj, np.array([0.07]), np.array([Z]), np.ones(1))
    assert z[0] < 0.02


def test_weights_normalise_heights_eq_2_8():
    traj = polyline((0, 0), (0.05, 0.1), (0.1, -0.05), (0.15, 0.0))
    z = heights(traj, np.array([0.05, 0.1]), np.array([Z, Z]), np.array([1.0, -0.5]))
    assert z == pytest.approx([0.1, 0.1])
    assert trajectory_height(traj, ObservationPoints(np.array([0.05, 0.1]), np.array([Z, Z]), np.array([1.0, -0.5]))) \
        == pytest.approx(0.1)


def test_a_point_never_reached_is_measured_at_the_closest_approach():
    traj = polyline((0, 0), (0.1, 0.08))
    z = heights(traj, np.array([0.12]), np.array([Z]), np.ones(1))
    assert z[0] == pytest.approx(0.08)


def test_scope_cost_counts_excursions_beyond_the_margin_eq_3_2():
    inside = polyline((0, 0), (-0.009, 0.05), (0.159, 0.05), (0.15, 0))
    assert scope_cost(inside, L, 0.01) == 0.0
    behind = np.zeros((3, 3))
    behind[:, 0] = [-0.03, 0.0, 0.18]
    assert scope_cost(behind, L, 0.01) == pytest.approx(0.02 + 0.02)


def test_precision_cost_is_the_goal_distance_eq_2_10():
    traj = polyline((0, 0), (0.15, 0.003))
    assert precision_cost(traj, np.array([L, 0, 0])) == pytest.approx(0.003)


def test_batched_heights_broadcast_points_per_optimization():
    a = polyline((0, 0), (0.05, 0.1), (0.15, 0.1))
    batch = np.stack([np.stack([a, a * [1, 1, 2]])] * 2)      # (M=2, K=2, T+1, 3)
    x = np.array([[0.025], [0.1]])[:, None, :]                # (M, 1, P)
    z = heights(batch, x, np.array([Z]), np.ones((2, 1, 1)))
    assert z[:, :, 0] == pytest.approx(np.array([[0.05, 0.1], [0.1, 0.2]]))


def test_three_dimensional_shape_of_fig_2_4_converges():
    cfg = Config()
    cfg = dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, rc_star=0.3),
                              pi2=dataclasses.replace(cfg.pi2, max_iterations=8000))
    dmp = DMP()
    x = np.tile([0.03, 0.06, 0.12, 0.04, 0.13], (2, 1))
    w = np.tile([-0.5, 1.0, -0.3, 1.0, 1.0], (2, 1))
    axis = np.array([Z, Z, Z, Y, Y])
    runs = optimize_shapes(dmp, cfg, x, axis, w, np.random.default_rng(0), np.array([True, True, True]))
    assert all(r.converged for r in runs)
    for r in runs:
        traj = dmp.rollout(r.thetas[-1])
        z = heights(traj, x[0], axis, w[0])
        assert (z >= 0.3 * L - 1e-9).all()                   # every weighted height reached r_c*
        assert precision_cost(traj, dmp.demo_goal) < 0.01


def test_continuous_library_spreads_steepness_over_the_range():
    from dmptamp.config import ShapingConfig
    from dmptamp.motion.shaping import library_jobs

    jobs = library_jobs(ShapingConfig(continuous=7))
    r_l = [steepness(pair, 20) for pair, _ in jobs]
    assert r_l == pytest.approx(np.linspace(0.1, 1.0, 7))
    assert len(library_jobs(ShapingConfig())) == 100

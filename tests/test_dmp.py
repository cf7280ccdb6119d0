import numpy as np
import pytest

from dmptamp.config import DMPConfig
from dmptamp.errors import InputError
from dmptamp.motion.dmp import DMP, Placement, basis_matrix, euler_rollout, minimum_jerk


def test_basis_functions_are_normalised_gaussians():
    cfg = DMPConfig()
    phi = basis_matrix(cfg)
    assert phi.shape == (cfg.n_steps + 1, cfg.n_basis)
    assert np.allclose(phi.sum(axis=1), 1.0)
    assert (phi > 0).all()
    # each basis function peaks at its centre: the first at s = 0, the last at s = 1
    assert phi[:, 0].argmax() == 0 and phi[:, -1].argmax() == cfg.n_steps
    peaks = phi.argmax(axis=0)
    assert (np.diff(peaks) > 0).all()


def test_fit_reproduces_the_demonstration():
    dmp = DMP()
    demo = minimum_jerk(dmp.cfg, dmp.demo_start, dmp.demo_goal)
    traj = dmp.rollout(dmp.theta_demo)
    assert np.abs(traj - demo).max() < 2e-4 * dmp.cfg.demo_length
    assert np.allclose(traj[-1], dmp.demo_goal, atol=2e-5)
    assert np.allclose(dmp.theta_demo[:, 1:], 0.0)  # a move along X needs no force in Y or Z


def test_affine_rollout_equals_euler_loop():
    dmp = DMP()
    rng = np.random.default_rng(3)
    thetas = dmp.theta_demo + rng.normal(0, 2.0, (5, dmp.cfg.n_basis, 3))
    batch = dmp.rollout(thetas)
    assert batch.shape == (5, dmp.cfg.n_steps + 1, 3)
    for theta, traj in zip(thetas, batch, strict=True):
        ref = euler_rollout(dmp.cfg, theta, dmp.demo_start, dmp.demo_goal)
        assert np.abs(ref - traj).max() < 1e-10


def test_without_forcing_the_system_is_critically_damped():
    cfg = DMPConfig()
    traj = euler_rollout(cfg, np.zeros((cfg.n_basis, 1)), np.zeros(1), np.ones(1))
    assert (np.diff(traj[:, 0]) >= -1e-15).all()      # no overshoot, no oscillation
    assert 0.9 < traj[-1, 0] <= 1.0


@pytest.mark.parametrize("goal", [(0.3, 0.2, 0.0), (-0.1, 0.05, 0.0), (0.0, -0.25, 0.0), (0.2, 0.1, 0.05)])
def test_roto_dilatation_maps_the_primitive_exactly(goal):
    dmp = DMP()
    rng = np.random.default_rng(0)
    theta = dmp.theta_demo + rng.normal(0, 1.0, dmp.theta_demo.shape)
    y0 = np.array([0.05, -0.02, 0.02])
    g = y0 + np.array(goal)
    world = dmp.rollout_between(theta, y0, g)
    place = Placement.between(y0, g, dmp.cfg.demo_length)
    # the mapped trajectory is the DMP with transformed weights θ = s R θ_D, integrated directly
    direct = euler_rollout(dmp.cfg, place.apply_theta(theta), y0, g)
    assert np.abs(world - direct).max() < 1e-10
    assert np.allclose(world[0], y0)
    demo = dmp.rollout_between(dmp.theta_demo, y0, g)
    assert np.linalg.norm(demo[-1] - g) < 2e-4 * np.linalg.norm(g - y0)
    # heights scale with the move length: the ratio r_c is kept (eq. 2.12)
    canonical = dmp.rollout(theta)
    if goal[2] == 0.0:
        up = (world[:, 2] - y0[2]) / np.linalg.norm(g - y0)
        assert np.allclose(up, canonical[:, 2] / dmp.cfg.demo_length, atol=1e-12)


def test_rotation_is_proper_and_keeps_up_up():
    place = Placement.between(np.zeros(3), np.array([0.0, 0.2, 0.0]), 0.15)
    r = place.rotation
    assert np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    assert np.allclose(r[:, 2], [0, 0, 1])
    assert np.isclose(place.scale, 0.2 / 0.15)


@pytest.mark.parametrize("goal", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (np.nan, 0.0, 0.0)])
def test_degenerate_moves_are_refused(goal):
    with pytest.raises(InputError):
        Placement.between(np.zeros(3), np.array(goal), 0.15)

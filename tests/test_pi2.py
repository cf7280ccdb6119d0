import numpy as np

from dmptamp.config import PI2Config
from dmptamp.motion import pi2


def test_weights_follow_eq_2_5():
    costs = np.array([[1.0, 2.0, 3.0]])
    w = pi2.weights(costs, gamma=10.0)
    assert np.allclose(w, np.exp(-10 * np.array([0.0, 0.5, 1.0])))
    assert np.allclose(pi2.weights(np.ones((1, 4)), 10.0), 1.0)  # equal costs: equal weights


def test_update_is_the_weighted_mean():
    samples = np.arange(2 * 3 * 1 * 1, dtype=float).reshape(2, 3, 1, 1)
    costs = np.array([[0.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    new = pi2.update(samples, costs, 10.0)
    w = np.exp(-10 * np.array([0.0, 1.0, 1.0]))
    assert np.isclose(new[0, 0, 0], (w * [0, 1, 2]).sum() / w.sum())
    assert np.isclose(new[1, 0, 0], 4.0)


def _quadratic(target):
    def cost(samples, active):
        return ((samples - target[active, None]) ** 2).sum(axis=(2, 3))

    def score(theta, active):
        dist = np.sqrt(((theta - target[active]) ** 2).sum(axis=(1, 2)))
        return dist, dist < 0.05

    return cost, score


def test_pibb_decreases_a_simple_cost_and_stops_each_run_individually():
    target = np.array([[[1.0, -2.0]], [[0.3, 0.3]]])          # (M=2, N=1, D=2)
    cost, score = _quadratic(target)
    cfg = PI2Config(n_samples=10, max_iterations=2000)
    runs = pi2.optimize(np.zeros_like(target), cost, score, 0.1, cfg, np.random.default_rng(0))
    assert all(r.converged for r in runs)
    assert runs[0].iterations > runs[1].iterations          # the farther target needs longer
    for r in runs:
        assert r.scores[-1] < 0.05 < r.scores[0]
        assert r.thetas.shape == (r.iterations + 1, 1, 2)


def test_pibb_is_reproducible_and_reports_the_cap():
    target = np.array([[[5.0, 5.0]]])
    cost, score = _quadratic(target)
    cfg = PI2Config(max_iterations=20, restart_after=0)
    a = pi2.optimize(np.zeros_like(target), cost, score, 0.1, cfg, np.random.default_rng(7))
    b = pi2.optimize(np.zeros_like(target), cost, score, 0.1, cfg, np.random.default_rng(7))
    assert np.array_equal(a[0].thetas, b[0].thetas)
    assert not a[0].converged and a[0].iterations == 20


def test_restarts_begin_again_from_theta0():
    target = np.array([[[5.0, 5.0]]])
    cost, score = _quadratic(target)
    cfg = PI2Config(max_iterations=25, restart_after=10)
    run = pi2.optimize(np.zeros_like(target), cost, score, 0.1, cfg, np.random.default_rng(1))[0]
    assert run.restarts == 2 and run.iterations == 5
    assert np.array_equal(run.thetas[0], np.zeros((1, 2)))


def test_unexplored_dimensions_stay_put():
    target = np.array([[[1.0, 1.0]]])
    cost, score = _quadratic(target)
    cfg = PI2Config(max_iterations=50)
    run = pi2.optimize(np.zeros_like(target), cost, score, 0.1, cfg, np.random.default_rng(0),
                       explore=np.array([True, False]))[0]
    assert np.all(run.thetas[:, :, 1] == 0.0)

import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config, PolicyConfig
from dmptamp.errors import InputError, OutOfRangeError, PolicyError
from dmptamp.motion.dmp import X, Z
from dmptamp.motion.policy import MLP, Policy, Scaling, fit_policy, lm_system, train_lm


def dense_lm_step(net, x, t, mu):
    """Reference: the LM step from a finite-difference Jacobian."""
    o, h = net.w2.shape
    i = net.w1.shape[1]

    def flat(n):
        return np.concatenate([np.column_stack([n.w2, n.b2]).ravel(), np.column_stack([n.w1, n.b1]).ravel()])

    def unflat(v):
        a, b = v[: o * (h + 1)].reshape(o, h + 1), v[o * (h + 1):].reshape(h, i + 1)
        return MLP(b[:, :-1].copy(), b[:, -1].copy(), a[:, :-1].copy(), a[:, -1].copy())

    w, eps = flat(net), 1e-6
    jac = np.zeros((t.size, w.size))
    for k in range(w.size):
        wp, wm = w.copy(), w.copy()
        wp[k] += eps
        wm[k] -= eps
        jac[:, k] = ((unflat(wp).forward(x)[0] - unflat(wm).forward(x)[0]) / (2 * eps)).ravel()
    err = (net.forward(x)[0] - t).ravel()
    return -np.linalg.solve(jac.T @ jac + mu * np.eye(w.size), jac.T @ err), np.linalg.norm(jac.T @ err)


def test_block_lm_step_equals_the_dense_jacobian_step():
    rng = np.random.default_rng(0)
    net = MLP.initial(2, 6, 4, rng)
    x, t = rng.uniform(-1, 1, (40, 2)), rng.normal(size=(40, 4))
    y, h = net.forward(x)
    solve, grad = lm_system(net, x, h, y - t)
    d_out, d_hid = solve(0.01)
    ref, ref_grad = dense_lm_step(net, x, t, 0.01)
    assert np.abs(np.concatenate([d_out.ravel(), d_hid.ravel()]) - ref).max() < 1e-6
    assert grad == pytest.approx(ref_grad, rel=1e-6)


def test_lm_fits_a_smooth_function():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (500, 2))
    t = np.column_stack([np.sin(2 * x[:, 0]) * x[:, 1], x[:, 0] ** 2 - x[:, 1]])
    net, history = train_lm(x, t, MLP.initial(2, 15, 2, rng), PolicyConfig(max_epochs=100))
    assert history[-1] < 1e-4 < history[0]
    assert all(b <= a for a, b in zip(history, history[1:], strict=False))


def test_scaling_maps_onto_unit_interval_and_back():
    v = np.array([[0.0, 5.0], [1.0, 5.0], [0.5, 5.0]])
    s = Scaling.fit(v)
    u = s.to_unit(v)
    assert u[:, 0] == pytest.approx([-1, 1, 0])
    assert np.allclose(s.from_unit(u), v)


@pytest.fixture(scope="module")
def small_policy():
    rng = np.random.default_rng(0)
    r_c = np.tile(np.linspace(0, 1, 50), 2)
    r_l = np.repeat([0.5, 1.0], 50)
    theta = np.zeros((100, 10, 3))
    theta[:, :, X] = r_c[:, None] * np.linspace(-1, 1, 10)
    theta[:, :, Z] = (r_c * r_l)[:, None]
    policy, _ = fit_policy(r_c, r_l, theta, (X, Z), Config(), rng, (0.0, 1.0))
    return policy, theta


def test_policy_reproduces_training_targets_and_keeps_y_zero(small_policy):
    policy, theta = small_policy
    out = policy.theta(np.array([0.2, 0.8]), np.array([0.5, 1.0]))
    assert out.shape == (2, 10, 3)
    assert np.allclose(out[:, :, 1], 0.0)
    assert np.abs(out[1, :, Z] - 0.8).max() < 0.02
    assert policy.theta(0.2, 0.5).shape == (10, 3)


def test_out_of_range_queries_are_refused(small_policy):
    policy, _ = small_policy
    with pytest.raises(OutOfRangeError, match="outside the trained range"):
        policy.theta(1.2, 0.5)
    with pytest.raises(OutOfRangeError, match="not trained"):
        policy.theta(0.5, 0.7)
    with pytest.raises(OutOfRangeError, match="finite"):
        policy.theta(np.nan, 0.5)


def test_save_and_load_round_trip(tmp_path, small_policy):
    policy, _ = small_policy
    path = policy.save(tmp_path / "p.npz")
    loaded = Policy.load(path, expect=Config())
    assert np.array_equal(loaded.theta(0.3, 1.0), policy.theta(0.3, 1.0))
    assert loaded.r_L_values == policy.r_L_values and loaded.rc_range == policy.rc_range


def test_load_refuses_missing_corrupt_and_mismatched_files(tmp_path, small_policy):
    policy, _ = small_policy
    with pytest.raises(PolicyError, match="no policy file"):
        Policy.load(tmp_path / "absent.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(PolicyError, match="corrupt"):
        Policy.load(bad)
    good = policy.save(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(PolicyError, match="corrupt"):
        Policy.load(truncated)
    other = dataclasses.replace(Config(), dmp=dataclasses.replace(Config().dmp, n_basis=12))
    with pytest.raises(PolicyError, match="n_basis"):
        Policy.load(good, expect=other)


def test_save_is_atomic(tmp_path, small_policy, monkeypatch):
    policy, _ = small_policy
    path = policy.save(tmp_path / "p.npz")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(InputError, match=r"cannot write .*p\.npz: No space left on device"):
        policy.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["p.npz"]


def test_continuous_policy_takes_any_steepness_in_its_range(tmp_path):
    rng = np.random.default_rng(0)
    r_c = np.tile(np.linspace(0, 1, 20), 5)
    r_l = np.repeat(np.linspace(0.1, 1.0, 5), 20)
    theta = np.zeros((100, 10, 3))
    theta[:, :, Z] = (r_c * r_l)[:, None]
    policy, _ = fit_policy(r_c, r_l, theta, (X, Z), Config(), rng, (0.0, 1.0), continuous=True)
    assert policy.theta(0.5, 0.37).shape == (10, 3)
    with pytest.raises(OutOfRangeError, match="outside the trained range"):
        policy.theta(0.5, 0.05)
    loaded = Policy.load(policy.save(tmp_path / "c.npz"))
    assert loaded.continuous and loaded.r_L_range == pytest.approx((0.1, 1.0))


def test_written_files_get_the_usual_permissions(tmp_path, small_policy):
    import os
    import stat

    policy, _ = small_policy
    path = policy.save(tmp_path / "p.npz")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_load_refuses_odd_metadata_and_scalings(tmp_path, small_policy):
    import json

    policy, _ = small_policy
    good = policy.save(tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    cases = {
        "list_meta.npz": dict(arrays, meta=np.array(json.dumps([1, 2]))),
        "short_scaling.npz": dict(arrays, x_lo=np.zeros(3)),
        "empty_scaling.npz": dict(arrays, y_hi=arrays["y_lo"].copy()),
    }
    for name, content in cases.items():
        np.savez(tmp_path / name, **content)
        with pytest.raises(PolicyError, match="corrupt"):
            Policy.load(tmp_path / name)

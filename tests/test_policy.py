import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config, PolicyConfig
from dmptamp.errors import InputError, OutOfRangeError, PolicyError
from dmptamp.motion.dmp import X, Z
from dmptamp.motion.network import MLP, Scaling, lm_system, train_lm
from dmptamp.motion.policy import Policy, fit_policy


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
    policy, _ = fit_policy((r_c, r_l, theta), (X, Z), Config(), rng, (0.0, 1.0))
    return policy, theta


def test_policy_reproduces_training_targets_and_keeps_y_zero(small_policy):
    policy, theta = small_policy
    out = policy.theta(np.array([0.2, 0.8]), np.array([0.5, 1.0]))
    assert out.shape == (2, 10, 3)
    assert np.allclose(out[:, :, 1], 0.0)
    assert np.abs(out[1, :, Z] - 0.8).max() < 0.02
    one = policy.theta(0.2, 0.5)    # a single situation: (N, 3), the targets' values (fit to ~1e-6)
    assert one.shape == (10, 3) and np.allclose(one, out[0], rtol=0, atol=1e-12)
    assert np.abs(one[:, X] - 0.2 * np.linspace(-1, 1, 10)).max() < 1e-4
    assert np.abs(one[:, Z] - 0.2 * 0.5).max() < 1e-4 and not one[:, 1].any()


def test_one_situation_is_the_batch_bit_for_bit(small_policy):
    """`theta` of one situation takes a shorter path (`Policy._theta_one`): the same floats as the array path on a
    batch of one (a larger batch may round differently in BLAS: within 1e-12, above)."""
    policy, _ = small_policy
    rng = np.random.default_rng(3)
    for c, steep in zip(rng.uniform(*policy.rc_range, 200), rng.choice(policy.r_L_values, 200), strict=True):
        one = policy.theta(np.array([c]), np.array([steep]))[0]
        assert np.array_equal(policy.theta(float(c), float(steep)), one) and np.array_equal(policy.theta(c, steep), one)


def test_one_situation_s_range_check_is_check_s(small_policy):
    """`_theta_one` asks `_in_range` first (Python floats) and `check` only where it fails: the two must agree,
    at the range's edges, off them, and on every r_L value and beside it."""
    policy, _ = small_policy
    lo, hi = policy.rc_range
    for r_c in (lo, hi, lo - 2e-9, hi + 2e-9, lo - 1e-10, hi + 1e-10, (lo + hi) / 2, np.nan, np.inf):
        for r_L in (*policy.r_L_values, policy.r_L_values[0] + 2e-6, policy.r_L_values[-1] - 5e-7, 0.7, np.nan):
            try:
                policy.check(np.array([r_c]), np.array([r_L]))
                passes = True
            except OutOfRangeError:
                passes = False
            assert policy._in_range(r_c, r_L) == passes, (r_c, r_L)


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
    """Trained on 19 steepness values, it interpolates θ at the 18 midway (never trained) to 1e-3."""
    rng = np.random.default_rng(0)
    r_c = np.tile(np.linspace(0, 1, 20), 19)
    r_l = np.repeat(np.linspace(0.1, 1.0, 19), 20)
    theta = np.zeros((len(r_c), 10, 3))
    theta[:, :, X] = (r_c**2)[:, None] * np.linspace(-1, 1, 10)
    theta[:, :, Z] = (r_c * r_l)[:, None]
    cfg = dataclasses.replace(Config(), shaping=dataclasses.replace(Config().shaping, continuous=19))
    policy, _ = fit_policy((r_c, r_l, theta), (X, Z), cfg, rng, (0.0, 1.0), continuous=True)
    trained = np.array(policy.r_L_values)
    for r_L in (trained[1:] + trained[:-1]) / 2:
        for rc in (0.1, 0.37, 0.9):
            got = policy.theta(rc, r_L)
            assert np.abs(got[:, X] - rc**2 * np.linspace(-1, 1, 10)).max() < 1e-3, (rc, r_L)
            assert np.abs(got[:, Z] - rc * r_L).max() < 1e-3 and not got[:, 1].any(), (rc, r_L)
    with pytest.raises(OutOfRangeError, match="outside the trained range"):
        policy.theta(0.5, 0.05)
    loaded = Policy.load(policy.save(tmp_path / "c.npz"))
    assert loaded.continuous and loaded.r_L_range == pytest.approx((0.1, 1.0))
    assert np.array_equal(loaded.theta(0.37, 0.425), policy.theta(0.37, 0.425))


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


def _rewritten(good, target, edit):
    """`good` with its metadata changed by `edit(meta)`."""
    import json

    with np.load(good, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    edit(meta)
    np.savez(target, **dict(arrays, meta=np.array(json.dumps(meta))))
    return target


def _set(path, value):
    def edit(meta):
        *parents, last = path.split(".")
        node = meta
        for key in parents:
            node = node[key]
        if value is _DELETE:
            del node[last]
        else:
            node[last] = value
    return edit


_DELETE = object()


@pytest.mark.parametrize("path, value, reason", [
    ("rc_range", [0, 3], "r_c range [0.0, 3.0] is not [r_c,min, 1], 0 ≤ r_c,min < r_c* of its [shaping] rc_star"),
    ("rc_range", [-0.2, 1.0], "r_c range [-0.2, 1.0] is not [r_c,min, 1]"),
    ("settings.dmp", {}, "its settings [dmp] lack alpha, basis_width, demo_length, duration, n_basis, n_steps"),
    ("settings.shaping", _DELETE, "its settings [shaping] lack c_prec"),
    ("settings.shaping.rc_margin", _DELETE, "its settings [shaping] lack rc_margin"),
    ("settings.dmp.n_steps", 3, "[dmp] n_steps must be at least n_basis (10), got 3"),
    ("settings.dmp.n_basis", 12, "n_basis 10 differs from its [dmp] n_basis 12"),
    ("settings.shaping.n_borders", 10, "r_L = 0.5 is no steepness of its [shaping] n_borders = 10 library pairs"),
    ("settings.shaping.continuous", 5, "continuous is false but its [shaping] continuous is 5"),
    ("settings.grounding.max_corrections", -1, "[grounding] max_corrections must be >= 0"),
    ("settings.robot", {"x": 1}, "unknown config section [robot]"),
    ("n_basis", 10.0, "n_basis: 10.0 is not an integer"),
    ("n_basis", True, "n_basis: True is not an integer"),
    ("dims", [0, 1], "dims [0, 1] are not [0, 2]"),
    ("r_L_values", [1.0, 0.5], "r_L values [1.0, 0.5] are not strictly increasing"),
    ("r_L_values", [0.5, 0.55], "r_L = 0.55 is no steepness"),
    ("continuous", 1, "continuous 1 is not true or false"),
])
def test_load_refuses_settings_the_policy_cannot_have_been_trained_with(tmp_path, small_policy, capsys, path, value,
                                                                        reason):
    """What `train` writes follows from the settings it records: anything else is refused in one line, and
    at the command line with exit code 2."""
    from dmptamp.cli import main

    good = small_policy[0].save(tmp_path / "good.npz")
    bad = _rewritten(good, tmp_path / "bad.npz", _set(path, value))
    with pytest.raises(PolicyError) as refused:
        Policy.load(bad)
    message = str(refused.value)
    assert reason in message and "\n" not in message and message.startswith(f"policy file {bad} is corrupt")
    capsys.readouterr()
    assert main(["trajectory", "--rc", "0.5", "--rl", "1", "--policy", str(bad), "--json", "-"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"dmptamp: error: {message}\n"
    assert main(["trajectory", "--rc", "0.5", "--rl", "1", "--policy", str(good), "--json", "-"]) == 0


def test_a_remembered_shape_is_the_rollout_of_theta_and_goes_with_its_policy(small_policy):
    """`motion.shapes.canonical`: DMP(trained.dmp).rollout(θ(r_c, r_L)) bit for bit, read-only, the same array
    for the same situation, a memo per policy object that is dropped with it; out of range it raises, as θ."""
    import gc

    from dmptamp.motion import shapes
    from dmptamp.motion.dmp import DMP

    policy, _ = small_policy
    dmp = DMP(policy.trained.dmp)
    for r_c, r_L in [(0.2, 0.5), (0.7, 1.0), (0.2, 1.0)]:
        shape = shapes.canonical(policy, r_c, r_L)
        assert np.array_equal(shape, dmp.rollout(policy.theta(r_c, r_L))) and not shape.flags.writeable
        assert shapes.canonical(policy, r_c, r_L) is shape
    with pytest.raises(OutOfRangeError):
        shapes.canonical(policy, 5.0, 0.5)
    twin = dataclasses.replace(policy)
    assert shapes.canonical(twin, 0.2, 0.5) is not shapes.canonical(policy, 0.2, 0.5)
    assert np.array_equal(shapes.canonical(twin, 0.2, 0.5), shapes.canonical(policy, 0.2, 0.5))
    key = id(twin)
    del twin
    gc.collect()
    assert key not in shapes._MEMOS


def test_a_free_move_s_r_l_is_rng_choice_s_draw():
    """The grounder draws r_L for a move with nothing in the way as ``rng.choice(values)`` would, value and stream."""
    from types import SimpleNamespace

    from dmptamp.grounding.core import MotionCore

    for seed in range(20):
        for values in [(0.5,), (0.25, 1.0), tuple(np.linspace(0.1, 1.0, 10))]:
            core = SimpleNamespace(policy=SimpleNamespace(r_L_values=values), rng=np.random.default_rng(seed))
            theirs = np.random.default_rng(seed)
            drawn = [MotionCore._drawn_r_L(core) for _ in range(30)]
            assert drawn == [float(theirs.choice(values)) for _ in range(30)]
            assert core.rng.bit_generator.state == theirs.bit_generator.state

import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config
from dmptamp.experiments.training import train
from dmptamp.motion.dmp import DMP
from dmptamp.motion.shaping import ObservationPoints, pair_for_steepness, precision_cost, trajectory_height


def reduced(repeats=2):
    cfg = Config()
    return dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=repeats))


@pytest.fixture(scope="module")
def default_run():
    return train(Config(), seed=0)


# The precision the README reports for seeds 0, 1, 2 (d_g mean 0.048–0.052 %, max 0.136–0.137 %; d_H mean
# 0.00–0.35 %, max 4.2–5.7 %, min −1.8…−2.5 %), with about 10 % to spare; the thesis' limits are 0.27 %, 1.6 %,
# 0.47 %, 6.8 %, −3.4 %.
D_G_MEAN, D_G_MAX = 0.0006, 0.0015
D_H_MEAN, D_H_MAX, D_H_MIN = 0.004, 0.063, -0.028


def test_default_training_converges_and_meets_the_thesis_precision(default_run):
    s = default_run.summary()
    assert len(s["optimizations"]) == 100
    assert all(o["converged"] for o in s["optimizations"])
    assert s["d_g"]["mean"] <= D_G_MEAN and s["d_g"]["max"] <= D_G_MAX     # seed 0: 0.048 %, 0.137 %
    assert abs(s["d_H"]["mean"]) <= D_H_MEAN                                # seed 0: 0.003 %
    assert s["d_H"]["max"] <= D_H_MAX and s["d_H"]["min"] >= D_H_MIN        # seed 0: 4.8 %, −2.1 %
    assert s["samples"] == 100 * 100


def test_precision_holds_on_rotated_and_dilated_moves(default_run):
    policy, cfg = default_run.policy, default_run.config
    dmp = DMP(cfg.dmp)
    rng = np.random.default_rng(5)
    for r_l in (0.1, 0.5, 1.0):
        pts = ObservationPoints.for_pair(
            {0.1: (10, 11), 0.5: (6, 15), 1.0: (1, 20)}[r_l], cfg.shaping.n_borders, cfg.dmp.demo_length)
        for r_c in (0.1, 0.4, 0.9):
            y0 = np.array([*rng.uniform(-0.3, 0.3, 2), 0.02])
            heading = rng.uniform(0, 2 * np.pi)
            length = rng.uniform(0.08, 0.45)
            g = y0 + length * np.array([np.cos(heading), np.sin(heading), 0.0])
            world = dmp.rollout_between(policy.theta(r_c, r_l), y0, g)
            # measure in the world: distance along the move, height above the start plane, relative to ‖g − y0‖
            u = (g - y0) / length
            local = np.stack([(world - y0) @ u * cfg.dmp.demo_length / length, np.zeros(len(world)),
                              (world[:, 2] - y0[2]) * cfg.dmp.demo_length / length], axis=-1)
            d_h = r_c - trajectory_height(local, pts) / cfg.dmp.demo_length
            d_g = np.linalg.norm(world[-1] - g) / length
            canonical = dmp.rollout(policy.theta(r_c, r_l))
            assert d_h == pytest.approx(r_c - trajectory_height(canonical, pts) / cfg.dmp.demo_length, abs=1e-9)
            assert d_g == pytest.approx(precision_cost(canonical, dmp.demo_goal) / cfg.dmp.demo_length, abs=1e-9)
            assert D_H_MIN <= d_h <= D_H_MAX and d_g <= D_G_MAX


def test_training_is_reproducible_for_a_seed():
    a = train(reduced(1), seed=3, precision_samples=50).summary()
    b = train(reduced(1), seed=3, precision_samples=50).summary()
    for key in ("d_g", "d_H", "mse", "samples"):
        assert a[key] == b[key]
    assert [o["iterations"] for o in a["optimizations"]] == [o["iterations"] for o in b["optimizations"]]


def precision_by_definition(policy, dmp, r_L, r_c, n_borders):
    """Fig. 3.5 from eq. 3.4 and 3.5 directly: d_g = ‖y_T − g‖ / l_D, d_H = r_c − H / l_D, with H the lower of
    the trajectory's heights at the two observation points of r_L's border pair (eq. 2.7, 3.1)."""
    length = dmp.cfg.demo_length
    traj = dmp.rollout(policy.theta(r_c, np.full(len(r_c), r_L)))
    d_g = np.linalg.norm(traj[:, -1] - [length, 0.0, 0.0], axis=1) / length
    height = trajectory_height(traj, ObservationPoints.for_pair(pair_for_steepness(r_L, n_borders), n_borders, length))
    return d_g, r_c - height / length


def test_the_precision_is_computed_as_fig_3_5_defines_it():
    result = train(reduced(1), seed=3, precision_samples=21)
    cfg, policy = result.config, result.policy
    dmp = DMP(cfg.dmp)
    assert [p.r_L for p in result.precision] == list(policy.r_L_values)
    d_g, d_h = [], []
    for p in result.precision:
        r_c = np.linspace(0.0, cfg.shaping.rc_star, 21)            # the whole range [0, r_c*]
        want_g, want_h = precision_by_definition(policy, dmp, p.r_L, r_c, cfg.shaping.n_borders)
        assert np.array_equal(p.r_c, r_c)
        assert np.allclose(p.d_g, want_g, rtol=1e-9, atol=1e-12) and np.allclose(p.d_H, want_h, rtol=1e-9, atol=1e-12)
        d_g.append(want_g)
        d_h.append(want_h)
    s = result.summary()
    d_g, d_h = np.concatenate(d_g), np.concatenate(d_h)
    assert s["d_g"] == pytest.approx({"mean": d_g.mean(), "max": d_g.max()}, rel=1e-9)
    assert s["d_H"] == pytest.approx({"mean": d_h.mean(), "max": d_h.max(), "min": d_h.min()}, rel=1e-9)


def test_continuous_training_reports_held_out_precision():
    """40 optimizations (the README's figures are for 300: `python -m benchmarks steepness`).  Seed 1
    measured: held out d_g mean 0.047 %, max 0.121 %, d_H mean −0.21 %, max 3.8 %, min −6.1 %."""
    cfg = dataclasses.replace(Config(), shaping=dataclasses.replace(Config().shaping, continuous=40))
    result = train(cfg, seed=1, precision_samples=200)
    s = result.summary()
    assert s["continuous"] and len(s["optimizations"]) == 40
    held = sorted(p["r_L"] for p in s["per_r_L"] if p["held_out"])
    assert held == pytest.approx([0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95])
    out = s["held_out"]
    assert out["d_g"]["mean"] <= 0.0006 and out["d_g"]["max"] <= 0.0015
    assert abs(out["d_H"]["mean"]) <= 0.004 and out["d_H"]["max"] <= 0.045 and out["d_H"]["min"] >= -0.07
    rows = [p for p in s["per_r_L"] if p["held_out"]]
    assert out["d_H"]["max"] == max(p["d_H_max"] for p in rows) and out["d_H"]["min"] == min(p["d_H_min"] for p in rows)
    assert out["d_g"]["max"] == max(p["d_g_max"] for p in rows)
    # θ between the trained r_L, by its values: the path it gives is as precise as the held-out figures say
    dmp, r_c, trained = DMP(cfg.dmp), np.array([0.1, 0.4, 0.9]), result.policy.r_L_values
    for r_L in ((trained[10] + trained[11]) / 2, (trained[30] + trained[31]) / 2):   # midway: never trained
        d_g, d_h = precision_by_definition(result.policy, dmp, r_L, r_c, cfg.shaping.n_borders)
        assert (d_g <= 0.0015).all() and (-0.07 <= d_h).all() and (d_h <= 0.045).all(), (r_L, d_g, d_h)

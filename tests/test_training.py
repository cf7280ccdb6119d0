import dataclasses

import numpy as np
import pytest

from dmptamp.config import Config
from dmptamp.experiments.training import train
from dmptamp.motion.dmp import DMP
from dmptamp.motion.shaping import ObservationPoints, precision_cost, trajectory_height


def reduced(repeats=2):
    cfg = Config()
    return dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=repeats))


@pytest.fixture(scope="module")
def default_run():
    return train(Config(), seed=0)


def test_default_training_converges_and_meets_the_thesis_precision(default_run):
    s = default_run.summary()
    assert len(s["optimizations"]) == 100
    assert all(o["converged"] for o in s["optimizations"])
    assert s["d_g"]["mean"] <= 0.0027 and s["d_g"]["max"] <= 0.016          # Fig. 3.5: 0.27 %, 1.6 %
    assert abs(s["d_H"]["mean"]) <= 0.0047
    assert s["d_H"]["max"] <= 0.068 and s["d_H"]["min"] >= -0.034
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
            assert -0.034 <= d_h <= 0.068 and d_g <= 0.016


def test_training_is_reproducible_for_a_seed():
    a = train(reduced(1), seed=3, precision_samples=50).summary()
    b = train(reduced(1), seed=3, precision_samples=50).summary()
    for key in ("d_g", "d_H", "mse", "samples"):
        assert a[key] == b[key]
    assert [o["iterations"] for o in a["optimizations"]] == [o["iterations"] for o in b["optimizations"]]


def test_continuous_training_reports_held_out_precision():
    cfg = dataclasses.replace(Config(), shaping=dataclasses.replace(Config().shaping, continuous=40))
    result = train(cfg, seed=1, precision_samples=200)
    s = result.summary()
    assert s["continuous"] and len(s["optimizations"]) == 40
    held = sorted(p["r_L"] for p in s["per_r_L"] if p["held_out"])
    assert held == pytest.approx([0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95])
    assert s["held_out"]["d_g"]["max"] <= 0.016
    assert result.policy.theta(0.4, 0.33).shape == (10, 3)

"""The reactive core: separation monitoring, the phase that slows and stops, re-grounding, separation geometry."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmptamp.config import DMPConfig
from dmptamp.control.detour import DetourRequest, RestWatch, turned_about_line
from dmptamp.control.geometry import (
    Capsule,
    HandBoxes,
    path_separations,
    point_box_distance,
    segment_box_distance,
    separation,
)
from dmptamp.control.phase import ReactivePhase
from dmptamp.control.regrounding import GoalFilter, least_duration, moved_goal, reroll, unforced_responses
from dmptamp.control.separation import PROTECTIVE, SLOWDOWN, SeparationMonitoring, protective_separation
from dmptamp.errors import InputError
from dmptamp.motion.dmp import DMP, Placement, basis_matrix, euler_rollout, minimum_jerk_profile
from dmptamp.world.grid import CubeSize
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.obstacles import Box

SIMULATION = Path(__file__).resolve().parents[1] / "src" / "dmptamp" / "sim" / "hand_world.py"
DT = 0.002


def follow_commands(path, duration, timestep):
    """The (targets, velocities) `Simulation.follow` commands, step by step (its formulas, copied)."""
    steps = max(1, round(duration / timestep))
    u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)  # along the waypoints
    i = u.astype(int)
    targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])
    velocities = (path[i + 1] - path[i]) / (duration / (len(path) - 1))
    return targets[:steps], velocities[:steps]


def run(phase, separations=None):
    """Advance until done; separations(k) gives the step's separation (default: nothing near)."""
    targets, velocities, rates = [], [], []
    k = 0
    while not phase.done:
        target, velocity = phase.advance(math.inf if separations is None else separations(k))
        targets.append(target)
        velocities.append(velocity)
        rates.append(phase.rate)
        k += 1
        assert k < 100_000
    return np.array(targets), np.array(velocities), np.array(rates)


def dmp_path(goal=(0.2, 0.1, 0.02), bump=0.0):
    dmp = DMP()
    theta = dmp.theta_demo.copy()
    theta[3:7, 2] += bump    # a rise in the middle, as over a block
    return dmp, theta, dmp.rollout_between(theta, np.array([0.0, 0.0, 0.02]), np.array(goal))


def straight(length=0.3, n=201):
    return np.column_stack([np.linspace(0.0, length, n), np.zeros(n), np.full(n, 0.02)])


# -- separation monitoring -------------------------------------------------------------------------

def test_the_defaults_are_the_iso_formula_at_the_documented_values():
    s_p = 1.6 * (0.004 + 0.05) + 1.0 * 0.004 + 1.0 * 0.05 / 2 + 0.0 + 0.01
    assert PROTECTIVE == pytest.approx(s_p) == pytest.approx(0.1254)
    assert SLOWDOWN == pytest.approx(s_p + 1.5 * 1.6 / 20.0)
    assert SeparationMonitoring.from_iso() == SeparationMonitoring()
    slower = SeparationMonitoring.from_iso(human_speed=1.0)
    assert slower.protective_m == pytest.approx(1.0 * 0.054 + 0.004 + 0.025 + 0.01)
    assert protective_separation(human_speed=2.0, robot_speed=0.0, reaction_s=0.1, stopping_s=0.0,
                                 intrusion_m=0.2) == pytest.approx(0.4)


def test_speed_limit_is_zero_below_protective_one_above_slowdown_and_monotone_between():
    m = SeparationMonitoring()
    d = np.linspace(-0.1, 0.5, 60001)
    s = np.array([m.speed_limit(x) for x in d])
    assert (s[d <= m.protective_m] == 0.0).all() and (s[d >= m.slowdown_m] == 1.0).all()
    assert (s[(d > m.protective_m) & (d < m.slowdown_m)] > 0.0).all()
    assert (np.diff(s) >= 0.0).all()
    # continuous, and no steeper than 3 / (2 W): the rate can brake as fast as a person at v_h lowers it
    assert np.abs(np.diff(s)).max() <= 1.5 / (m.slowdown_m - m.protective_m) * (d[1] - d[0]) * (1 + 1e-6)
    assert m.speed_limit((m.protective_m + m.slowdown_m) / 2) == pytest.approx(0.5)
    assert m.speed_limit(math.inf) == 1.0
    assert m.speed_limit(math.nan) == 0.0     # nothing measured: stand still


@pytest.mark.parametrize("kwargs", [{"protective_m": 0.3}, {"protective_m": -0.01}, {"max_decel": 0.0},
                                    {"max_accel": -1.0}, {"resume_delay_s": -0.1}, {"slowdown_m": math.inf},
                                    {"max_decel": True}])
def test_bad_monitoring_settings_are_refused(kwargs):
    with pytest.raises(InputError):
        SeparationMonitoring(**kwargs)


def test_an_obstacle_at_rest_needs_the_robots_share_of_the_separation_only_when_approached():
    m = SeparationMonitoring()
    assert m.at_rest(0.0) == m.at_rest(-1.0) == pytest.approx(0.01)                 # C + Z_d + Z_r
    assert m.at_rest(1.0) == pytest.approx(1.0 * 0.004 + 1.0 * 0.05 / 2 + 0.01)    # v_r (T_r + T_s/2) + C + Z
    assert m.at_rest(1.0) == pytest.approx(m.protective_m - 1.6 * (0.004 + 0.05))  # S_p − S_h at v = v_r
    assert SeparationMonitoring.from_iso(uncertainty_m=0.02, intrusion_m=0.01).at_rest(0.0) == pytest.approx(0.03)


def test_at_rest_a_hand_moving_away_goes_on_and_one_approaching_stops_at_its_own_share():
    # the separation grows along the path (moving away), far inside S_p: at rest the hand moves on from a
    # stop, the moving person's S_p keeps it standing
    moving, resting = ReactivePhase(straight(), 1.5, rate=0.0), ReactivePhase(straight(), 1.5, rate=0.0)
    for k in range(300):                                              # 20 → 26 mm: all the while below 39 mm
        moving.advance(0.02 + 0.00002 * k)
        resting.advance(0.02 + 0.00002 * k, resting=True)
    assert moving.rate == 0.0 and resting.rate == 1.0
    # approaching at full speed (v_r): stopped once d reaches v_r (T_r + T_s/2) + C + Z = 39 mm, not before
    phase, d, stopped_at = ReactivePhase(straight(), 1.5), 0.2, None
    for _ in range(400):
        phase.advance(d, resting=True)
        if phase.rate < 1.0 and stopped_at is None:
            stopped_at = d
        d -= 1.0 * DT * phase.rate
    assert stopped_at is not None and 0.039 - 0.002 <= stopped_at <= 0.039 + 0.002
    assert phase.rate == 0.0 and 0.01 <= d < 0.02           # it stops in v_r T_s / 2, C + Z short of the obstacle


def test_a_rest_watch_sees_an_obstacle_still_for_the_rest_time():
    watch, points = RestWatch(DT), np.array([[0.0, 0.0, 0.1], [0.3, 0.0, 0.1]])
    watch.update(points)
    assert not watch.still and not watch.at_rest()
    for k in range(1, 150):                                           # 0.3 s at 4 mm/s: still
        watch.update(points + [0.004 * DT * k, 0.0, 0.0])
    assert watch.still and watch.at_rest(0.29) and not watch.at_rest(0.31)
    watch.update(points + [0.1, 0.0, 0.0])                            # a jump: it moves again
    assert not watch.still and not watch.at_rest(0.0 + 1e-6)
    watch.update(None)
    assert not watch.still
    with pytest.raises(InputError):
        RestWatch(0.0)


def test_a_path_turned_about_its_chord_keeps_its_ends_and_its_shape():
    s = np.linspace(0.0, 1.0, 101)[:, None]
    path = np.array([0.0, 0.0, 0.02]) + s * [0.25, 0.05, 0.0] + np.sin(np.pi * s) * [0.0, 0.0, 0.04]
    turned = turned_about_line(path, [0.0, 90.0, -90.0, 30.0])
    assert turned.shape == (4, len(path), 3)
    assert np.allclose(turned[0], path, atol=1e-15)
    for t in turned:
        assert np.allclose(t[0], path[0], atol=1e-15) and np.allclose(t[-1], path[-1], atol=1e-12)
        assert np.allclose(np.linalg.norm(t[:, None] - t[None], axis=2),            # every distance kept
                           np.linalg.norm(path[:, None] - path[None], axis=2), atol=1e-12)
    rise = path[:, 2] - 0.02                                                    # the bump goes up ...
    assert np.abs(turned[1][:, 2] - 0.02).max() < 1e-12                          # ... and lies level at ±90°
    side = np.cross((path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0]), [0, 0, 1.0])   # u × up
    assert ((turned[1] - path[0]) @ side).max() == pytest.approx(rise.max())    # +90°: towards u × up
    assert ((turned[2] - path[0]) @ side).min() == pytest.approx(-rise.max())   # −90°: the other side
    with pytest.raises(InputError):
        turned_about_line(np.zeros((5, 3)), [0.0])


def test_path_separations_are_the_separation_at_each_waypoint():
    hand = HandBoxes.of(GripperGeometry().parts(None, 0.02))
    arm = Capsule.forearm(np.array([0.15, 0.1, 0.12]), np.array([0.3, 1.0, -0.2]))
    _, _, path = dmp_path(goal=(0.3, 0.2, 0.02), bump=0.08)
    expected = [separation(arm, hand, tcp) for tcp in path]
    assert np.allclose(path_separations(arm, hand, path), expected, atol=1e-12)
    assert min(expected) < 0.05 < max(expected)                                 # both near and far


def test_least_duration_bounds_the_speed_at_full_rate():
    path = straight(0.3, 101)
    assert least_duration(path, 1.0) == pytest.approx(0.3)
    assert least_duration(path, 0.2) == pytest.approx(1.5)
    with pytest.raises(InputError):
        least_duration(path, 0.0)


def test_a_detour_request_is_of_a_pick_or_a_place():
    arm, m = Capsule(np.zeros(3), np.ones(3)), SeparationMonitoring()
    DetourRequest("pick", np.zeros(3), np.ones(3), arm, m, 0.02, (0.0, 90.0))
    DetourRequest("place", np.zeros(3), np.ones(3), arm, m, 0.02, (0.0, 0.0), "cube1")
    for kind, carried in (("place", None), ("pick", "cube1"), ("turn", None)):
        with pytest.raises(InputError):
            DetourRequest(kind, np.zeros(3), np.ones(3), arm, m, 0.02, (0.0, 0.0), carried)
    with pytest.raises(InputError):
        DetourRequest("pick", np.zeros(3), np.full(3, np.nan), arm, m, 0.02, (0.0, 0.0))


# -- the phase -----------------------------------------------------------------------------------

def test_follow_still_computes_what_this_file_copies():
    source = SIMULATION.read_text(encoding="utf-8")
    for line in ("steps = max(1, round(duration / self.model.opt.timestep))",
                 "u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)",
                 "targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])"):
        assert line in source
    inline = "velocities = (path[i + 1] - path[i]) / (duration / (len(path) - 1))"
    named = ("period = duration / (len(path) - 1)", "velocities = (path[i + 1] - path[i]) / period")
    assert inline in source or all(line in source for line in named)


@pytest.mark.parametrize("duration, timestep, cut", [(1.5, 0.002, None), (1.5 * 37 / 200, 0.002, 37),
                                                     (1.5 * 163 / 200, 0.002, -163), (0.7, 0.005, None),
                                                     (0.001, 0.002, None)])
def test_with_nothing_near_the_commands_are_follows_bit_for_bit(duration, timestep, cut):
    _, _, path = dmp_path(bump=0.5)
    if cut is not None:   # the place path is followed in two parts around the grasp check
        path = path[:cut + 1] if cut > 0 else path[cut - 1:]
    targets, velocities, rates = run(ReactivePhase(path, duration, timestep=timestep))
    ref_targets, ref_velocities = follow_commands(path, duration, timestep)
    assert np.array_equal(targets, ref_targets) and np.array_equal(velocities, ref_velocities)
    assert (rates == 1.0).all()


def test_with_nothing_near_the_yaw_commands_are_follows_bit_for_bit():
    _, _, path = dmp_path()
    turn = np.linspace(0.0, 90.0, len(path)) ** 1.3 / 90.0 ** 0.3
    duration, phase = 1.5, ReactivePhase(path, 1.5, yaws=turn)
    steps = max(1, round(duration / DT))
    u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)
    i = u.astype(int)
    period = duration / (len(path) - 1)
    for k in range(steps):    # `follow`'s yaw command, copied
        phase.advance(math.inf)
        assert phase.yaw_command() == (float(turn[i[k]] + (u[k] - i[k]) * (turn[i[k] + 1] - turn[i[k]])),
                                       float((turn[i[k] + 1] - turn[i[k]]) / period))
    assert phase.done and phase.final_yaw == float(turn[-1])
    assert ReactivePhase(path, 1.5).yaw_command() is None
    with pytest.raises(InputError):
        ReactivePhase(path, 1.5, yaws=turn[:-1])


def test_a_far_separation_is_nothing_near_and_a_close_one_is_not():
    _, _, path = dmp_path()
    ref_targets, _ = follow_commands(path, 1.5, DT)
    far, _, _ = run(ReactivePhase(path, 1.5), lambda k: SLOWDOWN)
    near, _, _ = run(ReactivePhase(path, 1.5), lambda k: (PROTECTIVE + SLOWDOWN) / 2)
    assert np.array_equal(far, ref_targets)
    assert len(near) > len(ref_targets) and not np.array_equal(near[:len(ref_targets)], ref_targets)


def test_the_phase_stops_while_too_close_and_resumes_after_the_delay():
    path, m = straight(), SeparationMonitoring()
    speed = 0.3 / 1.5
    stop_from, stop_to = 100, 300
    targets, velocities, rates = run(ReactivePhase(path, 1.5, monitoring=m),
                                     lambda k: 0.05 if stop_from <= k < stop_to else math.inf)
    braking = math.ceil(1.0 / (m.max_decel * DT) - 1e-9)                        # 25 steps to a stop
    stopped = slice(stop_from + braking - 1, stop_to + round(m.resume_delay_s / DT))
    assert (rates[:stop_from] == 1.0).all() and (rates[stopped] == 0.0).all()
    assert (rates[stop_from:stop_from + braking - 1] > 0).all()
    assert (velocities[stopped] == 0.0).all() and (targets[stopped] == targets[stopped.start]).all()
    assert rates[stopped.stop] > 0.0                                          # moves again by itself
    assert rates[-1] == 1.0 and np.array_equal(ReactivePhase(path, 1.5).final()[0], path[-1])
    change = np.diff(rates)
    assert change.min() >= -m.max_decel * DT * (1 + 1e-9) and change.max() <= m.max_accel * DT * (1 + 1e-9)
    assert change.min() < -0.9 * m.max_decel * DT                             # the bound is reached, not loose
    dv = np.linalg.norm(np.diff(velocities, axis=0), axis=1)
    assert dv.max() <= m.max_decel * DT * speed * (1 + 1e-9)                  # bounded velocity change
    assert np.linalg.norm(np.diff(targets, axis=0), axis=1).max() <= speed * DT * (1 + 1e-9)   # no jump


def test_a_separation_at_the_protective_distance_or_unknown_stops_the_hand():
    for d in (PROTECTIVE, math.nan, 0.0):
        phase = ReactivePhase(straight(), 1.5)
        for _ in range(30):
            _, velocity = phase.advance(d)
        assert phase.rate == 0.0 and (velocity == 0.0).all()


def test_the_rate_follows_a_person_at_the_design_speed_without_lag_and_lags_a_faster_one():
    m = SeparationMonitoring()
    for speed, lags in ((1.6, False), (3.2, True)):
        phase = ReactivePhase(straight(), 1.5, monitoring=m)
        lag = 0.0
        for k in range(200):
            d = 0.4 - speed * DT * k
            phase.advance(d)
            lag = max(lag, phase.rate - m.speed_limit(d))
        assert (lag > 1e-3) == lags, (speed, lag)
        assert phase.rate == 0.0


def test_bad_phases_are_refused():
    with pytest.raises(InputError):
        ReactivePhase(np.zeros((1, 3)), 1.0)
    with pytest.raises(InputError):
        ReactivePhase(np.full((3, 3), np.nan), 1.0)
    with pytest.raises(InputError):
        ReactivePhase(straight(), 0.0)
    with pytest.raises(InputError):
        ReactivePhase(straight(), 1.0, rate=1.5)


# -- re-grounding --------------------------------------------------------------------------------

def test_the_goal_filter_converges_and_never_overshoots():
    f = GoalFilter()
    start, goal = np.array([0.1, 0.2, 0.02]), np.array([0.15, 0.17, 0.03])
    g, track = start.copy(), [start.copy()]
    for _ in range(round(10 * f.time_constant_s / DT)):
        nxt = f.step(g, goal, DT)
        assert (np.abs(nxt - g) <= DT / f.time_constant_s * np.abs(goal - g) + 1e-18).all()   # no jump
        g = nxt
        track.append(g)
    track = np.array(track)
    assert (np.diff(track, axis=0) * np.sign(goal - start) >= 0).all()                     # monotone
    assert ((track - goal) * np.sign(start - goal) >= 0).all()                             # never past the goal
    assert np.abs(g - goal).max() <= math.exp(-10) * np.abs(goal - start).max() * (1 + 1e-6)
    with pytest.raises(InputError):
        GoalFilter(0.0)
    with pytest.raises(InputError):
        f.step(g, goal, -DT)


def test_the_unforced_responses_are_the_dmp_recurrence():
    cfg = DMPConfig()
    h_g, h_v = unforced_responses(cfg)
    assert np.abs(h_g - euler_rollout(cfg, np.zeros((cfg.n_basis, 1)), np.zeros(1), np.ones(1))[:, 0]).max() < 1e-15
    y, v, ref = 0.0, 1.0, [0.0]
    for _ in range(cfg.n_steps):
        v += (cfg.alpha * (cfg.beta * (0.0 - y) - v)) / cfg.n_steps
        y += v / cfg.n_steps
        ref.append(y)
    assert np.abs(h_v - ref).max() < 1e-15
    assert h_g[0] == h_v[0] == 0.0 and (np.diff(h_g) >= 0).all() and 0.9 < h_g[-1] < 1.0


def test_a_moved_goal_is_the_dmp_with_the_goal_switched_bent_onto_the_goal():
    dmp, theta, path = dmp_path(bump=0.5)
    cfg, y0, goal = dmp.cfg, np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.1, 0.02])
    k0, delta = 80, np.array([0.03, -0.02, 0.01])
    theta_w = Placement.between(y0, goal, cfg.demo_length).apply_theta(theta)
    phi, y, v, direct = basis_matrix(cfg), y0.copy(), np.zeros(3), [y0.copy()]
    for k in range(cfg.n_steps):     # the DMP integrated with its goal switched at waypoint k0 (R.6)
        g = goal + (delta if k >= k0 else 0.0)
        v = v + (cfg.alpha * (cfg.beta * (g - y) - v) + phi[k] @ theta_w) / cfg.n_steps
        y = y + v / cfg.n_steps
        direct.append(y.copy())
    h_g, _ = unforced_responses(cfg)
    assert np.abs(np.array(direct)[k0:] - (path[k0:] + h_g[:cfg.n_steps - k0 + 1, None] * delta)).max() < 1e-10
    moved = moved_goal(path, k0, delta, cfg)
    assert np.array_equal(moved[:k0 + 1], path[:k0 + 1])
    assert np.abs(moved[-1] - (path[-1] + delta)).max() < 1e-15
    share = (moved - path)[k0:] @ delta / (delta @ delta)
    assert (np.diff(share) >= 0).all() and share[0] == 0.0 and share[-1] == pytest.approx(1.0)   # no overshoot
    assert np.array_equal(moved_goal(path, cfg.n_steps, delta, cfg), path)
    tail = moved_goal(path[50:], k0 - 50, delta, cfg)     # the part after a grasp check: the same bend
    assert np.array_equal(tail, moved[50:])
    with pytest.raises(InputError):
        moved_goal(np.vstack([path, path[-1:]]), k0, delta, cfg)
    with pytest.raises(InputError):
        moved_goal(path, len(path), delta, cfg)


def run_moving_goal(path, cfg, delta, at, goal_filter):
    """Nothing near; from step `at` on the goal is `delta` away, reached through `goal_filter` (or at once)."""
    phase, g_f, targets, velocities, k = ReactivePhase(path, 1.5), np.zeros(3), [], [], 0
    while not phase.done:
        if k >= at:
            g_new = delta if goal_filter is None else goal_filter.step(g_f, delta, DT)
            phase.splice(moved_goal(phase.path, phase.next_waypoint, g_new - g_f, cfg))
            g_f = g_new
        target, velocity = phase.advance(math.inf)
        targets.append(target)
        velocities.append(velocity)
        k += 1
    return phase, np.array(targets), np.array(velocities)


def test_a_moving_goal_is_reached_without_jumps():
    dmp, _, path = dmp_path(bump=0.5)
    delta, at = np.array([0.03, 0.02, 0.0]), 200
    ref_targets, ref_velocities = follow_commands(path, 1.5, DT)
    phase, targets, velocities = run_moving_goal(path, dmp.cfg, delta, at, GoalFilter())
    assert np.abs(phase.final()[0] - (path[-1] + delta)).max() <= 1e-4 * np.abs(delta).max()
    assert np.array_equal(targets[:at], ref_targets[:at])
    own = np.linalg.norm(np.diff(ref_velocities, axis=0), axis=1).max()     # the path's own velocity steps
    assert np.linalg.norm(np.diff(velocities, axis=0), axis=1).max() <= 1.25 * own
    # the filter keeps the goal's pull on the acceleration continuous: the jerk of the executed waypoints
    # stays the path's own, while a goal that jumps (through the same DMP response) jolts it
    jumped, _, _ = run_moving_goal(path, dmp.cfg, delta, at, None)
    own_jerk = np.linalg.norm(np.diff(path, 3, axis=0), axis=1).max()
    jerk = [np.linalg.norm(np.diff(p.path, 3, axis=0), axis=1).max() for p in (phase, jumped)]
    assert jerk[0] <= 1.5 * own_jerk < 5 * own_jerk < jerk[1], (own_jerk, jerk)


def test_a_rerolled_rest_is_the_dmp_started_with_the_current_velocity_ending_at_the_goal():
    dmp = DMP()
    cfg = dmp.cfg
    theta = dmp.theta_demo.copy()
    theta[2:8, 2] += 0.8
    start, velocity, goal, duration = np.array([0.05, 0.02, 0.03]), np.array([0.2, 0.1, 0.05]), \
        np.array([0.25, -0.05, 0.02]), 1.1
    path = reroll(dmp, theta, start, velocity, goal, duration)
    theta_w = Placement.between(start, goal, cfg.demo_length).apply_theta(theta)
    phi, y, v, direct = basis_matrix(cfg), start.copy(), duration * velocity, [start.copy()]
    for k in range(cfg.n_steps):
        v = v + (cfg.alpha * (cfg.beta * (goal - y) - v) + phi[k] @ theta_w) / cfg.n_steps
        y = y + v / cfg.n_steps
        direct.append(y.copy())
    _, h_v = unforced_responses(cfg)
    bend = -h_v[-1] * minimum_jerk_profile(cfg.n_steps + 1)[:, None] * (duration * velocity)
    assert np.abs(path - bend - np.array(direct)).max() < 1e-10                # (R.9)
    assert np.array_equal(path[0], start)
    assert np.abs(path[-1] - dmp.rollout_between(theta, start, goal)[-1]).max() < 1e-15


def test_switching_to_a_rerolled_rest_keeps_position_and_velocity():
    dmp, theta, path = dmp_path()
    goal, at = path[-1], 250
    phase = ReactivePhase(path, 1.5)
    before = [phase.advance(math.inf) for _ in range(at)]
    new_theta = theta.copy()
    new_theta[2:8, 2] += 0.8          # over a block that came to rest in the way
    results = {}
    for name, velocity in (("rerolled", phase.path_velocity), ("from rest", np.zeros(3))):
        rest = reroll(dmp, new_theta, phase.position, velocity, goal, 1.0)
        after = run(phase.switch(rest, 1.0))
        own = max(np.linalg.norm(np.diff(follow_commands(p, t, DT)[1], axis=0), axis=1).max()
                  for p, t in ((path, 1.5), (rest, 1.0)))
        targets = np.vstack([[c[0] for c in before], after[0]])
        velocities = np.vstack([[c[1] for c in before], after[1]])
        step = np.linalg.norm(np.diff(targets, axis=0), axis=1)
        assert step[at - 1] <= 1.01 * max(step[at - 2], step[at])              # no position jump
        results[name] = np.linalg.norm(velocities[at] - velocities[at - 1]) / own
    assert results["rerolled"] <= 1.5 < 10.0 < results["from rest"], results


def test_splice_and_switch_refuse_a_jump():
    dmp, _, path = dmp_path()
    phase = ReactivePhase(path, 1.5)
    for _ in range(100):
        phase.advance(math.inf)
    bad = path.copy()
    bad[phase.next_waypoint] += 0.001
    with pytest.raises(InputError):
        phase.splice(bad)
    with pytest.raises(InputError):
        phase.switch(path, 1.0)
    phase.splice(moved_goal(path, phase.next_waypoint, np.array([0.01, 0.0, 0.0]), dmp.cfg))


# -- separation geometry -----------------------------------------------------------------------------

def brute_force(a, b, lo, hi, n=20001):
    t = np.linspace(0.0, 1.0, n)
    points = a + t[:, None] * (b - a)
    return point_box_distance(points[:, None, :], lo[None], hi[None]).min(axis=0)


def test_segment_box_distance_matches_dense_sampling():
    rng = np.random.default_rng(7)
    for case in range(300):
        lo = rng.uniform(-0.1, 0.1, (4, 3))
        hi = lo + rng.uniform(0.0, 0.1, (4, 3))
        a, b = rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.3, 0.3, 3)
        if case % 5 == 0:
            b[case % 3] = a[case % 3]          # parallel to a face
        if case % 17 == 0:
            b = a.copy()                       # a sphere
        exact, sampled = segment_box_distance(a, b, lo, hi), brute_force(a, b, lo, hi)
        assert (exact <= sampled + 1e-15).all()
        assert (sampled - exact <= np.linalg.norm(b - a) / (2 * 20000) + 1e-15).all(), case


def test_segment_box_distance_in_known_cases():
    lo, hi = np.zeros((1, 3)), np.ones((1, 3))
    cases = [((-1.0, 0.5, 0.5), (2.0, 0.5, 0.5), 0.0),            # through the box
             ((0.2, 1.03, -1.0), (0.7, 1.03, 3.0), 0.03),         # parallel to a face
             ((2.0, 0.5, 1.0), (1.0, 0.5, 2.0), math.sqrt(0.5)),  # closest inside the segment, past an edge
             ((2.0, 2.0, 2.0), (2.0, 2.0, 2.0), math.sqrt(3.0))]  # a point beyond a corner
    for a, b, expected in cases:
        assert segment_box_distance(np.array(a), np.array(b), lo, hi)[0] == pytest.approx(expected, abs=1e-14)


def test_separation_of_a_forearm_from_the_gripper():
    parts = GripperGeometry().parts(None, 0.02)
    hand = HandBoxes.of(parts)
    palm = parts[2]
    assert np.array_equal(hand.hi[2], [palm.centre[0] + palm.half[0], palm.centre[1] + palm.half[1], palm.top])
    tcp = np.array([0.1, 0.15, 0.02])
    above = tcp[2] + palm.top + 0.05 + 0.1     # the forearm's axis 0.1 m above the palm, its surface 0.05 below that
    arm = Capsule.forearm(np.array([0.1, 0.15, above]), np.array([1.0, 0.0, 0.0]))
    assert np.linalg.norm(arm.b - arm.a) == pytest.approx(0.35) and arm.radius == 0.05
    assert separation(arm, hand, tcp) == pytest.approx(0.1, abs=1e-12)
    touching = Capsule(arm.a - [0, 0, 0.1], arm.b - [0, 0, 0.1])
    assert separation(touching, hand, tcp) == pytest.approx(0.0, abs=1e-15)
    assert separation(Capsule(arm.a - [0, 0, 0.3], arm.b - [0, 0, 0.3]), hand, tcp) == 0.0   # through the fingers
    carrying = HandBoxes.of(GripperGeometry().parts(CubeSize(), 0.02))
    assert len(carrying.lo) == 4


def test_bad_geometry_is_refused():
    with pytest.raises(InputError):
        Capsule(np.zeros(3), np.array([np.nan, 0, 0]))
    with pytest.raises(InputError):
        Capsule(np.zeros(3), np.ones(3), radius=-0.1)
    with pytest.raises(InputError):
        Capsule.forearm(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError):
        HandBoxes.of([])
    with pytest.raises(InputError):
        HandBoxes.of([Box((0.0, 0.0), (0.01, 0.01), 0.1, 0.0)])


def test_the_reactive_core_loads_no_mujoco():
    code = ("import sys, dmptamp.control.phase, dmptamp.control.detour, dmptamp.control.regrounding; "
            "print([m for m in sys.modules if m.split('.')[0] in ('mujoco', 'mink')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

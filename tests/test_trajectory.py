"""Trajectories in time: the DMP's own velocities and accelerations, and an arm's joint trajectory within
its limits whose TCP stays on the grounded path."""

import json

import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.config import DMPConfig
from dmptamp.errors import InputError
from dmptamp.grounding import Grounder
from dmptamp.motion.dmp import basis_matrix, euler_rollout
from dmptamp.motion.trajectory import MOTION_TIME, pick_duration, timed
from dmptamp.sim.joint_trajectory import joint_trajectory
from dmptamp.sim.robots import hand_spec
from dmptamp.task.strips import Action
from dmptamp.world.grid import Layout
from dmptamp.world.hands import grasp_pose
from dmptamp.world.robots import ARM_NAMES


def dmp_states(cfg, theta, y0, g, tau):
    """The transformation system stepped one sample at a time: y_k, ẏ_k = v_k/τ and
    ÿ_k = τ⁻² [α(β(g − y_k) − v_k) + f_k] (eq. 2.1 in the time scaling of `motion.dmp`)."""
    phi, a = basis_matrix(cfg), 1.0 / cfg.n_steps
    y, v = np.array(y0, float), np.zeros(3)
    ys, velocities, accelerations = [], [], []
    for k in range(cfg.n_steps + 1):
        f = phi[k] @ theta if k < cfg.n_steps else np.zeros(3)
        rhs = cfg.alpha * (cfg.beta * (g - y) - v) + f
        ys.append(y.copy()), velocities.append(v / tau), accelerations.append(rhs / tau**2)
        v = v + a * rhs
        y = y + a * v
    return np.array(ys), np.array(velocities), np.array(accelerations)


@pytest.mark.parametrize("tau", [1.5, 15.0])
def test_a_rollout_in_time_has_the_transformation_system_s_velocities_and_accelerations(tau):
    cfg = DMPConfig()
    rng = np.random.default_rng(3)
    theta, y0, g = rng.normal(0, 20, (cfg.n_basis, 3)), np.array([0.1, 0.2, 0.02]), np.array([0.3, 0.0, 0.05])
    positions = euler_rollout(cfg, theta, y0, g)   # the recurrence of `motion.dmp`, which `DMP.rollout` is
    trajectory = timed(positions, tau)
    y, v, acc = dmp_states(cfg, theta, y0, g, tau)
    assert np.allclose(trajectory.positions, y, atol=1e-12)
    assert np.allclose(trajectory.velocities, v, atol=1e-9)
    assert np.allclose(trajectory.accelerations[:-1], acc[:-1], atol=1e-7)   # k < T: eq. 2.1 itself
    assert np.allclose(trajectory.accelerations[-1], -trajectory.velocities[-1] / (tau / cfg.n_steps))   # to rest
    assert np.all(np.diff(trajectory.time) > 0) and trajectory.duration == pytest.approx(tau)
    assert np.allclose(np.diff(trajectory.time), tau / cfg.n_steps)


@pytest.mark.parametrize(("positions", "duration", "yaws", "match"), [
    (np.zeros((1, 3)), 1.0, None, "at least two"),
    (np.zeros((5, 2)), 1.0, None, "at least two"),
    (np.full((5, 3), np.nan), 1.0, None, "at least two"),
    (np.zeros((5, 3)), 0.0, None, "positive and finite"),
    (np.zeros((5, 3)), np.inf, None, "positive and finite"),
    (np.zeros((5, 3)), 1.0, np.zeros(4), "5 finite yaws"),
])
def test_a_trajectory_of_bad_waypoints_or_duration_is_refused(positions, duration, yaws, match):
    with pytest.raises(InputError, match=match):
        timed(positions, duration, yaws)


@pytest.fixture(scope="module")
def grounded(reduced_policy):
    layout = Layout()
    blocks = {cube: np.array(layout.xy(cell)) for cube, cell in (("cube1", "cell11"), ("cube2", "cell12"),
                                                                    ("cube3", "cell14"))}
    grounder = Grounder(reduced_policy, layout, rng=np.random.default_rng(0))
    return layout, grounder.ground(Action("pickplace", ("cell11", "cell13", "cube1")), blocks,
                                   grasp_pose(layout, "cell12") + [0, 0, 0.1])


def test_an_action_s_trajectories_are_played_as_the_simulator_plays_them(grounded):
    _, action = grounded
    pick, place = action.trajectories()
    assert place.duration == pytest.approx(MOTION_TIME)
    assert pick.duration == pytest.approx(pick_duration(len(action.pick.positions), len(action.place.positions)))
    assert np.array_equal(pick.positions, action.pick.positions) and np.array_equal(place.yaws, action.place.yaws)
    slow = action.place.trajectory(3.0)
    assert np.allclose(slow.velocities, place.velocities / 2)
    assert np.allclose(slow.accelerations, place.accelerations / 4)
    assert set(place.to_json()) == {"duration_s", "time_s", "positions", "velocities", "accelerations", "yaw_deg",
                                    "yaw_rate_deg_s"}


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_each_arm_s_joint_trajectory_keeps_its_limits_and_the_grounded_path(grounded, arm):
    layout, action = grounded
    spec = hand_spec(arm)
    for path in action.trajectories():
        joints = joint_trajectory(spec, layout, path)
        v_max, a_max = (np.array(limit) for limit in spec.joint_limits())
        assert np.all(np.diff(joints.time) > 0) and joints.time[0] == 0.0
        assert joints.time_scale >= 1.0 and joints.duration == pytest.approx(path.duration * joints.time_scale)
        assert np.all(np.abs(joints.velocities) <= v_max + 1e-9)
        assert np.all(np.abs(joints.accelerations) <= a_max + 1e-9)
        assert joints.tcp_error < 0.001                       # the bound; measured ≤ 0.01 mm
        model = spec.ik(layout).model
        ranges = np.array([model.jnt_range[model.joint(j).id] for j in joints.joints])
        limited = np.array([model.jnt_limited[model.joint(j).id] for j in joints.joints], bool)
        inside = (joints.positions >= ranges[:, 0] - 1e-6) & (joints.positions <= ranges[:, 1] + 1e-6)
        assert inside[:, limited].all()
        assert np.allclose(np.diff(joints.positions, axis=0) / np.diff(joints.time)[:, None], joints.velocities[1:])


def test_trajectory_command_adds_the_time_base_and_an_arm_s_joints(reduced_policy, tmp_path, capsys):
    reduced_policy.save(tmp_path / "policy.npz")
    capsys.readouterr()
    assert main(["trajectory", "--rc", "0.5", "--rl", "0.5", "--robot", "ur5e", "--duration", "2",
                 "--policy", str(tmp_path / "policy.npz"), "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["duration_s"] == 2.0 and len(data["time_s"]) == len(data["positions"]) == len(data["velocities"])
    assert data["joints"]["joints"][0] == "shoulder_pan_joint" and data["joints"]["tcp_error_mm"] < 1.0
    assert data["joints"]["duration_s"] >= 2.0


def test_a_goal_far_out_of_reach_is_one_line_for_every_arm(reduced_policy, tmp_path, capsys):
    """10 m away: the iiwa's and the Panda's inverse kinematics found no joint velocity within the limits and
    mink's NoSolutionFound ended the command with a traceback; the UR5e's strayed, and said so."""
    reduced_policy.save(tmp_path / "policy.npz")
    for robot in ("iiwa", "ur5e"):
        capsys.readouterr()
        assert main(["trajectory", "--rc", "0.5", "--rl", "1", "--goal", "10", "10", "10", "--robot", robot,
                     "--policy", str(tmp_path / "policy.npz")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "cannot follow the trajectory" in err and "out of reach" in err, err


def test_a_joint_trajectory_the_arm_cannot_follow_is_refused(grounded):
    layout, action = grounded
    arm, place = hand_spec("ur5e"), action.trajectories()[1]
    far = timed(place.positions + np.linspace(0, 1, len(place.positions))[:, None] * [1.5, 0, 0], place.duration)
    with pytest.raises(InputError, match="cannot follow the trajectory: .* mm from it"):
        joint_trajectory(arm, layout, far)
    with pytest.raises(InputError, match="needs an arm"):
        joint_trajectory(hand_spec("gripper"), layout, place)
    with pytest.raises(InputError, match="Layout or the stacking Scene"):
        joint_trajectory(arm, None, place)
    with pytest.raises(InputError, match="follows a Trajectory"):
        joint_trajectory(arm, layout, place.positions)
    for period in (0, -1, 10, float("nan")):
        with pytest.raises(InputError, match="control period"):
            joint_trajectory(arm, layout, place, control_period=period)
    with pytest.raises(InputError, match="positive and finite"):
        action.trajectories("1.5")


@pytest.mark.parametrize("duration", ["0", "0.001", "1e4", "nan"])
def test_a_duration_out_of_bounds_is_refused_while_reading_the_options(duration, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["trajectory", "--rc", "0.5", "--rl", "0.5", "--robot", "ur5e", "--duration", duration])
    assert exited.value.code == 2 and "duration" in capsys.readouterr().err

"""The built-in arms (robosuite's MJCF with the Franka hand): geometry measured on the composed model,
friction grasps tracked within the Panda's bounds (two actions end to end: `tests/test_sim_panda.py`)."""

import importlib.util

import numpy as np
import pytest

from dmptamp.errors import InputError
from dmptamp.sim import Simulation
from dmptamp.sim import arms as sim_arms
from dmptamp.sim.arms import ArmSpec
from dmptamp.sim.hand_geometry import measure_arm
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.world.arms import ARMS, ArmGeometry
from dmptamp.world.grid import CubeSize, GridSpec, perturbed_layout
from dmptamp.world.jaw_hand import PandaGeometry
from dmptamp.world.robots import ROBOT_NAMES, robot


def _box(b):
    return [*b.centre, *b.half, b.bottom, b.top]


def test_five_arms_are_built_in_and_named_by_robot():
    assert set(ARMS) == {"ur5e", "iiwa", "kinova3", "sawyer", "xarm7"}
    for name in ARMS:
        assert name in ROBOT_NAMES and robot(name).geometry().name == name
        assert isinstance(hand_spec(name), ArmSpec) and hand_spec(name).arm == name


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_the_stored_geometry_is_the_one_measured_on_the_composed_model(arm):
    """Planning uses `world.arms` without MuJoCo: the wrist as measured, the hand the Panda's own."""
    measured, stored, panda = measure_arm(ArmSpec(arm=arm)), ArmGeometry(arm=arm), PandaGeometry()
    assert np.allclose(_box(measured.wrist), _box(stored.wrist), atol=1e-7, rtol=0)   # stored to 0.1 µm
    for got, want in [(measured.palm, panda.palm), *zip(measured.finger_closed, panda.finger_closed, strict=True)]:
        assert np.allclose(_box(got), _box(want), atol=1e-4, rtol=0)
    assert measured.finger_axis == panda.finger_axis
    assert measured.pad_inset == pytest.approx(panda.pad_inset, abs=1e-4)


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_each_arm_carries_a_block_by_friction_tracking_its_path(arm):
    spec = ArmSpec(arm=arm)
    layout = perturbed_layout(GridSpec(), CubeSize(), np.random.default_rng(1))
    state = {c: None for c in layout.grid.cells}
    state.update(cell11="cube1", cell12="cube2", cell15="cube3")
    sim = Simulation(layout, state, settings=sim_settings(spec, layout.cube))
    report = sim.execute_trapezoid("cube1", "cell11", "cell13")
    assert report.success, report.failure
    assert abs(report.verdict.grip_gap - 0.04) < 0.002 and report.verdict.slip < 0.002
    # the Panda's bound on a trapezoid (its corners are harder than a DMP path); measured 0.49–0.96 mm at worst
    assert report.tracking.max < 0.0015 and report.tracking.median < 0.00025
    assert np.linalg.norm(report.tracking.place[-1] - sim.grasp_pose("cell13")) < 0.002


def test_an_unknown_arm_and_missing_model_files_are_input_errors(monkeypatch):
    with pytest.raises(InputError, match="unknown arm 'ur10'"):
        ArmSpec(arm="ur10")
    real = importlib.util.find_spec
    monkeypatch.setattr(sim_arms.importlib.util, "find_spec",
                        lambda name, *a: None if name == "robosuite" else real(name, *a))
    with pytest.raises(InputError, match="pip install --no-deps robosuite"):
        sim_arms.robot_file("ur5e")


def test_gymnasium_takes_a_built_in_arm():
    import gymnasium

    import dmptamp  # noqa: F401  (registers the environments)

    env = gymnasium.make("dmptamp/Rearrange-v0", robot="kinova3")
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["collision"] is False
    assert env.unwrapped.hand.arm == "kinova3"
    env.close()


def _ik(name: str):
    from dmptamp.sim import panda

    spec = hand_spec(name)
    return panda.panda_ik(spec, np.zeros(3)) if name == "panda" else sim_arms.arm_ik(spec, np.zeros(3))


def _least_gap(ik, pairs) -> float:
    import mujoco

    data = ik.configuration.data
    return min(mujoco.mj_geomDistance(ik.model, data, a, b, 0.2, None) for a, b in pairs)


@pytest.mark.parametrize("arm, target", [("panda", (-0.1, 0.0, 0.3)), ("ur5e", (0.1, 0.0, 0.05))])
def test_the_ik_keeps_the_arm_off_itself(arm, target):
    """The TCP led smoothly from home to a point over the arm's own base: without mink's collision limit the
    links pass through each other; with it (the default) every pair keeps its clearance."""
    from dmptamp.sim.arm_control import SELF_CLEARANCE

    gaps = []
    for limited in (True, False):
        ik = _ik(arm)
        pairs = ik.self_collision.geom_id_pairs
        if not limited:
            ik._limits = ik._limits[:1]
        ik.configuration.update(ik.home)
        start = ik.configuration.get_transform_frame_to_world(ik.chain.tcp_site, "site").translation()
        least = np.inf
        for k in range(1600):
            ik.step(start + (np.array(target) - start) * min(1.0, k / 1500), 0.004)
            least = min(least, _least_gap(ik, pairs))
        gaps.append(least)
    assert gaps[0] >= SELF_CLEARANCE - 1e-3 and gaps[1] < 0.0, gaps


def test_links_that_touch_at_home_are_left_out_of_the_limit():
    """robosuite's Sawyer meshes overlap where its turntable sits on its base link: that pair, within the
    detection distance at home, would hold the IK still, so the limit leaves it out."""
    import mujoco

    from dmptamp.sim.arm_control import SELF_DETECTION

    ik = _ik("sawyer")
    data = mujoco.MjData(ik.model)
    data.qpos[:] = ik.home
    mujoco.mj_kinematics(ik.model, data)
    pairs = ik.self_collision.geom_id_pairs
    assert pairs and all(mujoco.mj_geomDistance(ik.model, data, a, b, 1.0, None) >= SELF_DETECTION for a, b in pairs)
    names = {(ik.model.body(int(ik.model.geom_bodyid[a])).name, ik.model.body(int(ik.model.geom_bodyid[b])).name)
             for a, b in pairs}
    assert ("right_arm_base_link", "right_l1_2") not in names and ("right_l1_2", "right_arm_base_link") not in names


@pytest.mark.slow
def test_the_demo_shows_an_arm_s_pick_and_place_on_video(reduced_policy, tmp_path, few_frames):
    """`make demo` adds one pick-and-place per arm to the report (`arm_NAME.mp4`), here the UR5e's."""
    import json

    from dmptamp.cli.demo import arm_clip
    from dmptamp.experiments.reporting.report import write_report

    assert arm_clip(reduced_policy, "ur5e", tmp_path, 0).startswith("ur5e: completed")
    clip = json.loads((tmp_path / "arm_ur5e.json").read_text())
    assert clip["robot"] == "ur5e" and clip["totals"]["collisions"] == 0 and clip["runs"][0]["completed"]
    assert (tmp_path / "arm_ur5e.mp4").stat().st_size > 10_000
    (tmp_path / "run.json").write_text(json.dumps({"totals": {}, "runs": []}))
    html = write_report(tmp_path).read_text()
    assert "the UR5e: one pick-and-place" in html and "data:video/mp4" in html

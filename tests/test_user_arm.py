"""A user's own arm from its MJCF file (`--robot PATH.xml`): its parts found, its hand measured and cached,
§3.4's tasks run with it, and a model that lacks a part refused with exit code 2 naming the part."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from arm_model import six_joint_arm
from dmptamp.cli import main
from dmptamp.errors import InputError
from dmptamp.sim import user_arm
from dmptamp.sim.robots import hand_spec
from dmptamp.world.robots import robot
from dmptamp.world.user_arms import cache_path


@pytest.fixture
def arm_file(tmp_path):
    return six_joint_arm(tmp_path / "my_arm.xml")


def test_the_parts_are_found_and_the_hand_measured_and_cached(arm_file):
    spec = hand_spec(str(arm_file))
    f = spec.found
    assert f.joints == ("j1", "j2", "j3", "j4", "j5", "j6") and f.fingers == ("left_slide", "right_slide")
    assert f.palm == "palm" and f.base == "base" and f.torque == (80.0,) * 3 + (40.0,) * 3
    assert f.opens == (1.0, -1.0) and f.closed == (-0.03, 0.03) and f.travel == pytest.approx(0.04)
    # the fingers' inner faces meet at the TCP when closed; open they stand 80 mm apart, tips 20 mm below the TCP
    assert spec.pad_inset == pytest.approx(0.0, abs=1e-9) and spec.open_gap == pytest.approx(0.08)
    assert spec.fingertip_reach == pytest.approx(0.02, abs=1e-6)
    assert spec.palm.bottom == pytest.approx(0.06, abs=1e-6) and spec.palm.half[1] == pytest.approx(0.055)
    cached = json.loads(cache_path(arm_file).read_text())
    assert cached["found"]["joints"] == list(f.joints) and len(cached["hand"]) == 28
    assert robot(str(arm_file)).geometry().parts(None, 0.02) == spec.parts(None, 0.02)   # read back, no MuJoCo


def test_planning_reads_the_cached_hand_without_mujoco(arm_file):
    hand_spec(str(arm_file))
    code = ("import sys; from dmptamp.world.robots import robot; "
            f"g = robot({str(arm_file)!r}).geometry(); assert 'mujoco' not in sys.modules; print(g.open_gap)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ}, check=True)
    assert float(out.stdout) == pytest.approx(0.08)


def test_the_cache_is_reused_and_renewed_when_the_file_changes(arm_file, monkeypatch):
    first = hand_spec(str(arm_file))
    monkeypatch.setattr(user_arm, "measure_user_arm", lambda path: pytest.fail("measured again"))
    assert hand_spec(str(arm_file)) == first
    arm_file.write_text(arm_file.read_text().replace('name="palm"', 'name="hand"'))
    with pytest.raises(pytest.fail.Exception, match="measured again"):
        hand_spec(str(arm_file))


def test_the_fingers_are_normalised_to_open_from_zero(arm_file):
    spec = hand_spec(str(arm_file))
    model = spec.composed((0.0, 0.0, 0.0)).compile()
    left, right = (model.joint(j) for j in spec.found.fingers)
    assert np.allclose(left.range, [0, 0.04]) and np.allclose(right.range, [0, 0.04])
    assert np.allclose(model.jnt_axis[right.id], [0, -1, 0])          # the right finger opened the other way
    assert model.nu == 6 and model.neq == 1            # the arm's servos (the jaws': the scene's) and the coupling
    assert model.ngeom == 1 + 6 + 1 + 2                # the floor gone: base, links, palm, fingers


@pytest.mark.slow
def test_section_3_4_s_tasks_run_with_the_user_s_arm(arm_file, reduced_policy, tmp_path):
    policy = reduced_policy.save(tmp_path / "policy.npz")
    runs = {}
    for name in ("gripper", str(arm_file)):
        out = tmp_path / f"{Path(name).stem}.json"
        assert main(["run", "--robot", name, "--runs", "2", "--seed", "0", "--policy", str(policy),
                     "--json", str(out)]) == 0
        runs[name] = json.loads(out.read_text())
    mine = runs[str(arm_file)]
    assert mine["robot"] == str(arm_file)
    for run in mine["runs"]:
        assert run["completed"]
        for action in run["actions"]:
            assert action["success"] and action["first_attempt"] and not action["collision"], action["failure"]
            assert action["tracking"]["max_mm"] < 1.0
    plans = {name: [[a["action"] for a in r["actions"]] for r in data["runs"]] for name, data in runs.items()}
    assert plans[str(arm_file)] == plans["gripper"]


def _written(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: six_joint_arm(p, fingers=1), "two slide joints, one per finger, and the arm none; found 1: left_slide"),
    (lambda p: six_joint_arm(p, joints=5), "at least 6 hinge joints between its base and its palm"),
    (lambda p: _written(p, "<mujoco><worldbody><body><geom size='1'/></body></worldbody>"), "MuJoCo cannot load it"),
    (lambda p: p, "arm model"),
])
def test_a_model_that_lacks_a_part_is_exit_2_naming_it(tmp_path, capsys, make, message):
    path = make(tmp_path / "bad.xml")
    with pytest.raises(SystemExit) as exited:       # refused while the options are read, before anything runs
        main(["run", "--robot", str(path), "--runs", "1"])
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    with pytest.raises(InputError, match="measured yet|cannot read"):
        robot(str(path)).geometry()


def test_an_experiment_that_names_the_arm_measures_it_first(arm_file):
    from dmptamp.experiments.spec import ExperimentSpec

    with pytest.raises(InputError, match="measured yet"):
        robot(str(arm_file)).geometry()
    ExperimentSpec.of(runs=1, robot=str(arm_file))      # the API's `simulate` and `experiment` come this way
    assert robot(str(arm_file)).geometry().open_gap == pytest.approx(0.08)


def test_an_edited_cache_entry_is_measured_again(arm_file):
    spec = hand_spec(str(arm_file))
    entry = cache_path(arm_file)
    data = json.loads(entry.read_text())
    data["found"]["joints"] = ["nope"] * 6                      # plausible, and wrong
    entry.write_text(json.dumps(data))
    assert hand_spec(str(arm_file)) == spec


def test_odd_models_and_names_are_refused_saying_what_to_do(tmp_path):
    upper = six_joint_arm(tmp_path / "arm.xml").rename(tmp_path / "ARM.XML")
    with pytest.raises(InputError, match="rename it to end in lowercase .xml"):
        hand_spec(str(upper))
    text = re.sub(r'<joint name="j4"[^>]*/>', '<joint name="j4" type="ball"/>', (tmp_path / "ARM.XML").read_text())
    with pytest.raises(InputError, match="j4 is a ball joint"):
        hand_spec(str(_written(tmp_path / "ball.xml", text)))
    with pytest.raises(InputError, match="a robot is named by a string"):
        hand_spec(None)
    assert hand_spec(Path(six_joint_arm(tmp_path / "ok.xml"))).found.palm == "palm"


def test_jaws_that_cannot_close_on_the_blocks_are_refused():
    from dmptamp.world.arms import ArmGeometry
    from dmptamp.world.grid import CubeSize
    from dmptamp.world.jaw_hand import MeasuredHand, PandaGeometry

    panda = PandaGeometry()
    hand = MeasuredHand(panda.wrist, panda.palm, panda.finger_closed, panda.finger_axis, -0.027, 0.04)
    with pytest.raises(InputError, match="too narrow for the wide_jaws.xml's jaws, which close only to 0.054 m"):
        ArmGeometry(arm="wide_jaws.xml", measured=hand).check_blocks(CubeSize(), 0.02)


def test_a_journal_of_another_arm_file_is_not_resumed(arm_file, reduced_policy):
    from dmptamp.experiments.engines.execution import journal_header
    from dmptamp.experiments.spec import ExperimentSpec

    before = journal_header(ExperimentSpec.of(runs=1, robot=str(arm_file)), reduced_policy)
    arm_file.write_text(arm_file.read_text().replace('range="-2.8 2.8"', 'range="-2.7 2.7"', 1))
    after = journal_header(ExperimentSpec.of(runs=1, robot=str(arm_file)), reduced_policy)
    assert before["robot_sha256"] != after["robot_sha256"] and before["experiment"] == after["experiment"]
    assert "robot_sha256" not in journal_header(ExperimentSpec.of(runs=1), reduced_policy)   # built-in: as before


def test_an_arm_whose_start_sweeps_the_blocks_away_is_exit_2(tmp_path, reduced_policy, capsys):
    huge = six_joint_arm(tmp_path / "huge.xml", scale=10.0)    # reaches the cells, but its links cross the grid
    policy = reduced_policy.save(tmp_path / "policy.npz")
    assert main(["run", "--robot", str(huge), "--runs", "1", "--policy", str(policy)]) == 2
    assert "starting posture moves cube" in capsys.readouterr().err

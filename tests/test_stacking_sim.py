"""Towers in MuJoCo: the stacking world executed with friction grasps, observed, and judged.

Every run here is real physics (`sim.StackSimulation`): blocks are grasped by the pads' friction,
never welded or teleported; a released block must stand within 3 mm of its support's centre.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dmptamp.errors import InputError, OutOfRangeError
from dmptamp.grounding.core import Refusal
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.stack_simulation import StackSimulation, stack_settings
from dmptamp.tamp.stacking import run_stacks
from dmptamp.task.files import read_any_task
from dmptamp.task.strips import Action
from dmptamp.world.observation import CubePose, SuccessCriteria
from dmptamp.world.obstacles import Box, describe, sweeps
from dmptamp.world.stack_geometry import footprint, rotated_xy, stack_boxes
from dmptamp.world.stack_observation import observe_stacks
from dmptamp.world.stacks import (
    BlockSize,
    On,
    Place,
    Scene,
    StackTask,
    as_cube,
    cube_scene,
    row_places,
)
from test_hostile_input import cli

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory, reduced_policy) -> Path:
    return reduced_policy.save(tmp_path_factory.mktemp("stacks") / "policy.npz")


def towers(path: Path, policy: Path, tmp_path: Path, *options: str) -> dict:
    out = tmp_path / "run.json"
    code, _, err = cli("run", "--task", str(path), "--policy", str(policy), "--json", str(out), *options)
    assert code == 0, err
    return json.loads(out.read_text())


def assert_clean(data: dict) -> None:
    t = data["totals"]
    assert t["tasks_completed"] == t["runs"] and t["first_attempt"] == t["actions"] == t["succeeded"]
    assert t["collisions"] == 0 and t["fell"] == 0 and t["refused"] == 0
    assert t["worst_offset_mm"] <= 3.0


@pytest.mark.parametrize("robot", ["gripper", "panda"])
def test_a_six_block_tower_is_reversed_with_friction_grasps(policy_file, tmp_path, robot):
    data = towers(ROOT / "examples" / "tower.toml", policy_file, tmp_path, "--robot", robot)
    assert_clean(data)
    run = data["runs"][0]
    assert run["completed"] and len(run["actions"]) == 6
    assert run["final"]["p2"] == ["f", "e", "d", "c", "b", "a"]   # the new tower: f at the bottom, a on top


@pytest.mark.parametrize("robot", ["gripper", pytest.param("panda", marks=pytest.mark.slow)])
def test_ten_blocks_spread_on_the_table_become_one_tower(policy_file, tmp_path, robot):
    """Each block is set down on its support's centre, not where the TCP would put it: it lags in the Panda's
    pads by about 1 mm, and set down there the Panda's tower falls at its eighth or ninth block."""
    data = towers(ROOT / "examples" / "blocksworld" / "bw-10.pddl", policy_file, tmp_path, "--robot", robot)
    assert_clean(data)
    assert data["totals"]["worst_offset_mm"] <= 1.0
    final = data["runs"][0]["final"]
    assert ["j", "i", "h", "g", "f", "e", "d", "c", "b", "a"] in final.values()


@pytest.mark.parametrize("path", sorted((ROOT / "examples" / "blocksworld").glob("bw-0*.pddl")), ids=lambda p: p.stem)
def test_the_competition_problems_run_and_reach_their_goals(policy_file, tmp_path, path):
    data = towers(path, policy_file, tmp_path)
    assert_clean(data)


def test_blocks_of_three_sizes_shuffle_between_grid_cells(policy_file, tmp_path):
    data = towers(ROOT / "examples" / "shuffle.toml", policy_file, tmp_path)
    assert_clean(data)
    assert data["runs"][0]["final"]["cell13"] == ["big", "cube", "small"]


def test_random_towers_run_from_their_seed_and_say_so_on_any_engine(policy_file, tmp_path):
    out = tmp_path / "r.json"
    args = ("run", "--scene", "stacks", "--places", "3", "--blocks", "4", "--runs", "2", "--seed", "3",
            "--policy", str(policy_file), "--json", str(out))
    code, _, err = cli(*args)
    assert code == 0, err
    first = json.loads(out.read_text())
    assert first["experiment"] == {"scene": "stacks", "runs": 2, "seed": 3, "planner": "fd", "robot": "gripper",
                                   "feedback": "on", "places": 3, "blocks": 4}
    assert_clean(first)
    code, _, err = cli(*args, "--workers", "2")   # in two local worker processes: the same runs
    assert code == 0 and "2 local worker processes" in err, err
    again = json.loads(out.read_text())
    for run in (*first["runs"], *again["runs"]):   # wall-clock times aside, the same seed gives the same JSON
        run.pop("seconds")
        run.pop("planning_s")
        for action in run["actions"]:
            for key in ("task_s", "exec_s"):
                action.pop(key)
            for move in ("pick", "place"):
                action[move].pop("motion_s")
    assert again["runs"] == first["runs"]


@pytest.mark.parametrize("option, words", [
    (("--grasp", "fixed"), "--grasp: not for towers"),
    (("--vary-sizes",), "--vary-sizes: not for towers"),
    (("--dynamic", "intruder"), "--dynamic: not for towers"),
    (("--figures", "figs"), "--figures: not for towers"),
    (("--ray", "--video", "v.mp4"), "--video is not written by Ray tasks"),
    (("--places", "3"), "only with --scene stacks"),
])
def test_options_towers_do_not_take_are_one_line(policy_file, option, words):
    code, _, err = cli("run", "--task", str(ROOT / "examples" / "tower.toml"), "--policy", str(policy_file), *option)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err


# -- falls, refusals and the observation -------------------------------------------------------------

def test_a_tower_that_falls_is_seen_as_fallen_never_as_stacked():
    scene = Scene(row_places(2), {b: BlockSize() for b in "abc"})
    hand = hand_spec("gripper")
    sim = StackSimulation(scene, {"p1": ("a", "b", "c"), "p2": ()}, settings=sim_settings(hand, as_cube(BlockSize())))
    assert sim.observe_stacks().stacks["p1"] == ("a", "b", "c") and not sim.observe_stacks().fallen
    sim._put("c", np.array([0.03, 0.0, 0.10]))   # c half off b: it tips over (a fault someone else made)
    sim.hold(1.0)
    seen = sim.observe_stacks()
    assert "c" in seen.fallen and seen.stacks["p1"] == ("a", "b")


def test_a_move_beyond_the_policys_range_is_refused_with_its_reason(reduced_policy):
    scene = Scene((Place("p1", 0.0, 0.0), Place("p2", 0.1, 0.0), Place("p3", 0.2, 0.0)),
                  {b: BlockSize() for b in "abcdef"})
    stacks = {"p1": ("a",), "p2": ("b", "c", "d", "e", "f"), "p3": ()}   # a 0.2 m tower between a and p3
    grounder = StackGrounder(reduced_policy, scene)
    with pytest.raises(OutOfRangeError, match=r"needs r_c = \d\.\d\d .* beyond the policy's trained r_c\*"):
        grounder.ground(Action("pickplace", ("p1", "p3", "a")), stacks, np.array([0.0, -0.1, 0.02]))
    here = grounder.ground(Action("pickplace", ("p1", "p2", "a")), {"p1": ("a",), "p2": (), "p3": ()},
                           np.array([0.0, 0.0, 0.05]))   # the hand already over a: straight down, no shape
    assert here.pick.kind == "turn" and np.allclose(here.pick.positions[-1], [0.0, 0.0, 0.02])


def test_the_observation_builds_stacks_from_the_table_up():
    scene = Scene(row_places(2), {b: BlockSize() for b in "abcd"})
    upright = np.eye(3)
    poses = {"a": CubePose(np.array([0.0, 0.0, 0.02]), upright), "b": CubePose(np.array([0.001, 0.0, 0.06]), upright),
             "c": CubePose(np.array([0.1, 0.0, 0.02]), upright),
             "d": CubePose(np.array([0.13, 0.0, 0.06]), upright)}   # d hangs 30 mm off c's centre: beside its top
    seen = observe_stacks(poses, scene, SuccessCriteria())
    assert seen.stacks == {"p1": ("a", "b"), "p2": ("c",)} and seen.fallen == ("d",)


# -- the motion between heights ------------------------------------------------------------------------

def test_upright_placement_is_roto_dilatation_on_level_moves_and_keeps_vertical_ends():
    dmp = DMP()
    canonical = dmp.rollout(dmp.theta_demo)
    y0, level, up = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.1, 0.02]), np.array([0.2, 0.1, 0.3])
    length = dmp.cfg.demo_length
    assert np.array_equal(Placement.upright(y0, level, length).apply(canonical),
                          Placement.between(y0, level, length).apply(canonical))
    path = Placement.upright(y0, up, length).apply(canonical)
    assert np.allclose(path[-1], up, atol=1e-3)
    m = Placement.upright(y0, up, length).rotation
    assert np.allclose(m[:, 2] / np.linalg.norm(m[:, 2]), [0.0, 0.0, 1.0])   # the shape's "up" stays vertical


def test_the_sloped_description_is_the_level_one_where_start_and_goal_are_level():
    parts = [Box((0.0, 0.0), (0.02, 0.02), -0.02, 0.02)]
    blocks = [Box((0.1, 0.0), (0.02, 0.02), 0.0, 0.12)]
    start, goal = np.array([0.0, 0.0, 0.02]), np.array([0.2, 0.0, 0.02])
    swept = sweeps(start, goal, parts, blocks)
    level = describe(start, goal, swept, 19, clearance=0.1, margin=0.01)
    assert describe(start, goal, swept, 19, clearance=0.1, margin=0.01, sloped=True) == level
    higher = describe(start, goal + [0, 0, 0.1], swept, 19, clearance=0.1, margin=0.01, sloped=True)
    assert higher.height < level.height   # a line rising towards the tower's top needs less above it


@pytest.mark.parametrize("robot", ["gripper", "panda"])
def test_blocks_on_places_with_a_yaw_stand_turned_and_are_stacked_square(reduced_policy, robot):
    """A tower on a place turned 60°, of blocks from a square place and one turned −30°: the hand grasps each
    block along its faces and turns it by the least turn onto the tower (60° is −30° for a square block),
    every block within 5° of it.  Grounded in the world's frame, the hand's turned boxes refused the grasps."""
    scene = Scene((Place("p1", 0.0, 0.0), Place("p2", 0.15, 0.0, yaw=60.0), Place("p3", 0.0, 0.15, yaw=-30.0)),
                  {b: BlockSize() for b in "abcd"})
    task = StackTask(scene, {"p1": ("a", "b"), "p2": ("c",), "p3": ("d",)}, (On("a", "c"), On("b", "a"), On("d", "b")))
    hand = hand_spec(robot)
    sim = StackSimulation(scene, task.initial, settings=stack_settings(hand, scene))
    assert sim.cube_poses()["d"].yaw_deg() == pytest.approx(-30.0, abs=0.1)
    record = run_stacks(sim, StackGrounder(reduced_policy, scene, hand=hand, rng=np.random.default_rng(0)), task)
    assert record.completed and all(a.success and a.first_attempt and not a.collision for a in record.actions)
    assert record.final["p2"] == ("c", "a", "b", "d") and max(record.offsets) < 0.001
    assert all(abs(sim.cube_poses()[b].yaw_deg() + 30.0) < 1.0 for b in "abcd")


def test_a_turned_footprint_is_bounded_in_any_frame():
    size = BlockSize(0.06, 0.04, 0.04)
    assert footprint(size, 0.0, 0.0) == (0.03, 0.02) and footprint(size, 90.0, 0.0) == (0.02, 0.03)
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    assert footprint(size, 30.0, 0.01) == pytest.approx((0.03 * c + 0.02 * s + 0.01, 0.03 * s + 0.02 * c + 0.01))
    scene = Scene((Place("p1", 0.1, 0.0, yaw=30.0), Place("p2", 0.25, 0.0)), {"a": size})
    [box] = stack_boxes(scene, {"p1": ("a",), "p2": ()}, 0.0, frame=30.0).values()   # square in its own frame
    assert box.half == pytest.approx((0.03, 0.02)) and box.centre == pytest.approx((0.1 * c, -0.1 * s))
    assert rotated_xy(rotated_xy(np.array([0.1, 0.2, 0.3]), 30.0), -30.0) == pytest.approx([0.1, 0.2, 0.3])


def test_every_example_file_reads(tmp_path):
    for name in ("tower.toml", "shuffle.toml"):
        assert isinstance(read_any_task(ROOT / "examples" / name), StackTask)


def test_the_python_api_builds_plans_and_simulates_towers(reduced_policy):
    import dmptamp

    scene = dmptamp.Scene((dmptamp.Place("p1", 0.0, 0.0), dmptamp.Place("p2", 0.15, 0.0)),
                          {"red": dmptamp.BlockSize(), "blue": dmptamp.BlockSize(0.04, 0.04, 0.03)})
    task = dmptamp.StackTask(scene, {"p1": ("red", "blue")}, (dmptamp.On("red", "blue"),))   # red on blue
    assert [str(a) for a in dmptamp.plan(task).actions] == ["pickplace red p2 blue", "pickplace p1 blue red"]
    record = dmptamp.simulate(task, reduced_policy)
    assert record.completed and record.final["p2"] == ("blue", "red") and max(record.offsets) < 0.003
    assert isinstance(dmptamp.read_task(ROOT / "examples" / "tower.toml"), dmptamp.StackTask)
    assert isinstance(dmptamp.read_task(ROOT / "examples" / "swap.toml"), dmptamp.Task)


def test_faults_between_stacks_are_each_detected_and_recovered(policy_file, tmp_path):
    out = tmp_path / "f.json"
    code, _, err = cli("run", "--scene", "stacks", "--places", "4", "--blocks", "5", "--runs", "3", "--seed", "1",
                       "--faults", "0.5", "--policy", str(policy_file), "--json", str(out))
    data = json.loads(out.read_text())
    t = data["totals"]
    kinds = {f["kind"] for run in data["runs"] for f in run["faults"]}
    assert code == 0, err
    assert t["faults_injected"] >= 3 and t["faults_detected"] == t["faults_injected"] and kinds >= {"slip", "nudge"}
    assert t["tasks_completed"] == 3 and t["collisions"] == 0 and t["fell"] == 0
    assert data["faults"] == {"rate": 0.5, "kinds": ["slip", "nudge", "move"]}


def test_a_block_pushed_off_its_tower_is_put_back_from_where_it_lies(reduced_policy):
    from dmptamp.grounding.stacks import OFF_PLACE

    scene = Scene(row_places(3), {b: BlockSize() for b in "abc"})
    task = StackTask(scene, {"p1": ("a", "b"), "p2": ("c",)}, (On("c", "b"),))
    sim = StackSimulation(scene, task.initial, settings=sim_settings(hand_spec("gripper"), as_cube(BlockSize())))
    assert sim.put_block("b", np.array([0.0, -0.08, 0.02]), clearance=0.005, settle=0.2)   # b off a, on the table
    assert not sim.put_block("c", np.array([0.0, -0.08, 0.02]), clearance=0.005, settle=0.2)   # b is there: refused
    record = run_stacks(sim, StackGrounder(reduced_policy, scene), task)
    assert record.completed and record.anomalies[0].what == "off every support"
    assert str(record.actions[0].action).startswith(f"pickplace {OFF_PLACE}")


@pytest.mark.slow
def test_the_demo_builds_a_tower_on_video_and_the_report_shows_it(reduced_policy, tmp_path, few_frames):
    from dmptamp.cli.demo import tower_run
    from dmptamp.experiments.reporting.report import write_report

    tower_run(reduced_policy, tmp_path, seed=0, robot="gripper")
    tower = json.loads((tmp_path / "tower.json").read_text())
    assert_clean(tower)
    assert ["b6", "b5", "b4", "b3", "b2", "b1"] in tower["runs"][0]["final"].values()
    assert (tmp_path / "tower.mp4").stat().st_size > 10_000
    (tmp_path / "run.json").write_text(json.dumps({"totals": {}, "runs": []}))
    html = write_report(tmp_path).read_text()
    assert "A tower" in html and "a tower built" in html and "data:video/mp4" in html


def test_a_block_released_more_than_3_mm_off_its_supports_centre_fails_its_action():
    from dmptamp.world.observation import Handling
    from dmptamp.world.stack_observation import StackCriteria, check_stack_action

    scene = Scene(row_places(2), {b: BlockSize() for b in "ab"})
    upright = np.eye(3)
    before = {"a": CubePose(np.array([0.0, 0.0, 0.02]), upright), "b": CubePose(np.array([0.1, 0.0, 0.02]), upright)}
    held = Handling([], 0.04, 0.0)
    rules = (SuccessCriteria(), StackCriteria())
    for off, ok in ((0.002, True), (0.004, False)):
        after = {**before, "b": CubePose(np.array([off, 0.0, 0.06]), upright)}
        verdict = check_stack_action(scene, ("b", "a"), (before, after), held, rules)
        assert verdict.success is ok, verdict.failures
    assert "off a's centre" in verdict.failures[0]


def test_a_run_whose_goal_holds_with_a_block_tipped_over_is_not_completed(reduced_policy):

    scene = Scene(row_places(3), {b: BlockSize() for b in "abc"})
    task = StackTask(scene, {"p1": ("a",), "p2": ("b",), "p3": ("c",)}, (On("a", "p1"),))   # holds from the start
    sim = StackSimulation(scene, task.initial, settings=sim_settings(hand_spec("gripper"), as_cube(BlockSize())))
    sim._put("c", np.array([0.05, 0.2, 0.02]), np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]))
    sim.hold(0.5)   # c on its side, off every place
    record = run_stacks(sim, StackGrounder(reduced_policy, scene), task)
    assert "c" in record.fallen and not record.completed and "cannot be grasped" in record.reason


def test_a_block_lying_beside_a_tower_is_picked_straight_down_from_above_it(reduced_policy):
    """Pushed off, a block may land beside a tower: the line to it from above the towers passes the tower's
    side (r_c beyond r_c*), so its pick comes straight down onto it from above the tower — unless the open
    hand would come within 1 cm of the tower on the way down (refused, with the policy's reason).  The jaws
    close along the block's faces, as it lies turned."""
    scene = Scene(row_places(3), {b: BlockSize() for b in "abcde"})
    grounder = StackGrounder(reduced_policy, scene)
    stacks = {"p1": (), "p2": ("a", "b", "c", "d"), "p3": ()}   # a 16 cm tower on p2
    tcp = np.array([*scene.xy("p1"), 0.03])
    beside = scene.xy("p2") + [0.0, 0.065]   # 25 mm from the tower's side, the jaws opening towards it
    pick = grounder.ground_loose("e", (beside, 0.0), "p3", stacks, tcp).pick
    down = np.all(np.abs(pick.positions[:, :2] - beside) < 1e-9, axis=1)
    first = int(np.argmax(down))
    assert down[first:].all() and pick.positions[first, 2] > 0.16 and abs(pick.positions[-1, 2] - 0.02) < 1e-9
    turned = grounder.ground_loose("e", (beside, 20.0), "p3", stacks, tcp).pick
    assert turned.yaw_end % 90.0 == pytest.approx(20.0) and turned.positions[-1] == pytest.approx(pick.positions[-1])
    with pytest.raises(OutOfRangeError, match="the pick needs r_c .*; straight down from above, the open hand "
                                              "would come within 10 mm of [abcd]$"):   # 6 mm from the tower
        grounder.ground_loose("e", (scene.xy("p2") + [0.0, 0.046], 0.0), "p3", stacks, tcp)


def test_a_pick_that_starts_over_its_block_keeps_the_open_hand_off_its_neighbours(reduced_policy):
    """Straight down from where the hand stands (a retry after a slip): with the jaws along Y a finger would
    come down into the 14 mm beside the block it is to be put back onto (unchecked, one touched it), so the
    jaws turn along X."""
    scene = Scene(row_places(3), {b: BlockSize() for b in "ab"})
    grounder = StackGrounder(reduced_policy, scene)
    lying = scene.xy("p3") - [0.0, 0.054]   # a, pushed off, 14 mm from b along Y
    grounded = grounder.ground_loose("a", (lying, 0.0), "b", {"p1": (), "p2": (), "p3": ("b",)},
                                     np.array([*lying, 0.1]))
    assert grounded.pick.kind == "turn" and grounded.pick.yaw_end == 90.0


@pytest.mark.ray
def test_towers_on_a_local_ray_instance_are_the_serial_runs(policy_file, tmp_path):
    args = ("run", "--scene", "stacks", "--places", "3", "--blocks", "4", "--runs", "2", "--seed", "5",
            "--policy", str(policy_file))
    runs = []
    for engine in ((), ("--ray",)):
        out = tmp_path / f"{len(engine)}.json"
        code, _, err = cli(*args, *engine, "--json", str(out))
        assert code == 0, err
        runs.append([{k: v for k, v in r.items() if k not in ("seconds", "planning_s", "actions")}
                     for r in json.loads(out.read_text())["runs"]])
    assert runs[0] == runs[1]


def test_the_api_runs_towers_on_workers_and_refuses_a_video_from_ray(reduced_policy, tmp_path):
    from dmptamp.api import experiment
    from dmptamp.experiments.stacking import StackSpec

    spec = StackSpec(runs=2, seed=5, places=3, blocks=4)
    with pytest.raises(InputError, match="video is not written by Ray tasks"):
        experiment(reduced_policy, spec, ray="local", video=tmp_path / "v.mp4")
    with pytest.raises(InputError, match="resume: not for towers"):
        experiment(reduced_policy, spec, json=tmp_path / "r.json", resume=True)
    serial, two = experiment(reduced_policy, spec), experiment(reduced_policy, spec, workers=2)
    assert [r.record.plan_length for r in serial.runs] == [r.record.plan_length for r in two.runs]
    assert serial.totals.actions == two.totals.actions and two.totals.tasks_completed == 2


def _beyond_a_tower(height: int) -> tuple[StackTask, StackSimulation]:
    """A block on p4 to go to p2, beyond a tower of `height` blocks on p3, the row nearer the Panda's base."""
    scene = cube_scene(4, height + 1)
    names = list(scene.blocks)
    stacks = {"p1": (), "p2": (), "p3": tuple(names[:height]), "p4": (names[height],)}
    hand = hand_spec("panda")
    return (StackTask(scene, stacks, (On(names[height], "p2"),)),
            StackSimulation(scene, stacks, settings=stack_settings(hand, scene)))


@pytest.mark.parametrize("height, touches", [(5, False), (6, True)])
def test_the_pandas_links_above_its_hand_are_checked_before_it_moves(reduced_policy, height, touches):
    """Grounding models the hand alone; over a six-block tower the Panda's forearm (link 5) would touch the
    top block. The reach check says so before the hand moves, and the move, executed, does touch it."""
    task, sim = _beyond_a_tower(height)
    block = task.goal[0].block
    grounder = StackGrounder(reduced_policy, task.scene, hand=hand_spec("panda"), rng=np.random.default_rng(0))
    move = grounder.ground(Action("pickplace", ("p4", "p2", block)), task.initial, sim.tcp,
                           hand_yaw=sim.hand_yaw).pickplace("p4")
    if touches:
        with pytest.raises(Refusal, match=rf"the Panda's panda0_link5 would pass within \d+ mm of b{height} "
                                          "on the pick path") as refused:
            sim.check_reach(move)
        assert refused.value.in_way == (f"b{height}",)
    else:
        sim.check_reach(move)
    assert bool(sim.execute_pickplace(move).verdict.touches) == touches


def test_a_move_the_pandas_forearm_refuses_is_planned_around(reduced_policy):
    """Fed back, the refusal makes the planner take the tower's top block away first: no collision."""
    task, sim = _beyond_a_tower(6)
    record = run_stacks(sim, StackGrounder(reduced_policy, task.scene, hand=hand_spec("panda")), task)
    assert record.completed and not any(a.collision for a in record.actions)
    assert [str(a.action) for a in record.actions] == ["pickplace b5 p1 b6", "pickplace p4 p2 b7"]
    assert "panda0_link5 would pass within" in record.constraints[0].reason

"""Pick-and-place in MuJoCo with hand-made paths: success, determinism, and detected failures."""

import numpy as np
import pytest

from dmptamp.control.execution import PickPlace
from dmptamp.errors import InputError
from dmptamp.sim import GripperSpec, SimSettings, Simulation, trapezoid_path, trapezoid_pickplace
from dmptamp.world.grid import CubeSize, GridSpec, Layout, cube_cells, perturbed_layout, random_task
from dmptamp.world.hands import start_pose


def random_pickplaces(sim, state, rng, n):
    """Move random cubes to the free cell along trapezoids; check each action and the observation."""
    reports = []
    for _ in range(n):
        target = next(c for c, v in state.items() if v is None)
        cube = str(rng.choice(sorted(cube_cells(state))))
        source = cube_cells(state)[cube]
        reports.append(sim.execute_trapezoid(cube, source, target))
        state[source], state[target] = None, cube
        assert reports[-1].success, reports[-1].failure
        assert sim.observe().state == state
    return reports


DEFAULT_CUBE = CubeSize()


def run_task(seed, cube=DEFAULT_CUBE, n=6):
    rng = np.random.default_rng(seed)
    layout = perturbed_layout(GridSpec(), cube, rng)
    state, _ = random_task(layout.grid, 8, rng)
    sim = Simulation(layout, state)
    return sim, random_pickplaces(sim, state, rng, n)


@pytest.mark.slow
def test_random_pickplaces_succeed_and_are_deterministic():
    sim_a, reports_a = run_task(seed=11, n=30)
    sim_b, reports_b = run_task(seed=11, n=30)
    assert [(r.cube, r.source, r.target, r.verdict.slip) for r in reports_a] == \
           [(r.cube, r.source, r.target, r.verdict.slip) for r in reports_b]
    for cube, pose in sim_a.cube_poses().items():
        assert np.array_equal(pose.pos, sim_b.cube_poses()[cube].pos)
    assert all(r.verdict.slip < 0.001 and r.verdict.touches == () for r in reports_a)


@pytest.mark.parametrize("L, H", [(0.048, 0.112), (0.024, 0.112), (0.024, 0.032)])
def test_tall_wide_and_small_blocks_are_grasped_and_placed(L, H):
    _, reports = run_task(seed=5, cube=CubeSize(L, H), n=3)
    assert all(abs(r.verdict.grip_gap - L) < 0.002 for r in reports)


def three_cubes(hand_over="cell13"):
    """cube1 on cell11, cube2 on cell12 (its X neighbour), cube3 on cell14 (its Y neighbour)."""
    layout = Layout()
    state = {c: None for c in layout.grid.cells}
    state.update(cell11="cube1", cell12="cube2", cell14="cube3")
    sim = Simulation(layout, state, tcp=np.array([*layout.xy(hand_over), 0.02]))
    return sim


def test_a_place_path_through_a_neighbouring_cube_is_a_collision():
    sim = three_cubes()
    pick = trapezoid_path(sim.tcp, sim.grasp_pose("cell11"), 0.08)
    low = np.linspace(sim.grasp_pose("cell11"), sim.grasp_pose("cell13"), 100) + [0, 0, 0.01]
    place = np.concatenate([pick[-1:], low, [sim.grasp_pose("cell13")]])
    report = sim.execute_pickplace(PickPlace(pick, place, "cube1", "cell11", "cell13"))
    assert not report.success
    assert {(t.actor, t.other) for t in report.verdict.touches} >= {("cube1", "cube2")}
    assert all(t.phase == "place" for t in report.verdict.touches)
    assert "cube2 moved" in "; ".join(report.verdict.failures)


def test_an_open_hand_sweeping_along_the_jaw_axis_hits_cubes_and_then_the_table():
    sim = three_cubes(hand_over="cell17")
    sweep = np.concatenate([np.linspace(sim.tcp, sim.grasp_pose("cell11"), 100),
                            [sim.grasp_pose("cell11") - [0, 0, 0.015]]])
    place = trapezoid_path(sweep[-1], sim.grasp_pose("cell17"), 0.1)
    report = sim.execute_pickplace(PickPlace(sweep, place, "cube1", "cell11", "cell17"))
    touched = {(t.actor, t.other) for t in report.verdict.touches if t.phase == "pick"}
    assert touched >= {("hand", "cube3"), ("hand", "table")}  # (cube3, pushed, may also hit cube1)
    assert "hand touched cube3" in report.verdict.failures and not report.success


def test_open_jaws_straddle_cubes_when_sweeping_across_the_jaw_axis():
    sim = three_cubes(hand_over="cell13")
    sweep = np.linspace(sim.tcp, sim.grasp_pose("cell11"), 100)   # along X through cube2, at grasp height
    place = trapezoid_path(sweep[-1], sim.grasp_pose("cell13"), 0.1)
    report = sim.execute_pickplace(PickPlace(sweep, place, "cube1", "cell11", "cell13"))
    assert report.success and report.verdict.touches == ()


def test_a_slippery_grasp_is_reported_and_the_friction_restored():
    sim = three_cubes()
    report = sim.execute_trapezoid("cube1", "cell11", "cell13", pad_friction=0.005)
    assert report.failure == f"cube1 slipped from the grasp ({report.verdict.slip * 1000:.0f} mm)"
    assert sim.observe().state["cell11"] == "cube1"          # it never left its cell
    assert sim.execute_trapezoid("cube1", "cell11", "cell13").success


def test_a_cube_that_slips_out_of_the_grasp_is_left_behind_not_dragged():
    """Along the jaw axis a closed, slippery grip pushes the cube with a finger: without the grasp
    check of the lift, this arc pushes it 35 mm, off its cell."""
    layout = Layout()
    sim = Simulation(layout, {c: ("cube1" if c == "cell11" else None) for c in layout.grid.cells})
    pick = trapezoid_path(sim.tcp, sim.grasp_pose("cell11"), 0.08)
    s = np.linspace(0.0, 1.0, 201)[:, None]
    arc = (1 - s) * sim.grasp_pose("cell11") + s * sim.grasp_pose("cell14") + 0.03 * np.sin(np.pi * s) * [0, 0, 1]
    report = sim.execute_pickplace(PickPlace(pick, arc, "cube1", "cell11", "cell14"), pad_friction=0.001)
    assert report.failure.startswith("cube1 slipped from the grasp")
    assert sim.observe().state["cell11"] == "cube1" and sim.observe().elsewhere == ()
    assert len(report.tracking.place) < len(arc)     # the action ended at the check
    with pytest.raises(InputError, match="lift before the place path"):
        SimSettings(lift=0.004)


def test_the_first_pick_starts_over_the_free_cell():
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(0))
    free = next(c for c, v in state.items() if v is None)
    sim = Simulation(layout, state)
    np.testing.assert_allclose(start_pose(layout, state), [*layout.xy(free), 0.02])
    np.testing.assert_allclose(sim.tcp, start_pose(layout, state), atol=1e-4)
    assert sim.observe().state == state and sim.observe().elsewhere == ()


def test_bad_requests_are_refused():
    sim = three_cubes()
    ok_pick, ok_place = trapezoid_pickplace(sim.tcp, sim.grasp_pose("cell11"), sim.grasp_pose("cell13"), 0.04, 0.02)
    with pytest.raises(InputError, match="pick path starts"):
        sim.execute_pickplace(PickPlace(ok_pick + [0.05, 0, 0], ok_place, "cube1", "cell11", "cell13"))
    with pytest.raises(InputError, match="place path starts"):
        sim.execute_pickplace(PickPlace(ok_pick, ok_place[1:] + [0, 0, 0.05], "cube1", "cell11", "cell13"))
    with pytest.raises(InputError, match="unknown cube"):
        sim.execute_pickplace(PickPlace(ok_pick, ok_place, "cube9", "cell11", "cell13"))
    with pytest.raises(InputError, match="unknown cell"):
        sim.execute_pickplace(PickPlace(ok_pick, ok_place, "cube1", "cell11", "cell10"))
    with pytest.raises(InputError, match=r"\(n, 3\)"):
        sim.execute_pickplace(PickPlace(ok_pick[:, :2], ok_place, "cube1", "cell11", "cell13"))
    with pytest.raises(InputError, match="two time steps"):
        SimSettings(timestep=0.005)
    with pytest.raises(InputError, match="touch the table"):
        SimSettings(hand=GripperSpec(finger_reach=0.025))
    with pytest.raises(InputError, match="too wide"):
        Simulation(Layout(cube=CubeSize(0.08, 0.04)), {c: None for c in GridSpec().cells})
    with pytest.raises(InputError, match="no free cell"):
        start_pose(Layout(grid=GridSpec(1, 2)), {"cell11": "cube1", "cell12": "cube2"})


def test_someone_else_sets_cubes_down_and_takes_them_away_through_the_simulation():
    """The methods fault injection uses: a set-down too close to a cube is refused and changes nothing."""
    layout = Layout()
    state = {c: None for c in layout.grid.cells}
    state.update(cell11="cube1", cell12="cube2")
    sim = Simulation(layout, state)
    before = sim.data.qpos.copy()
    too_close = layout.xy("cell12") + np.array([-0.042, 0.0])          # 2 mm from cube2's face
    assert not sim.set_cube_down("cube1", too_close, clearance=0.005, settle=0.05)
    assert np.array_equal(sim.data.qpos, before)
    assert sim.set_cube_down("cube1", layout.xy("cell19"), clearance=0.005, settle=0.05)
    assert sim.observe().state["cell19"] == "cube1" and sim.observe().state["cell11"] is None
    sim.take_off_table("cube2", settle=0.05)
    assert sim.cube_poses()["cube2"].pos[2] < -0.5 and sim.observe().elsewhere == ("cube2",)
    with pytest.raises(InputError, match="unknown cube 'cube9'"):
        sim.take_off_table("cube9", settle=0.05)


# -- grasp yaw and fail-safe grasping (issue: two grasp orientations) --------------------------------

def lone_cube(cell="cell11"):
    layout = Layout()
    return Simulation(layout, {c: ("cube1" if c == cell else None) for c in layout.grid.cells})


def test_the_hand_turns_as_its_path_says_and_grasps_with_the_jaws_along_x():
    sim = lone_cube()
    pick = trapezoid_path(sim.tcp, sim.grasp_pose("cell11"), 0.08)
    place = trapezoid_path(pick[-1], sim.grasp_pose("cell15"), 0.08)
    turn = np.linspace(0.0, 90.0, len(pick))
    report = sim.execute_pickplace(PickPlace(pick, place, "cube1", "cell11", "cell15", pick_yaw=turn,
                                             place_yaw=np.full(len(place), 90.0)))
    assert report.success, report.failure
    assert abs(sim.hand_yaw - 90.0) < 0.5
    assert abs(sim.cube_poses()["cube1"].yaw_deg()) < 1.0            # square on its cell
    with pytest.raises(InputError, match="finite yaws"):
        sim.execute_pickplace(PickPlace(place[::-1], pick[::-1], "cube1", "cell15", "cell11", pick_yaw=turn[:3]))


def test_a_slipped_grasp_is_caught_by_the_lift_before_a_short_low_move_drags_the_block():
    """A put-back move that never rises 10 mm, along the jaw axis, where a finger pushes a block it does not
    hold: before the lift, its grasp check came only at the end,
    after dragging the block along (128–144 mm measured in a Panda run)."""
    sim = lone_cube()
    pick = trapezoid_path(sim.tcp, sim.grasp_pose("cell11"), 0.08)
    low = np.linspace(sim.grasp_pose("cell11"), sim.grasp_pose("cell11") + [0.0, 0.03, 0.0], 60) + [0, 0, 0.003]
    before = sim.cube_poses()["cube1"].pos.copy()
    report = sim.execute_pickplace(PickPlace(pick, low, "cube1", "cell11", "cell11"), pad_friction=0.001)
    assert report.failure.startswith("cube1 slipped from the grasp")
    assert np.linalg.norm(sim.cube_poses()["cube1"].pos[:2] - before[:2]) < sim.criteria.slip_tolerance
    assert len(report.tracking.place) == 1                          # only the lift: no lateral motion at all
    assert report.verdict.touches == ()


def test_jaws_that_close_on_nothing_never_follow_the_place_path():
    sim = lone_cube()
    pick = trapezoid_path(sim.tcp, sim.grasp_pose("cell13"), 0.08)   # cube1 is on cell11, not cell13
    place = trapezoid_path(pick[-1], sim.grasp_pose("cell15"), 0.08)
    report = sim.execute_pickplace(PickPlace(pick, place, "cube1", "cell13", "cell15"))
    assert report.failure.startswith("cube1 not grasped")
    assert np.allclose(sim.tcp, pick[-1], atol=0.002)                # it stayed where it closed


# -- blocks at rest sleep (SimSettings.sleep) ------------------------------------------------------------------

def _asleep(sim, cube):
    return sim.data.tree_asleep[sim.model.body_treeid[sim.model.body(cube).id]] >= 0


def test_blocks_at_rest_sleep_and_wake_when_touched_or_moved():
    """Asleep while nothing touches them; the cube the hand picks wakes and is carried; a sleeping block that a
    fault sets down elsewhere is seen there; with `sleep=False` nothing ever sleeps."""
    layout = Layout()
    state = {c: None for c in layout.grid.cells}
    state.update(cell11="cube1", cell12="cube2", cell19="cube3")
    sim = Simulation(layout, state)
    sim.hold(0.4, "reset")   # still for a tenth of a second or two at the sleep tolerance (`SLEEP_TOLERANCE`)
    assert all(_asleep(sim, c) for c in ("cube1", "cube2", "cube3"))
    assert not sim.data.tree_asleep[sim.model.body_treeid[sim.model.body("hand").id]] >= 0   # actuated: never
    report = sim.execute_trapezoid("cube1", "cell11", "cell13")
    assert report.success and sim.observe().state["cell13"] == "cube1"
    assert _asleep(sim, "cube3")
    assert sim.set_cube_down("cube3", layout.xy("cell17"), clearance=0.005, settle=0.1)   # a fault moves it
    assert sim.observe().state["cell17"] == "cube3" and sim.observe().state["cell19"] is None
    awake = Simulation(layout, state, settings=SimSettings(sleep=False))
    awake.hold(0.3, "reset")
    assert not any(_asleep(awake, c) for c in ("cube1", "cube2", "cube3"))


CHANGED_BY_SLEEP = ("seconds", "seconds_per_run", "motion_s_median_per_action", "r_c", "yaw", "offsets_mm",
                    "worst_offset_mm", "min_separation_m")


def _outcome(data):
    """An experiment's JSON without what the clock and the physics' last digits change: times, tracking, r_c and
    the grasp's yaw (of the blocks as observed), the towers' offsets, the separation from the forearm."""
    if isinstance(data, dict):
        return {k: _outcome(v) for k, v in data.items() if not (k.endswith(("_s", "_s_per_run")) or "tracking" in k
                or k in CHANGED_BY_SLEEP)}
    return [_outcome(v) for v in data] if isinstance(data, list) else data


SLEEPY_SPECS = {   # what wakes blocks: the hand (§3.4), faults that move them, the forearm (a mocap body), towers
    "§3.4": {"runs": 2, "seed": 3},
    "faults": {"runs": 2, "seed": 1, "faults": 0.5},
    "intruder": {"runs": 1, "seed": 0, "dynamic": ("intruder",), "dynamic_rate": 1.0},
    "towers": {"runs": 1, "seed": 2, "places": 4, "blocks": 5},
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", SLEEPY_SPECS)
def test_sleeping_blocks_change_no_outcome_of_an_experiment(kind, reduced_policy, monkeypatch):
    """An experiment with blocks asleep at rest and with every body awake: the same JSON but for the clocks, the
    tracking and the poses' last digits (r_c, the towers' offsets)."""
    import dataclasses

    from dmptamp.api import experiment
    from dmptamp.experiments.spec import ExperimentSpec
    from dmptamp.experiments.stacking import StackSpec
    from dmptamp.sim import hand_world

    options = SLEEPY_SPECS[kind]
    spec = StackSpec(**options) if kind == "towers" else ExperimentSpec.of(**options)
    asleep = _outcome(experiment(reduced_policy, spec).data)
    load = hand_world.HandWorld._load

    def awake(self, *args):
        self.settings = dataclasses.replace(self.settings, sleep=False)
        load(self, *args)

    monkeypatch.setattr(hand_world.HandWorld, "_load", awake)
    assert _outcome(experiment(reduced_policy, spec).data) == asleep


def test_a_simulation_that_blows_up_is_an_execution_error_naming_its_time_and_phase(tmp_path, monkeypatch):
    from dmptamp.errors import ExecutionError

    monkeypatch.chdir(tmp_path)   # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    sim = lone_cube()
    sim.data.xfrc_applied[sim.model.body("cube1").id, 2] = 1e30   # MuJoCo: "Nan, Inf or huge value in QACC"
    with pytest.raises(ExecutionError, match=r"the simulation became unstable at t = 0\.\d+ s \(move\)"):
        sim.step("move")

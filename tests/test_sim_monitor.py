"""The success check and the observation, on hand-made cube poses (no physics)."""

import numpy as np
import pytest

from dmptamp.world.grid import CubeSize, Layout
from dmptamp.world.observation import CubePose, Handling, SuccessCriteria, Touch, check_action, corner_excess, observe

LAYOUT = Layout(cube=CubeSize(0.04, 0.04))
CRITERIA = SuccessCriteria()


def rot_z(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def rot_x(deg):
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def on(cell, dx=0.0, dy=0.0, dz=0.0, rot=None):
    x, y = LAYOUT.xy(cell)
    return CubePose(np.array([x + dx, y + dy, 0.02 + dz]), np.eye(3) if rot is None else rot)


def test_bottom_vertices_and_tilt():
    pose = CubePose(np.array([1.0, 2.0, 0.02]), rot_x(30))
    v = pose.bottom_vertices(0.04, 0.04)
    assert v.shape == (4, 3)
    assert pose.tilt_deg() == pytest.approx(30)
    np.testing.assert_allclose(v.mean(axis=0), pose.pos + rot_x(30) @ [0, 0, -0.02])


def test_corner_excess_measures_the_worst_vertex_against_the_wg_square():
    assert corner_excess(on("cell15"), LAYOUT, "cell15", 0.05) == pytest.approx(-0.005)
    assert corner_excess(on("cell15", dx=0.008), LAYOUT, "cell15", 0.05) == pytest.approx(0.003)
    # a 45° yaw turns the 20 mm half-width into a 28 mm half-diagonal
    assert corner_excess(on("cell15", rot=rot_z(45)), LAYOUT, "cell15", 0.05) == \
        pytest.approx(0.02 * np.sqrt(2) - 0.025)


def judge(after, touches=(), grip_gap=0.0395, slip=0.0):
    before = {"cube1": on("cell11"), "cube2": on("cell12")}
    return check_action(LAYOUT, "cube1", "cell13", before, after, Handling(list(touches), grip_gap, slip), CRITERIA)


def test_a_clean_placement_succeeds():
    outcome = judge({"cube1": on("cell13", dx=0.004), "cube2": on("cell12", dx=0.004)})
    assert outcome.success and outcome.failure is None
    assert outcome.moved == {"cube2": pytest.approx(0.004)}


@pytest.mark.parametrize("after, kwargs, reason", [
    ({"cube1": on("cell13", dx=0.011), "cube2": on("cell12")}, {}, "cube1 outside cell13 by 6 mm"),
    ({"cube1": on("cell13", rot=rot_x(12)), "cube2": on("cell12")}, {}, "cube1 tilted 12°"),
    ({"cube1": on("cell13", dz=0.01), "cube2": on("cell12")}, {}, "cube1 not resting on the table"),
    ({"cube1": on("cell13"), "cube2": on("cell12", dy=0.006)}, {}, "cube2 moved 6 mm"),
    ({"cube1": on("cell11"), "cube2": on("cell12")}, {"slip": 0.2}, "cube1 slipped from the grasp"),
    ({"cube1": on("cell11"), "cube2": on("cell12")}, {"grip_gap": 0.003}, "cube1 not grasped"),
    ({"cube1": on("cell13"), "cube2": on("cell12")}, {"touches": [Touch(1.0, "place", "cube1", "cube2")]},
     "cube1 touched cube2"),
    ({"cube1": on("cell13"), "cube2": on("cell12")}, {"touches": [Touch(1.0, "pick", "hand", "table")]},
     "hand touched the table"),
])
def test_each_failure_is_named(after, kwargs, reason):
    outcome = judge(after, **kwargs)
    assert not outcome.success
    assert outcome.failure.startswith(reason)


def test_observe_maps_resting_cubes_to_cells_and_reports_the_rest():
    poses = {
        "cube1": on("cell11", dx=0.02),                # centre inside the w_g square: on cell11
        "cube2": on("cell12", dx=0.03),                # centre outside every square
        "cube3": on("cell13", rot=rot_x(20)),          # tipped over
        "cube4": on("cell14", dz=0.05),                # in the air (held)
        "cube5": on("cell19"),
        "cube6": on("cell15", rot=rot_z(20)),          # on cell15, but turned 20° from square
        "cube7": on("cell16", rot=rot_z(95)),          # square (modulo 90°): on cell16
    }
    obs = observe(poses, LAYOUT, CRITERIA)
    expected = {c: None for c in LAYOUT.grid.cells}
    expected.update(cell11="cube1", cell19="cube5", cell16="cube7")
    assert obs.state == expected
    assert sorted(obs.elsewhere) == ["cube2", "cube3", "cube4", "cube6"]
    assert obs.yaws["cube6"] == pytest.approx(20) and obs.yaws["cube7"] == pytest.approx(5)


@pytest.mark.parametrize("inside, outside, reason", [
    # jaw gap within grasp_tolerance (3 mm) of L̂ = 40 mm, on either side
    ({"grip_gap": 0.0375}, {"grip_gap": 0.0365}, "cube1 not grasped (jaws closed to 36 mm)"),
    ({"grip_gap": 0.0425}, {"grip_gap": 0.0435}, "cube1 grasped askew (jaw gap 44 mm for a 40 mm block)"),
    ({"slip": 0.0045}, {"slip": 0.0055}, "cube1 slipped from the grasp"),                     # slip_tolerance 5 mm
    ({"cube2": on("cell12", dy=0.0045)}, {"cube2": on("cell12", dy=0.0055)}, "cube2 moved 6 mm"),   # moved 5 mm
    ({"cube1": on("cell13", rot=rot_x(9.5))}, {"cube1": on("cell13", rot=rot_x(10.5))}, "cube1 tilted 10°"),
    ({"cube1": on("cell13", dz=0.0025)}, {"cube1": on("cell13", dz=0.0035)}, "cube1 not resting on the table"),
    ({"cube1": on("cell13", dx=0.0045)}, {"cube1": on("cell13", dx=0.006)}, "cube1 outside cell13 by 1 mm"),   # w_g
    ({"cube1": on("cell13", rot=rot_z(-9.5))}, {"cube1": on("cell13", rot=rot_z(-10.5))},   # square within 10°
     "cube1 turned -10° from square on cell13"),
    ({"cube1": on("cell13", rot=rot_z(80.5))}, {"cube1": on("cell13", rot=rot_z(79.5))},    # modulo 90°
     "cube1 turned -10° from square on cell13"),
])
def test_each_criterion_holds_at_its_threshold(inside, outside, reason):
    """Just inside each tolerance the action succeeds; just outside it fails for that reason alone."""
    def verdict(change):
        after = {"cube1": change.get("cube1", on("cell13")), "cube2": change.get("cube2", on("cell12"))}
        return judge(after, **{k: v for k, v in change.items() if k not in after})

    assert verdict(inside).success, verdict(inside).failures
    failed = verdict(outside)
    assert len(failed.failures) == 1 and failed.failure.startswith(reason), failed.failures

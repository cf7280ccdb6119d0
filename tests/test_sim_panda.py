"""The Franka Panda: geometry measured on its model, IK tracking, friction grasps, and end to end."""

import dataclasses

import numpy as np
import pytest

from dmptamp.errors import InputError
from dmptamp.grounding import Grounder
from dmptamp.sim import Simulation
from dmptamp.sim.arms import ArmSpec
from dmptamp.sim.hand_geometry import measure_hand
from dmptamp.sim.panda import PandaSpec
from dmptamp.sim.robots import sim_settings
from dmptamp.tamp import run_task
from dmptamp.world.grid import CubeSize, GridSpec, Layout, perturbed_layout
from dmptamp.world.jaw_hand import PALM_MARGIN, PandaGeometry

PANDA = PandaSpec()


@pytest.mark.parametrize("tcp_offset", [0.245, 0.2])
def test_the_stored_geometry_is_the_one_measured_on_the_model(tcp_offset):
    """Planning uses `world.hands.PandaGeometry` without MuJoCo; it must be the model's own geometry."""
    measured, stored = measure_hand(PandaSpec(tcp_offset=tcp_offset)), PandaGeometry(tcp_offset=tcp_offset)
    for got, want in [(measured.wrist, stored.wrist), (measured.palm, stored.palm),
                      *zip(measured.finger_closed, stored.finger_closed, strict=True)]:
        assert np.allclose([*got.centre, *got.half, got.bottom, got.top],
                           [*want.centre, *want.half, want.bottom, want.top], atol=1e-4, rtol=0)
    assert measured.finger_axis == stored.finger_axis
    assert measured.pad_inset == pytest.approx(stored.pad_inset, abs=1e-4)
    if tcp_offset == 0.245:  # the default: bit for bit, so that grounding gives the very same paths
        assert (measured.wrist, measured.palm, measured.finger_closed) == \
            (stored.wrist, stored.palm, stored.finger_closed)


def test_the_hand_geometry_is_measured_on_the_model():
    g = PANDA
    assert 0.06 < g.palm.bottom < 0.08 and g.palm.half[1] > 0.09       # the hand is wide along the jaw axis
    assert g.wrist.bottom > g.palm.bottom
    assert 0.0 < g.pad_inset < 0.003 and g.open_gap == pytest.approx(0.078, abs=0.002)
    tips = min(f.bottom for f in g.fingers_at(0.04))
    assert -0.02 < tips < -0.01                                           # fingertips 15 mm below the TCP
    fingers = PANDA.parts(CubeSize(0.04, 0.04), 0.02)[2:4]
    inner = [min(abs(f.centre[1] - f.half[1]), abs(f.centre[1] + f.half[1])) for f in fingers]
    assert inner == pytest.approx([0.02, 0.02], abs=1e-4)                # closed: the pads on the block's faces
    assert {np.sign(f.centre[1]) for f in fingers} == {-1.0, 1.0}


def test_the_grasp_height_rises_for_tall_blocks_so_that_the_palm_clears_them():
    palm = PANDA.palm.bottom
    assert PANDA.grasp_height(CubeSize(0.04, 0.04)) == 0.02
    for H in (0.1, 0.112):
        h = PANDA.grasp_height(CubeSize(0.04, H))
        assert h > 0.02 and h + palm == pytest.approx(H + PALM_MARGIN)


def test_grids_out_of_reach_and_blocks_too_wide_are_refused():
    with pytest.raises(InputError, match="out of the Panda's reach"):
        Simulation(Layout(grid=GridSpec(5, 5)), {c: None for c in GridSpec(5, 5).cells},
                   settings=sim_settings(PANDA, CubeSize()))
    with pytest.raises(InputError, match="too wide"):
        Simulation(Layout(cube=CubeSize(0.075, 0.04)), {c: None for c in GridSpec().cells},
                   settings=sim_settings(PANDA, CubeSize(0.075, 0.04)))
    with pytest.raises(InputError, match="too tall"):
        Simulation(Layout(cube=CubeSize(0.04, 0.112)), {c: None for c in GridSpec().cells},
                   settings=dataclasses.replace(sim_settings(PANDA, CubeSize()), hand=PANDA))


def test_a_tall_block_is_carried_by_friction_with_the_hand_tracking_its_path():
    layout = perturbed_layout(GridSpec(), CubeSize(0.048, 0.112), np.random.default_rng(1))
    state = {c: None for c in layout.grid.cells}
    state.update(cell11="cube1", cell12="cube2", cell15="cube3")
    sim = Simulation(layout, state, settings=sim_settings(PANDA, layout.cube))
    report = sim.execute_trapezoid("cube1", "cell11", "cell13")
    assert report.success, report.failure
    assert abs(report.verdict.grip_gap - 0.048) < 0.002 and report.verdict.slip < 0.002
    # a trapezoid's corners are harder to follow than a DMP path: measured 1.27 mm at worst, 0.17 mm median
    assert report.tracking.max < 0.0015 and report.tracking.median < 0.00025
    assert report.tracking.pick.shape[1] == 3
    assert np.linalg.norm(report.tracking.place[-1] - sim.grasp_pose("cell13")) < 0.002


@pytest.mark.parametrize("hand", [PANDA, ArmSpec(arm="ur5e")], ids=["panda", "ur5e"])
def test_two_arm_actions_end_to_end(reduced_policy, hand):
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2", cell14="cube3")
    goal = dict(initial, cell11=None, cell13="cube1", cell14=None, cell16="cube3")
    settings = sim_settings(hand, layout.cube)
    sim = Simulation(layout, initial, settings=settings)
    grounder = Grounder(reduced_policy, layout, hand=hand, grasp_height=settings.grasp_height,
                        rng=np.random.default_rng(0))
    record = run_task(sim, grounder, goal)
    assert record.completed and len(record.actions) == 2
    for a in record.actions:
        assert a.success and a.first_attempt and not a.collision, a.failure
        # README: 0.68–0.83 mm for the worst action, 0.06–0.07 mm median; measured here 0.34 and 0.83 mm, 0.08 mm
        assert a.tracking is not None and a.tracking.max < 0.001 and a.tracking.median < 0.0001
        assert a.to_json()["tracking"] == {"max_mm": round(a.tracking.max * 1000, 3),
                                           "median_mm": round(a.tracking.median * 1000, 3)}

"""Reacting while moving (sim/dynamic.py, sim/following.py): an intruding forearm, a target
that moves, a target that is taken, each against the same episode open loop; nothing moving changes
nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmptamp.control.separation import REST_SPEED, SeparationMonitoring
from dmptamp.control.settings import ReactiveSettings
from dmptamp.errors import InputError
from dmptamp.experiments.reporting.run_figures import detour, nearest_detour
from dmptamp.grounding import Grounder
from dmptamp.sim.dynamic import DynamicSettings, Scenario
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import run_task
from dmptamp.world.grid import Layout

SEED = 3


def three_cubes():
    layout = Layout()
    initial = {c: None for c in layout.grid.cells} | {"cell11": "cube1", "cell12": "cube2", "cell13": "cube3"}
    goal = {c: None for c in layout.grid.cells} | {"cell17": "cube1", "cell18": "cube2", "cell19": "cube3"}
    return layout, initial, goal


def episode(policy, kind, *, reactive=True, rate=1.0, seed=SEED, detour=True):
    layout, initial, goal = three_cubes()
    reaction = ReactiveSettings(reactive=reactive, detour=detour, dmp=policy.trained.dmp)
    scenario = Scenario(DynamicSettings((kind,), rate), np.random.default_rng(seed))
    sim = Simulation(layout, initial, settings=SimSettings(reaction=reaction), dynamic=scenario)
    record = run_task(sim, Grounder(policy, layout, rng=np.random.default_rng(0)), goal)
    return sim, record, scenario.events


def test_the_hand_stops_for_the_forearm_and_open_loop_runs_into_it(reduced_policy):
    _, record, events = episode(reduced_policy, "intruder")
    assert record.completed and events and all(e.kind == "intruder" for e in events)
    assert not any(e.robot_caused for e in events)
    assert all(e.min_separation_m is not None and e.min_separation_m > 0 for e in events)
    slowed = [e for e in events if e.reaction_s is not None]
    assert slowed and all(e.reaction_s <= 0.002 + 1e-9 for e in slowed)      # within one control period
    assert sum(e.extra_s for e in events) > 0.5                               # waiting costs time
    _, blind, blind_events = episode(reduced_policy, "intruder", reactive=False)
    assert [e.t for e in blind_events][:1] == [e.t for e in events][:1]       # the same first event
    assert any(e.robot_caused for e in blind_events)                          # the scenario tests something


def test_a_contact_the_robot_causes_fails_its_action_and_counts_as_a_collision(reduced_policy):
    """Open loop the hand runs into the forearm: that action fails with the contact named, like a touched cube
    (it once passed as "ok" with collisions 0 and exit 0)."""
    _, blind, events = episode(reduced_policy, "intruder", reactive=False)
    caused = [e.action for e in events if e.robot_caused]
    hit = [k for k, a in enumerate(blind.actions, start=1) if "intruder" in a.contacts]
    assert caused and hit == caused
    assert all(not blind.actions[k - 1].success and blind.actions[k - 1].collision for k in hit)
    assert all("hand touched intruder" in (blind.actions[k - 1].failure or "") for k in hit)


def stopped_inside(event, monitoring):
    """Whether the phase rate is zero at every step from the braking time (1/a = 50 ms) after the
    separation entered S_p until it leaves it."""
    trace = np.array(event.trace)
    inside = trace[:, 1] <= monitoring.protective_m
    late = inside & (np.concatenate([[0], np.cumsum(inside)[:-1]]) > round(0.05 / 0.002))
    return bool((trace[late, 2] == 0.0).all())


def moving_for(trace, seconds):
    """Whether the forearm (its own speed, the trace's fourth column) has moved faster than v_rest for
    longer than `seconds` at each step of the trace."""
    run, out = 0, np.zeros(len(trace), bool)
    for k, speed in enumerate(trace[:, 3]):
        run = run + 1 if speed > REST_SPEED else 0
        out[k] = run * 0.002 > seconds
    return out


def test_the_stop_holds_while_the_forearm_is_within_the_protective_separation(reduced_policy):
    _, _, events = episode(reduced_policy, "intruder", detour=False)
    monitoring = SeparationMonitoring()
    assert events and all(stopped_inside(event, monitoring) for event in events)


def test_a_forearm_at_rest_in_the_way_is_gone_around_and_no_sooner(reduced_policy, tmp_path):
    _, record, events = episode(reduced_policy, "intruder")
    _, waiting, waited = episode(reduced_policy, "intruder", detour=False)
    assert record.completed and waiting.completed and len(events) == len(waited)
    assert sum(e.detours for e in events) >= 1 and not any(e.detours for e in waited)
    assert not any(e.contact for e in events)
    monitoring = SeparationMonitoring()
    for went, stayed in zip(events, waited, strict=True):
        if went.detours:   # it moved on inside S_p (the forearm at rest, R.12), and sooner than waiting
            assert not stopped_inside(went, monitoring) and went.extra_s < stayed.extra_s
            assert went.min_separation_m >= 0.01                      # C + Z_d + Z_r, never closer
        else:
            assert went.extra_s == pytest.approx(stayed.extra_s, abs=1e-9)
    assert sum(e.extra_s for e in events) < sum(e.extra_s for e in waited) - 0.5
    # the moment the forearm moves again, S_p applies again: moving for longer than the braking time
    # (50 ms, + the reaction), inside S_p, the hand stands still
    late = [moving_for(np.array(e.trace), 0.06) & (np.array(e.trace)[:, 1] <= monitoring.protective_m)
            for e in events if e.detours]
    assert sum(int(m.sum()) for m in late) > 50                               # it happens in these episodes
    assert all((np.array(e.trace)[m, 2] == 0.0).all() for e, m in zip([e for e in events if e.detours], late,
                                                                         strict=True))
    nearest = nearest_detour(events)          # the figure of the report (`make demo`) and of `--figures`
    assert nearest is not None and nearest.detoured and nearest_detour(waited) is None
    way = nearest.detoured[0]
    assert np.allclose(way.detour[0], way.remaining[0]) and np.allclose(way.detour[-1], way.remaining[-1], atol=1e-3)
    assert detour(nearest, monitoring, tmp_path / "detour.png").stat().st_size > 10_000


def test_a_moved_target_is_picked_where_it_is_now(reduced_policy):
    sim, record, events = episode(reduced_policy, "moved-target")
    assert record.completed and all(a.success and a.first_attempt for a in record.actions)
    assert events and not any(e.contact for e in events)
    for event in events:   # the grasp ended where the cube went (10–24 mm away), not where the path was planned
        action = record.actions[event.action - 1]
        assert action.tracking is not None and action.grounded is not None
        assert np.linalg.norm(action.tracking.pick[-1] - action.grounded.pick.positions[-1]) > 0.008
    assert all(abs(pose.yaw_deg()) < 10 for pose in sim.cube_poses().values())


def test_a_taken_target_is_replanned_during_the_motion(reduced_policy):
    # every other action (at rate 1 someone would take every target, and the goal would never be reached)
    _, record, events = episode(reduced_policy, "occupied-target", rate=0.5)
    assert record.completed and not any(a.collision for a in record.actions)
    assert events and all(e.replans == 1 for e in events)
    assert record.replans >= len(events)
    for event in events:   # the action went where the new plan said, not to the cell someone else took
        action = record.actions[event.action - 1]
        assert action.success and not action.collision


def test_nothing_moving_changes_nothing(reduced_policy):
    layout, initial, goal = three_cubes()
    plain = run_task(Simulation(layout, initial), Grounder(reduced_policy, layout), goal)
    _, still, events = episode(reduced_policy, "intruder", rate=0.0)
    assert events == []

    def stripped(record):
        data = record.to_json()
        for action in data["actions"]:
            for key in ("task_s", "exec_s"):
                action.pop(key)
            for move in ("pick", "place"):
                action[move].pop("motion_s")
        return data

    assert stripped(plain) == stripped(still)


def test_the_command_line_offers_the_simulators_scenarios():
    from dmptamp.cli.run import DYNAMIC_KINDS as offered
    from dmptamp.sim.dynamic import DYNAMIC_KINDS

    assert offered == DYNAMIC_KINDS


def test_dynamic_settings_are_checked():
    with pytest.raises(InputError, match="dynamic scenarios must be among"):
        DynamicSettings(("ghost",))
    with pytest.raises(InputError, match="probability"):
        DynamicSettings(("intruder",), rate=1.5)
    assert math.isfinite(SeparationMonitoring().protective_m)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_the_hand_reacts_within_one_control_step_on_every_seed(reduced_policy, seed):
    """On 20 runs, 12 of 76 events once had reaction_s of 52–352 ms: the forearm had entered S_w while the hand
    stood (settling, closing, opening), and the clock ran until the next path began. The measure now starts
    when the hand follows a path inside S_w, and the reaction is one control step, on every seed."""
    _, _, events = episode(reduced_policy, "intruder", seed=seed)
    timed = [e.reaction_s for e in events if e.reaction_s is not None]
    assert timed and all(r <= 0.002 + 1e-9 for r in timed), timed



def test_the_wrist_is_over_the_table_exactly_where_it_has_a_position():
    """`Crossing.over_table` (what the separation asks every control step): from `start` to its return, both
    ends included (a speed of 0.6 m/s makes the 0.6 m approach 1 s: every time below is exact), and `wrist(t)`
    has a position exactly then."""
    from dmptamp.sim.dynamic import APPROACH, Crossing

    assert APPROACH == 0.6
    crossing = Crossing(np.zeros(3), np.array([0.6, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 2.0, 0.6, 1.5)
    last = 2.0 + 1.0 + 1.5 + 1.0   # there, lingering, back
    expected = {2.0: True, last: True, 3.7: True, np.nextafter(2.0, 0.0): False, np.nextafter(last, 9.0): False,
                0.0: False, 9.0: False, math.inf: False, -math.inf: False}
    for t, over in expected.items():
        assert crossing.over_table(float(t)) is over, t
    for t in [*expected, *np.linspace(0.0, 10.0, 2001), math.nan]:
        assert crossing.over_table(float(t)) == (crossing.wrist(float(t)) is not None), t

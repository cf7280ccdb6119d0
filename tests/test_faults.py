"""Execution monitoring under injected faults: each fault acts through the physics, the loop sees it in
its own observations, re-observes, replans and carries on, or ends with the reason; runs are seeded."""

from __future__ import annotations

import copy
import io
import json
from contextlib import redirect_stderr, redirect_stdout

import mujoco
import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.errors import InputError
from dmptamp.experiments import spec as spec_module
from dmptamp.experiments.rearrangement import run_experiment, to_json
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.grounding import Grounder
from dmptamp.sim.faults import CLEARANCE, FAULT_KINDS, Fault, FaultInjector, assess, parse_kinds
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import OFF_CELL, Anomaly, LoopLimits, run_task, unreachable
from dmptamp.world.grid import Layout
from dmptamp.world.observation import CubePose, SuccessCriteria

TIMING_KEYS = {"seconds", "task_s", "exec_s", "motion_s", "wall_s", "motion_s_median_per_action",
               "motion_median_per_action_s"}


def three_cubes_to_the_last_row():
    layout = Layout()
    initial = {c: None for c in layout.grid.cells}
    initial.update(cell11="cube1", cell12="cube2", cell13="cube3")
    goal = {c: None for c in layout.grid.cells}
    goal.update(cell17="cube1", cell18="cube2", cell19="cube3")
    return layout, initial, goal


def run_with_one_fault(policy, kind: str, seed: int = 0):
    """The task above with a fault of `kind` in (or after) its first action, and none afterwards."""
    layout, initial, goal = three_cubes_to_the_last_row()
    sim = Simulation(layout, initial)
    injector = FaultInjector(1.0, [kind], np.random.default_rng(seed))

    def no_more(_entry) -> None:
        injector.rate = 0.0

    record = run_task(sim, Grounder(policy, layout), goal, on_action=no_more, disturbance=injector)
    return sim, record, injector.faults


@pytest.mark.parametrize("kind", ["slip", "nudge", "move", "turn"])
def test_a_fault_is_seen_in_the_observations_and_the_task_still_completes(reduced_policy, kind):
    sim, record, faults = run_with_one_fault(reduced_policy, kind)
    assert [f.kind for f in faults] == [kind] and faults[0].action == 1
    [seen] = assess(faults, record.anomalies)
    assert seen.detected and seen.recovered
    assert record.completed and record.reason is None and record.replans >= 1
    assert sim.observe().elsewhere == ()
    first = record.actions[0]
    if kind == "slip":   # the cube stayed on its cell; the same action is tried again and succeeds
        assert not first.success and first.failure.startswith(f"{faults[0].cube} slipped from the grasp")
        assert record.actions[1].action == first.action and record.actions[1].success
    else:
        assert first.success
    if kind == "nudge":  # put back from where it lies, onto the nearest free cell: the one it left
        assert record.actions[1].action.source == OFF_CELL and record.actions[1].success
        assert "on no cell instead of" in record.anomalies[0].what
    if kind == "move":
        assert "instead of" in record.anomalies[0].what and faults[0].cube in record.anomalies[0].cubes
    if kind == "turn":   # grasped at its own yaw, so that the jaws meet its faces, and set down square
        back = record.actions[1]
        assert back.action.source == OFF_CELL and back.success and not back.collision
        turned = float(faults[0].detail.split("°")[0].split()[-1])
        assert abs(back.pick.yaw_end % 90 - turned % 90) < 3 or abs(back.pick.yaw_end % 90 - turned % 90) > 87
        assert all(abs(pose.yaw_deg()) < sim.criteria.max_turn_deg for pose in sim.cube_poses().values())


def test_a_removed_cube_ends_the_run_with_the_reason(reduced_policy):
    _, record, faults = run_with_one_fault(reduced_policy, "remove")
    [seen] = assess(faults, record.anomalies)
    assert seen.detected and not seen.recovered and not record.completed
    assert record.reason == f"{faults[0].cube} is no longer on the table, and the goal needs it"


def test_a_world_that_keeps_changing_stops_the_run_after_max_actions(reduced_policy):
    layout, initial, goal = three_cubes_to_the_last_row()
    sim = Simulation(layout, initial)
    injector = FaultInjector(1.0, ["move"], np.random.default_rng(1))
    record = run_task(sim, Grounder(reduced_policy, layout), goal, limits=LoopLimits(max_actions=4),
                      disturbance=injector)
    assert record.reason == "stopped after 4 actions without reaching the goal" and len(record.actions) == 4
    assert len(injector.faults) == 4 and all(a.detected for a in assess(injector.faults, record.anomalies))


def test_a_displaced_cube_keeps_clear_of_the_hand_and_the_other_cubes():
    """The hand stands open around the cube it just placed: a nudge toward a finger is redrawn."""
    layout, initial, _ = three_cubes_to_the_last_row()
    for seed in range(6):
        sim = Simulation(layout, initial)
        sim.execute_trapezoid("cube1", "cell11", "cell15")
        injector = FaultInjector(1.0, ["nudge"], np.random.default_rng(seed))
        injector.grasp_friction("cube1")
        injector.after_action(sim, "cube1")
        assert [f.kind for f in injector.faults] == ["nudge"]
        assert sim.observe().elsewhere == ("cube1",)
        cube = sim.model.geom("cube1").id
        others = [g for g in range(sim.model.ngeom) if g != cube and sim.model.geom(g).name != "table"
                  and (sim.model.geom_contype[g] or sim.model.geom_conaffinity[g])]
        assert min(mujoco.mj_geomDistance(sim.model, sim.data, cube, g, 1.0, None) for g in others) >= CLEARANCE - 1e-3


def test_detected_means_seen_by_the_loop_at_that_action_and_about_that_cube():
    faults = [Fault(2, "move", "cube3", "moved"), Fault(4, "slip", "cube1", "slip"), Fault(5, "nudge", "cube2", "")]
    anomalies = [Anomaly(2, ("cube3",), "cube3 on cell16 instead of cell13", recovered=True),
                 Anomaly(4, ("cube5",), "another cube"), Anomaly(6, ("cube2",), "too late")]
    assert [(a.detected, a.recovered) for a in assess(faults, anomalies)] == \
        [(True, True), (False, False), (False, False)]


def test_why_a_cube_on_no_cell_cannot_be_put_back():
    layout, criteria = Layout(), SuccessCriteria()
    upright, H = np.eye(3), layout.cube.H
    tipped = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    assert unreachable("cube1", CubePose(np.array([0.03, 0.0, H / 2]), upright), layout, criteria) is None
    assert "no longer on the table" in unreachable("cube1", CubePose(np.array([2.0, 0, -1.0]), upright),
                                                   layout, criteria)
    assert "tipped over (90°)" in unreachable("cube1", CubePose(np.array([0.03, 0, 0.02]), tipped), layout, criteria)
    assert "centre 60 mm up" in unreachable("cube1", CubePose(np.array([0, 0, 1.5 * H]), upright), layout, criteria)


def test_fault_kinds_and_rates_are_checked():
    assert parse_kinds(["move", "slip", "move"]) == ("slip", "move") and set(FAULT_KINDS) >= {"slip", "remove"}
    with pytest.raises(InputError, match="fire"):
        parse_kinds(["slip", "fire"])
    with pytest.raises(InputError, match="probability"):
        FaultInjector(1.5, ["slip"], np.random.default_rng(0))


def without_timings(data):
    if isinstance(data, dict):
        return {k: without_timings(v) for k, v in data.items() if k not in TIMING_KEYS}
    if isinstance(data, list):
        return [without_timings(v) for v in data]
    return data


def test_the_same_seed_gives_the_same_plans_trajectories_and_json(reduced_policy):
    spec = ExperimentSpec.of(runs=2, seed=5, faults=0.3, fault_kinds=FAULT_KINDS)
    first, again = run_experiment(reduced_policy, spec), run_experiment(reduced_policy, spec)
    assert without_timings(to_json(spec, first)) == without_timings(to_json(spec, again))
    assert sum(len(r.faults) for r in first) > 0
    for a, b in zip((a for r in first for a in r.record.actions), (b for r in again for b in r.record.actions),
                    strict=True):
        assert (a.grounded is None) == (b.grounded is None)
        if a.grounded is not None:
            assert np.array_equal(a.grounded.pick.positions, b.grounded.pick.positions)
            assert np.array_equal(a.grounded.place.positions, b.grounded.place.positions)


@pytest.mark.slow
def test_faults_draw_from_their_own_stream(reduced_policy, monkeypatch):
    """The injector's generator is seeded (run seed, 1): a stream of its own, apart from the task draw and
    from the grounding's r_L draws.  An injector that draws for every action but never fires leaves the runs
    exactly those without faults, and its draws are those of an independent generator of that seed."""
    made = []

    class Recording(FaultInjector):
        def __init__(self, rate, kinds, rng):
            super().__init__(rate, kinds, rng)
            made.append(copy.deepcopy(rng.bit_generator.state))

    monkeypatch.setattr(spec_module, "FaultInjector", Recording)
    plain_spec = ExperimentSpec.of(runs=2, seed=7)
    plain = to_json(plain_spec, run_experiment(reduced_policy, plain_spec))
    assert made == []                                     # no faults: no injector at all
    never = ExperimentSpec.of(runs=2, seed=7, faults=1e-12)
    quiet = to_json(never, run_experiment(reduced_policy, never))
    assert quiet["totals"]["faults_injected"] == 0 and len(made) == 2
    assert [state == np.random.default_rng((run["seed"], 1)).bit_generator.state
            for state, run in zip(made, plain["runs"], strict=True)] == [True, True]
    assert without_timings(quiet["runs"]) == without_timings(plain["runs"])
    free_places = {a["place"]["r_L"] for r in plain["runs"] for a in r["actions"]}
    assert len(free_places) > 2      # the grounding did draw r_L from the run's generator: a shared stream shows
    faulty = ExperimentSpec.of(runs=2, seed=7, faults=0.5)
    data = to_json(faulty, run_experiment(reduced_policy, faulty))
    task = [(r["seed"], r["initial"], r["goal"], r["cube_size"], r["plan_length"]) for r in data["runs"]]
    assert task == [(r["seed"], r["initial"], r["goal"], r["cube_size"], r["plan_length"]) for r in plain["runs"]]
    assert data["totals"]["faults_injected"] > 0 and plain["totals"]["faults_injected"] == 0


def test_an_action_that_keeps_failing_ends_the_run_after_max_attempts(reduced_policy):
    """Every grasp slips: the same action is tried again after each failure, max_attempts times (default 3)."""
    layout, initial, goal = three_cubes_to_the_last_row()
    for max_attempts in (None, 1):
        sim = Simulation(layout, initial)
        injector = FaultInjector(1.0, ["slip"], np.random.default_rng(0))
        options = {} if max_attempts is None else {"limits": LoopLimits(max_attempts=max_attempts)}
        record = run_task(sim, Grounder(reduced_policy, layout), goal, disturbance=injector, **options)
        attempts = 3 if max_attempts is None else max_attempts
        first = record.actions[0]
        assert [a.action for a in record.actions] == [first.action] * attempts and not record.completed
        assert not any(a.success for a in record.actions) and first.failure.startswith(f"{first.action.cube} slipped")
        assert record.reason == f"{first.action} failed {attempts} times; last: {record.actions[-1].failure}"
        assert record.replans == attempts - 1 and len(injector.faults) == attempts


def test_run_reports_the_faults(reduced_policy, tmp_path):
    path = reduced_policy.save(tmp_path / "policy.npz")
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["run", "--runs", "2", "--seed", "1", "--faults", "0.4", "--policy", str(path),
                     "--json", str(tmp_path / "run.json")])
    data = json.loads((tmp_path / "run.json").read_text())
    t = data["totals"]
    assert data["faults"] == {"rate": 0.4, "kinds": ["slip", "nudge", "move"]}
    assert t["faults_injected"] == sum(len(r["faults"]) for r in data["runs"]) > 0
    assert t["faults_detected"] == sum(r["detected"] for r in data["runs"])
    entries = [f for r in data["runs"] for f in r["faults"]]
    assert all(set(f) == {"action", "kind", "cube", "detail", "detected", "recovered"} for f in entries)
    assert f"{t['faults_injected']} injected, {t['faults_detected']} detected" in out.getvalue()
    assert "faults " in err.getvalue()
    assert code == (0 if t["tasks_completed"] == 2 and t["faults_detected"] == t["faults_injected"] else 1)

"""Parallel and distributed experiments: identical results on every engine, a real Ray cluster on
loopback, nothing lost to a SIGKILL (journal, --resume), and sweeps with confidence intervals."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from dmptamp.cli import main
from dmptamp.errors import DmptampError, ExecutionError, InputError
from dmptamp.experiments.engines.execution import execute
from dmptamp.experiments.engines.journal import Journal, journal_path
from dmptamp.experiments.engines.parallel import Processes, reachable
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.sweep import bootstrap_mean, bootstrap_ratio, cell_seed, sweep_from, wilson
from dmptamp.experiments.totals import (
    ActionCounts,
    EventCounts,
    FaultCounts,
    FeedbackCounts,
    RunSummary,
    Shapes,
    Timings,
    TrackingErrors,
)
from dmptamp.sim.faults import RECOVERABLE

ROOT = Path(__file__).resolve().parents[1]
SPEC = ExperimentSpec.of(runs=3, seed=11, faults=0.2)


def without_clocks(data: object) -> object:
    """The JSON without its wall-clock fields: `seconds`, and every key ending in `_s`."""
    if isinstance(data, dict):
        return {k: without_clocks(v) for k, v in data.items() if k != "seconds" and not k.endswith("_s")
                and k != "motion_s_median_per_action"}
    if isinstance(data, list):
        return [without_clocks(v) for v in data]
    return data


@pytest.fixture(scope="module")
def serial(reduced_policy) -> dict[str, object]:
    return execute(reduced_policy, SPEC).data


@pytest.mark.slow
def test_local_worker_processes_give_the_serial_json(reduced_policy, serial):
    parallel = execute(reduced_policy, SPEC, engine=Processes(2)).data
    assert without_clocks(parallel) == without_clocks(serial)
    assert [r["seed"] for r in parallel["runs"]] == [r["seed"] for r in serial["runs"]]   # seed order
    assert parallel["totals"]["faults_injected"] > 0 and "elapsed_s" in parallel


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def _cluster(home: Path):
    """A real local Ray cluster (`ray start --head`, 2 CPUs) bound to 127.0.0.1, stopped on leaving."""
    env = dict(os.environ, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0", HOME=str(home))
    ray = str(Path(sys.executable).parent / "ray")
    port = free_port()
    started = subprocess.run([ray, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
                              "--include-dashboard=false", "--disable-usage-stats"], env=env, capture_output=True,
                             text=True, timeout=120)
    assert started.returncode == 0, started.stderr[-2000:]
    try:
        yield f"127.0.0.1:{port}", env
    finally:
        subprocess.run([ray, "stop", "--force"], env=env, capture_output=True, timeout=120)


@pytest.fixture
def ray_cluster(tmp_path):
    """A cluster of the test's own (one it may stop)."""
    with _cluster(tmp_path) as cluster:
        yield cluster


@pytest.fixture(scope="class")
def shared_ray_cluster(tmp_path_factory):
    """One cluster for the tests of a class (each start and stop is ~15 s), stopped after its last test, before
    the next test's own (`ray stop` stops every cluster of the machine)."""
    with _cluster(tmp_path_factory.mktemp("ray-home")) as cluster:
        yield cluster


@pytest.mark.ray
class TestOneCluster:
    """The tests that leave their cluster running, on one cluster."""

    def test_a_real_ray_cluster_gives_the_serial_json_and_stays_on_loopback(self, tmp_path, reduced_policy, serial,
                                                                            shared_ray_cluster):
        address, env = shared_ray_cluster
        policy = tmp_path / "policy.npz"
        reduced_policy.save(policy)
        out = tmp_path / "ray.json"
        argv = ["run", "--runs", "3", "--seed", "11", "--faults", "0.2", "--ray", address, "--policy", str(policy),
                "--json", str(out)]
        done = subprocess.run([sys.executable, "-m", "dmptamp.cli", *argv], env=env, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        assert without_clocks(json.loads(out.read_text())) == without_clocks(serial)
        listening = subprocess.run(["ss", "-ltnp"], capture_output=True, text=True).stdout.splitlines()
        ray_sockets = [line.split()[3] for line in listening if "gcs_server" in line or "raylet" in line]
        loopback = ("127.", "[::ffff:127.", "[::1]")
        assert ray_sockets and all(address.startswith(loopback) for address in ray_sockets), ray_sockets

    def test_a_ray_worker_killed_mid_run_costs_no_run(self, tmp_path, reduced_policy, shared_ray_cluster):
        """SIGKILL a worker while it executes a run: Ray runs the task again elsewhere, and the JSON is the
        serial one."""
        address, env = shared_ray_cluster
        policy = tmp_path / "policy.npz"
        reduced_policy.save(policy)
        argv = ["run", "--runs", "2", "--seed", "5", "--dynamic", "intruder", "--policy", str(policy)]
        serial = tmp_path / "serial.json"
        assert main([*argv, "--json", str(serial)]) == 0
        out = tmp_path / "ray.json"
        child = subprocess.Popen([sys.executable, "-m", "dmptamp.cli", *argv, "--ray", address, "--json", str(out)],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        killed = []
        deadline = time.monotonic() + 120
        while not killed and child.poll() is None and time.monotonic() < deadline:
            busy = _busy_ray_workers()
            if busy:
                time.sleep(0.5)   # well inside its run
                os.kill(busy[0], signal.SIGKILL)
                killed.append(busy[0])
            time.sleep(0.05)
        _, err = child.communicate(timeout=300)
        assert killed, "no worker was seen executing a run"
        assert child.returncode == 0, err[-2000:]
        assert without_clocks(json.loads(out.read_text())) == without_clocks(json.loads(serial.read_text()))


@pytest.mark.ray
def test_a_cluster_lost_mid_run_is_one_line_exit_1_and_the_journal_resumes(tmp_path, reduced_policy, ray_cluster):
    """`ray stop` while the runs execute: one line naming the cluster and the runs kept, exit 1, within
    seconds (Ray alone waits 60 s and aborts with a C++ trace); `--resume` finishes from the journal."""
    address, env = ray_cluster
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    out = tmp_path / "run.json"
    argv = [sys.executable, "-m", "dmptamp.cli", "run", "--runs", "8", "--seed", "11", "--policy", str(policy),
            "--json", str(out)]
    child = subprocess.Popen([*argv, "--ray", address], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    journal = journal_path(out)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and (not journal.exists() or journal.read_text().count("\n") < 2):
        time.sleep(0.2)
    subprocess.run([str(Path(sys.executable).parent / "ray"), "stop", "--force"], env=env, capture_output=True,
                   timeout=120)
    stopped = time.monotonic()
    _, err = child.communicate(timeout=120)
    assert child.returncode == 1 and time.monotonic() - stopped < 30, err[-2000:]
    errors = [line for line in err.splitlines() if line.startswith("dmptamp: error:")]
    assert len(errors) == 1 and f"lost the Ray cluster at {address} after " in errors[0], err[-2000:]
    assert "Traceback" not in err and "Failed to" not in err and not out.exists()
    kept = journal.read_text().count("\n") - 1
    assert 1 <= kept < 8 and f"after {kept} of 8 runs" in errors[0]
    resumed = subprocess.run([*argv, "--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert len(json.loads(out.read_text())["runs"]) == 8


def test_an_unreachable_cluster_is_one_line_and_exit_2(capsys):
    port = free_port()
    assert main(["run", "--runs", "1", "--ray", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert f"no Ray cluster answers at 127.0.0.1:{port}" in err and err.count("\n") == 1
    with pytest.raises(InputError, match="HOST:PORT"):
        reachable("nowhere")


@pytest.mark.slow
def test_a_killed_experiment_resumed_gives_the_same_json(tmp_path, reduced_policy):
    spec = ExperimentSpec.of(runs=4, seed=13)
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    out = tmp_path / "run.json"
    argv = [sys.executable, "-m", "dmptamp.cli", "run", "--runs", "4", "--seed", "13", "--policy", str(policy),
            "--json", str(out)]
    child = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = journal_path(out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not journal.exists() or journal.read_text().count("\n") < 3):
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert not out.exists()                                    # no JSON yet: the kill came before the end
    kept = journal.read_text().count("\n") - 1
    assert 2 <= kept < 4
    with open(journal, "a") as torn:
        torn.write('{"index": 3, "run": {"seed"')              # a write cut short by the kill
    assert subprocess.run([*argv, "--resume"], capture_output=True).returncode == 0
    resumed = json.loads(out.read_text())
    assert without_clocks(resumed) == without_clocks(execute(reduced_policy, spec).data)
    assert journal.read_text().count("\n") == 1 + 4            # the torn line was replaced by its run
    entries = [json.loads(line) for line in journal.read_text().splitlines()[1:]]   # every line whole again
    assert sorted(e["index"] for e in entries) == [0, 1, 2, 3]


def a_summary() -> RunSummary:
    return RunSummary(
        ActionCounts(actions=1, succeeded=1, first_attempt=1, collisions=0, completed=True, unsolvable=False,
                     plan_length=1, refused=0, yaws=(1, 0)),
        EventCounts(events=1, contacts=0, robot_caused=0, min_separation=0.0123, detours=1),
        FaultCounts(faults_injected=0, faults_detected=0, faults_recovered=0), Shapes(((0.1, 1.0),)),
        Timings(task_s=(0.01,), motion_s=(0.001,), exec_s=(0.5,), seconds=0.6),
        TrackingErrors(tracking_max=(1e-4,), tracking_median=(5e-5,)),
        FeedbackCounts(constraints=0, feedback_iterations=0, no_grounded_plan=0))


def test_the_journal_refuses_what_it_cannot_trust(tmp_path):
    header = {"experiment": SPEC.to_json(), "runs": SPEC.runs}
    path = tmp_path / "j.jsonl"
    book = Journal.open(path, header, resume=False)
    summary = a_summary()
    book.append(0, {"seed": 1}, summary)
    book.close()
    again = Journal.open(path, header, resume=True)
    again.close()
    assert again.done[0] == ({"seed": 1}, summary)             # full precision back
    older = {k: v for k, v in summary.to_json().items() if k != "detours"}   # a journal from before detours
    assert RunSummary.from_json(older) == dataclasses.replace(summary, dynamic=dataclasses.replace(summary.dynamic,
                                                                                                  detours=0))
    with pytest.raises(InputError, match="journal of another experiment"):
        Journal.open(path, {**header, "runs": 9}, resume=True)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], "{broken", lines[1]]) + "\n")
    with pytest.raises(InputError, match=":2: a corrupt line in the middle"):
        Journal.open(path, header, resume=True)
    for edited in ('{"index": 0, "run": "garbage"}', '{"index": 0, "run": {"seed": 1}}'):   # last, but whole JSON
        path.write_text("\n".join([lines[0], edited]) + "\n")
        with pytest.raises(InputError, match=":2: a line that is no journaled run"):   # was dropped without a word
            Journal.open(path, header, resume=True)


def test_a_journal_is_only_resumed_by_its_own_experiment_and_keeps_its_runs_meanwhile(tmp_path):
    """Another task, policy or number of runs is refused; an index outside the experiment is refused; a
    rerun without --resume that stops before its first run leaves the earlier journal whole."""
    header = {"experiment": SPEC.to_json(), "runs": SPEC.runs, "task_sha256": None, "policy_sha256": "a"}
    path = tmp_path / "j.jsonl"
    book = Journal.open(path, header, resume=False)
    assert not path.exists()                                   # a new journal appears with its first run
    book.append(0, {"seed": 1}, a_summary())
    book.close()
    kept = path.read_bytes()
    for other, words in (({"policy_sha256": "b"}, "another policy"), ({"task_sha256": "t"}, "another task"),
                         ({"runs": 9}, "another number of runs"),
                         ({"experiment": {**SPEC.to_json(), "seed": 99}},
                          rf"other settings: seed {SPEC.seed} in the journal, 99 now\)")):
        with pytest.raises(InputError, match=words):
            Journal.open(path, {**header, **other}, resume=True)
    Journal.open(path, header, resume=False).close()           # a fresh start that never got to a run ...
    assert path.read_bytes() == kept                           # ... destroyed nothing
    lines = kept.decode().splitlines()
    path.write_text("\n".join([lines[0], lines[1].replace('"index": 0', '"index": 7')]) + "\n")
    with pytest.raises(InputError, match=":2: run index 7 is outside the experiment's 3 runs"):
        Journal.open(path, header, resume=True)


@pytest.mark.parametrize("content", [b"", b'{"format": "dmptamp-jour'])
def test_an_empty_or_headless_journal_is_started_afresh_with_its_header(tmp_path, content):
    header = {"experiment": SPEC.to_json(), "runs": SPEC.runs}
    path = tmp_path / "j.jsonl"
    path.write_bytes(content)
    book = Journal.open(path, header, resume=True)
    book.append(1, {"seed": 2}, a_summary())
    book.close()
    again = Journal.open(path, header, resume=True)            # the next resume trusts it
    again.close()
    assert list(again.done) == [1]


def test_a_journal_that_is_no_regular_file_or_holds_garbage_is_one_line(tmp_path, monkeypatch):
    header = {"experiment": SPEC.to_json(), "runs": SPEC.runs}
    folder = tmp_path / "dir.jsonl"
    folder.mkdir()
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "link.jsonl"
    link.symlink_to(target)
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_bytes(bytes(range(256)) * 4)
    for path, resume, words in ((folder, True, "it is a folder"), (link, False, "it is a link"),
                                (link, True, "it is a link"), (garbage, True, "not a dmptamp journal")):
        with pytest.raises(InputError, match=words):
            Journal.open(path, header, resume=resume)
    assert target.read_text() == "keep me"
    book = Journal.open(tmp_path / "full.jsonl", header, resume=False)

    def full(_fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(DmptampError, match="No space left on device.*keeps 0 run"):
        book.append(0, {"seed": 1}, a_summary())
    book.close()


def test_resume_needs_a_json_file_and_figures_need_every_run(capsys):
    assert main(["run", "--runs", "1", "--resume"]) == 2
    assert main(["run", "--runs", "1", "--resume", "--json", "x.json", "--figures", "f"]) == 2
    err = capsys.readouterr().err
    assert "--resume needs --json PATH" in err and "--figures needs every run's paths" in err


def test_wilson_and_bootstrap_intervals():
    low, high = wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)          # the textbook value
    low, high = wilson(8, 10)
    assert (low, high) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert bootstrap_mean([1.0, 2.0, 3.0], seed=1) == bootstrap_mean([1.0, 2.0, 3.0], seed=1)
    low, high = bootstrap_mean([1.0, 2.0, 3.0, 4.0], seed=1)
    assert 1.0 <= low < 2.5 < high <= 4.0


def test_the_success_interval_draws_whole_runs():
    """Actions of one run share its task: the interval of Σ succeeded / Σ actions resamples runs, not actions.
    Ten runs of 10 actions, half of them perfect and half failing 5: the run-level interval is far wider than
    Wilson's over 100 independent actions would be."""
    runs = [(10, 10)] * 5 + [(5, 10)] * 5
    low, high = bootstrap_ratio(runs, seed=1)
    w_low, w_high = wilson(75, 100)
    assert low < 0.75 < high and (high - low) > 1.5 * (w_high - w_low)
    assert bootstrap_ratio(runs, seed=1) == (low, high)                       # seeded
    assert bootstrap_ratio(runs[:4], seed=1) is None                          # too few runs
    assert bootstrap_ratio([(0, 0)] * 6, seed=1) is None                      # no actions at all


@pytest.mark.parametrize("option, value, words", [
    ("vary_sizes", "false", "vary_sizes must be true or false"), ("rows", 2.5, "rows must be a whole number"),
    ("rows", 20, None), ("faults", "0.1", "faults must be a probability"), ("reactive", 1, "true or false"),
    ("robot", "ur5", "robot must be one of gripper, panda"), ("pitch", [0.1, "x"], "two positive distances"),
    ("dynamic_rate", float("nan"), "probability"), ("cubes", True, "whole number of cubes"),
])
def test_a_sweeps_options_are_checked_like_the_command_lines(option, value, words):
    data = {"base": {option: value}}
    if option == "rows" and value == 20:
        data = {"base": {"rows": 20, "cols": 20}}
        words = "the planners handle at most 100"
    with pytest.raises(InputError, match=words):
        sweep_from(data)


def test_a_sweeps_stacking_task_is_named_for_what_it_is():
    """A valid stacking task as a sweep's task was blamed on its file ("unknown section [places]")."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    with pytest.raises(InputError, match="a stacking task; a sweep's cells are grid tasks"):
        sweep_from({"base": {"task": str(examples / "tower.toml")}})
    assert len(sweep_from({"base": {"task": str(examples / "swap.toml")}}).cells) == 1


def test_a_sweep_too_large_is_refused_before_its_cells_are_made():
    vary = {"faults": [0.1] * 100, "dynamic_rate": [0.5] * 100, "robot": ["gripper"] * 10}
    with pytest.raises(InputError, match="100,000 cells"):
        sweep_from({"vary": vary})


def test_a_sweep_file_makes_cells_with_their_own_seeds():
    sweep = sweep_from({"sweep": {"runs": 2, "seed": 3}, "base": {"robot": "gripper"},
                        "vary": {"faults": [0.0, 0.2], "vary_sizes": [False, True]}})
    combos = [{"faults": f, "vary_sizes": v} for f in (0.0, 0.2) for v in (False, True)]
    assert [c.varied for c in sweep.cells] == combos
    assert [c.spec.seed for c in sweep.cells] == [cell_seed(3, i) for i in range(4)]
    assert len({c.spec.seed for c in sweep.cells}) == 4 and all(c.spec.runs == 2 for c in sweep.cells)
    for bad, fragment in (({"vary": {"speed": [1]}}, "unknown option 'speed'"),
                          ({"vary": {"faults": []}}, "non-empty list"),
                          ({"base": {"faults": 0.1}, "vary": {"faults": [0.2]}}, "both in [base] and in [vary]"),
                          ({"vary": {"faults": [2.0]}}, "probability"),
                          ({"sweep": {"runs": 0}}, "runs must be ≥ 1")):
        with pytest.raises(InputError, match=fragment.replace("[", "\\[").replace("]", "\\]")):
            sweep_from(bad)


def test_a_sweeps_dynamic_scenarios_are_not_taken_for_fault_kinds():
    """`[base] dynamic = ["intruder"]` once overwrote the fault kinds ("fault kinds must be among …, got intruder")."""
    sweep = sweep_from({"base": {"dynamic": ["intruder"], "faults": 0.1}, "vary": {"dynamic_rate": [0.5, 1.0]}})
    assert [c.spec.scenario.kinds for c in sweep.cells] == [("intruder",), ("intruder",)]
    assert [c.spec.scenario.rate for c in sweep.cells] == [0.5, 1.0]
    assert all(c.spec.faults.kinds == RECOVERABLE for c in sweep.cells)
    one = sweep_from({"base": {"dynamic": "moved-target"}, "vary": {"robot": ["gripper"]}})
    assert one.cells[0].spec.scenario.kinds == ("moved-target",)


@pytest.mark.slow
def test_a_small_sweep_end_to_end_with_resume(tmp_path, reduced_policy, capsys):
    policy = tmp_path / "policy.npz"
    reduced_policy.save(policy)
    spec = tmp_path / "sweep.toml"
    spec.write_text('[sweep]\nruns = 2\nseed = 4\n[vary]\nfaults = [0.0, 0.5]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--policy", str(policy)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [c["settings"] for c in summary["cells"]] == [{"faults": 0.0}, {"faults": 0.5}]
    first = summary["cells"][0]
    assert first["runs"] == 2 and first["success_rate"] == 1.0
    assert first["success_ci95"] is None and first["seconds_ci95"] is None    # 2 runs: too few to bootstrap
    assert (out / "rates.png").stat().st_size > 10_000
    assert "| cell-02 | faults = 0.5 |" in (out / "summary.md").read_text()
    cell = json.loads((out / "cell-02.json").read_text())
    assert cell["faults"]["rate"] == 0.5 and cell["totals"]["faults_injected"] >= 1
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--policy", str(policy), "--resume"]) == 0
    assert "4 run(s) taken from the cells' journals" in capsys.readouterr().err
    assert without_clocks(json.loads((out / "cell-02.json").read_text())) == without_clocks(cell)


def test_the_planning_comparison_runs_its_tasks_in_workers_too(reduced_policy):
    from dmptamp.experiments.comparison import ComparisonSpec, compare

    spec = ComparisonSpec(max_length=2, tasks_per_length=1, seed=3, execute=False, time_limit=20.0)
    here, there = compare(reduced_policy, spec), compare(reduced_policy, spec, engine=Processes(2))
    assert [(r.length, r.initial, r.goal, r.ours.plan_length, r.baseline.plan_length) for r in here] == \
           [(r.length, r.initial, r.goal, r.ours.plan_length, r.baseline.plan_length) for r in there]


class _Fatal:
    """An item whose unpickling ends the worker process that reads it (as a killed worker would end)."""

    def __reduce__(self):
        return os._exit, (3,)


def test_a_worker_process_that_dies_is_one_line_exit_1(reduced_policy):
    from dmptamp.experiments.engines.parallel import map_items

    with pytest.raises(ExecutionError, match=r"a worker process died after 0 of 2 runs .*fewer --workers") as died:
        map_items(Processes(2), json.dumps, reduced_policy, [_Fatal(), _Fatal()])
    assert died.value.exit_code == 1


WORKERS_OF_A_KILLED_RUN = """
import sys, time
from dmptamp.experiments.engines.parallel import Processes, map_items
class Slow:
    def __reduce__(self):
        return time.sleep, (60,)   # the worker reading it stays busy for a minute
print("started", flush=True)
map_items(Processes(2), print, None, [Slow(), Slow()])
"""


def test_the_worker_processes_of_a_killed_experiment_die_with_it():
    """SIGKILL leaves a parent no time to stop its pool: its workers ask the kernel to end them (`die_with`)."""
    parent = subprocess.Popen([sys.executable, "-c", WORKERS_OF_A_KILLED_RUN], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None and parent.stdout.readline().strip() == "started"
        workers: list[int] = []
        for _ in range(300):   # spawned workers need a few seconds to import
            workers = [int(p) for p in subprocess.run(["pgrep", "-P", str(parent.pid), "-f", "spawn_main"],
                                                     capture_output=True, text=True).stdout.split()]
            if len(workers) == 2 and all(_worker_ready(w) for w in workers):
                break
            time.sleep(0.1)
        assert len(workers) == 2
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{w}").exists() and _not_zombie(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{w}").exists() and _not_zombie(w) for w in workers)


@pytest.mark.parametrize("moment", ["starting", "running"])
def test_ctrl_c_ends_an_experiment_on_workers_at_once_with_its_workers(moment):
    """Ctrl-C (SIGINT to the whole process group) while the workers start or run: the parent is interrupted and
    ends them, none prints a traceback, nothing waits for ever (an interrupt in the pool's bookkeeping hung)."""
    code = WORKERS_OF_A_KILLED_RUN.replace("map_items(", "try:\n    map_items(") + \
        "except KeyboardInterrupt:\n    print('interrupted', flush=True)\n"
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        assert parent.stdout is not None and parent.stdout.readline().strip() == "started"
        workers: list[int] = []
        for _ in range(300):
            workers = [int(p) for p in subprocess.run(["pgrep", "-P", str(parent.pid), "-f", "spawn_main"],
                                                     capture_output=True, text=True).stdout.split()]
            if len(workers) == 2 and (moment == "starting" or all(_worker_ready(w) for w in workers)):
                break
            time.sleep(0.05)
        time.sleep(0.3 if moment == "starting" else 0.0)   # past the ms the parent ignores it while they start;
        os.killpg(parent.pid, signal.SIGINT)                  # the workers import for a second or two more
        out, err = parent.communicate(timeout=20)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(parent.pid, signal.SIGKILL)
    assert out.strip() == "interrupted" and "Traceback" not in err, err
    assert not any(Path(f"/proc/{w}").exists() and _not_zombie(w) for w in workers)


def _worker_ready(pid: int) -> bool:
    """Whether the worker has run its initializer: it is asleep in the item's time.sleep (its wchan a sleep)."""
    try:
        return Path(f"/proc/{pid}/wchan").read_text() in ("hrtimer_nanosleep", "do_nanosleep")
    except OSError:
        return False


def _not_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def test_the_rates_figure_takes_intervals_rounded_below_a_rate_of_one(tmp_path):
    from dmptamp.experiments.sweep import rates_figure

    row = {"settings": {"faults": 0.0}, "cell": "cell-01", "success_rate": 1.0, "success_ci95": (0.97, 1 - 1e-16),
           "completion_rate": 1.0, "completion_ci95": (0.84, 1.0)}
    assert rates_figure([row], tmp_path / "rates.png").stat().st_size > 5_000


def test_a_ray_host_whose_name_does_not_resolve_in_time_is_one_line(monkeypatch):
    """The name lookup has no time limit of its own: a DNS server that never answers held --ray for minutes."""
    import socket as socket_module

    from dmptamp.experiments.engines import parallel

    answered = threading.Event()

    def hang(*_args, **_kwargs):
        answered.wait(30)
        raise socket_module.gaierror("the lookup ended with the test")

    monkeypatch.setattr(socket_module, "getaddrinfo", hang)
    started = time.monotonic()
    try:
        with pytest.raises(InputError, match="cannot resolve the Ray host 'cluster.example' within 0.5 s"):
            parallel.reachable("cluster.example:6379", timeout=0.5)
    finally:
        answered.set()   # the lookup thread ends here, not in a later test
    assert time.monotonic() - started < 5
    assert parallel.resolve("127.0.0.1", 0.5) == "127.0.0.1"


def _busy_ray_workers() -> list[int]:
    """The pids of Ray worker processes executing a task of ours (their title names the function)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                title = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if title.startswith("ray::_ray_apply"):
                found.append(int(entry.name))
    return found


def test_a_raylet_dying_under_a_run_is_the_lost_cluster_not_a_traceback():
    """`ray stop` can kill the raylet before the watch sees the control store go: `ray.get` then raises
    LocalRayletDiedError (or NodeDiedError), which is the same lost cluster."""
    import types

    import ray

    from dmptamp.errors import ClusterLost
    from dmptamp.experiments.engines import parallel

    lost = parallel._lost("127.0.0.1:6379", "127.0.0.1:6379", 2, 8)
    for error in (ray.exceptions.LocalRayletDiedError(), ray.exceptions.NodeDiedError("dead")):
        def get(_ref, error=error):
            raise error
        with pytest.raises(ClusterLost, match="lost the Ray cluster at 127.0.0.1:6379 after 2 of 8 runs"):
            parallel._result(types.SimpleNamespace(exceptions=ray.exceptions, get=get), None, lost)

    def reset(*_args, **_kwargs):   # `ray stop` while the driver waits: CI once saw this traceback
        raise OSError("Connection reset by peer")
    with pytest.raises(ClusterLost, match="after 2 of 8 runs"):
        parallel._wait(types.SimpleNamespace(exceptions=ray.exceptions, wait=reset), ["ref"], lost)

"""Warm searches (a spare Fast Downward process started ahead of the request) against cold ones: the same
plans and errors, time limits, processes of their own after a fork, and nothing left behind."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

import dmptamp.task.planner as planner
from dmptamp.errors import NoPlanError, PlannerTimeout
from dmptamp.task import fast_downward, plan_task, solve
from dmptamp.task import warm as warm_pool
from dmptamp.task.limits import Deadline
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.rearrangement import goal_conditions
from dmptamp.task.sas import task_sas
from dmptamp.world.grid import GridSpec
from test_task_planner import parsed, sliding_tiles

GRID = GridSpec(3, 3)


def children(pid: int | None = None) -> set[int]:
    """Processes whose parent is `pid` (default: this one), zombies included, read from /proc."""
    pid = os.getpid() if pid is None else pid
    found = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:  # ended meanwhile
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.add(int(entry))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("dmptamp-fd-*"))


@pytest.fixture(autouse=True)
def own_temp_folder(tmp_path, monkeypatch):
    """Spares (and cold searches) make their folders in tmp_path, and no test starts with or leaves spares."""
    warm_pool.shutdown_spares()
    monkeypatch.setattr(planner, "WARM_SEARCH", True)  # on (the default is off), whatever DMPTAMP_WARM_SEARCH says,
    monkeypatch.setenv("DMPTAMP_WARM_SEARCH", "1")     # here and in spawned interpreters
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # for spawned workers
    yield tmp_path
    warm_pool.shutdown_spares()


def plan(initial, goal, warm: bool, **kwargs) -> list[str]:
    """`plan_task`'s plan, warm or cold (`plan_task` has no keyword for it: the module setting)."""
    setting, planner.WARM_SEARCH = planner.WARM_SEARCH, warm
    try:
        return [str(a) for a in plan_task(GRID, initial, goal, **kwargs).actions]
    finally:
        planner.WARM_SEARCH = setting


def tasks(seed: int, lengths=range(1, 11)) -> list[tuple[dict, dict]]:
    rng = np.random.default_rng(seed)
    return [task_of_length(GRID, 8, length, rng) for length in lengths]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_warm_and_cold_give_the_same_plans(seed):
    for initial, goal in tasks(seed):
        assert plan(initial, goal, warm=True) == plan(initial, goal, warm=False)
    assert len(warm_pool.spare_pids()) == 1  # one spare for "fd", replaced after every warm search


def test_the_keyword_overrides_the_setting_and_lama_has_its_own_spare():
    initial, goal = tasks(5, [7])[0]
    sas = task_sas(GRID.cells, initial, goal_conditions(GRID, initial, goal), encoding="pickplace")
    for name in ("fd", "fd-lama"):
        warm, cold = (planner.solve_sas(sas, "t", name, warm=w).actions for w in (True, False))
        assert warm == cold
    assert len(warm_pool.spare_pids()) == 2


def test_unsolvable_and_broken_tasks_raise_the_same_errors_warm_and_cold():
    full = {"cell11": "cube1", "cell12": "cube2", "cell13": "cube3"}
    messages = {}
    for warm in (True, False):
        planner.WARM_SEARCH = warm  # put back by the fixture
        with pytest.raises(NoPlanError) as unsolvable:
            plan_task(GridSpec(1, 3), full, {"cube1": "cell12", "cube2": "cell11"})
        with pytest.raises(NoPlanError) as broken:
            planner.solve_sas("begin_version\n3\nend_version\n", "junk.sas")
        messages[warm] = (str(unsolvable.value), str(broken.value))
    assert messages[True] == messages[False]
    assert "search proved that the goal cannot be reached" in messages[True][0]
    assert "search failed on junk.sas (exit code" in messages[True][1]


def test_the_time_limit_stops_a_warm_search_as_a_cold_one(own_temp_folder):
    task = parsed(*sliding_tiles(4, solvable=False))
    before = children()
    for warm in (True, False):
        started = time.perf_counter()
        with pytest.raises(PlannerTimeout, match="within the time limit of 0.3 s"):
            solve(*task, "fd", time_limit=0.3, warm=warm)
        assert time.perf_counter() - started < 0.3 + 0.5
    warm_pool.shutdown_spares()
    assert children() <= before and leftovers(own_temp_folder) == []


def answer_of(script: str, limit: float | None = None) -> tuple[subprocess.CompletedProcess[str], float]:
    """`fast_downward._answer` of a process that runs `script` (reading the task on stdin first), and its seconds."""
    process = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read()\n" + script],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    started = time.perf_counter()
    try:
        run = fast_downward._answer(process, "x\n" * 100_000, Deadline(started, limit))  # > a pipe's buffer
        return run, time.perf_counter() - started
    finally:
        process.kill()
        process.wait()
        for stream in (process.stdin, process.stdout, process.stderr):
            with contextlib.suppress(OSError):
                stream.close()


def test_a_solved_search_answers_before_its_process_exits_and_any_other_end_waits_for_the_exit_code():
    solved = "print('Solution found!'); print('Search time: 0.1s'); print('Total time: 0.2s', flush=True)\n"
    run, seconds = answer_of(solved + "import time; time.sleep(30)")
    assert run.returncode == 0 and "Search time: 0.1s" in run.stdout and seconds < 10
    run, _ = answer_of("print('Completely explored state space -- no solution!'); print('Total time: 0.2s')\n"
                       "import sys; sys.stderr.write('why'); sys.exit(12)")
    assert run.returncode == 12 and run.stderr == "why"
    with pytest.raises(PlannerTimeout):
        answer_of("import time; time.sleep(30)", limit=0.5)


def test_a_spare_killed_while_it_waits_is_replaced():
    initial, goal = tasks(3, [6])[0]
    expected = plan(initial, goal, warm=False)
    fast_downward.warm_up("fd")
    (pid,) = warm_pool.spare_pids()
    os.kill(pid, signal.SIGKILL)
    while alive(pid):
        time.sleep(0.001)
    assert plan(initial, goal, warm=True) == expected
    assert pid not in warm_pool.spare_pids()


def test_threads_plan_at_once():
    work = tasks(4)
    expected = [plan(i, g, warm=False) for i, g in work]
    got: dict[int, list[str]] = {}

    def run(n: int) -> None:
        got[n] = [str(a) for a in plan_task(GRID, *work[n]).actions]

    threads = [threading.Thread(target=run, args=(n,)) for n in range(len(work))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert [got[n] for n in range(len(work))] == expected


def test_a_forked_child_plans_with_its_own_process_and_leaves_the_parents_alone(own_temp_folder):
    initial, goal = tasks(6, [8])[0]
    expected = plan(initial, goal, warm=False)
    fast_downward.warm_up("fd")
    parents = set(warm_pool.spare_pids())
    read, write = os.pipe()
    go_read, go_write = os.pipe()
    child = os.fork()
    if child == 0:  # the child: report over the pipe, whatever happens, and leave without pytest's exit
        report: dict[str, object] = {}
        try:
            report["inherited"] = warm_pool.spare_pids()
            report["plan"] = [str(a) for a in plan_task(GRID, initial, goal, time_limit=10).actions]
            report["spares"] = warm_pool.spare_pids()
            report["their_parent"] = [p for p in report["spares"] if p in children()]
            warm_pool.shutdown_spares()
            report["left"] = sorted(children())
        except BaseException as exc:
            report["error"] = repr(exc)
        finally:
            os.write(write, json.dumps(report).encode())
            os.close(write)
            os.read(go_read, 1)  # stay alive (holding whatever it inherited) until the parent has planned
            os._exit(0)
    os.close(write)
    try:
        with os.fdopen(read) as pipe:
            report = json.loads(pipe.read())
        assert "error" not in report, report
        assert report["inherited"] == [] and report["plan"] == expected
        assert len(report["spares"]) == 1 and not set(report["spares"]) & parents
        assert report["their_parent"] == report["spares"] and report["left"] == []
        # the parent's spare is intact and, the child alive, still sees the end of its input: the child
        # closed its copy of the spare's stdin
        assert set(warm_pool.spare_pids()) == parents
        assert plan(initial, goal, warm=True, time_limit=5) == expected
    finally:
        os.write(go_write, b"x")
        os.waitpid(child, 0)


def plan_in_worker(task: tuple[dict, dict]) -> tuple[list[str], list[int], int]:
    """In a worker process: the plan, this worker's spares and its pid."""
    actions = plan_task(GRID, *task).actions
    return [str(a) for a in actions], warm_pool.spare_pids(), os.getpid()


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_multiprocessing_workers_plan_with_their_own_spares_and_clean_up(method, own_temp_folder):
    work = tasks(7, [3, 9])
    expected = [plan(i, g, warm=False) for i, g in work]
    fast_downward.warm_up("fd")
    parents = set(warm_pool.spare_pids())
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context(method)) as pool:
        results = list(pool.map(plan_in_worker, work))
    assert [r[0] for r in results] == expected
    workers = {r[2] for r in results}
    spares = {pid for r in results for pid in r[1]}
    assert os.getpid() not in workers and spares and not spares & parents
    deadline = time.monotonic() + 5
    while any(alive(pid) for pid in spares) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not any(alive(pid) for pid in spares)
    warm_pool.shutdown_spares()
    assert leftovers(own_temp_folder) == []  # the workers' exit hooks deleted their spares' folders


def test_no_child_process_or_folder_remains_after_shutdown(own_temp_folder):
    before = children()
    for initial, goal in tasks(8, [2, 5, 10]):
        plan(initial, goal, warm=True)
        plan(initial, goal, warm=False)
    fast_downward.warm_up("fd", "fd-lama")
    spares = warm_pool.spare_pids()
    assert len(spares) == 2 and set(spares) <= children()
    warm_pool.shutdown_spares()
    assert warm_pool.spare_pids() == [] and children() <= before  # killed and waited for: no zombies
    assert leftovers(own_temp_folder) == []


PLAN_AND_EXIT = """
import os, signal, sys
import numpy as np
from dmptamp.task import plan_task
from dmptamp.task.warm import spare_pids
from dmptamp.task.rearrangement import goal_conditions
from dmptamp.task.random_tasks import task_of_length
from dmptamp.task.sas import task_sas
from dmptamp.world.grid import GridSpec
g = GridSpec(3, 3)
plan_task(g, *task_of_length(g, 8, 4, np.random.default_rng(0)))
print(spare_pids()[0], flush=True)
if sys.argv[1] == "kill":
    os.kill(os.getpid(), signal.SIGKILL)
"""


def plan_in_interpreter(how: str, folder: Path) -> int:
    """The spare's pid of a fresh interpreter that plans once, then exits or is killed (`how`)."""
    import subprocess
    import sys

    env = {**os.environ, "TMPDIR": str(folder)}
    out = subprocess.run([sys.executable, "-c", PLAN_AND_EXIT, how], capture_output=True, text=True, env=env)
    assert out.returncode == (-signal.SIGKILL if how == "kill" else 0), out.stderr
    return int(out.stdout.split()[-1])


def wait_gone(pid: int) -> bool:
    deadline = time.monotonic() + 5
    while alive(pid) and time.monotonic() < deadline:
        time.sleep(0.01)
    return not alive(pid)


def test_spares_end_with_their_interpreter_and_a_killed_ones_folder_is_swept_later(tmp_path):
    """Exit: the exit hooks kill the spare and delete its folder.  SIGKILL: no hook runs; the spare ends at
    end of file on its stdin, its folder stays, and the next process's first refill deletes it."""
    assert wait_gone(plan_in_interpreter("exit", tmp_path)) and leftovers(tmp_path) == []
    assert wait_gone(plan_in_interpreter("kill", tmp_path))
    stale = leftovers(tmp_path)
    assert len(stale) == 1 and stale[0].startswith(f"dmptamp-fd-spare-{warm_pool.pid_namespace()}-")
    foreign = tmp_path / "dmptamp-fd-spare-1-1-x"   # another PID namespace: not ours to judge
    foreign.mkdir()
    assert wait_gone(plan_in_interpreter("exit", tmp_path)) and leftovers(tmp_path) == [foreign.name]


SEARCH_AND_WAIT = """
import sys
sys.path.insert(0, sys.argv[2])
from test_task_planner import parsed, sliding_tiles
from dmptamp.task import solve
print("searching", flush=True)
solve(*parsed(*sliding_tiles(4, solvable=False)), "fd", warm=sys.argv[1] == "warm")   # runs for hours
"""


@pytest.mark.parametrize("how", ["cold", "warm"])
def test_a_search_dies_with_its_interpreter_when_that_is_killed(tmp_path, how):
    """SIGKILL of the process that planned (a time-out's SIGTERM alike) runs no exit hook: the search it started
    dies with it all the same (PR_SET_PDEATHSIG), and its folder is swept by the next process that plans."""
    env = {**os.environ, "TMPDIR": str(tmp_path), "PYTHONPATH": os.pathsep.join(sys.path)}
    parent = subprocess.Popen([sys.executable, "-c", SEARCH_AND_WAIT, how, str(Path(__file__).parent)],
                              stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert parent.stdout is not None and parent.stdout.readline() == "searching\n"
        deadline = time.monotonic() + 20
        while not (searches := children(parent.pid)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert searches, "no search was started"
        time.sleep(0.5)   # searching, stdin read and closed
    finally:
        parent.kill()
        parent.wait()
    gone = [wait_gone(pid) for pid in searches]
    for pid in (p for p, dead in zip(searches, gone, strict=True) if not dead):
        os.kill(pid, signal.SIGKILL)   # a search that outlived its parent must not outlive the test too
    assert all(gone)
    assert leftovers(tmp_path) != []            # SIGKILL: no exit hook deleted the folder ...
    plan_in_interpreter("exit", tmp_path)       # ... the next process's first search does
    assert leftovers(tmp_path) == []

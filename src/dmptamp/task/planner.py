"""Planner backends: Fast Downward (A* + LM-cut, or LAMA's first iteration) and pyperplan.

Fast Downward comes from the ``up-fast-downward`` wheel (search binary) and the
``fast-downward.translate`` package (translator).  Start-up, not search, dominates its wall time
on small tasks, so the translator runs in this process on the already-parsed s-expressions (no
interpreter start, no re-reading files) and only the search binary is a subprocess, reading the
SAS task on stdin.  pyperplan is the pure-Python fallback: A* with its own LM-cut heuristic, so
both "fd" and "pyperplan" return optimal (shortest) plans.  Fast Downward reads every requirement
of `pddl.py`; pyperplan (2.1) reads plain STRIPS only, so a task with a negative precondition or
goal, or an (in)equality, is refused before it reaches pyperplan (whose parser would raise).

Every plan is validated against the STRIPS semantics of `strips.py` before it is returned.

The search binary plans one task per process, and starting it (exec, loading, static set-up) costs
about 2–3 ms of a 3×3 replan.  So with ``warm=True`` (replanning during a motion), or `WARM_SEARCH`
(``DMPTAMP_WARM_SEARCH=1``) for every call, one search process per configuration is kept started ahead
of time, blocked reading its stdin in its own folder: a request writes the SAS task to it and reads the
plan, as the cold path does with a process of its own, but takes the answer as soon as the search's log
ends (its exit, about 2 ms of freeing memory, is waited for in a thread that also starts the next spare).
Of what remains of a 3×3 replan (about 6 ms of the binary's CPU time), reading the task and building
its option parser take about 3 ms, the search about 2 ms.  The cold path
stays the default: an experiment's plans between motions do not need the 2–3 ms, and no idle search
process then outlives a plan.

Times (`Seconds`): ``translate`` — from the request to the instantiated SAS task (parsing included);
``search`` — the search itself as the planner reports it (Fast Downward's "Search time");
``wall`` — everything from the request to the validated plan.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import importlib.util
import io
import logging
import math
import os
import re
import selectors
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from dmptamp.errors import DmptampError, InputError, NoPlanError, PDDLError, PlannerTimeout
from dmptamp.io import JSONObject
from dmptamp.task.pddl import EQUALITY, Atom, Domain, Problem, literal_text, plain
from dmptamp.task.strips import Action, validate_plan

PLANNERS = ("fd", "fd-lama", "pyperplan")

# Search options of the Fast Downward binary.  "fd-lama" is the driver's alias "lama-first"
# (driver/aliases.py of the same release): greedy search with FF and landmarks, not optimal.
SEARCH_OPTIONS = {
    # silent: the same search without a log line per f-layer and per new best h value (each a write the
    # reader wakes for: ~2 ms of a replan, bench_dynamic)
    "fd": ["--search", "astar(lmcut(verbosity=silent),verbosity=silent)"],
    "fd-lama": [
        "--search",
        "let(hlm, eval_modify_costs(landmark_sum(lm_factory=lm_reasonable_orders_hps(lm_rhw()),pref=false),"
        "cost_type=one),let(hff, eval_modify_costs(ff(),cost_type=one),"
        "lazy_greedy([hff,hlm],preferred=[hff,hlm],cost_type=one,reopen_closed=false)))",
    ],
}
SEARCH_UNSOLVABLE = (11, 12)  # Fast Downward exit codes: proved unsolvable / search space exhausted
SEARCH_OUT_OF_MEMORY = 22
_PIPE_CHUNK = 1 << 16   # bytes written to, or read from, a search process's pipe at a time

# Whether Fast Downward's searches use a spare process started ahead of the request (see `_SparePool`);
# False (the default): each search starts its own process (the cold path).  A call's ``warm=`` overrides it.
WARM_SEARCH = os.environ.get("DMPTAMP_WARM_SEARCH", "0") == "1"


@dataclass(frozen=True)
class Seconds:
    translate: float
    search: float
    wall: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class PlanResult:
    """A validated plan, the backend that found it and how long it took."""

    actions: list[Action]
    planner: str
    seconds: Seconds

    def to_json(self) -> JSONObject:
        """The JSON of `dmptamp plan --json` (a public interface)."""
        return {"plan": [str(a) for a in self.actions], "length": len(self.actions), "planner": self.planner,
                "seconds": self.seconds.as_dict()}


@dataclass(frozen=True)
class _Deadline:
    """The time limit of one request, counted from its start (perf_counter seconds)."""

    started: float
    limit: float | None

    def remaining(self) -> float | None:
        """Seconds left (None: no limit); raises PlannerTimeout when none are."""
        if self.limit is None:
            return None
        left = self.started + self.limit - time.perf_counter()
        if left <= 0:
            raise self.expired()
        return left

    def expired(self) -> PlannerTimeout:
        return PlannerTimeout(f"no plan found within the time limit of {self.limit:g} s; "
                              f"raise --time-limit, or use --planner fd-lama for large tasks")


def solve(domain: Domain, problem: Problem, planner: str = "fd", *, time_limit: float | None = None,
          started: float | None = None, warm: bool | None = None) -> PlanResult:
    """Plan for a parsed problem and validate the plan.

    `started` is the perf_counter() time at which the caller's request began (default: now), so
    that ``translate`` and ``wall`` include the caller's own preparation (reading, parsing); the
    time limit counts from there too.  `warm`: whether Fast Downward's search takes a spare process
    (None: `WARM_SEARCH`); the plan is the same either way.
    """
    started = time.perf_counter() if started is None else started
    if planner not in PLANNERS:
        raise InputError(f"unknown planner '{planner}'; choose one of {', '.join(PLANNERS)}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit}")
    deadline = _Deadline(started, time_limit)
    if planner == "pyperplan":
        actions, translated, search = _pyperplan(domain, problem, deadline)
    else:
        actions, translated, search = _fast_downward(domain, problem, SEARCH_OPTIONS[planner], deadline,
                                                     WARM_SEARCH if warm is None else warm)
    validate_plan(domain, problem, actions)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))


def solve_sas(sas: str, name: str, planner: str = "fd", *, time_limit: float | None = None,
              started: float | None = None, warm: bool | None = None) -> PlanResult:
    """Search a task already in SAS form (see `sas.py`) with Fast Downward; the caller validates the plan.

    `warm` as in `solve`: a spare search process (the default, `WARM_SEARCH`) or one of its own.
    """
    started = time.perf_counter() if started is None else started
    if planner not in SEARCH_OPTIONS:
        raise InputError(f"planner '{planner}' does not read SAS tasks; choose one of {', '.join(SEARCH_OPTIONS)}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit}")
    translated = time.perf_counter()
    actions, search = _search(sas, SEARCH_OPTIONS[planner], _Deadline(started, time_limit), name,
                              WARM_SEARCH if warm is None else warm)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))


def _no_plan(name: str, why: str) -> NoPlanError:
    return NoPlanError(f"no plan exists for {name}: {why}")


# ---------------------------------------------------------------- Fast Downward

def _fast_downward(domain: Domain, problem: Problem, search_options: list[str],
                   deadline: _Deadline, warm: bool) -> tuple[list[Action], float, float]:
    sas = _translate(domain, problem)
    translated = time.perf_counter()
    actions, search = _search(sas, search_options, deadline, str(problem.path), warm)
    return actions, translated, search


def _translate(domain: Domain, problem: Problem) -> str:
    """PDDL → SAS text with Fast Downward's translator, in this process.

    The translator keeps its options in a module global and reports progress with print():
    the options are set to their defaults for this call and restored after it, and its output
    is captured (it is only read to learn why a task was found unsolvable).
    """
    from fast_downward.translate import main as translator
    from fast_downward.translate import normalize, options
    from fast_downward.translate.pddl_parser import ParseError, parsing_functions

    log = io.StringIO()
    previous = options.options
    try:
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            options.set_options(["domain.pddl", "problem.pddl"])  # the defaults; no file is read
            task = parsing_functions.parse_task(plain(domain.sexpr), plain(problem.sexpr))
            normalize.normalize(task)
            sas_task = translator.pddl_to_sas(task)
    except ParseError as exc:
        raise PDDLError(f"{problem.path}: Fast Downward's translator refused the task: "
                        f"{' '.join(str(exc).split())}") from None
    finally:
        options.options = previous
    unsolvable = [line for line in log.getvalue().splitlines() if "Generating unsolvable task" in line]
    if unsolvable:
        reason = unsolvable[0].split("!")[0]
        raise _no_plan(str(problem.path), f"the goal cannot be reached from the initial state "
                                f"(Fast Downward's translator: {reason.lower()})")
    out = io.StringIO()
    sas_task.output(out)
    return out.getvalue()


@functools.cache   # looked up once (~1 ms); a missing binary raises, and is looked for again next time
def search_binary() -> Path:
    """Fast Downward's search executable inside the up-fast-downward wheel."""
    spec = importlib.util.find_spec("up_fast_downward")  # locate the wheel without importing it
    binary = None
    if spec is not None and spec.submodule_search_locations:
        binary = Path(spec.submodule_search_locations[0]) / "downward" / "builds" / "release" / "bin" / "downward"
    if binary is None or not binary.is_file():
        raise DmptampError("Fast Downward's search binary is missing; reinstall it with "
                           "'pip install up-fast-downward==1.0.0', or use --planner pyperplan")
    return binary


def _search(sas: str, search_options: list[str], deadline: _Deadline, name: str,
            warm: bool) -> tuple[list[Action], float]:
    """Run the search binary on the SAS task; return the plan and the search time it reports.

    Cold: a process of its own in a temporary folder.  Warm: the spare process of `_SparePool`,
    started with the same command in a folder of its own; both end in `_outcome`.
    """
    if warm:
        return _search_warm(sas, search_options, deadline, name)
    with tempfile.TemporaryDirectory(prefix="dmptamp-fd-") as tmp:
        plan_file = Path(tmp) / "plan"
        command = [str(search_binary()), *search_options, "--internal-plan-file", str(plan_file)]
        try:
            run = subprocess.run(command, input=sas, capture_output=True, text=True, cwd=tmp,
                                 timeout=deadline.remaining())
        except subprocess.TimeoutExpired:
            raise deadline.expired() from None
        except OSError as exc:
            raise _cannot_run(command[0], exc) from None
        return _outcome(run, plan_file, name)


def _cannot_run(binary: str, exc: OSError) -> DmptampError:
    return DmptampError(f"cannot run Fast Downward's search binary {binary} ({exc.strerror}); "
                        "reinstall up-fast-downward==1.0.0, or use --planner pyperplan")


def _outcome(run: subprocess.CompletedProcess[str], plan_file: Path, name: str) -> tuple[list[Action], float]:
    """The plan and reported search time of a finished search, or the error its exit code means."""
    if run.returncode in SEARCH_UNSOLVABLE:
        raise _no_plan(name, "Fast Downward's search proved that the goal cannot be reached")
    if run.returncode == SEARCH_OUT_OF_MEMORY:
        raise NoPlanError(f"Fast Downward ran out of memory on {name}; try --planner fd-lama")
    if run.returncode != 0:
        last = (run.stderr.strip() or run.stdout.strip() or "no output").splitlines()[-1]
        raise NoPlanError(f"Fast Downward's search failed on {name} (exit code {run.returncode}): {last}")
    if not plan_file.is_file():
        raise NoPlanError(f"Fast Downward's search ended without a plan for {name}")
    steps = [line for line in plan_file.read_text().splitlines() if line.startswith("(")]
    reported = re.search(r"Search time: ([0-9.eE+-]+)s", run.stdout)
    if reported is None:
        raise NoPlanError("Fast Downward's search log has no 'Search time' line; is the up-fast-downward wheel intact?")
    return [Action.parse(step) for step in steps], float(reported.group(1))


def _search_warm(sas: str, search_options: list[str], deadline: _Deadline, name: str) -> tuple[list[Action], float]:
    """`_search` on a spare process: the SAS task to a process that is already running, and its answer.

    The answer is complete when the search's log says "Total time:" (its last line before the exit
    handler's); the process then still frees its memory and exits (about 2 ms), which its retirement
    waits for in a thread (`_SparePool.retire_later`), off the request's path.  The time limit counts as
    on the cold path (the process is killed and the request raises PlannerTimeout).
    """
    key = (str(search_binary()), *search_options)
    spare = _POOL.take(key)
    answered = False
    try:
        run = _answer(spare.process, sas, deadline)
        answered = True
        return _outcome(run, spare.folder / "plan", name)
    finally:
        _POOL.retire_later(spare, key, kill=not answered)  # an interrupted search: its process goes too


def _answer(process: subprocess.Popen[str], sas: str, deadline: _Deadline) -> subprocess.CompletedProcess[str]:
    """Write `sas` to the waiting search process and read its log up to "Total time:" or to its exit.

    A log with that line and "Solution found!" means the search succeeded (Fast Downward's exit code is
    0 exactly when it saved a plan), so the exit is not waited for; any other end waits for the exit code.
    """
    assert process.stdin is not None and process.stdout is not None and process.stderr is not None
    pending = memoryview(sas.encode())
    out, err = process.stdout.fileno(), process.stderr.fileno()
    logs = {out: bytearray(), err: bytearray()}
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdin.fileno(), selectors.EVENT_WRITE)
        for fd in logs:
            selector.register(fd, selectors.EVENT_READ)
        while selector.get_map() and not _solved(logs[out]):
            for fd, mask in _ready(selector, process, deadline):
                if mask & selectors.EVENT_WRITE:
                    pending = _write(fd, pending)
                    if not pending:
                        selector.unregister(fd)
                        process.stdin.close()
                elif chunk := os.read(fd, _PIPE_CHUNK):
                    logs[fd] += chunk
                else:
                    selector.unregister(fd)
    code = 0 if _solved(logs[out]) else process.wait()
    return subprocess.CompletedProcess(process.args, code, logs[out].decode(), logs[err].decode())


def _solved(log: bytearray) -> bool:
    return log.endswith(b"\n") and b"Total time:" in log and b"Solution found!" in log


def _write(fd: int, pending: memoryview) -> memoryview:
    """What is left of `pending` after one write; nothing where the reader has gone (its exit code says why)."""
    try:
        return pending[os.write(fd, pending[:_PIPE_CHUNK]):]
    except BrokenPipeError:
        return pending[:0]



def _ready(selector: selectors.BaseSelector, process: subprocess.Popen[str],
           deadline: _Deadline) -> list[tuple[int, int]]:
    """(descriptor, event mask) of each pipe ready now; past the deadline the process is killed and
    PlannerTimeout raised."""
    try:
        remaining = deadline.remaining()
    except PlannerTimeout:
        process.kill()
        raise
    events = selector.select(remaining)
    if not events and remaining is not None:
        process.kill()
        raise deadline.expired()
    return [(key.fd, mask) for key, mask in events]


# ---------------------------------------------------------------- spare search processes

@dataclass(frozen=True, eq=False)
class _Spare:
    """A search process started before its request, blocked reading the SAS task on stdin.

    It runs in a folder of its own (its plan file is ``folder/plan``), which is made with mkdtemp
    rather than TemporaryDirectory: a finalizer would delete it from a forked child too, under the
    parent's process.
    """

    process: subprocess.Popen[str]
    folder: Path


def _pid_namespace() -> str | None:
    """This process's PID namespace ("4026531836"; None off Linux): pids only mean something within it."""
    try:
        return os.readlink("/proc/self/ns/pid").removeprefix("pid:[").removesuffix("]")
    except OSError:
        return None


def _start_spare(key: tuple[str, ...]) -> _Spare:
    """Start the search binary key[0] with options key[1:], exactly as the cold path does.

    The folder's name carries the PID namespace and pid of its owner, for `_sweep_stale_folders`.
    """
    folder = Path(tempfile.mkdtemp(prefix=f"dmptamp-fd-spare-{_pid_namespace()}-{os.getpid()}-"))
    command = [*key, "--internal-plan-file", str(folder / "plan")]
    try:
        process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True, cwd=folder)
    except OSError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        raise _cannot_run(key[0], exc) from None
    return _Spare(process, folder)


def _sweep_stale_folders() -> None:
    """Delete the folders of spares whose owner died without its exit hooks.

    A process killed by a signal (SIGKILL; SIGTERM, which multiprocessing.Pool's terminate sends)
    runs no exit hook: its spare ends by itself, at end of file on its stdin, but its folder stays.
    A folder goes only if its owner's pid is in this PID namespace and no process has it; a pid since
    reused only keeps a stale folder a while longer.
    """
    namespace = _pid_namespace()
    if namespace is None:
        return
    for folder in Path(tempfile.gettempdir()).glob(f"dmptamp-fd-spare-{namespace}-*-*"):
        pid = folder.name.split("-")[4]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except OSError:  # someone else's process: alive
            pass


def _discard(spare: _Spare) -> None:
    """Kill an unused spare, wait for it (no zombie) and delete its folder."""
    with spare.process as process:
        process.kill()
    shutil.rmtree(spare.folder, ignore_errors=True)


class _SparePool:
    """One spare search process per (binary, search options), owned by the process that started it.

    After a search, the replacement starts in a thread of its own, off the request's path (Popen alone
    takes about 0.4 ms), and its start-up then overlaps whatever the caller does next.

    A forked child inherits the parent's spares as objects and as pipe descriptors.  It must not use
    them (the process is the parent's child, and the parent will write to it), kill them or delete their
    folders, and it must close its copies of their stdin: Fast Downward reads its task until end of file,
    which the parent's process would never see while a child holds the write end open.  `forget` does that
    at fork, for the waiting spares and those in use, and a fork waits (`lock`) until no spare is half
    started, so that every pipe it copies belongs to a spare `forget` knows.  Where os.getpid() changed
    without the fork hooks (a fork from C), `_adopt` forgets all the same.
    """

    def __init__(self) -> None:
        self.spares: dict[tuple[str, ...], _Spare] = {}  # waiting, one per command
        self.busy: set[_Spare] = set()                 # taken by a request, not yet waited for
        self.threads: list[threading.Thread] = []      # refills under way
        self.lock = threading.Lock()
        self.owner = os.getpid()
        self.finalized = 0  # pid whose multiprocessing exit hook is registered
        self.swept = False  # whether `_sweep_stale_folders` ran (in a refill)

    def take(self, key: tuple[str, ...]) -> _Spare:
        """The spare for this command, or one started now if there is none (or it died waiting)."""
        self._adopt()
        with self.lock:
            spare = self.spares.pop(key, None)
            if spare is not None and spare.process.poll() is not None:  # killed from outside while it waited
                _discard(spare)
                spare = None
            spare = spare or _start_spare(key)
            self.busy.add(spare)
            self._hook_multiprocessing_exit()
            return spare

    def release(self, spare: _Spare) -> None:
        with self.lock:
            self.busy.discard(spare)

    def refill(self, key: tuple[str, ...]) -> None:
        """Start the spare for this command unless a live one waits already."""
        self._adopt()
        with self.lock:
            spare = self.spares.get(key)
            if spare is None or spare.process.poll() is not None:
                if spare is not None:
                    _discard(spare)
                self.spares[key] = _start_spare(key)
            self._hook_multiprocessing_exit()

    def retire_later(self, spare: _Spare, key: tuple[str, ...], *, kill: bool = False) -> None:
        """In a thread, off the request's path: start the next spare for this command (unless one waits),
        then wait for the used one to exit (killed first if `kill`) and delete its folder.
        If the refill fails, the next request starts its own process, or says why it cannot.

        Not a daemon thread: the interpreter waits for it before the exit hooks, which then kill its spare.
        """
        def retire() -> None:
            if sweep:
                _sweep_stale_folders()
            with contextlib.suppress(DmptampError):
                self.refill(key)
            with spare.process as process:  # on leaving: pipes closed, process waited for (no zombie)
                if kill:
                    process.kill()
            shutil.rmtree(spare.folder, ignore_errors=True)
            self.release(spare)

        sweep, self.swept = not self.swept, True  # the sweep: once a process, off the request's path
        thread = threading.Thread(target=retire, name="dmptamp-fd-spare")
        with self.lock:  # started under the lock, so that `shutdown` never sees it unstarted
            self.threads = [t for t in self.threads if t.is_alive()]
            thread.start()
            self.threads.append(thread)

    def pids(self) -> list[int]:
        """Process ids of the waiting spares, once the refills under way have started theirs."""
        self._join()
        with self.lock:
            return [spare.process.pid for spare in self.spares.values()]

    def shutdown(self) -> None:
        """Kill and wait for this process's waiting spares and delete their folders (at exit, or on request)."""
        self._join()
        with self.lock:
            spares, self.spares, self.threads = list(self.spares.values()), {}, []
        for spare in spares:
            _discard(spare)

    def forget(self) -> None:
        """In a forked child: drop the parent's spares, closing only this process's copies of their pipes."""
        for spare in [*self.spares.values(), *self.busy]:
            for stream in (spare.process.stdin, spare.process.stdout, spare.process.stderr):
                if stream is not None:
                    with contextlib.suppress(OSError, ValueError):
                        stream.close()
        self.spares, self.busy, self.threads = {}, set(), []
        self.lock, self.owner = threading.Lock(), os.getpid()

    def _join(self) -> None:
        self._adopt()
        with self.lock:
            threads = list(self.threads)
        for thread in threads:
            thread.join()

    def _adopt(self) -> None:
        if self.owner != os.getpid():
            self.forget()

    def _before_fork(self) -> None:
        self.lock.acquire()

    def _after_fork_in_parent(self) -> None:
        self.lock.release()

    def _hook_multiprocessing_exit(self) -> None:
        """A multiprocessing worker started by fork (or forkserver) leaves with os._exit, skipping atexit;
        its own exit hooks (multiprocessing.util.Finalize, run on every worker's way out) do run."""
        if self.finalized != os.getpid() and "multiprocessing.util" in sys.modules:
            from multiprocessing import util

            util.Finalize(None, self.shutdown, exitpriority=0)
            self.finalized = os.getpid()


_POOL = _SparePool()
atexit.register(_POOL.shutdown)
os.register_at_fork(before=_POOL._before_fork, after_in_parent=_POOL._after_fork_in_parent,
                    after_in_child=_POOL.forget)


def warm_up(*planners: str) -> None:
    """Start the spare search process of each planner now (default: "fd"), e.g. before a motion begins,
    so that even the first plan finds one waiting; later plans start their own replacements."""
    for planner in planners or ("fd",):
        if planner not in SEARCH_OPTIONS:
            raise InputError(f"planner '{planner}' has no search process; choose one of {', '.join(SEARCH_OPTIONS)}")
        _POOL.refill((str(search_binary()), *SEARCH_OPTIONS[planner]))


def spare_pids() -> list[int]:
    """Process ids of this process's spare search processes (started by it, not inherited)."""
    return _POOL.pids()


def shutdown_spares() -> None:
    """Kill this process's spare search processes and delete their folders; runs at exit by itself.

    A process that leaves with os._exit outside multiprocessing (a bare os.fork child) should call it
    first: its spares would end at end of file on their stdin all the same, but leave their folders.
    """
    _POOL.shutdown()


# ---------------------------------------------------------------- pyperplan

@contextlib.contextmanager
def _quiet_logging() -> Iterator[None]:
    """pyperplan logs through the root logger (and installs a handler on first use): mute and undo both."""
    handlers = list(logging.root.handlers)
    disabled = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        yield
    finally:
        logging.disable(disabled)
        logging.root.handlers[:] = handlers


def pyperplan_unsupported(domain: Domain, problem: Problem) -> str | None:
    """Where the task uses what pyperplan cannot read: "FILE, action 'turn_to': (not (= ?d_new ?d_prev))".

    pyperplan 2.1's parser takes preconditions and goals as conjunctions of atoms: it raises
    SemanticError on (not …) ("unknown predicate not") and (= …) ("unknown predicate =").
    """
    def beyond_strips(negative: tuple[Atom, ...], equal: tuple[tuple[str, str], ...],
                      distinct: tuple[tuple[str, str], ...]) -> list[tuple[bool, Atom]]:
        return [*((False, atom) for atom in negative), *((True, (EQUALITY, *pair)) for pair in equal),
                *((False, (EQUALITY, *pair)) for pair in distinct)]

    for schema in domain.actions.values():
        literals = beyond_strips(schema.negative_precondition, schema.equal, schema.distinct)
        if literals:
            return f"{domain.path}, action '{schema.name}': {literal_text(*literals[0])}"
    goal = beyond_strips(problem.goal_negative, problem.goal_equal, problem.goal_distinct)
    return f"{problem.path}, goal: {literal_text(*goal[0])}" if goal else None


def _pyperplan(domain: Domain, problem: Problem, deadline: _Deadline) -> tuple[list[Action], float, float]:
    unsupported = pyperplan_unsupported(domain, problem)
    if unsupported is not None:
        raise InputError(f"pyperplan does not read negative preconditions or equality ({unsupported}); "
                         "use --planner fd or fd-lama")
    from pyperplan import grounding
    from pyperplan.heuristics.lm_cut import LmCutHeuristic
    from pyperplan.pddl.parser import Parser
    from pyperplan.search import astar_search

    with _quiet_logging():
        parser = Parser(None)
        parser.domInput, parser.probInput = domain.text, problem.text
        task = grounding.ground(parser.parse_problem(parser.parse_domain(read_from_file=False), read_from_file=False))
        translated = time.perf_counter()
        deadline.remaining()
        lm_cut = LmCutHeuristic(task)

        def heuristic(node: object) -> float:  # A* calls it for every generated node
            deadline.remaining()
            value: float = lm_cut(node)
            return value

        plan = astar_search(task, heuristic)
        search = time.perf_counter() - translated
    if plan is None:
        raise _no_plan(str(problem.path), "pyperplan's A* search exhausted the reachable states")
    return [Action.parse(op.name) for op in plan], translated, search


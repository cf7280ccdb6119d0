"""Fast Downward: the in-process translator, the search binary (cold, or a spare process of `task.warm`)
and what its exit codes and log mean.

Fast Downward comes from the ``up-fast-downward`` wheel (search binary) and the
``fast-downward.translate`` package (translator).  Start-up, not search, dominates its wall time on small
tasks, so the translator runs in this process on the already-parsed s-expressions and only the search
binary is a subprocess, reading the SAS task on stdin.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import io
import os
import re
import selectors
import subprocess
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from dmptamp import children
from dmptamp.errors import DmptampError, InputError, NoPlanError, PDDLError, PlannerTimeout
from dmptamp.task.limits import Deadline, no_plan
from dmptamp.task.pddl import Domain, Problem
from dmptamp.task.sexpr import plain
from dmptamp.task.strips import Action
from dmptamp.task.warm import cannot_run, pid_namespace, pool, sweep_stale_folders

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

if TYPE_CHECKING:
    from multiprocessing.connection import Connection


def fast_downward(domain: Domain, problem: Problem, search_options: list[str],
                   deadline: Deadline, warm: bool) -> tuple[list[Action], float, float]:
    sas = _translate(domain, problem) if deadline.limit is None else _translate_within(domain, problem, deadline)
    translated = time.perf_counter()
    actions, search = run_search(sas, search_options, deadline, str(problem.path), warm)
    return actions, translated, search


def _translate_within(domain: Domain, problem: Problem, deadline: Deadline) -> str:
    """`_translate` in a forked child that is killed when the time limit runs out (a large grounding once ran
    for 100 s past `--time-limit 5`): the translator cannot be interrupted in this process."""
    import multiprocessing  # here, not at the top: importing it registers an exit hook in every process

    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_translate_into, args=(domain, problem, send, os.getpid()), daemon=True)
    child.start()
    send.close()
    try:
        if not receive.poll(deadline.remaining()):
            raise deadline.expired()
        _, value = receive.recv()
    except EOFError:   # the child died without an answer (out of memory, killed)
        raise NoPlanError(f"Fast Downward's translator ended without an answer on {problem.path}") from None
    finally:
        if child.is_alive():
            child.kill()
        child.join()
        receive.close()
    if isinstance(value, BaseException):
        raise value
    return str(value)


def _translate_into(domain: Domain, problem: Problem, send: Connection[tuple[str, object], object],
                    parent: int) -> None:
    """In the forked child: translate, send the SAS text or the error, and leave at once (no exit hooks).  It
    dies with `parent` however that ends (a kill leaves no translator grounding on past the time limit)."""
    try:
        children.die_with(parent)
        send.send(("sas", _translate(domain, problem)))
    except DmptampError as exc:
        send.send(("error", exc))
    except BaseException as exc:   # anything else, as a one-line error of the planner
        send.send(("error", NoPlanError(f"Fast Downward's translator failed: {exc}")))
    finally:
        send.close()
        os._exit(0)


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
        raise no_plan(str(problem.path), f"the goal cannot be reached from the initial state "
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


def run_search(sas: str, search_options: list[str], deadline: Deadline, name: str,
            warm: bool) -> tuple[list[Action], float]:
    """Run the search binary on the SAS task; return the plan and the search time it reports.

    Cold: a process of its own in a temporary folder.  Warm: the spare process of `_SparePool`,
    started with the same command in a folder of its own; both end in `_outcome`.
    """
    if warm:
        return _search_warm(sas, search_options, deadline, name)
    sweep_stale_folders()
    with tempfile.TemporaryDirectory(prefix=f"dmptamp-fd-{pid_namespace()}-{os.getpid()}-") as tmp:
        plan_file = Path(tmp) / "plan"
        command = [str(search_binary()), *search_options, "--internal-plan-file", str(plan_file)]
        try:
            run = children.run(command, sas, cwd=tmp, timeout=deadline.remaining())
        except subprocess.TimeoutExpired:
            raise deadline.expired() from None
        except OSError as exc:
            raise cannot_run(command[0], exc) from None
        return _outcome(run, plan_file, name)


def _outcome(run: subprocess.CompletedProcess[str], plan_file: Path, name: str) -> tuple[list[Action], float]:
    """The plan and reported search time of a finished search, or the error its exit code means."""
    if run.returncode in SEARCH_UNSOLVABLE:
        raise no_plan(name, "Fast Downward's search proved that the goal cannot be reached")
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


def _search_warm(sas: str, search_options: list[str], deadline: Deadline, name: str) -> tuple[list[Action], float]:
    """`run_search` on a spare process: the SAS task to a process that is already running, and its answer.

    The answer is complete when the search's log says "Total time:" (its last line before the exit
    handler's); the process then still frees its memory and exits (about 2 ms), which its retirement
    waits for in a thread (`_SparePool.retire_later`), off the request's path.  The time limit counts as
    on the cold path (the process is killed and the request raises PlannerTimeout).
    """
    key = (str(search_binary()), *search_options)
    spare = pool().take(key)
    answered = False
    try:
        run = _answer(spare.process, sas, deadline)
        answered = True
        return _outcome(run, spare.folder / "plan", name)
    finally:
        pool().retire_later(spare, key, kill=not answered)  # an interrupted search: its process goes too


def _answer(process: subprocess.Popen[str], sas: str, deadline: Deadline) -> subprocess.CompletedProcess[str]:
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
           deadline: Deadline) -> list[tuple[int, int]]:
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


def warm_up(*planners: str) -> None:
    """Start the spare search process of each planner now (default: "fd"), e.g. before a motion begins,
    so that even the first plan finds one waiting; later plans start their own replacements."""
    for planner in planners or ("fd",):
        if planner not in SEARCH_OPTIONS:
            raise InputError(f"planner '{planner}' has no search process; choose one of {', '.join(SEARCH_OPTIONS)}")
        pool().refill((str(search_binary()), *SEARCH_OPTIONS[planner]))

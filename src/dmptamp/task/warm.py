"""Spare search processes: Fast Downward's search binary started ahead of its request.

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

The pool and its exit and fork hooks come into being with the first spare (`pool()`): a process that
never plans warm registers nothing.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from dmptamp import children
from dmptamp.errors import DmptampError


def cannot_run(binary: str, exc: OSError) -> DmptampError:
    return DmptampError(f"cannot run Fast Downward's search binary {binary} ({exc.strerror}); "
                        "reinstall up-fast-downward==1.0.0, or use --planner pyperplan")


@dataclass(frozen=True, eq=False)
class _Spare:
    """A search process started before its request, blocked reading the SAS task on stdin.

    It runs in a folder of its own (its plan file is ``folder/plan``), which is made with mkdtemp
    rather than TemporaryDirectory: a finalizer would delete it from a forked child too, under the
    parent's process.
    """

    process: subprocess.Popen[str]
    folder: Path


def pid_namespace() -> str | None:
    """This process's PID namespace ("4026531836"; None off Linux): pids only mean something within it."""
    try:
        return os.readlink("/proc/self/ns/pid").removeprefix("pid:[").removesuffix("]")
    except OSError:
        return None


def _start_spare(key: tuple[str, ...]) -> _Spare:
    """Start the search binary key[0] with options key[1:], exactly as the cold path does.

    The folder's name carries the PID namespace and pid of its owner, for `sweep_stale_folders`.
    """
    folder = Path(tempfile.mkdtemp(prefix=f"dmptamp-fd-spare-{pid_namespace()}-{os.getpid()}-"))
    command = [*key, "--internal-plan-file", str(folder / "plan")]
    try:
        process = children.start(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, cwd=folder)
    except OSError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        raise cannot_run(key[0], exc) from None
    return _Spare(process, folder)


_STALE = re.compile(r"dmptamp-fd-(?:spare-)?(\d+)-(\d+)-")   # (PID namespace, owner's pid)
_SWEPT: list[int] = []   # the pid of the process that swept: once a process


def sweep_stale_folders() -> None:
    """Delete the folders of searches (spare or cold) whose owner died without its exit hooks, once a process.

    A process killed by a signal (SIGKILL; SIGTERM, which multiprocessing.Pool's terminate sends)
    runs no exit hook: its searches die with it (`children`), but their folders stay.  A folder goes
    only if its owner's pid is in this PID namespace and no process has it; a pid since reused only
    keeps a stale folder a while longer.
    """
    namespace = pid_namespace()
    if namespace is None or _SWEPT[-1:] == [os.getpid()]:
        return
    _SWEPT.append(os.getpid())
    for folder in Path(tempfile.gettempdir()).glob("dmptamp-fd-*"):
        found = _STALE.match(folder.name)
        if found is None or found.group(1) != namespace or int(found.group(2)) == os.getpid():
            continue
        try:
            os.kill(int(found.group(2)), 0)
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
        self.swept = False  # whether `sweep_stale_folders` ran (in a refill)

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
                sweep_stale_folders()
            with contextlib.suppress(DmptampError):
                self.refill(key)
            with spare.process as process:  # on leaving: pipes closed, process waited for (no zombie)
                if kill:
                    process.kill()
            shutil.rmtree(spare.folder, ignore_errors=True)
            self.release(spare)

        sweep, self.swept = not self.swept, True  # the sweep: off the request's path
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


_POOL: _SparePool | None = None


def pool() -> _SparePool:
    """This process's pool of spares, made (and its exit and fork hooks registered) on first use."""
    global _POOL
    if _POOL is None:
        _POOL = _SparePool()
        atexit.register(_POOL.shutdown)
        os.register_at_fork(before=_POOL._before_fork, after_in_parent=_POOL._after_fork_in_parent,
                            after_in_child=_POOL.forget)
    return _POOL


def spare_pids() -> list[int]:
    """Process ids of this process's spare search processes (started by it, not inherited)."""
    return [] if _POOL is None else _POOL.pids()


def shutdown_spares() -> None:
    """Kill this process's spare search processes and delete their folders; runs at exit by itself.

    A process that leaves with os._exit outside multiprocessing (a bare os.fork child) should call it
    first: its spares would end at end of file on their stdin all the same, but leave their folders.
    """
    if _POOL is not None:
        _POOL.shutdown()

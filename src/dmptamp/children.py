"""Child processes that die with this one, however it ends (an exit, SIGTERM from a time-out, SIGKILL).

On Linux a child asks the kernel for SIGKILL when its parent dies: ``prctl(PR_SET_PDEATHSIG)``, which
survives exec.  The kernel sends it when the *thread* that started the child ends, so:

- `run` (a search the caller waits for) starts it from the calling thread, which outlives the child by
  waiting for it, through ``setpriv --pdeathsig KILL`` (util-linux) where there is one, else by a
  function run between fork and exec (a function there makes Python fork the whole process instead of
  `vfork`: 10 ms more per search in a process holding MuJoCo, measured in `dmptamp bench planning`);
- `start` (a process that outlives the call: a spare search) starts the child from one thread that lives
  as long as the process, through ``setpriv --pdeathsig KILL`` (util-linux): a function run between fork
  and exec would also run the fork hooks of the spare pool, whose lock the caller holds.

A worker process of Python's own (a `ProcessPoolExecutor`'s, started by spawning) asks for it in its
initializer: `die_with`.  Elsewhere (no Linux, no setpriv for `start`) they are plain `subprocess` calls.
"""

from __future__ import annotations

import ctypes
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from typing import Any

PR_SET_PDEATHSIG = 1   # <linux/prctl.h>
_PRCTL: Callable[..., int] | None = ctypes.CDLL(None).prctl if sys.platform.startswith("linux") else None
_SETPRIV = shutil.which("setpriv") if _PRCTL is not None else None


def _die_with_parent(parent: int) -> Callable[[], None]:
    """The child's last step before exec: SIGKILL when the starting thread ends (and now, if it already has)."""
    def arm() -> None:
        assert _PRCTL is not None
        _PRCTL(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:   # the parent died before the request took effect
            os._exit(1)
    return arm


def die_with(parent: int) -> None:
    """Called in a child (a worker process's initializer): SIGKILL when `parent`, the process whose thread started
    it, dies, and now if it already has; nothing off Linux."""
    if _PRCTL is not None:
        _die_with_parent(parent)()


def run(command: list[str], stdin: str, *, cwd: str, timeout: float | None) -> subprocess.CompletedProcess[str]:
    """`subprocess.run(command, input=stdin, capture_output=True, text=True, cwd=cwd, timeout=timeout)`, the
    child killed when this process dies; on a time-out or an interrupt it is killed and waited for."""
    guard = None if _PRCTL is None or _SETPRIV is not None else _die_with_parent(os.getpid())
    if _SETPRIV is not None:
        command = [_SETPRIV, "--pdeathsig", "KILL", "--", *command]
    with subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=cwd, preexec_fn=guard) as process:
        try:
            out, err = process.communicate(stdin, timeout=timeout)
        except BaseException:   # TimeoutExpired, KeyboardInterrupt: no search outlives the request
            process.kill()
            process.communicate()
            raise
    return subprocess.CompletedProcess(command, process.returncode, out, err)


class _Launcher:
    """The thread that starts the long-lived children, for as long as the process lives (anew after a fork)."""

    def __init__(self) -> None:
        self.requests: queue.SimpleQueue[tuple[list[str], dict[str, Any], queue.SimpleQueue[Any]]] = \
            queue.SimpleQueue()
        self.owner = os.getpid()
        threading.Thread(target=self._serve, name="dmptamp-children", daemon=True).start()

    def _serve(self) -> None:
        while True:
            command, options, answer = self.requests.get()
            try:
                answer.put(subprocess.Popen(command, **options))
            except BaseException as exc:   # handed to the caller, who raises it
                answer.put(exc)


_LAUNCHER: _Launcher | None = None
_LOCK = threading.Lock()


def start(command: list[str], **options: Any) -> subprocess.Popen[str]:
    """`subprocess.Popen(command, **options)` for a child that outlives the call, killed when this process dies."""
    global _LAUNCHER
    if _SETPRIV is None:
        return subprocess.Popen(command, **options)
    with _LOCK:
        if _LAUNCHER is None or _LAUNCHER.owner != os.getpid():
            _LAUNCHER = _Launcher()
        launcher = _LAUNCHER
    answer: queue.SimpleQueue[Any] = queue.SimpleQueue()
    launcher.requests.put(([_SETPRIV, "--pdeathsig", "KILL", "--", *command], options, answer))
    result = answer.get()
    if isinstance(result, BaseException):
        raise result
    process: subprocess.Popen[str] = result
    return process

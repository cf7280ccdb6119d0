"""Where an experiment's runs execute: in this process, in N local processes, or as Ray tasks.

Run k of an experiment depends only on the policy, the `ExperimentSpec` and its own seed
(`rearrangement.run_one`), so the runs can execute anywhere and in any order; the engines hand them
back as they finish, and the caller keeps them in seed order.  Every worker uses one BLAS/OpenMP
thread (`threads.single_blas_thread`, ``OMP_NUM_THREADS=1``), as the CLI does, so that a run gives
bit for bit the same result wherever it executes.

Ray stays on this machine's loopback unless the user gives another address: a local instance is
started for the command with ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, which makes Ray register its
services under 127.0.0.1 (DESIGN.md), and its start-up counts in the experiment's elapsed time.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import signal
import socket
import threading
from collections.abc import Callable, Hashable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

from dmptamp.children import die_with
from dmptamp.errors import ClusterLost, DmptampError, ExecutionError, InputError
from dmptamp.motion.policy import Policy
from dmptamp.threads import single_blas_thread

if TYPE_CHECKING:
    from dmptamp.experiments.run import Run
    from dmptamp.experiments.spec import ExperimentSpec

# One run to execute: a key to hand back with it (its experiment and index), its experiment, index k and seed.
Job = tuple[Hashable, "ExperimentSpec", int, int]
RAY_VIDEO = "--video is not written by Ray tasks (they may run on other machines); use --workers N for a local video"
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
Item = TypeVar("Item")
Result = TypeVar("Result")


class Engine(Protocol):
    """Executes runs and yields (index, run) as each finishes, in any order."""

    name: str

    def runs(self, policy: Policy, jobs: list[Job], video: str | Path | None) -> Iterator[tuple[Hashable, Run]]:
        """Yield (key, run) for every job; `video` records the first job's run (index 0)."""
        ...


def _run(policy: Policy, job: Job, video: str | Path | None) -> tuple[Hashable, Run]:
    from dmptamp.experiments.rearrangement import run_one

    key, spec, k, seed = job
    return key, run_one(policy, spec, k, seed, video=video)


@dataclass
class Serial:
    """Every run in this process, one after the other."""

    name: str = "serial"

    def runs(self, policy: Policy, jobs: list[Job], video: str | Path | None) -> Iterator[tuple[Hashable, Run]]:
        for n, job in enumerate(jobs):
            yield _run(policy, job, video if n == 0 else None)


_WORKER_POLICY: Policy | None = None


def _start_worker(policy: Policy, parent: int) -> None:
    global _WORKER_POLICY
    die_with(parent)   # a killed experiment leaves no worker behind
    os.environ.update(WORKER_ENV)
    single_blas_thread()
    _WORKER_POLICY = policy


def _apply(fn: Callable[[Policy, Item], Result], item: Item) -> Result:
    assert _WORKER_POLICY is not None, "the worker was not started by _in_processes"
    return fn(_WORKER_POLICY, item)


def _in_processes(workers: int, fn: Callable[[Policy, Item], Result], policy: Policy,
                  items: list[Item]) -> Iterator[tuple[int, Result]]:
    """(i, fn(policy, items[i])) in `workers` fresh processes, as each finishes.

    The workers are started (by the submissions) ignoring Ctrl-C, which is this process's to handle: an
    interrupt, an error or a caller that stops early ends them (`_stop`), and the pool is not waited for
    (an interrupt inside its bookkeeping could leave it waiting for ever)."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_start_worker,
                               initargs=(policy, os.getpid()))
    finished = 0
    try:
        with _interrupts_ignored():
            pending = {pool.submit(_apply, fn, item): i for i, item in enumerate(items)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                result = future.result()
                yield pending.pop(future), result
                finished += 1
    except BrokenProcessPool:   # killed (out of memory, a signal), or it could not read its run
        _stop(pool)
        raise ExecutionError(f"a worker process died after {finished} of {len(items)} runs "
                             "(killed, or out of memory): rerun with fewer --workers, or serially") from None
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()


@contextlib.contextmanager
def _interrupts_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (in the main thread, with a handler set from Python; elsewhere as it is): processes
    started now inherit that.  A Ctrl-C in these few milliseconds is not seen."""
    before = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or before is None:   # None: set from C
        yield
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def _stop(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now (SIGTERM, then waited for) and leave the pool without waiting for it."""
    processes = list((getattr(pool, "_processes", None) or {}).values())   # CPython's own record of them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=10.0)


def _ray_apply(fn: Callable[[Policy, Item], Result], policy: Policy, item: Item) -> Result:
    os.environ.update(WORKER_ENV)
    single_blas_thread()
    return fn(policy, item)


def _on_ray(address: str | None, cpus: int | None, fn: Callable[[Policy, Item], Result], policy: Policy,
            items: list[Item]) -> Iterator[tuple[int, Result]]:
    """(i, fn(policy, items[i])) as Ray tasks, as each finishes; the policy is shipped once."""
    ray = connect(address, cpus)
    gcs = ray.get_runtime_context().gcs_address
    try:
        task = ray.remote(num_cpus=1)(_ray_apply)
        shared = ray.put(policy)
        refs = [task.remote(fn, shared, item) for item in items]
        index = {ref: i for i, ref in enumerate(refs)}
        while refs:
            done, refs = _wait(ray, refs, lost=_lost(address, gcs, len(items) - len(refs), len(items)))
            if not done:
                _still_there(gcs, address, finished=len(items) - len(refs), total=len(items))
                continue
            yield index[done[0]], _result(ray, done[0], lost=_lost(address, gcs, len(items) - len(refs) - 1,
                                                                  len(items)))
    finally:
        ray.shutdown()


def _wait(ray: Any, refs: list[Any], lost: ClusterLost) -> tuple[list[Any], list[Any]]:
    """`ray.wait` for the next of `refs` to finish, for `WATCH_S` at most; the connection to the raylet reset under
    it (`ray stop` while it waited: an OSError from Ray's core worker) is `lost`."""
    try:
        done, pending = ray.wait(refs, num_returns=1, timeout=WATCH_S)
    except (OSError, ray.exceptions.RaySystemError):
        raise lost from None
    return done, pending


def _result(ray: Any, ref: Any, lost: ClusterLost) -> Any:
    """`ray.get(ref)`, a dmptamp error raised in the task re-raised as itself (Ray wraps it in a RayTaskError
    whose text is the worker's whole traceback); the raylet or node under the task dying (`ray stop` while
    it ran) is `lost`."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = getattr(exc, "cause", None)
        if isinstance(cause, DmptampError):
            raise cause from None
        raise
    except (ray.exceptions.LocalRayletDiedError, ray.exceptions.NodeDiedError, ray.exceptions.RaySystemError,
            OSError):
        raise lost from None


WATCH_S = 2.0   # s: how often a Ray run that waits checks that its cluster still answers


def _still_there(gcs: str, address: str | None, *, finished: int, total: int) -> None:
    """Raise ClusterLost when the cluster's control store no longer accepts connections (its head died,
    `ray stop`): without it Ray's driver waits 60 s and then aborts the process with a C++ trace."""
    host, _, port = gcs.rpartition(":")
    try:
        _answers(host, int(port), WATCH_S)
    except OSError:
        raise _lost(address, gcs, finished, total) from None


def _lost(address: str | None, gcs: str, finished: int, total: int) -> ClusterLost:
    where = address or f"local instance {gcs}"
    return ClusterLost(f"lost the Ray cluster at {where} after {finished} of {total} runs; the journal "
                       "(--json PATH.jsonl) keeps the finished ones: rerun with --resume")


def _run_job(policy: Policy, item: tuple[Job, str | Path | None]) -> tuple[Hashable, Run]:
    job, video = item
    return _run(policy, job, video)


def _with_video(jobs: list[Job], video: str | Path | None) -> list[tuple[Job, str | Path | None]]:
    """Each job with the video to record: the first one's, the others none."""
    return [(job, video if n == 0 else None) for n, job in enumerate(jobs)]


@dataclass
class Processes:
    """N local worker processes (started fresh, each with the policy, one BLAS thread)."""

    workers: int
    name: str = "processes"

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise InputError(f"--workers must be at least 1, got {self.workers}")

    def runs(self, policy: Policy, jobs: list[Job], video: str | Path | None) -> Iterator[tuple[Hashable, Run]]:
        for _, result in _in_processes(self.workers, _run_job, policy, _with_video(jobs, video)):
            yield result


@dataclass
class Ray:
    """Ray tasks on the cluster at `address`, or on a local instance started for the command (None)."""

    address: str | None = None
    cpus: int | None = None        # of a local instance (default: this machine's)
    name: str = "ray"

    def runs(self, policy: Policy, jobs: list[Job], video: str | Path | None) -> Iterator[tuple[Hashable, Run]]:
        if video is not None:
            raise InputError(RAY_VIDEO)
        for _, result in _on_ray(self.address, self.cpus, _run_job, policy, _with_video(jobs, None)):
            yield result


def connect(address: str | None, cpus: int | None = None) -> ModuleType:
    """`ray`, initialised: on the cluster at `address` (checked for reachability first, so that a wrong
    address is a one-line error, not minutes of retries), or on a local loopback instance."""
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "fatal")   # the driver's C++ errors: ours are one line
    if address is not None:
        reachable(address)
        if (Path.home() / ".ray" / "auth_token").exists():   # `ray start` turned token authentication on
            os.environ.setdefault("RAY_AUTH_MODE", "token")
    import ray

    env = {"env_vars": dict(WORKER_ENV)}
    if address is None:
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, runtime_env=env,
                 _node_ip_address="127.0.0.1")
        return ray
    try:
        ray.init(address=address, log_to_driver=False, runtime_env=env)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise InputError(f"cannot join the Ray cluster at {address}: {' '.join(str(exc).split())[:200]} "
                         "(a cluster with token authentication needs RAY_AUTH_MODE=token and its token)") from None
    return ray


def reachable(address: str, timeout: float = 3.0) -> None:
    """Raise InputError when nothing listens at `address` (host:port)."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise InputError(f"--ray takes a cluster address HOST:PORT (e.g. 127.0.0.1:6379), got '{address}'")
    ip = resolve(host, timeout)
    try:
        _answers(ip, int(port), timeout)
    except OSError as exc:
        raise InputError(f"no Ray cluster answers at {address} ({exc.strerror or exc}); start one with "
                         "'ray start --head' or check the address") from None


def _answers(host: str, port: int, timeout: float) -> None:
    """Return when something accepts a TCP connection at host:port within `timeout` s; raise OSError if not."""
    socket.create_connection((host, port), timeout=timeout).close()


def resolve(host: str, timeout: float) -> str:
    """`host`'s address within `timeout` s: the system's name lookup has no time limit of its own (a name
    whose DNS server does not answer once held `--ray HOST:PORT` for minutes), so it runs in a thread."""
    try:
        return str(ipaddress.ip_address(host.strip("[]")))
    except ValueError:
        pass
    found: list[str] = []

    def lookup() -> None:
        with contextlib.suppress(OSError):
            found.append(str(socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)[0][4][0]))

    worker = threading.Thread(target=lookup, name="dmptamp-resolve", daemon=True)
    worker.start()
    worker.join(timeout)
    if not found:
        raise InputError(f"cannot resolve the Ray host '{host}' within {timeout:g} s; give its IP address "
                         "(e.g. 127.0.0.1:6379) or check the name")
    return found[0]


def engine_for(workers: object, ray: object) -> Engine:
    """The engine the options `--workers N` and `--ray [ADDRESS]` ask for: N local processes, or Ray (`ray`
    "local": an instance of its own; else the cluster's HOST:PORT), serial without either."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers is a whole number of processes ≥ 1, or None, got {workers!r}")
    if ray is not None and not isinstance(ray, str):
        raise InputError(f'ray is "local" or a cluster\'s address HOST:PORT, or None, got {ray!r}')
    if ray is not None and workers is not None:
        raise InputError("give --workers N or --ray [ADDRESS], not both")
    if ray is not None:
        return Ray(None if ray == "local" else ray)
    if workers is not None and workers > 1:
        return Processes(workers)
    return Serial()


def label(engine: Engine) -> str:
    """How the progress lines name where the runs execute."""
    if isinstance(engine, Processes):
        return f"{engine.workers} local worker processes"
    if isinstance(engine, Ray):
        return f"Ray at {engine.address}" if engine.address else "Ray, a local instance"
    return "serially, in this process"


def map_items(engine: Engine, fn: Callable[[Policy, Item], Result], policy: Policy,
              items: list[Item]) -> list[Result]:
    """`[fn(policy, item) for item in items]` on the engine's workers (any other engine: here), in item
    order; `fn` must be a module-level function, so that workers can import it."""
    if isinstance(engine, Processes):
        unordered = _in_processes(engine.workers, fn, policy, items)
    elif isinstance(engine, Ray):
        unordered = _on_ray(engine.address, engine.cpus, fn, policy, items)
    else:
        return [fn(policy, item) for item in items]
    results = dict(unordered)
    return [results[i] for i in range(len(items))]

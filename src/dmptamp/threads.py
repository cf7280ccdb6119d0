"""One BLAS thread: the matrices here are small (a 201 × 11 rollout operator, a 2-50-20 network), so
a second thread only adds synchronisation, and on a loaded 2-core machine it made training 2–7×
slower (measured: 4.3 s single-threaded against 10.4 s with two threads while other jobs ran).
The CLI, the benchmarks and the tests call `single_blas_thread()` once at start; library users
decide for themselves."""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def single_blas_thread() -> None:
    threadpool_limits(limits=1, user_api="blas")

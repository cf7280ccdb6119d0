"""One BLAS thread: the matrices here are small (a 201 × 11 rollout operator, a 2-50-20 network), so
a second thread only adds synchronisation, and on a loaded 2-core machine it made training 2–7×
slower (measured: 4.3 s single-threaded against 10.4 s with two threads while other jobs ran).
The CLI, the benchmarks and the tests call `single_blas_thread()` once at start; library users
decide for themselves."""

from __future__ import annotations

import numpy  # noqa: F401  (loads numpy's BLAS, which `single_blas_thread` must see loaded)
from threadpoolctl import threadpool_limits


def single_blas_thread() -> None:
    """Limit the BLAS that numpy loaded to one thread.  threadpoolctl limits only the libraries loaded when it
    is called, so numpy (and with it its BLAS) is imported first: the package itself loads lazily, and a
    BLAS loaded later would run with every core, its sums in another order (results differing at 1e-10)."""
    threadpool_limits(limits=1, user_api="blas")

"""PI^BB: policy improvement with black-box exploration (thesis §2.2.2, eq. 2.3–2.6; Stulp & Sigaud 2012).

One iteration j of one optimization::

    θ_k = θ^j + ε_k,          ε_k ~ N(0, σ² I), once per rollout, k = 1 … K      (eq. 2.3)
    S_k = S(θ_k)                                                                 (eq. 2.4)
    W_k = exp(−γ (S_k − min S) / (max S − min S))                               (eq. 2.5)
    θ^{j+1} = Σ_k W_k θ_k / Σ_k W_k                                              (eq. 2.6)

`optimize` advances M independent optimizations together: their K samples are one batch for the
cost function, and each optimization leaves the batch when its own termination test says so (or at
the iteration cap, when it is reported as not converged).  Convergence has a heavy tail: a rare run
stalls in a poor local optimum (on the steepest shapes H stays near 0 for thousands of iterations),
so a run that has not finished `restart_after` iterations after its (re)start begins again from θ⁰
with fresh noise; its trace then holds the final attempt only, and the restarts are counted.  All
randomness comes from the generator passed in, so a seed reproduces a run exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import BoolArray, FloatArray, IntArray
from dmptamp.config import PI2Config

# cost(samples (M_active, K, N, D), active indices (M_active,)) -> S (M_active, K)
CostFn = Callable[[FloatArray, IntArray], FloatArray]
# score(means (M_active, N, D), active indices) -> (value (M_active,), done (M_active,) bool)
ScoreFn = Callable[[FloatArray, IntArray], tuple[FloatArray, BoolArray]]


@dataclass
class Optimization:
    """The trace of one optimization: the mean θ^j and its score for j = 0 … J."""

    thetas: FloatArray      # (J+1, N, D)
    scores: FloatArray      # (J+1,)
    converged: bool
    seconds: float          # wall time from the batch's start until this optimization stopped
    restarts: int = 0

    @property
    def iterations(self) -> int:
        return len(self.scores) - 1


def weights(costs: FloatArray, gamma: float) -> FloatArray:
    """Eq. 2.5 along the last axis; equal weights when all K costs are equal."""
    lo = costs.min(axis=-1, keepdims=True)
    span = costs.max(axis=-1, keepdims=True) - lo
    w: FloatArray = np.exp(-gamma * (costs - lo) / np.where(span > 0, span, 1.0))
    return w


def update(samples: FloatArray, costs: FloatArray, gamma: float) -> FloatArray:
    """Eq. 2.6: the cost-weighted mean of samples (M, K, N, D) with costs (M, K)."""
    w = weights(costs, gamma)
    mean: FloatArray = np.einsum("mk,mknd->mnd", w, samples) / w.sum(axis=1)[:, None, None]
    return mean


def optimize(
    theta0: FloatArray,
    cost: CostFn,
    score: ScoreFn,
    sigma: float,
    cfg: PI2Config,
    rng: np.random.Generator,
    *,
    explore: BoolArray | None = None,
    on_iteration: Callable[[int, int], None] | None = None,
) -> list[Optimization]:
    """Run M optimizations from theta0 (M, N, D) until each one's `score` reports done.

    explore: boolean mask (D,) of the dimensions that receive noise (default: all).
    on_iteration(j, n_active) is called after every iteration (for progress output).
    """
    theta = np.array(theta0, dtype=float)
    m, n, d = theta.shape
    mask = np.ones(d, bool) if explore is None else np.asarray(explore, bool)
    start = time.perf_counter()
    restarts = np.zeros(m, int)

    value, done = score(theta, np.arange(m))
    traces: list[list[FloatArray]] = [[theta[i].copy()] for i in range(m)]
    values: list[list[float]] = [[float(value[i])] for i in range(m)]
    stopped_at = np.where(done, 0.0, np.nan)
    active = np.flatnonzero(~done)

    j = 0
    while active.size and j < cfg.max_iterations:
        j += 1
        eps = np.zeros((active.size, cfg.n_samples, n, d))
        eps[..., mask] = rng.normal(0.0, sigma, size=(active.size, cfg.n_samples, n, int(mask.sum())))
        samples = theta[active, None] + eps
        theta[active] = update(samples, cost(samples, active), cfg.gamma)
        value, done = score(theta[active], active)
        for i, idx in enumerate(active):
            traces[idx].append(theta[idx].copy())
            values[idx].append(float(value[i]))
        stopped_at[active[done]] = time.perf_counter() - start
        active = active[~done]
        for idx in active if cfg.restart_after and j < cfg.max_iterations else ():
            if len(values[idx]) > cfg.restart_after:
                theta[idx] = theta0[idx]
                traces[idx], values[idx] = [theta[idx].copy()], [values[idx][0]]
                restarts[idx] += 1
        if on_iteration is not None:
            on_iteration(j, int(active.size))

    stopped_at[np.isnan(stopped_at)] = time.perf_counter() - start
    unfinished = set(active.tolist())
    return [
        Optimization(np.array(traces[i]), np.array(values[i]), i not in unfinished, float(stopped_at[i]),
                     int(restarts[i]))
        for i in range(m)
    ]

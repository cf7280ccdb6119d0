"""The policy's network, an MLP trained by Levenberg–Marquardt (thesis §2.2.3, §3.3).

Network (inputs and outputs scaled to [−1, 1] per component, as MATLAB's ``mapminmax``)::

    h = tanh(W₁ x + b₁),    y = W₂ h + b₂          (2 inputs, 50 tanh neurons, 2·N outputs)

Levenberg–Marquardt on the sum of squared errors E = ½ Σ ‖y − t‖² takes steps
δ = −(JᵀJ + μ I)⁻¹ Jᵀe, with μ shrunk after a successful step and grown until a step succeeds
(MATLAB ``trainlm``'s rule).  The Jacobian of 10⁴ samples × 20 outputs × 1,170 weights is never
formed.  With x̃ = [x, 1], h̃ = [h, 1], s = 1 − h² and U_n = s_n ⊗ x̃_n (one row per sample)::

    ∂y_o/∂W̃₂[o', l] = δ_oo' h̃_l              →  JᵀJ over W̃₂ = blockdiag_o(H̃ᵀH̃)    =: D
    ∂y_o/∂W̃₁[j, a]  = W₂[o, j] s_j x̃_a       →  JᵀJ over W̃₁ = (UᵀU) ⊙ (W₂ᵀW₂ ⊗ 1)  =: G
    cross terms     C_o = (H̃ᵀU) ⊙ (W₂[o] ⊗ 1)

and the damped system is solved through the Schur complement of its block-diagonal part
(one 51 × 51 inverse shared by all outputs, then a 150 × 150 solve), so one epoch costs a few
matrix products over the samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import PolicyConfig


@dataclass(frozen=True)
class Scaling:
    """Affine map of each component from [lo, hi] onto [−1, 1] (mapminmax)."""

    lo: FloatArray
    hi: FloatArray

    @classmethod
    def fit(cls, values: FloatArray) -> Scaling:
        lo, hi = values.min(axis=0), values.max(axis=0)
        flat = hi - lo < 1e-12
        return cls(lo=np.where(flat, lo - 1.0, lo), hi=np.where(flat, hi + 1.0, hi))

    def to_unit(self, v: FloatArray) -> FloatArray:
        u: FloatArray = 2.0 * (v - self.lo) / (self.hi - self.lo) - 1.0
        return u

    def from_unit(self, u: FloatArray) -> FloatArray:
        v: FloatArray = self.lo + 0.5 * (u + 1.0) * (self.hi - self.lo)
        return v


@dataclass
class MLP:
    w1: FloatArray  # (H, I)
    b1: FloatArray  # (H,)
    w2: FloatArray  # (O, H)
    b2: FloatArray  # (O,)

    @classmethod
    def initial(cls, n_in: int, n_hidden: int, n_out: int, rng: np.random.Generator) -> MLP:
        """Nguyen–Widrow initialisation of the hidden layer, small random output weights."""
        beta = 0.7 * n_hidden ** (1.0 / n_in)
        w1 = rng.uniform(-1.0, 1.0, (n_hidden, n_in))
        w1 *= beta / np.linalg.norm(w1, axis=1, keepdims=True)
        b1 = rng.uniform(-beta, beta, n_hidden)
        w2 = rng.uniform(-0.5, 0.5, (n_out, n_hidden)) / math.sqrt(n_hidden)
        return cls(w1, b1, w2, np.zeros(n_out))

    def forward(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        h = np.tanh(x @ self.w1.T + self.b1)
        return h @ self.w2.T + self.b2, h

    def step(self, d_out: FloatArray, d_hidden: FloatArray) -> MLP:
        """The network moved by δ: d_out (O, H+1) for [W₂ b₂], d_hidden (H, I+1) for [W₁ b₁]."""
        return MLP(self.w1 + d_hidden[:, :-1], self.b1 + d_hidden[:, -1],
                   self.w2 + d_out[:, :-1], self.b2 + d_out[:, -1])


def lm_system(
    net: MLP, x: FloatArray, h: FloatArray, err: FloatArray,
) -> tuple[Callable[[float], tuple[FloatArray, FloatArray]], float]:
    """Blocks of JᵀJ and Jᵀe at the current weights.

    Returns (solve, gradient): solve(μ) gives the step δ = −(JᵀJ + μI)⁻¹ Jᵀe as (d_out, d_hidden),
    gradient is ‖Jᵀe‖.
    """
    n, n_in = x.shape
    n_hidden = h.shape[1]
    xt = np.hstack([x, np.ones((n, 1))])                     # x̃ (S, I+1)
    ht = np.hstack([h, np.ones((n, 1))])                     # h̃ (S, H+1)
    u = ((1.0 - h**2)[:, :, None] * xt[:, None, :]).reshape(n, -1)   # U (S, H(I+1))
    hh = ht.T @ ht                                           # one block of D
    hu = ht.T @ u                                            # (H+1, H(I+1))
    uu = u.T @ u
    r = np.repeat(net.w2, n_in + 1, axis=1)                  # W₂[o, j] spread over a: (O, H(I+1))
    k = np.kron(net.w2.T @ net.w2, np.ones((n_in + 1, n_in + 1)))
    g_out = err.T @ ht                                       # Jᵀe over W̃₂ (O, H+1)
    g_hid = np.einsum("nj,nja->ja", err @ net.w2, u.reshape(n, n_hidden, n_in + 1)).reshape(-1)

    def solve(mu: float) -> tuple[FloatArray, FloatArray]:
        d_inv = np.linalg.inv(hh + mu * np.eye(len(hh)))
        schur = (uu - hu.T @ d_inv @ hu) * k + mu * np.eye(len(uu))
        rhs = g_hid - ((g_out @ d_inv) @ hu * r).sum(axis=0)
        d_hid = np.linalg.solve(schur, rhs)
        d_out = (g_out - (hu @ (r * d_hid).T).T) @ d_inv
        return -d_out, -d_hid.reshape(n_hidden, n_in + 1)

    return solve, float(np.sqrt((g_out**2).sum() + (g_hid**2).sum()))


def train_lm(
    x: FloatArray, t: FloatArray, net: MLP, cfg: PolicyConfig, *,
    on_epoch: Callable[[int, float], None] | None = None,
) -> tuple[MLP, list[float]]:
    """Levenberg–Marquardt on unit-scaled inputs x (S, I) and targets t (S, O); returns the net and MSE per epoch."""
    y, h = net.forward(x)
    err = y - t
    sse = float((err**2).sum())
    history = [sse / err.size]
    mu = cfg.mu_init
    for epoch in range(1, cfg.max_epochs + 1):
        solve, gradient = lm_system(net, x, h, err)
        if gradient < cfg.min_grad:
            break
        while mu <= cfg.mu_max:
            trial = net.step(*solve(mu))
            y_new, h_new = trial.forward(x)
            err_new = y_new - t
            sse_new = float((err_new**2).sum())
            if sse_new < sse:
                net, h, err, sse = trial, h_new, err_new, sse_new
                mu *= cfg.mu_dec
                break
            mu *= cfg.mu_inc
        else:
            break  # no step improves: converged to the precision the damping allows
        history.append(sse / err.size)
        if on_epoch is not None:
            on_epoch(epoch, history[-1])
    return net, history

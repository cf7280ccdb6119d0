"""The shaping cost of PI^BB and the shape library (thesis §2.3, §3.1–3.2, eq. 2.7–2.12, 3.1–3.3).

All trajectories here live in the canonical frame of `motion.dmp`: from the origin to the goal
g = (l_D, 0, 0), Z up.  An observation point is a position p along X where the trajectory's Y or Z
coordinate h_p is measured; it can be read as a thin wall that the trajectory learns to clear::

    z_p = h_p / W_p                                       (eq. 2.8)
    H   = min_p z_p                                       (eq. 2.7)
    S_scope = −Σ_t min(0, m + X_t − y_{0,X}) − Σ_t min(0, m + g_X − X_t)      (eq. 3.2)
    S_prec  = ‖g − y_end‖                                 (eq. 2.10)
    S = −H + c_1 S_prec + c_2 S_scope                     (eq. 2.11)
    r_c = H / l_D                                         (eq. 2.12)

h_p is read where the trajectory crosses X = p, linearly interpolated between time steps.  Converged
trajectories often move backwards in X for a while, so X = p can be crossed several times: every
crossing counts and the worst (smallest z_p) is taken, so that H is a height the whole trajectory
keeps over the wall.  A trajectory that never reaches p is measured at its closest approach.

The library (§3.2): for each symmetric pair of borders L̃ = (b_1, b_2), b_2 = B + 1 − b_1, points at
p = l_D · b / (B + 1) (eq. 3.1) with W_p = 1, steepness r_L = (|b_2 − b_1| + 1) / B (eq. 3.3), and
n_P independent optimizations that stop at r_c ≥ r_c* (they run on by a small margin, see
`ShapingConfig.rc_margin`).  Every iteration's θ^j and r_c^j are kept: they are the training data
of the action policy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import BoolArray, FloatArray, IntArray
from dmptamp.config import Config, ShapingConfig
from dmptamp.motion import pi2
from dmptamp.motion.dmp import DMP, X, Z


def border_position(b: float, n_borders: int, length: float) -> float:
    """Eq. 3.1: the X position of border b of B between start (b = 0) and goal (b = B + 1)."""
    return length * b / (n_borders + 1)


def steepness(pair: tuple[float, float], n_borders: int) -> float:
    """Eq. 3.3: r_L of a border pair; (1, 20) → 1.0 (steepest), (10, 11) → 0.1 for B = 20."""
    return (abs(pair[1] - pair[0]) + 1) / n_borders


def pair_for_steepness(r_L: float, n_borders: int) -> tuple[float, float]:
    """The symmetric pair with steepness r_L: b_1 = (B + 2 − r_L·B)/2, b_2 = B + 1 − b_1 (inverse of eq. 3.3).

    Integral for the library's r_L = 0.1 … 1.0; real-valued borders in between.
    """
    b1 = (n_borders + 2 - r_L * n_borders) / 2
    b1 = round(b1) if abs(b1 - round(b1)) < 1e-9 else b1
    return (b1, n_borders + 1 - b1)


def library_pairs(n_borders: int) -> list[tuple[int, int]]:
    """The symmetric pairs (1, B), (2, B−1), … , (B/2, B/2+1): the ten shapes of §3.2 for B = 20."""
    return [(b, n_borders + 1 - b) for b in range(1, n_borders // 2 + 1)]


@dataclass(frozen=True)
class ObservationPoints:
    """Where (x along the move), in which coordinate (axis Y or Z) and with which weight W_p to measure."""

    x: FloatArray
    axis: IntArray
    weight: FloatArray

    @classmethod
    def for_pair(cls, pair: tuple[float, float], n_borders: int, length: float) -> ObservationPoints:
        """Two Z points at the borders of L̃ with equal weights, as in the library."""
        x = np.array([border_position(b, n_borders, length) for b in pair])
        return cls(x=x, axis=np.array([Z, Z]), weight=np.ones(2))


def heights(traj: FloatArray, x: FloatArray, axis: IntArray, weight: FloatArray) -> FloatArray:
    """z_p (eq. 2.8) at the worst crossing of X = p, for trajectories (..., T+1, 3).

    x and weight broadcast against traj.shape[:-2] + (P,); axis (P,) is shared.  Crossings are
    sparse (one to a few per trajectory and point), so only those are interpolated.
    """
    batch, n_t = traj.shape[:-2], traj.shape[-2]
    n_p = len(axis)
    along = traj[..., X].reshape(-1, n_t)                       # (R, T+1)
    x = np.broadcast_to(x, batch + (n_p,)).reshape(-1, n_p)
    w = np.broadcast_to(weight, batch + (n_p,)).reshape(-1, n_p)
    z = np.full(x.shape, np.inf)
    for p in range(n_p):
        coord = traj[..., axis[p]].reshape(-1, n_t)
        d = along - x[:, p, None]
        below = d < 0
        r, t = np.divmod(np.flatnonzero(below[:, 1:] != below[:, :-1]), n_t - 1)  # sign changes
        d0, d1, c0, c1 = d[r, t], d[r, t + 1], coord[r, t], coord[r, t + 1]
        np.minimum.at(z[:, p], r, (c0 + d0 / (d0 - d1) * (c1 - c0)) / w[r, p])
        missed = np.flatnonzero(np.isinf(z[:, p]))
        if missed.size:  # never reaches p: measure at the closest approach
            closest = np.abs(d[missed]).argmin(axis=1)
            z[missed, p] = coord[missed, closest] / w[missed, p]
    return z.reshape(batch + (n_p,))


def trajectory_height(traj: FloatArray, points: ObservationPoints) -> FloatArray:
    """H = min_p z_p (eq. 2.7)."""
    h: FloatArray = heights(traj, points.x, points.axis, points.weight).min(axis=-1)
    return h


def scope_cost(traj: FloatArray, length: float, margin: float) -> FloatArray:
    """S_scope (eq. 3.2): how far, summed over time, X leaves [−m, l + m]."""
    half = 0.5 * length  # −min(0, m + X) − min(0, m + l − X) = max(0, |X − l/2| − (l/2 + m))
    cost: FloatArray = np.maximum(np.abs(traj[..., X] - half) - (half + margin), 0.0).sum(axis=-1)
    return cost


def precision_cost(traj: FloatArray, goal: FloatArray) -> FloatArray:
    """S_prec = ‖g − y_end‖ (eq. 2.10)."""
    cost: FloatArray = np.linalg.norm(traj[..., -1, :] - goal, axis=-1)
    return cost


@dataclass(frozen=True)
class Shaping:
    """The shaping problem of a batch of M optimizations, each with its own P observation points."""

    dmp: DMP
    cfg: ShapingConfig
    x: FloatArray        # (M, P)
    axis: IntArray       # (P,)
    weight: FloatArray   # (M, P)

    def cost(self, samples: FloatArray, active: IntArray) -> FloatArray:
        """S (eq. 2.11) of samples (M_active, K, N, 3)."""
        traj = self.dmp.rollout(samples)
        length = self.dmp.cfg.demo_length
        z = heights(traj, self.x[active, None, :], self.axis, self.weight[active, None, :])
        s: FloatArray = (-z.min(axis=-1)
                         + self.cfg.c_prec * precision_cost(traj, self.dmp.demo_goal)
                         + self.cfg.c_scope * scope_cost(traj, length, self.cfg.margin))
        return s

    def ratio(self, theta: FloatArray, active: IntArray) -> FloatArray:
        """r_c = H / l_D (eq. 2.12) of the mean policies (M_active, N, 3)."""
        traj = self.dmp.rollout(theta)
        z = heights(traj, self.x[active], self.axis, self.weight[active])
        rc: FloatArray = z.min(axis=-1) / self.dmp.cfg.demo_length
        return rc

    def score(self, theta: FloatArray, active: IntArray) -> tuple[FloatArray, BoolArray]:
        rc = self.ratio(theta, active)
        return rc, rc >= self.cfg.rc_star * (1.0 + self.cfg.rc_margin)


def noise_scale(dmp: DMP, relative_noise: float) -> float:
    """σ of eq. 2.3: the noise of Table 3.2 taken relative to the demonstration's largest weight.

    θ has units of acceleration and scales with l_D, so an absolute σ = 0.04 depends on the demo;
    σ = 0.04 · max|θ_D| (≈ 0.15 for the 0.15 m demo) converges in the thesis' ~900 iterations.
    """
    return relative_noise * float(np.abs(dmp.theta_demo).max())


@dataclass
class ShapeRun:
    """One optimization of the library: its L̃, repeat index, and every iteration's θ^j and r_c^j."""

    pair: tuple[float, float]
    repeat: int
    r_L: float
    thetas: FloatArray     # (J+1, N, 3), J the last iteration run (a little past r_c*, see rc_margin)
    r_c: FloatArray        # (J+1,)
    rc_star: float
    seconds: float
    converged: bool
    restarts: int

    @property
    def iterations(self) -> int:
        """J of Fig. 3.4: the first iteration whose policy reaches r_c* (all of them if none did)."""
        reached = np.flatnonzero(self.r_c >= self.rc_star)
        return int(reached[0]) if reached.size else len(self.r_c) - 1


@dataclass
class ShapeLibrary:
    runs: list[ShapeRun]
    sigma: float


def optimize_shapes(
    dmp: DMP,
    cfg: Config,
    x: FloatArray,
    axis: IntArray,
    weight: FloatArray,
    rng: np.random.Generator,
    explore: BoolArray,
    *,
    on_iteration: Callable[[int, int], None] | None = None,
) -> list[pi2.Optimization]:
    """Run one PI^BB optimization per row of x/weight (M, P), all from the demonstration."""
    shaping = Shaping(dmp, cfg.shaping, np.asarray(x, float), np.asarray(axis), np.asarray(weight, float))
    theta0 = np.broadcast_to(dmp.theta_demo, (len(shaping.x),) + dmp.theta_demo.shape)
    sigma = noise_scale(dmp, cfg.pi2.noise)
    return pi2.optimize(theta0, shaping.cost, shaping.score, sigma, cfg.pi2, rng, explore=explore,
                        on_iteration=on_iteration)


def library_jobs(shaping: ShapingConfig) -> list[tuple[tuple[float, float], int]]:
    """(L̃, repeat) of every optimization: the ten pairs × n_P (§3.2), or `continuous` pairs with r_L
    spread evenly over [2/B, 1] on real-valued borders, one optimization each."""
    b = shaping.n_borders
    if shaping.continuous:
        return [(pair_for_steepness(float(r), b), 0) for r in np.linspace(2 / b, 1.0, shaping.continuous)]
    return [(pair, r) for pair in library_pairs(b) for r in range(shaping.repeats)]


def build_library(
    dmp: DMP,
    cfg: Config,
    rng: np.random.Generator,
    *,
    on_iteration: Callable[[int, int], None] | None = None,
) -> ShapeLibrary:
    """The optimizations of §3.2 (`library_jobs`), batched; the 2D shapes bend X and Z only (§2.3.1)."""
    b = cfg.shaping.n_borders
    jobs = library_jobs(cfg.shaping)
    length = dmp.cfg.demo_length
    x = np.array([ObservationPoints.for_pair(pair, b, length).x for pair, _ in jobs])
    explore = np.array([True, False, True])
    results = optimize_shapes(dmp, cfg, x, np.array([Z, Z]), np.ones_like(x), rng, explore, on_iteration=on_iteration)
    runs = [
        ShapeRun(pair=pair, repeat=r, r_L=steepness(pair, b), thetas=o.thetas, r_c=o.scores,
                 rc_star=cfg.shaping.rc_star, seconds=o.seconds, converged=o.converged, restarts=o.restarts)
        for (pair, r), o in zip(jobs, results, strict=True)
    ]
    return ShapeLibrary(runs=runs, sigma=noise_scale(dmp, cfg.pi2.noise))

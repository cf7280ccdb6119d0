"""Dynamic Movement Primitives (thesis §2.2.1, eq. 2.1–2.2) in closed, affine form.

Transformation system, per Cartesian dimension, in the time scaling of Ijspeert et al. (2013)::

    τ² ÿ = α (β (g − y) − τ ẏ) + f(t),        β = α / 4            (eq. 2.1, see note)
    f(t) = Σ_i Ψ_i(t) θ_i / Σ_i Ψ_i(t)                                  (eq. 2.2)

with time-based Gaussian basis functions Ψ_i (fixed centres in normalised time s = t / τ̂, no
canonical system) and τ = τ̂, the duration.  Note: eq. 2.1 is printed as τ̂ ÿ = α(β(g − y) − ẏ) + f;
taken literally with τ̂ = 15 s it is under-damped and oscillates.  The Ijspeert form is the same
spring-damper in normalised time and is critically damped for β = α/4, as §2.2.1 intends.

Discretisation (semi-implicit Euler, T steps of dt = τ̂/T, so dt/τ = 1/T), with v = τ ẏ::

    v_{k+1} = v_k + (1/T) [α(β(g − y_k) − v_k) + f_k]
    y_{k+1} = y_k + (1/T) v_{k+1},            y_0 given, v_0 = 0.

The recurrence is linear in (y_0, g, θ) as long as f does not depend on the state, so the whole
trajectory of T + 1 positions is affine in θ::

    Y = A θ + b_0 y_0 + b_g g                                  (A: (T+1) × N, shared by all dims)

`DMP` builds A, b_0 and b_g once; a batch of K parameter sets is then a single matrix product.

Roto-dilatation invariance (Ginesi et al. 2019): because the system is linear and its forcing term
is not scaled by (g − y_0), mapping the demonstration's start-goal vector onto a new one by a
rotation R and a uniform scale s maps every trajectory exactly::

    y(t) = y_0 + s R (y_D(t) − y_{0,D})    ⇔    θ = s R θ_D   (each basis weight a 3-vector).

R rotates in the XY plane (the demonstration direction onto the new one); when the new move also
has a Z component, R additionally pitches about the horizontal axis, keeping "up" perpendicular to
the move in the vertical plane.  s dilates X, Y and Z alike (§2.2.1).

The same linearity holds for any linear map M in place of s R (y = y_0 + M (y_D − y_{0,D}) ⇔ θ = θ_D Mᵀ):
`Placement.upright` takes the one that maps the demonstration's vector onto g − y_0, rise included,
and keeps "up" vertical, scaled like the horizontal distance l_h: M = [(g − y_0)/l_D, s ŝ, s ẑ] with
s = l_h / l_D.  A level move gets exactly the rotation and dilatation above; between stacks of other
heights the shape is sheared, not pitched, so a steep start or end stays vertical, as a pick from a
tower's top or a place onto one needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import cast

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import DMPConfig
from dmptamp.errors import InputError

# The canonical frame of every primitive: the demonstration goes from the origin along +X.
X, Y, Z = 0, 1, 2

MAX_COORDINATE = 1000.0   # m: a start or goal farther from the origin is no robot's (and overflows the rollout)


def basis_matrix(cfg: DMPConfig) -> FloatArray:
    """Normalised basis activations Φ[k, i] = Ψ_i(s_k) / Σ_j Ψ_j(s_k) at s_k = k / T (eq. 2.2)."""
    s = np.arange(cfg.n_steps + 1) / cfg.n_steps
    centres = np.linspace(0.0, 1.0, cfg.n_basis)
    width = cfg.basis_width / (cfg.n_basis - 1)
    psi = np.exp(-0.5 * ((s[:, None] - centres[None, :]) / width) ** 2)
    phi: FloatArray = psi / psi.sum(axis=1, keepdims=True)
    return phi


def euler_rollout(cfg: DMPConfig, theta: FloatArray, y0: FloatArray, g: FloatArray) -> FloatArray:
    """Plain step-by-step integration of the recurrence above: the reference for `DMP.rollout`.

    theta: (N, D), y0 and g: (D,).  Returns (T+1, D) positions.
    """
    phi = basis_matrix(cfg)
    a, al, be = 1.0 / cfg.n_steps, cfg.alpha, cfg.beta
    y = np.array(y0, dtype=float)
    v = np.zeros_like(y)
    out = [y.copy()]
    for k in range(cfg.n_steps):
        f = phi[k] @ theta
        v = v + a * (al * (be * (g - y) - v) + f)
        y = y + a * v
        out.append(y.copy())
    return np.array(out)


@lru_cache(maxsize=16)
def _operator(cfg: DMPConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, b_0, b_g) of Y = A θ + b_0 y_0 + b_g g, by running the recurrence on unit inputs."""
    phi = basis_matrix(cfg)
    n, a, al, be = cfg.n_basis, 1.0 / cfg.n_steps, cfg.alpha, cfg.beta
    # Columns: the N basis weights, then y_0, then g — each response to a unit input.
    y = np.zeros(n + 2)
    v = np.zeros(n + 2)
    y[n] = 1.0
    g = np.zeros(n + 2)
    g[n + 1] = 1.0
    rows = [y.copy()]
    for k in range(cfg.n_steps):
        f = np.concatenate([phi[k], [0.0, 0.0]])
        v = v + a * (al * (be * (g - y) - v) + f)
        y = y + a * v
        rows.append(y.copy())
    m = np.array(rows)
    m.setflags(write=False)
    return m[:, :n], m[:, n], m[:, n + 1]


def minimum_jerk_profile(n: int) -> FloatArray:
    """n samples, evenly spaced in time, of the minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ from 0 to 1."""
    s = np.linspace(0.0, 1.0, n)
    return s**3 * (10 - 15 * s + 6 * s**2)


def minimum_jerk(cfg: DMPConfig, y0: FloatArray, g: FloatArray) -> FloatArray:
    """A straight, minimum-jerk demonstration from y0 to g over τ̂: (T+1, D) positions at s_k = k/T."""
    y0 = np.asarray(y0, dtype=float)
    demo: FloatArray = y0 + minimum_jerk_profile(cfg.n_steps + 1)[:, None] * (np.asarray(g, dtype=float) - y0)
    return demo


def frame(direction: FloatArray) -> FloatArray:
    """Orthonormal frame (columns: along, sideways, up) of a move direction; see roto-dilatation above.

    The components are computed on Python floats, the same IEEE operations as on arrays (the length is
    ``np.linalg.norm``'s square root of the dot product; the horizontal length numpy's ``hypot``): one move's
    frame costs a few microseconds, not tens."""
    d = np.asarray(direction, dtype=float)
    length = math.sqrt(d.dot(d))
    horizontal = float(np.hypot(d[X], d[Y]))
    if length == 0.0:
        raise InputError("start and goal coincide: a movement primitive needs y0 ≠ g")
    if horizontal < 1e-9 * length:
        raise InputError("a vertical move has no heading in the XY plane: start and goal must differ in X or Y")
    dx, dy, dz = d.tolist()
    ax, ay, az = dx / length, dy / length, dz / length                       # along
    sx, sy = -dy / horizontal, dx / horizontal                               # side (its Z is 0)
    ux, uy, uz = -az * sy, az * sx, ax * sy - ay * sx                        # up = along × side
    return np.array([[ax, sx, ux], [ay, sy, uy], [az, 0.0, uz]])


@dataclass(frozen=True)
class Placement:
    """The similarity y = y0 + s R (y_canonical − y0_D) that puts a canonical primitive on (y0, g)."""

    y0: FloatArray
    scale: float
    rotation: FloatArray

    @classmethod
    def between(cls, y0: FloatArray, g: FloatArray, demo_length: float) -> Placement:
        y0, g = np.asarray(y0, float), np.asarray(g, float)
        ends = y0.tolist() + g.tolist() if y0.shape == (3,) and g.shape == (3,) else None
        if ends is None or not all(map(math.isfinite, ends)):
            raise InputError("start and goal must be finite 3-vectors (x, y, z)")
        if max(map(abs, ends)) > MAX_COORDINATE:
            raise InputError(f"start and goal must lie within ±{MAX_COORDINATE:g} m of the origin, got "
                             f"{y0.tolist()} and {g.tolist()}")
        d = g - y0
        rot = frame(d)  # the canonical frame's along axis is +X, so R = F(g − y0) F(X)ᵀ = F
        return cls(y0=y0, scale=math.sqrt(d.dot(d)) / demo_length, rotation=rot)

    @classmethod
    def upright(cls, y0: FloatArray, g: FloatArray, demo_length: float) -> Placement:
        """The map of the module docstring that keeps "up" vertical (`between` where y_0 and g are level)."""
        y0, g = np.asarray(y0, float), np.asarray(g, float)
        if y0.shape != (3,) or g.shape != (3,) or y0[Z] == g[Z]:
            return cls.between(y0, g, demo_length)
        level = cls.between(y0, np.array([g[X], g[Y], y0[Z]]), demo_length)   # the checks, and s R of the level move
        along = level.rotation[:, X] * level.scale + (g[Z] - y0[Z]) / demo_length * np.array([0.0, 0.0, 1.0])
        linear = np.column_stack([along, level.rotation[:, Y] * level.scale, level.rotation[:, Z] * level.scale])
        return cls(y0=y0, scale=1.0, rotation=linear)

    def apply(self, canonical: FloatArray) -> FloatArray:
        """Map canonical positions (..., 3), starting at the origin, into the world."""
        world: FloatArray = self.y0 + self.scale * canonical @ self.rotation.T
        return world

    def apply_theta(self, theta: FloatArray) -> FloatArray:
        """θ = s R θ_D: the forcing-term weights that generate the mapped trajectory directly."""
        mapped: FloatArray = self.scale * theta @ self.rotation.T
        return mapped


class DMP:
    """A discretised DMP in affine form; rollouts of whole batches are one matrix product."""

    def __init__(self, cfg: DMPConfig | None = None, demo: FloatArray | None = None) -> None:
        """The DMP of `cfg` and its demonstration `demo` (T+1, 3), from the origin to (l_D, 0, 0) (a recorded
        one, `motion.demonstration`); None: the thesis' straight minimum-jerk move (Table 3.3)."""
        self.cfg = cfg or DMPConfig()
        self.A, _, self.bg = _operator(self.cfg)  # b_0 is not needed: canonical rollouts start at 0
        # [Aᵀ; b_gᵀ]: with the goal appended to each dimension's weights, one product gives A θ + b_g g
        self._operator_t = np.ascontiguousarray(np.vstack([self.A.T, self.bg[None, :]]))
        demo_goal = np.array([self.cfg.demo_length, 0.0, 0.0])
        self.demo_start = np.zeros(3)
        self.demo_goal = demo_goal
        #  the canonical offset b = b_0 y_0 + b_g g of the demonstration's start and goal
        self.b_demo = np.outer(self.bg, demo_goal)
        self.theta_demo = self.fit(minimum_jerk(self.cfg, self.demo_start, demo_goal) if demo is None else demo)

    def fit(self, demo: FloatArray) -> FloatArray:
        """θ (N, 3) from one demonstration (T+1, 3) that starts at the origin and ends at (l_D, 0, 0).

        Eq. 2.1 solved for the forcing term along the demonstration, in the discretised system:
        the least-squares θ of A θ = y_D − b, so that the rollout reproduces the demo as closely as
        N basis functions allow (the continuous-time inversion leaves a goal error of ~0.2 %).
        """
        demo = np.asarray(demo, dtype=float)
        if demo.shape != self.b_demo.shape:
            raise InputError(f"a demonstration must have shape {self.b_demo.shape}, got {demo.shape}")
        theta, *_ = np.linalg.lstsq(self.A, demo - self.b_demo, rcond=None)
        return cast(FloatArray, theta)  # numpy types lstsq's solution floating[Any]; from float64 inputs it is float64

    def rollout(self, theta: FloatArray) -> FloatArray:
        """Canonical trajectories, from the origin to (l_D, 0, 0), for θ of shape (..., N, 3).

        Returns (..., T+1, 3).  One matrix product for the whole batch; the result is laid out
        dimension-major in memory, so each coordinate's time series is contiguous.
        """
        theta = np.asarray(theta, dtype=float)
        n = theta.shape[-2]
        if theta.ndim == 2:   # one θ: the same product, without the batch's reshapes
            one = np.empty((3, n + 1))
            one[:, :n], one[:, n] = theta.T, self.demo_goal
            return (one @ self._operator_t).T
        weights = np.empty(theta.shape[:-2] + (3, n + 1))           # (..., 3, N + 1): [θ_d, g_d]
        weights[..., :n] = np.swapaxes(theta, -1, -2)
        weights[..., n] = self.demo_goal
        flat = weights.reshape(-1, n + 1) @ self._operator_t          # one (R·3 × N+1)(N+1 × T+1) product
        return np.swapaxes(flat.reshape(weights.shape[:-1] + (self.cfg.n_steps + 1,)), -1, -2)

    def rollout_between(self, theta: FloatArray, y0: FloatArray, g: FloatArray) -> FloatArray:
        """World trajectory (T+1, 3) from y0 to g: the canonical rollout rotated and dilated (Ginesi 2019)."""
        return Placement.between(y0, g, self.cfg.demo_length).apply(self.rollout(theta))

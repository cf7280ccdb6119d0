"""The action policy: an MLP (r_c, r_L) → θ trained by Levenberg–Marquardt (thesis §2.2.3, §3.3).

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

The policy file is a plain ``.npz`` (no pickle): weights, scalings, and a JSON record of the DMP
and shaping settings the policy was trained with; loading checks them.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import Config, DMPConfig, PolicyConfig, ShapingConfig, from_dict
from dmptamp.errors import ConfigError, OutOfRangeError, PolicyError
from dmptamp.io import atomic_write
from dmptamp.motion.dmp import X, Z
from dmptamp.motion.shaping import library_pairs, steepness

FORMAT = "dmptamp-policy/1"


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


def _numbers(values: object, what: str) -> dict[str, int | float]:
    """A JSON object of numbers from a policy file's metadata, checked: {name: int or float}."""
    if not isinstance(values, dict):
        raise ValueError(f"{what} is not a JSON object")
    numbers: dict[str, int | float] = {}
    for name, value in values.items():
        if not isinstance(name, str) or not isinstance(value, (int, float)):
            raise ValueError(f"{what} {name!r} is not a number")
        numbers[name] = value
    return numbers


def _settings(sections: object) -> dict[str, dict[str, int | float]]:
    """The metadata's settings, checked: {section: {field: int or float}}, as `Config.to_dict` gives them."""
    if not isinstance(sections, dict):
        raise ValueError("its settings are not a JSON object")
    settings: dict[str, dict[str, int | float]] = {}
    for section, values in sections.items():
        if not isinstance(section, str):
            raise ValueError(f"settings section {section!r} is not a name")
        settings[section] = _numbers(values, f"settings [{section}]")
    return settings


def _sequence(value: object, what: str) -> list[object]:
    if not isinstance(value, list):
        raise ValueError(f"{what} {value!r} is not a list")
    return value


def _integer(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what}: {value!r} is not an integer")
    return value


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what}: {value!r} is not a number")
    return float(value)


TRAINED_DIMS = (X, Z)   # the dimensions of θ that `experiments.training.train` learns: the library bends X and Z


def _check_trained_with(trained: Config, settings: dict[str, dict[str, int | float]], n_basis: int,
                        rc_range: tuple[float, float], r_L_values: tuple[float, ...], continuous: bool) -> None:
    """Refuse (ValueError) a policy whose metadata no training under its own settings can have written.

    The DMP and shaping settings define what θ means, so they must be complete (no field left to a
    default); the arrays and ranges must be what `train` builds from them: N basis weights per
    dimension, r_c ∈ [0, r_c*], r_L among the steepness values of the B borders (eq. 3.3: the library's
    pairs, or [2/B, 1] for a continuous library), strictly increasing as `fit_policy` writes them.
    """
    for section, fields in (("dmp", DMPConfig), ("shaping", ShapingConfig)):
        missing = sorted({f.name for f in dataclasses.fields(fields)} - set(settings.get(section, {})))
        if missing:
            raise ValueError(f"its settings [{section}] lack {', '.join(missing)}")
    if trained.dmp.n_basis != n_basis:
        raise ValueError(f"n_basis {n_basis} differs from its [dmp] n_basis {trained.dmp.n_basis}")
    rc_star = trained.shaping.rc_star
    if rc_range != (0.0, rc_star):
        raise ValueError(f"r_c range {list(rc_range)} is not [0, {rc_star:g}], the [0, r_c*] of its [shaping] rc_star")
    b = trained.shaping.n_borders
    if continuous != (trained.shaping.continuous > 0):
        raise ValueError(f"continuous is {str(continuous).lower()} but its [shaping] continuous is "
                         f"{trained.shaping.continuous}")
    if any(later <= earlier for earlier, later in zip(r_L_values, r_L_values[1:], strict=False)):
        raise ValueError(f"r_L values {list(r_L_values)} are not strictly increasing")
    tol = 1e-9
    if continuous:
        off = [r for r in r_L_values if not 2 / b - tol <= r <= 1.0 + tol]
    else:
        library = np.array([steepness(pair, b) for pair in library_pairs(b)])
        off = [r for r in r_L_values if np.abs(library - r).min() > tol]
    if off:
        raise ValueError(f"r_L = {off[0]:g} is no steepness of its [shaping] n_borders = {b}"
                         + (" continuous library, [2/B, 1]" if continuous else " library pairs (eq. 3.3)"))


@dataclass
class Policy:
    """θ for a situation (r_c, r_L): the trained network plus what it was trained on."""

    net: MLP
    x_scale: Scaling
    y_scale: Scaling
    dims: tuple[int, ...]            # the Cartesian dimensions whose θ the network outputs
    n_basis: int
    rc_range: tuple[float, float]
    r_L_values: tuple[float, ...]    # the steepness values trained
    continuous: bool = False         # trained over a continuum of r_L: any value in their range is valid
    settings: dict[str, dict[str, int | float]] = field(default_factory=dict)  # Config.to_dict() of the training run
    info: dict[str, int | float] = field(default_factory=dict)  # seed, sample count, timings: informational

    def check(self, r_c: FloatArray, r_L: FloatArray) -> None:
        lo, hi = self.rc_range
        tol = 1e-9
        if not (np.isfinite(r_c).all() and np.isfinite(r_L).all()):
            raise OutOfRangeError("r_c and r_L must be finite numbers")
        if (r_c < lo - tol).any() or (r_c > hi + tol).any():
            bad = r_c[(r_c < lo - tol) | (r_c > hi + tol)][0]
            raise OutOfRangeError(
                f"r_c = {bad:g} is outside the trained range [{lo:g}, {hi:g}]; "
                "train with a larger rc_star to go higher")
        if self.continuous:
            lo, hi = self.r_L_range
            off = (r_L < lo - tol) | (r_L > hi + tol)
            if off.any():
                raise OutOfRangeError(f"r_L = {r_L[off][0]:g} is outside the trained range [{lo:g}, {hi:g}]")
            return
        known = self._known_r_L
        off = np.abs(r_L[:, None] - known[None, :]).min(axis=1) > 1e-6
        if off.any():
            raise OutOfRangeError(
                f"r_L = {r_L[off][0]:g} was not trained; "
                f"this policy knows r_L ∈ {{{', '.join(f'{v:g}' for v in known)}}}"
                " (train with --continuous N for any value in between)")

    @property
    def r_L_range(self) -> tuple[float, float]:
        return (min(self.r_L_values), max(self.r_L_values))

    @functools.cached_property
    def _known_r_L(self) -> FloatArray:
        return np.array(self.r_L_values)

    def theta(self, r_c: float | FloatArray, r_L: float | FloatArray) -> FloatArray:
        """θ (N, 3) for one situation, or (S, N, 3) for arrays of S situations."""
        inputs = np.column_stack(np.broadcast_arrays(np.atleast_1d(np.asarray(r_c, float)),
                                                     np.atleast_1d(np.asarray(r_L, float))))
        self.check(inputs[:, 0], inputs[:, 1])
        n = len(inputs)
        y, _ = self.net.forward(self.x_scale.to_unit(inputs))
        out = np.zeros((n, self.n_basis, 3))
        weights = self.y_scale.from_unit(y).reshape(n, len(self.dims), self.n_basis)
        out[:, :, list(self.dims)] = weights.transpose(0, 2, 1)
        return out[0] if np.ndim(r_c) == 0 and np.ndim(r_L) == 0 else out

    # ---- portable file ------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        meta = {"format": FORMAT, "dims": list(self.dims), "n_basis": self.n_basis,
                "rc_range": list(self.rc_range), "r_L_values": list(self.r_L_values), "continuous": self.continuous,
                "settings": self.settings, "info": self.info}
        meta_array = np.array(json.dumps(meta))

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                # by keyword, not `**dict`: mypy matches a dict's values against savez's `allow_pickle: bool` too
                np.savez(fh, w1=self.net.w1, b1=self.net.b1, w2=self.net.w2, b2=self.net.b2,
                         x_lo=self.x_scale.lo, x_hi=self.x_scale.hi, y_lo=self.y_scale.lo, y_hi=self.y_scale.hi,
                         meta=meta_array)

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | Path, expect: Config | None = None) -> Policy:
        """Read a policy file; with `expect`, refuse one trained under other DMP or shaping settings."""
        path = Path(path)
        if not path.is_file():
            raise PolicyError(f"no policy file at {path}; run 'dmptamp train' first (or pass --policy PATH)")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            meta = json.loads(str(arrays.pop("meta")))
            if not isinstance(meta, dict):
                raise ValueError("its metadata is not a JSON object")
            if meta.get("format") != FORMAT:
                raise ValueError(f"unknown format {meta.get('format')!r}")
            dims = tuple(_integer(d, "dims") for d in _sequence(meta["dims"], "dims"))
            n_basis = _integer(meta["n_basis"], "n_basis")
            net = MLP(arrays["w1"], arrays["b1"], arrays["w2"], arrays["b2"])
            n_hidden, n_in = net.w1.shape
            if (n_in != 2 or net.b1.shape != (n_hidden,) or net.w2.shape != (len(dims) * n_basis, n_hidden)
                    or net.b2.shape != (len(dims) * n_basis,)):
                raise ValueError("weight shapes do not fit together")
            if not all(np.isfinite(a).all() for a in arrays.values()):
                raise ValueError("weights are not finite")
            n_out = len(dims) * n_basis
            for name, size in (("x_lo", 2), ("x_hi", 2), ("y_lo", n_out), ("y_hi", n_out)):
                if arrays[name].shape != (size,):
                    raise ValueError(f"scaling {name} has shape {arrays[name].shape}, not ({size},)")
            if not ((arrays["x_hi"] > arrays["x_lo"]).all() and (arrays["y_hi"] > arrays["y_lo"]).all()):
                raise ValueError("a scaling interval is empty")
            rc_range = tuple(_number(v, "r_c range") for v in _sequence(meta["rc_range"], "r_c range"))
            r_L_values = tuple(_number(v, "r_L values") for v in _sequence(meta["r_L_values"], "r_L values"))
            if len(rc_range) != 2 or not rc_range[0] < rc_range[1] or not np.isfinite(rc_range).all():
                raise ValueError(f"r_c range {list(rc_range)} is not an interval")
            if not r_L_values or not np.isfinite(r_L_values).all():
                raise ValueError("no finite r_L values")
            if dims != TRAINED_DIMS:
                raise ValueError(f"dims {list(dims)} are not {list(TRAINED_DIMS)}: the shape library bends X and Z")
            continuous = meta.get("continuous", False)
            if not isinstance(continuous, bool):
                raise ValueError(f"continuous {continuous!r} is not true or false")
            settings = _settings(meta["settings"])
            trained = from_dict(settings)   # each section checked as a config file's (`config.from_dict`)
            _check_trained_with(trained, settings, n_basis, (rc_range[0], rc_range[1]), r_L_values, continuous)
            policy = cls(net=net, x_scale=Scaling(arrays["x_lo"], arrays["x_hi"]),
                         y_scale=Scaling(arrays["y_lo"], arrays["y_hi"]), dims=dims, n_basis=n_basis,
                         rc_range=(rc_range[0], rc_range[1]), r_L_values=r_L_values, continuous=continuous,
                         settings=settings, info=_numbers(dict(meta.get("info", {})), "info"))
        except (OSError, ValueError, KeyError, TypeError, AttributeError, ConfigError, zipfile.BadZipFile,
                EOFError) as exc:
            raise PolicyError(f"policy file {path} is corrupt or not a dmptamp policy ({exc}); "
                              "retrain with 'dmptamp train'") from None
        if expect is not None:
            policy.require(expect)
        return policy

    def require(self, cfg: Config) -> None:
        """The settings that give θ its meaning must be those the policy was trained with: every DMP
        setting (θ drives that very system), the border count B (it defines r_L) and r_c*.  How the
        library was built (repeats, noise, cost weights) does not change what θ means and is not checked."""
        current = cfg.to_dict()
        wanted = [("dmp", k) for k in current["dmp"]] + [("shaping", "n_borders"), ("shaping", "rc_star")]
        for section, key in wanted:
            trained = self.settings.get(section, {}).get(key)
            if trained != current[section][key]:
                raise PolicyError(
                    f"policy was trained with [{section}] {key} = {trained!r}, the settings in use have "
                    f"{current[section][key]!r}; retrain or use the matching config")


def fit_policy(
    r_c: FloatArray, r_L: FloatArray, theta: FloatArray, dims: tuple[int, ...], cfg: Config,
    rng: np.random.Generator, rc_range: tuple[float, float], *,
    on_epoch: Callable[[int, float], None] | None = None, continuous: bool = False,
) -> tuple[Policy, list[float]]:
    """Train on samples (r_c, r_L) → θ (S, N, 3), learning the dimensions `dims` of θ."""
    inputs = np.column_stack([r_c, r_L])
    targets = theta[:, :, list(dims)].transpose(0, 2, 1).reshape(len(theta), -1)
    x_scale, y_scale = Scaling.fit(inputs), Scaling.fit(targets)
    net = MLP.initial(2, cfg.policy.hidden, targets.shape[1], rng)
    net, history = train_lm(x_scale.to_unit(inputs), y_scale.to_unit(targets), net, cfg.policy, on_epoch=on_epoch)
    policy = Policy(net=net, x_scale=x_scale, y_scale=y_scale, dims=dims, n_basis=theta.shape[1],
                    rc_range=rc_range, r_L_values=tuple(sorted(set(np.round(r_L, 9).tolist()))),
                    continuous=continuous, settings=cfg.to_dict())
    return policy, history

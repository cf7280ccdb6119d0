"""The action policy: situation (r_c, r_L) → θ through the network of `motion.network` (thesis §2.2.3, §3.3).

The policy file is a plain ``.npz`` (no pickle): weights, scalings, and a JSON record of the DMP
and shaping settings the policy was trained with; loading checks them.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import Config, DMPConfig, ShapingConfig, from_dict
from dmptamp.errors import ConfigError, OutOfRangeError, PolicyError
from dmptamp.io import atomic_write, check_npz_sizes
from dmptamp.motion.dmp import X, Z
from dmptamp.motion.network import MLP, Scaling, train_lm
from dmptamp.motion.shaping import library_pairs, steepness

FORMAT = "dmptamp-policy/1"
MAX_POLICY_BYTES = 64 << 20   # a policy is about 16 KB; its file is refused beyond this, before it is read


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
    dimension, r_c ∈ [r_c,min, r_c*] (r_c,min 0, or a recorded demonstration's own clearance), r_L among
    the steepness values of the B borders (eq. 3.3: the library's pairs, or [2/B, 1] for a continuous
    library), strictly increasing as `fit_policy` writes them.
    """
    for section, fields in (("dmp", DMPConfig), ("shaping", ShapingConfig)):
        missing = sorted({f.name for f in dataclasses.fields(fields)} - set(settings.get(section, {})))
        if missing:
            raise ValueError(f"its settings [{section}] lack {', '.join(missing)}")
    if trained.dmp.n_basis != n_basis:
        raise ValueError(f"n_basis {n_basis} differs from its [dmp] n_basis {trained.dmp.n_basis}")
    rc_star = trained.shaping.rc_star
    if rc_range[1] != rc_star or not 0.0 <= rc_range[0] < rc_star:
        raise ValueError(f"r_c range {list(rc_range)} is not [r_c,min, {rc_star:g}], 0 ≤ r_c,min < r_c* of its "
                         "[shaping] rc_star")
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

    @functools.cached_property
    def fingerprint(self) -> str:
        """A SHA-256 of what the policy computes (weights, scalings, ranges, settings), e.g. for a journal."""
        digest = hashlib.sha256()
        for array in (self.net.w1, self.net.b1, self.net.w2, self.net.b2, self.x_scale.lo, self.x_scale.hi,
                      self.y_scale.lo, self.y_scale.hi):
            digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
        meta = {"dims": list(self.dims), "n_basis": self.n_basis, "rc_range": list(self.rc_range),
                "r_L_values": list(self.r_L_values), "continuous": self.continuous, "settings": self.settings}
        digest.update(json.dumps(meta, sort_keys=True).encode())
        return digest.hexdigest()

    @functools.cached_property
    def trained(self) -> Config:
        """The settings the policy was trained with, typed (`settings` is their JSON form, as the file keeps it)."""
        return from_dict(self.settings)

    def check(self, r_c: FloatArray, r_L: FloatArray) -> None:
        """Refuse situations outside the trained range: OutOfRangeError unless every (r_c, r_L) lies in it.

        Args:
            r_c: the height ratios r_c = H / l (eq. 2.12) of the situations, (S,), within `rc_range`.
            r_L: their steepness values r_L (eq. 3.3), (S,): among `r_L_values`, or within `r_L_range` for a
                continuous policy.

        Raises:
            OutOfRangeError: an r_c or r_L that is not finite, an r_c outside the trained range, or an r_L that
                was not trained (exit code 2).
        """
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
        """The smallest and largest steepness r_L trained (eq. 3.3)."""
        return (min(self.r_L_values), max(self.r_L_values))

    @functools.cached_property
    def _known_r_L(self) -> FloatArray:
        return np.array(self.r_L_values)

    def theta(self, r_c: float | FloatArray, r_L: float | FloatArray) -> FloatArray:
        """θ (N, 3) for one situation, or (S, N, 3) for arrays of S situations.

        Args:
            r_c: the height ratio r_c = H / l (eq. 2.12), a number or an array of S; within `rc_range`.
            r_L: the steepness r_L (eq. 3.3), a number or an array broadcast against `r_c`.

        Returns:
            The DMP weights θ of each situation, N basis weights per Cartesian dimension (X, Y, Z); the
            dimensions not in `dims` are zero.

        Raises:
            OutOfRangeError: a situation outside the trained range (`check`).
        """
        if np.ndim(r_c) == 0 and np.ndim(r_L) == 0:
            return self._theta_one(float(r_c), float(r_L))
        inputs = np.column_stack(np.broadcast_arrays(np.atleast_1d(np.asarray(r_c, float)),
                                                     np.atleast_1d(np.asarray(r_L, float))))
        self.check(inputs[:, 0], inputs[:, 1])
        n = len(inputs)
        y, _ = self.net.forward(self.x_scale.to_unit(inputs))
        out = np.zeros((n, self.n_basis, 3))
        weights = self.y_scale.from_unit(y).reshape(n, len(self.dims), self.n_basis)
        out[:, :, list(self.dims)] = weights.transpose(0, 2, 1)
        return out[0] if np.ndim(r_c) == 0 and np.ndim(r_L) == 0 else out

    def _theta_one(self, r_c: float, r_L: float) -> FloatArray:
        """`theta` of one situation, without the array path's set-up (it costs more than the network).

        The same IEEE operations in the same order: the input's scaling on Python floats, the network on a
        (1, 2) array.
        """
        if not self._in_range(r_c, r_L):
            self.check(np.array([r_c]), np.array([r_L]))   # raises, with the array path's message
        (lo_c, lo_L), (hi_c, hi_L) = self._x_bounds
        unit = np.array([[2.0 * (r_c - lo_c) / (hi_c - lo_c) - 1.0, 2.0 * (r_L - lo_L) / (hi_L - lo_L) - 1.0]])
        y, _ = self.net.forward(unit)
        out = np.zeros((self.n_basis, 3))
        out.T[list(self.dims)] = self.y_scale.from_unit(y[0]).reshape(len(self.dims), self.n_basis)
        return out

    def _in_range(self, r_c: float, r_L: float) -> bool:
        """`check`'s conditions on one situation: True where it would pass."""
        lo, hi = self.rc_range
        tol = 1e-9
        if not (math.isfinite(r_c) and math.isfinite(r_L) and lo - tol <= r_c <= hi + tol):
            return False
        if self.continuous:
            return self.r_L_range[0] - tol <= r_L <= self.r_L_range[1] + tol
        return min(abs(r_L - known) for known in self.r_L_values) <= 1e-6

    @functools.cached_property
    def _x_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The input scaling's lower and upper bounds (r_c, r_L) as Python floats."""
        lo, hi = self.x_scale.lo.tolist(), self.x_scale.hi.tolist()
        return (lo[0], lo[1]), (hi[0], hi[1])

    # ---- portable file ------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write the policy to `path` (NPZ, atomically).

        Args:
            path: the policy file to write (``.npz``, no pickle); replaced atomically if it exists.

        Returns:
            The path written.
        """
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
        """Read a policy file; with `expect`, refuse one trained under other DMP or shaping settings.

        Args:
            path: the policy file (``.npz``, as `save` writes it).
            expect: the settings in use; the policy must have been trained with the same DMP settings, border
                count B and r_c* (`require`).  None: no check.

        Returns:
            The policy, every part of the file checked.

        Raises:
            PolicyError: no file at `path`, a file too large, corrupt or not a dmptamp policy, or one trained
                under other settings than `expect` (exit code 2).
        """
        path = Path(path)
        if not path.is_file():
            raise PolicyError(f"no policy file at {path}; run 'dmptamp train' first (or pass --policy PATH)")
        if path.stat().st_size > MAX_POLICY_BYTES:
            raise PolicyError(f"policy file {path} is {path.stat().st_size:,} bytes, more than any policy "
                              f"({MAX_POLICY_BYTES:,}); is it the right file?")
        try:
            check_npz_sizes(path)
            policy = cls._read(path)
        except (OSError, ValueError, KeyError, TypeError, AttributeError, ConfigError, zipfile.BadZipFile,
                EOFError) as exc:
            raise PolicyError(f"policy file {path} is corrupt or not a dmptamp policy ({exc}); "
                              "retrain with 'dmptamp train'") from None
        if expect is not None:
            policy.require(expect)
        return policy

    @classmethod
    def _read(cls, path: Path) -> Policy:
        """The policy in the file, every part checked (ValueError and kin for anything `save` cannot write)."""
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("meta")))
        if not isinstance(meta, dict):
            raise ValueError("its metadata is not a JSON object")
        if meta.get("format") != FORMAT:
            raise ValueError(f"unknown format {meta.get('format')!r}")
        dims = tuple(_integer(d, "dims") for d in _sequence(meta["dims"], "dims"))
        if dims != TRAINED_DIMS:
            raise ValueError(f"dims {list(dims)} are not {list(TRAINED_DIMS)}: the shape library bends X and Z")
        n_basis = _integer(meta["n_basis"], "n_basis")
        net = _network(arrays, len(dims) * n_basis)
        rc_range, r_L_values, continuous = _ranges(meta)
        settings = _settings(meta["settings"])
        trained = from_dict(settings)   # each section checked as a config file's (`config.from_dict`)
        _check_trained_with(trained, settings, n_basis, rc_range, r_L_values, continuous)
        return cls(net=net, x_scale=Scaling(arrays["x_lo"], arrays["x_hi"]),
                   y_scale=Scaling(arrays["y_lo"], arrays["y_hi"]), dims=dims, n_basis=n_basis, rc_range=rc_range,
                   r_L_values=r_L_values, continuous=continuous, settings=settings,
                   info=_numbers(dict(meta.get("info", {})), "info"))

    def require(self, cfg: Config) -> None:
        """Refuse settings under which θ means something other than it did in training.

        The settings that give θ its meaning must be those the policy was trained with: every DMP setting (θ
        drives that very system), the border count B (it defines r_L) and r_c*.  How the library was built
        (repeats, noise, cost weights) does not change what θ means and is not checked.

        Args:
            cfg: the settings in use.

        Raises:
            PolicyError: a DMP setting, B or r_c* of `cfg` differs from the training run's (exit code 2).
        """
        current = cfg.to_dict()
        wanted = [("dmp", k) for k in current["dmp"]] + [("shaping", "n_borders"), ("shaping", "rc_star")]
        for section, key in wanted:
            trained = self.settings.get(section, {}).get(key)
            if trained != current[section][key]:
                raise PolicyError(
                    f"policy was trained with [{section}] {key} = {trained!r}, the settings in use have "
                    f"{current[section][key]!r}; retrain or use the matching config")


def fit_policy(
    samples: tuple[FloatArray, FloatArray, FloatArray], dims: tuple[int, ...], cfg: Config,
    rng: np.random.Generator, rc_range: tuple[float, float], *,
    on_epoch: Callable[[int, float], None] | None = None, continuous: bool = False,
) -> tuple[Policy, list[float]]:
    """Train on samples (r_c (S,), r_L (S,)) → θ (S, N, 3), learning the dimensions `dims` of θ."""
    r_c, r_L, theta = samples
    inputs = np.column_stack([r_c, r_L])
    targets = theta[:, :, list(dims)].transpose(0, 2, 1).reshape(len(theta), -1)
    x_scale, y_scale = Scaling.fit(inputs), Scaling.fit(targets)
    net = MLP.initial(2, cfg.policy.hidden, targets.shape[1], rng)
    net, history = train_lm(x_scale.to_unit(inputs), y_scale.to_unit(targets), net, cfg.policy, on_epoch=on_epoch)
    policy = Policy(net=net, x_scale=x_scale, y_scale=y_scale, dims=dims, n_basis=theta.shape[1],
                    rc_range=rc_range, r_L_values=tuple(sorted(set(np.round(r_L, 9).tolist()))),
                    continuous=continuous, settings=cfg.to_dict())
    return policy, history


def _network(arrays: dict[str, FloatArray], n_out: int) -> MLP:
    """The 2-H-`n_out` network and its scalings' shapes, checked: finite weights, non-empty intervals."""
    net = MLP(arrays["w1"], arrays["b1"], arrays["w2"], arrays["b2"])
    n_hidden, n_in = net.w1.shape
    if (n_in != 2 or net.b1.shape != (n_hidden,) or net.w2.shape != (n_out, n_hidden)
            or net.b2.shape != (n_out,)):
        raise ValueError("weight shapes do not fit together")
    if not all(np.isfinite(a).all() for a in arrays.values()):
        raise ValueError("weights are not finite")
    for name, size in (("x_lo", 2), ("x_hi", 2), ("y_lo", n_out), ("y_hi", n_out)):
        if arrays[name].shape != (size,):
            raise ValueError(f"scaling {name} has shape {arrays[name].shape}, not ({size},)")
    if not ((arrays["x_hi"] > arrays["x_lo"]).all() and (arrays["y_hi"] > arrays["y_lo"]).all()):
        raise ValueError("a scaling interval is empty")
    return net


def _ranges(meta: dict[str, object]) -> tuple[tuple[float, float], tuple[float, ...], bool]:
    """The r_c range, the r_L values and whether the policy interpolates, checked."""
    rc_range = tuple(_number(v, "r_c range") for v in _sequence(meta["rc_range"], "r_c range"))
    r_L_values = tuple(_number(v, "r_L values") for v in _sequence(meta["r_L_values"], "r_L values"))
    if len(rc_range) != 2 or not rc_range[0] < rc_range[1] or not np.isfinite(rc_range).all():
        raise ValueError(f"r_c range {list(rc_range)} is not an interval")
    if not r_L_values or not np.isfinite(r_L_values).all():
        raise ValueError("no finite r_L values")
    continuous = meta.get("continuous", False)
    if not isinstance(continuous, bool):
        raise ValueError(f"continuous {continuous!r} is not true or false")
    return (rc_range[0], rc_range[1]), r_L_values, continuous

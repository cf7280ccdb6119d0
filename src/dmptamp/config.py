"""Thesis parameters as frozen dataclasses (Table 3.2, §2.2, §3.1–3.3), overridable from TOML.

A TOML file overrides any field by section, e.g.::

    [pi2]
    n_samples = 10
    [shaping]
    rc_star = 1.2

Unknown sections or keys, wrong types and out-of-range values raise `ConfigError`, from a file and
from the constructors alike: ``DMPConfig(n_steps=-1)`` is refused with the same one-line message.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, TypeAlias, TypeVar

from dmptamp.errors import ConfigError, InputError
from dmptamp.io import UNPARSABLE, read_bytes, why_unparsable

# Config.to_dict(): section → field → value (every field is an int or a float)
Settings: TypeAlias = "dict[str, dict[str, float]]"


class _Checked:
    """Validates every field of a frozen config dataclass in its constructor (`_check`)."""

    section: ClassVar[str]
    minimum: ClassVar[dict[str, int]] = {}   # integer fields with a lower bound above 1
    maximum: ClassVar[dict[str, float]] = {}   # upper bounds: beyond them training would not end, or not fit memory

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]  # every subclass is a dataclass
            value = _check(self.section, f.name, getattr(self, f.name), f.default)
            object.__setattr__(self, f.name, value)
        for name, least in self.minimum.items():
            if getattr(self, name) < least:
                raise ConfigError(f"[{self.section}] {name} must be at least {least}")
        for name, most in self.maximum.items():
            if getattr(self, name) > most:
                raise ConfigError(f"[{self.section}] {name} must be at most {most:g}, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class DMPConfig(_Checked):
    """Transformation system of eq. 2.1 in the Ijspeert (2013) time scaling (see `motion.dmp`)."""

    section: ClassVar[str] = "dmp"
    minimum: ClassVar[dict[str, int]] = {"n_basis": 2}
    maximum: ClassVar[dict[str, float]] = {"n_steps": 10_000, "n_basis": 500, "duration": 3600.0, "alpha": 1000.0,
                                           "demo_length": 10.0}

    n_steps: int = 200          # T (Table 3.2)
    duration: float = 15.0      # τ̂ in seconds (Table 3.2); the discretised system needs only dt/τ̂ = 1/T,
                                # and the simulator plays a path over its own SimSettings.motion_time
    n_basis: int = 10           # N (Table 3.2)
    alpha: float = 10.0         # α (Table 3.2); β = α / 4 (critically damped, §2.2.1)
    basis_width: float = 0.5    # standard deviation of each Gaussian, relative to the centre spacing
    demo_length: float = 0.15   # l_D in metres (Table 3.2)

    def __post_init__(self) -> None:
        super().__post_init__()
        # Y = Aθ + b: A's first row is zero (y_0 is given), so rank A = min(T, N); with fewer steps than
        # basis functions different θ give the same path, and neither the demonstration fit nor a policy
        # trained on the shapes' θ is determined by the paths.
        if self.n_steps < self.n_basis:
            raise ConfigError(f"[dmp] n_steps must be at least n_basis ({self.n_basis}), got {self.n_steps}: "
                              "with fewer time steps than basis functions the path does not determine θ")

    @property
    def beta(self) -> float:
        """β = α / 4 of eq. 2.1: the damping that makes the transformation system critically damped (§2.2.1)."""
        return self.alpha / 4.0



@dataclass(frozen=True)
class PI2Config(_Checked):
    """PI^BB (§2.2.2, eq. 2.3–2.6)."""

    section: ClassVar[str] = "pi2"
    minimum: ClassVar[dict[str, int]] = {"n_samples": 2}
    maximum: ClassVar[dict[str, float]] = {"n_samples": 1000, "max_iterations": 1_000_000}

    n_samples: int = 10                 # K (Table 3.2)
    gamma: float = 10.0                 # γ of eq. 2.5
    noise: float = 0.04                 # ε of Table 3.2, relative to max|θ_demo| (see motion.pi2)
    max_iterations: int = 20000         # cap; runs that hit it are reported as not converged
    restart_after: int = 2000           # a run not done after this many iterations restarts (0: never)


@dataclass(frozen=True)
class ShapingConfig(_Checked):
    """The shaping cost (eq. 2.7–2.11, 3.1, 3.2) and the shape library (§3.2)."""

    section: ClassVar[str] = "shaping"
    maximum: ClassVar[dict[str, float]] = {"n_borders": 1000, "rc_star": 5.0, "repeats": 1000, "continuous": 100_000}
    minimum: ClassVar[dict[str, int]] = {"n_borders": 2}

    n_borders: int = 20         # B (§3.1)
    margin: float = 0.01        # m of S_scope in metres (eq. 3.2)
    c_prec: float = 10.0        # c_1 of eq. 2.11
    c_scope: float = 1.0        # c_2 of eq. 2.11
    rc_star: float = 1.0        # termination ratio r_c* (§2.3): the policy's range is [0, r_c*]
    rc_margin: float = 0.05     # optimizations run on to r_c*·(1 + margin), so that the training data
                                # covers the top of the range too (the fit is weakest at its edges)
    repeats: int = 10           # n_P optimizations per steepness (§3.2)
    continuous: int = 0         # > 0: that many optimizations with r_L spread evenly over [2/B, 1]
                                # (real-valued borders) instead of the ten pairs × repeats


@dataclass(frozen=True)
class PolicyConfig(_Checked):
    """The action policy network (§2.2.3, §3.3) and its Levenberg-Marquardt training."""

    section: ClassVar[str] = "policy"
    maximum: ClassVar[dict[str, float]] = {"hidden": 2000, "samples": 1_000_000, "max_epochs": 100_000}

    hidden: int = 50                    # hidden tanh neurons (§3.3)
    samples: int = 10000                # training set size; per optimization: min(min J, samples / count) (§3.3)
    max_epochs: int = 40                # the thesis trains for 40 epochs (§3.3)
    mu_init: float = 1e-3               # trainlm defaults
    mu_dec: float = 0.1
    mu_inc: float = 10.0
    mu_max: float = 1e10
    min_grad: float = 1e-7


@dataclass(frozen=True)
class GroundingConfig(_Checked):
    """Turning an action into hand paths (§3.4, `grounding`)."""

    section: ClassVar[str] = "grounding"

    clearance: float = 0.1          # h_clearance = 10 % · ‖y0 − g‖ (Table 3.2), as a ratio added to r_c
    margin: float = 0.005           # vertical safety margin over a block's top (m)
    footprint_margin: float = 0.003 # blocks' footprints grown by this much (m) for the sweep and the check
    max_corrections: int = 3        # r_c raises after a failed collision check before the action is refused
    correction_step: float = 0.02   # extra r_c added on each raise


@dataclass(frozen=True)
class Config:
    """Every thesis parameter, by section: the DMP, PI^BB, the shaping cost, the policy network and grounding.

    The defaults are the thesis values (Table 3.2); `load` reads a TOML override file, `from_dict` overlays a
    mapping of sections.
    """

    dmp: DMPConfig = field(default_factory=DMPConfig)
    pi2: PI2Config = field(default_factory=PI2Config)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    grounding: GroundingConfig = field(default_factory=GroundingConfig)

    def to_dict(self) -> Settings:
        """Every section and field as plain values, as a TOML file or a policy's settings hold them."""
        return dataclasses.asdict(self)


_SECTIONS = ("dmp", "pi2", "shaping", "policy", "grounding")

# Fields that must be strictly positive; everything numeric must be finite.
_POSITIVE = {
    "n_steps", "duration", "n_basis", "alpha", "basis_width", "demo_length",
    "n_samples", "gamma", "noise", "max_iterations",
    "n_borders", "c_prec", "rc_star", "repeats",
    "hidden", "samples", "max_epochs", "mu_init", "mu_dec", "mu_inc", "mu_max",
    "clearance",
}

# Sizes bounded so that a typo cannot ask for terabytes: generous against the thesis' values.
_MAXIMUM = {
    "n_steps": 100_000, "n_basis": 1_000, "n_samples": 10_000, "max_iterations": 10_000_000,
    "restart_after": 10_000_000, "n_borders": 1_000, "repeats": 10_000, "continuous": 100_000,
    "hidden": 10_000, "samples": 10_000_000, "max_epochs": 100_000, "max_corrections": 1_000,
}


def _check(section: str, name: str, value: object, default: object) -> float:
    where = f"[{section}] {name}"
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        raise ConfigError(f"{where}: unsupported field")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    if isinstance(default, int) and not isinstance(value, int):
        raise ConfigError(f"{where} must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value!r}")
    if name in _POSITIVE and value <= 0:
        raise ConfigError(f"{where} must be > 0, got {value!r}")
    if value < 0:
        raise ConfigError(f"{where} must be >= 0, got {value!r}")
    if name in _MAXIMUM and value > _MAXIMUM[name]:
        raise ConfigError(f"{where} must be at most {_MAXIMUM[name]:,}, got {value!r}")
    return type(default)(value)


def from_dict(data: Mapping[str, object], base: Config | None = None) -> Config:
    """Overlay `data` ({section: {field: value}}) on `base` (default: the thesis values)."""
    base = base or Config()
    for section, values in data.items():
        if section not in _SECTIONS:
            raise ConfigError(f"unknown config section [{section}]; known: {', '.join(_SECTIONS)}")
        if not isinstance(values, dict):
            raise ConfigError(f"config section [{section}] must be a table")
    return Config(dmp=_overlay(data, "dmp", base.dmp), pi2=_overlay(data, "pi2", base.pi2),
                  shaping=_overlay(data, "shaping", base.shaping), policy=_overlay(data, "policy", base.policy),
                  grounding=_overlay(data, "grounding", base.grounding))


_Section = TypeVar("_Section", DMPConfig, PI2Config, ShapingConfig, PolicyConfig, GroundingConfig)


def _overlay(data: Mapping[str, object], section: str, current: _Section) -> _Section:
    """`current` with the fields that `data[section]` gives (the constructor checks every value)."""
    values = data.get(section, {})
    assert isinstance(values, dict)   # from_dict checked it
    known = {f.name for f in dataclasses.fields(current)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}' in [{section}]; known: {', '.join(sorted(known))}")
    return dataclasses.replace(current, **values)


def load(path: str | Path | None) -> Config:
    """Read a TOML override file; None gives the thesis defaults."""
    if path is None:
        return Config()
    path = Path(path)
    try:
        text = read_bytes(path, "config file").decode("utf-8-sig")
    except InputError as exc:
        raise ConfigError(str(exc)) from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except UNPARSABLE as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {why_unparsable(exc)}") from None
    return from_dict(data)

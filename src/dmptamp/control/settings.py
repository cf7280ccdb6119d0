"""The reactive controller's settings: how the robot reacts to what moves near it, whatever moves it."""

from __future__ import annotations

from dataclasses import dataclass, field

from dmptamp.config import DMPConfig
from dmptamp.control.separation import REST_TIME, SeparationMonitoring
from dmptamp.errors import InputError


@dataclass(frozen=True)
class ReactiveSettings:
    """How the hand follows its paths while something moves near it (`sim.following`).  `reactive`
    False follows them open loop (the thesis' behaviour): nothing slows, follows or replans."""

    reactive: bool = True
    monitoring: SeparationMonitoring = field(default_factory=SeparationMonitoring)   # (R.1), (R.2), (R.12)
    goal_filter_s: float = 0.1      # s, T_g of (R.8): the time constant through which a moved target reaches the path
    dmp: DMPConfig = field(default_factory=DMPConfig)   # the DMP the paths are rollouts of (its goal response)
    max_wait: float = 10.0          # s a motion may take beyond its own duration before it is given up
    detour: bool = True             # re-ground a move around an obstacle that came to rest in the way
    detour_after_s: float = REST_TIME   # s, T_rest of (R.12): how long it must be still first

    def __post_init__(self) -> None:
        if not self.goal_filter_s > 0:
            raise InputError(f"the goal filter's time constant must be > 0 s, got {self.goal_filter_s}")
        if not self.detour_after_s >= 0:
            raise InputError(f"the time before a detour must be ≥ 0 s, got {self.detour_after_s}")
        if not self.max_wait >= 0:
            raise InputError(f"the longest wait of a motion must be ≥ 0 s, got {self.max_wait}")

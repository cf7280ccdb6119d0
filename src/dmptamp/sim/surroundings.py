"""What moves in the simulated world besides the robot, as the simulator sees it: a small protocol.

`Simulation` steps its `Surroundings` (e.g. `sim.dynamic.Scenario`, people and things that move during
actions) once per control step and asks them what the robot can measure: the separation from an
obstacle and the obstacle's geometry.  The surroundings see the simulation only through `SimView`.
Neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from dmptamp.control.geometry import Capsule
from dmptamp.sim.settings import SimSettings
from dmptamp.world.grid import Layout
from dmptamp.world.observation import CubePose, Observation, Touch


class SimView(Protocol):
    """What surroundings may read of, and do in, the simulation they move in."""

    model: mujoco.MjModel
    data: mujoco.MjData
    settings: SimSettings
    layout: Layout

    @property
    def robot_geoms(self) -> np.ndarray: ...

    def cube_poses(self) -> dict[str, CubePose]: ...

    def observe(self) -> Observation: ...

    def set_cube_down(self, cube: str, xy: np.ndarray, *, clearance: float, settle: float,
                      yaw: float | None = None) -> bool: ...


@dataclass(frozen=True)
class Detoured:
    """A move re-grounded around an obstacle at rest: the obstacle as measured, the remaining path it
    left and the detour it took instead (m, from where the hand stood)."""

    obstacle: Capsule
    remaining: np.ndarray
    detour: np.ndarray


class Surroundings(Protocol):
    """Things that move during actions, stepped with the physics (`sim.dynamic.Scenario` is one)."""

    displaced: dict[str, CubePose]   # the cubes this action's surroundings set down, and where

    def mjcf(self) -> str:
        """Worldbody MJCF of what they bring into the scene (e.g. a forearm), or ""."""

    def begin(self, sim: SimView, cube: str, target: str, pick: np.ndarray, place: np.ndarray) -> None:
        """An action on `cube` towards `target` starts along these paths."""

    def step(self, sim: SimView) -> None:
        """Before each control step: move on."""

    def separation(self, sim: SimView, geoms: np.ndarray) -> float:
        """The least distance (m) between an obstacle and `geoms`; inf where none is near."""

    def measure(self, sim: SimView, separation: float, rate: float | None, speed: float) -> None:
        """After each control step: the separation (m), the phase rate (None: no path followed) and the TCP
        speed (m/s), for the surroundings' own record."""

    def obstacle_ends(self, sim: SimView) -> np.ndarray | None:
        """The ends (2, 3) m of the obstacle's axis as the robot measures them now, or None."""

    def obstacle(self, sim: SimView) -> Capsule | None:
        """The obstacle as the robot measures it now, or None."""

    def replanned(self) -> None:
        """The loop replanned during this action's motion."""

    def detoured(self, way: Detoured) -> None:
        """A move was re-grounded around the obstacle at rest."""

    def end(self, sim: SimView, touched: bool) -> tuple[Touch, ...]:
        """The action is over (`touched`: the contact watch saw the hand touch a cube); returns the contacts
        the robot caused with what moves, forbidden like any other."""

"""Around an obstacle at rest: when it has come to rest (`RestWatch`), what a detour starts from
(`DetourRequest`), and the planes a detour may bend in (R.13).  The thresholds that monitor a detour
are `SeparationMonitoring.at_rest` (R.12).

A detour's plane.  The policy's shapes bend a move upwards, in the vertical plane through start and
goal (`motion.shaping`); an obstacle that lies across the way at the hand's height is often passed
more easily beside its end than over it.  The same rollout turned rigidly by φ about the line through
y_0 and g (the unit u = (g − y_0)/‖g − y_0‖, Rodrigues' rotation) bends sideways instead::

    y'_j = y_0 + R_u(φ) (y_j − y_0),   R_u(φ) = I + sin φ [u]_× + (1 − cos φ) [u]_×²              (R.13)

R_u(φ) keeps y_0, g and every distance: the turned path has the same length, speed and jerk, still
starts at rest at y_0 and ends at g.  φ = 0 is the rollout itself; ±90° bends it level (for a level
move) to either side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.arrays import check_finite as _finite
from dmptamp.control.geometry import Capsule
from dmptamp.control.separation import CONTROL_PERIOD, REST_SPEED, REST_TIME, SeparationMonitoring
from dmptamp.errors import InputError


@dataclass(frozen=True)
class DetourRequest:
    """A move stopped for an obstacle at rest in its way (R.12): what a detour around it starts from."""

    kind: str                      # "pick" (the open hand) or "place" (carrying `carried`)
    position: FloatArray           # (3,) m, where the hand stands
    goal: FloatArray               # (3,) m, the move's end
    obstacle: Capsule              # as measured now
    monitoring: SeparationMonitoring   # its thresholds for an obstacle at rest (R.12)
    separation: float | None           # m, d as the monitoring measures it now (None: from the hand's boxes)
    yaws: tuple[float, float]      # degrees, the hand's yaw now and at the move's end
    carried: str | None = None     # the cube in the hand (a place)

    def __post_init__(self) -> None:
        if self.kind not in ("pick", "place") or (self.kind == "place") != (self.carried is not None):
            raise InputError(f"a detour is of a pick (nothing carried) or a place (a cube carried), got "
                             f"{self.kind!r} carrying {self.carried!r}")
        _finite([*np.ravel(self.position), *np.ravel(self.goal), *self.yaws,
                 *([] if self.separation is None else [self.separation])], "a detour's request")


def turned_about_line(path: FloatArray, angles_deg: Sequence[float]) -> FloatArray:
    """(R.13): `path` (T+1, 3) turned rigidly by each angle (degrees) about the line through its first and
    last point; (len(angles), T+1, 3).  A path whose ends coincide has no such line: InputError."""
    path = np.asarray(path, dtype=float)
    chord = path[-1] - path[0]
    length = float(np.linalg.norm(chord))
    if not length > 1e-9:
        raise InputError("a path is turned about the line through its ends, but its ends coincide")
    ux, uy, uz = chord / length
    cross = np.array([[0.0, -uz, uy], [uz, 0.0, -ux], [-uy, ux, 0.0]])            # [u]_×
    phi = np.radians(np.asarray(angles_deg, dtype=float))[:, None, None]
    rotations = np.eye(3) + np.sin(phi) * cross + (1.0 - np.cos(phi)) * (cross @ cross)
    turned: FloatArray = path[0] + np.einsum("kij,tj->kti", rotations, path - path[0])
    return turned


class RestWatch:
    """Whether a moving obstacle has come to rest (R.12): its points' speed, measured step by step.

    `update(points)` once per control step with the obstacle's points as measured (e.g. a capsule's
    ends; None: nothing there); `still_s` is how long every point has moved slower than v_rest."""

    def __init__(self, timestep: float = CONTROL_PERIOD, *, speed: float = REST_SPEED) -> None:
        _finite([timestep, speed], "the time step and the rest speed")
        if timestep <= 0 or speed <= 0:
            raise InputError(f"the time step and the rest speed must be > 0, got {timestep} s and {speed} m/s")
        self.timestep, self.speed = float(timestep), float(speed)
        self.still_s = 0.0
        self._last: FloatArray | None = None

    def update(self, points: FloatArray | None) -> None:
        now = None if points is None else np.array(points, dtype=float)
        if now is None or self._last is None or now.shape != self._last.shape:
            self.still_s = 0.0
        elif np.linalg.norm(now - self._last, axis=-1).max() <= self.speed * self.timestep:
            self.still_s += self.timestep
        else:
            self.still_s = 0.0
        self._last = now

    def at_rest(self, after: float = REST_TIME) -> bool:
        return self.still_s >= after - 1e-9

    @property
    def still(self) -> bool:
        """Slower than v_rest in the last step (the moment it moves, the full thresholds apply again)."""
        return self.still_s > 0.0

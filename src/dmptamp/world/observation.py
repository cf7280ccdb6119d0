"""What the world shows and reports: cube poses, the symbolic observation, and the verdict on an action.

Success of a pick-and-place (stricter than the thesis' §3.4, which checks only the vertices):

1. the jaws closed on the cube (gap within `grasp_tolerance` of L̂) and it did not slip: at the
   end of the place path it sits within `slip_tolerance` of where it sat between the fingers;
2. neither the hand nor the carried cube touched another cube, and the hand never touched the
   table (the `Touch`es the simulator's contact watch records, `sim.monitor.ContactWatch`);
3. no other cube moved more than `moved_tolerance`;
4. the moved cube is upright (tilt of its Z axis < `max_tilt_deg`), rests on the table, stands
   square to its cell (its yaw within `max_turn_deg` of a multiple of 90°), and its four bottom
   vertices lie inside the w_g × w_g square centred on the goal cell.

Everything here is geometry over `CubePose`s and plain records, independent of any simulator: a
real robot's perception can produce the same `Observation`s and `ActionReport`s for the online
loop (`tamp.World`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.world.grid import TABLE, Layout, State


@dataclass(frozen=True)
class SuccessCriteria:
    """Thresholds of the success check and the observation (metres, degrees)."""

    cell_width: float = 0.05        # w_g (Table 3.2)
    max_tilt_deg: float = 10.0
    max_turn_deg: float = 10.0      # a placed block's yaw from square to its cell (modulo 90°)
    moved_tolerance: float = 0.005
    slip_tolerance: float = 0.005
    grasp_tolerance: float = 0.003
    rest_tolerance: float = 0.003   # |centre height − Ĥ/2| of a cube resting on the table

    def __post_init__(self) -> None:
        values = [getattr(self, f.name) for f in fields(self)]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                   for v in values):
            raise InputError(f"success criteria must be positive, finite numbers: {self}")
        if self.max_tilt_deg >= 90:
            raise InputError(f"the largest tilt of an upright cube must be below 90°, got {self.max_tilt_deg}")
        if self.max_turn_deg >= 45:
            raise InputError(f"the largest turn of a square block must be below 45°, got {self.max_turn_deg}")


@dataclass(frozen=True)
class CubePose:
    """Position of a cube's centre and its rotation matrix (columns: the cube's axes in world)."""

    pos: FloatArray
    rot: FloatArray

    def tilt_deg(self) -> float:
        """Angle between the cube's Z axis and the world's vertical (degrees)."""
        return float(np.degrees(np.arccos(np.clip(self.rot[2, 2], -1.0, 1.0))))

    def yaw_deg(self) -> float:
        """The cube's turn about the vertical from square to the grid, in [−45°, 45°).

        It is its X axis's heading, modulo the cube's 90° symmetry.
        """
        heading = float(np.degrees(np.arctan2(self.rot[1, 0], self.rot[0, 0])))
        return (heading + 45.0) % 90.0 - 45.0

    def bottom_vertices(self, L: float, H: float) -> FloatArray:
        """The four corners of the face that is the bottom when upright, shape (4, 3).

        Args:
            L: the cube's side (L̂, m).
            H: the cube's height (Ĥ, m).

        Returns:
            The corners' positions in world (m), one per row, shape (4, 3).
        """
        corners = np.array([[sx * L / 2, sy * L / 2, -H / 2] for sx in (-1, 1) for sy in (-1, 1)])
        return self.pos + corners @ self.rot.T


@dataclass(frozen=True)
class Touch:
    """A forbidden contact: `actor` (the hand or the carried cube) touched `other`."""

    time: float
    phase: str
    actor: str
    other: str

    def describe(self) -> str:
        """The contact in words, as a failure reads it: "`actor` touched `other`" (or "the table")."""
        return f"{self.actor} touched {'the table' if self.other == TABLE else self.other}"


@dataclass(frozen=True)
class ActionVerdict:
    """The verdict on one action and the measurements behind it."""

    failures: tuple[str, ...]
    touches: tuple[Touch, ...]
    grip_gap: float            # distance between the pads after closing (m)
    # How far the cube moved relative to the TCP between the end of closing and the end of the
    # place path, both with the hand at rest.  (In motion, MuJoCo's soft friction lets a held cube
    # run ahead of the fingers by ≈ 1 ms × speed at dt = 2 ms; that elastic lead vanishes when the hand stops.)
    slip: float
    corner_excess: float       # how far the worst bottom vertex lies outside the goal square (m; ≤ 0 inside)
    tilt_deg: float
    moved: dict[str, float] = field(default_factory=dict)   # displacement of every other cube (m)

    @property
    def success(self) -> bool:
        """Whether every success criterion held (no failure)."""
        return not self.failures

    @property
    def failure(self) -> str | None:
        """The first (most fundamental) reason for failure, or None."""
        return self.failures[0] if self.failures else None


def corner_excess(pose: CubePose, layout: Layout, cell: str, cell_width: float) -> float:
    """Largest distance (per axis) by which a bottom vertex leaves the cell's w_g square; ≤ 0 inside."""
    offsets = np.abs(pose.bottom_vertices(layout.cube.L, layout.cube.H)[:, :2] - layout.xy(cell))
    return float(offsets.max() - cell_width / 2)


def rests_on_table(pose: CubePose, layout: Layout, criteria: SuccessCriteria) -> bool:
    """Upright and with its centre at Ĥ/2 above the table."""
    return (pose.tilt_deg() < criteria.max_tilt_deg
            and abs(pose.pos[2] - layout.cube.H / 2) < criteria.rest_tolerance)


@dataclass(frozen=True)
class Handling:
    """What the hand did to the cube it carried, as measured during the action."""

    touches: list[Touch]   # forbidden contacts, in the order they began
    grip_gap: float        # m between the pads after closing
    slip: float            # m the cube moved relative to the TCP while carried (`ActionVerdict.slip`)


def check_action(layout: Layout, cube: str, target: str, before: dict[str, CubePose], after: dict[str, CubePose],
                 handling: Handling, criteria: SuccessCriteria) -> ActionVerdict:
    """Judge a finished pick-and-place of `cube` onto `target` (see the module docstring)."""
    touches, grip_gap, slip = handling.touches, handling.grip_gap, handling.slip
    failures = []
    L = layout.cube.L
    if grip_gap < L - criteria.grasp_tolerance:
        failures.append(f"{cube} not grasped (jaws closed to {grip_gap * 1000:.0f} mm)")
    elif grip_gap > L + criteria.grasp_tolerance:
        failures.append(f"{cube} grasped askew (jaw gap {grip_gap * 1000:.0f} mm for a {L * 1000:.0f} mm block)")
    elif slip > criteria.slip_tolerance:
        failures.append(f"{cube} slipped from the grasp ({slip * 1000:.0f} mm)")
    failures += [t.describe() for t in touches]
    moved = {c: float(np.linalg.norm(after[c].pos - before[c].pos)) for c in before if c != cube}
    failures += [f"{c} moved {d * 1000:.0f} mm" for c, d in moved.items() if d > criteria.moved_tolerance]
    pose = after[cube]
    tilt = pose.tilt_deg()
    excess = corner_excess(pose, layout, target, criteria.cell_width)
    if tilt >= criteria.max_tilt_deg:
        failures.append(f"{cube} tilted {tilt:.0f}°")
    elif not rests_on_table(pose, layout, criteria):
        failures.append(f"{cube} not resting on the table (centre at {pose.pos[2] * 1000:.0f} mm)")
    elif abs(pose.yaw_deg()) >= criteria.max_turn_deg:
        failures.append(f"{cube} turned {pose.yaw_deg():.0f}° from square on {target}")
    if excess > 0:
        failures.append(f"{cube} outside {target} by {excess * 1000:.0f} mm")
    return ActionVerdict(tuple(failures), tuple(touches), grip_gap, slip, excess, tilt, moved)


@dataclass(frozen=True)
class Observation:
    """What the simulator shows symbolically: cubes on cells, and cubes that are on none."""

    state: State
    elsewhere: tuple[str, ...]
    yaws: dict[str, float] = field(default_factory=dict)   # each cube's turn from square (degrees, `yaw_deg`)


def observe(poses: dict[str, CubePose], layout: Layout, criteria: SuccessCriteria) -> Observation:
    """The symbolic observation of the cubes' poses: which cube is on which cell, and which are on none.

    Each cube resting upright on the table, square to the grid (within `max_turn_deg`), with its footprint
    centre inside a cell's w_g square is on that cell; every other cube is reported in `elsewhere` (and put
    back by the online loop).
    """
    state: State = {cell: None for cell in layout.grid.cells}
    elsewhere = []
    half = criteria.cell_width / 2
    for cube, pose in poses.items():
        cell = next((c for c in layout.grid.cells if np.all(np.abs(pose.pos[:2] - layout.xy(c)) <= half)), None)
        if (cell is None or state[cell] is not None or not rests_on_table(pose, layout, criteria)
                or abs(pose.yaw_deg()) >= criteria.max_turn_deg):
            elsewhere.append(cube)
        else:
            state[cell] = cube
    return Observation(state, tuple(elsewhere), {cube: pose.yaw_deg() for cube, pose in poses.items()})


@dataclass(frozen=True)
class Tracking:
    """Where the TCP went along an action's pick and place paths, against where the paths told it to go.

    `pick` and `place` are the measured TCP at each path's waypoint times (the paths' shapes, so
    they overlay them); `errors` the distance from the commanded path at every time step of both (m).
    """

    pick: FloatArray
    place: FloatArray
    errors: FloatArray

    @property
    def max(self) -> float:
        """The TCP's largest distance from the commanded path over the action (m)."""
        return float(self.errors.max())

    @property
    def median(self) -> float:
        """The TCP's median distance from the commanded path over the action (m)."""
        return float(np.median(self.errors))


@dataclass(frozen=True)
class ActionReport:
    """One executed pick-and-place: the verdict, its measurements, and the time it took."""

    cube: str
    source: str | None  # None: the cube lay on no cell
    target: str
    verdict: ActionVerdict
    sim_time: float     # s of simulated time
    wall_time: float    # s of wall-clock time
    tracking: Tracking

    @property
    def success(self) -> bool:
        """Whether every success criterion held (`ActionVerdict`)."""
        return self.verdict.success

    @property
    def failure(self) -> str | None:
        """Why the action failed, in words, or None where it succeeded."""
        return self.verdict.failure

"""Sampling-based motion planning of the baseline: OMPL's RRT-Connect with path simplification.

The configuration space is the TCP position (the hand keeps its orientation, as in the simulator),
bounded by the table in X, Y and from the table top to `ceiling` above the blocks in Z.  A state is
valid when no part of the hand (nor the carried block) comes within `margin` of a block or the table
(`collision.Scene.free`); OMPL checks an edge at states `resolution` apart, less than the margin, so no
obstacle can slip between two checks.

    pick    the open hand, from where it stands to the grasp pose over the block;
    place   the hand with the block, from the grasp pose to the target's grasp pose.  There the block
            rests on the table, closer to it than the margin, so the planner connects the poses `lift`
            above them, and the path starts straight up and ends straight down.

RRT-Connect's path is shortened by OMPL's simplifier (vertex reduction, shortcutting, B-spline
smoothing) and then timed for the simulator: `waypoints` TCP positions equally spaced in time, along
the path's arc length with a minimum-jerk profile (corners kept), so the hand starts and stops at rest
like a DMP.
OMPL's random generator is reseeded before every query from the planner's own seeded generator, so
a run is reproducible.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from dmptamp.baselines.collision import Scene, pick_scene, place_scene
from dmptamp.errors import InputError
from dmptamp.motion.dmp import minimum_jerk_profile
from dmptamp.world.grid import Layout, State, table_extent
from dmptamp.world.hands import GRASP_HEIGHT, GripperGeometry, HandGeometry, grasp_pose

ou.setLogLevel(ou.LOG_WARN)  # OMPL reports every query at its default level, INFO


@dataclass(frozen=True)
class RRTSettings:
    """Limits and tolerances of one motion query (s, m)."""

    time_limit: float = 1.0     # per query; TMKit's default is 3 s
    margin: float = 0.005       # the smallest distance to blocks and table a state may have
    resolution: float = 0.002   # distance between validity checks along an edge (< margin)
    lift: float = 0.01          # straight up from the grasp pose and down onto the target when placing
    ceiling: float = 0.2        # above the blocks' tops, the highest the TCP may go
    waypoints: int = 201        # of the timed path, as many as a DMP rollout (T + 1)

    def __post_init__(self) -> None:
        if not min(self.time_limit, self.margin, self.resolution, self.ceiling) > 0 or self.lift < 0:
            raise InputError(f"RRT settings must be positive: {self}")
        if self.resolution >= self.margin:
            raise InputError(f"the check resolution ({self.resolution} m) must be finer than the margin "
                             f"({self.margin} m)")
        if self.waypoints < 2:
            raise InputError(f"a timed path needs at least 2 waypoints, got {self.waypoints}")


@dataclass(frozen=True)
class MotionResult:
    """One query's answer: the timed path (None when none was found), the simplified path's vertices,
    and the seconds of the whole query (set-up, search, simplification, timing)."""

    kind: str
    path: np.ndarray | None
    vertices: np.ndarray | None = field(repr=False)
    seconds: float

    @property
    def solved(self) -> bool:
        return self.path is not None


class RRTConnectPlanner:
    """Pick and place paths for one layout, by RRT-Connect + simplification."""

    def __init__(self, layout: Layout, settings: RRTSettings | None = None, *, gripper: HandGeometry | None = None,
                 grasp_height: float = GRASP_HEIGHT, seed: int = 0) -> None:
        self.layout = layout
        self.settings = settings or RRTSettings()
        self.gripper = gripper if gripper is not None else GripperGeometry()
        self.grasp_height = grasp_height
        self.rng = np.random.default_rng(seed)
        centre, half = table_extent(layout)
        self.low = np.array([*(centre - half), 0.0])
        self.high = np.array([*(centre + half), layout.cube.H + self.settings.ceiling])

    def pick(self, state: State, cell: str, hand: np.ndarray, time_limit: float | None = None) -> MotionResult:
        """The open hand from `hand` to the grasp pose over `cell`, among the blocks of `state`."""
        started = time.perf_counter()
        scene = pick_scene(self.layout, state, self.gripper, self.grasp_height)
        goal = grasp_pose(self.layout, cell, self.grasp_height)
        vertices = self._connect(scene, np.asarray(hand, float), goal, time_limit)
        return self._result("pick", vertices, started)

    def place(self, state: State, source: str, target: str, time_limit: float | None = None) -> MotionResult:
        """The hand carrying the block of `source` to the grasp pose over `target`."""
        started = time.perf_counter()
        cube = state[source]
        if cube is None:
            raise InputError(f"there is no block on {source} to carry")
        scene = place_scene(self.layout, state, cube, self.gripper, self.grasp_height)
        start, goal = grasp_pose(self.layout, source, self.grasp_height), grasp_pose(self.layout, target,
                                                                                      self.grasp_height)
        up = np.array([0.0, 0.0, self.settings.lift])
        if not (self._vertical_free(scene, start, up) and self._vertical_free(scene, goal, up)):
            return self._result("place", None, started)
        vertices = self._connect(scene, start + up, goal + up, time_limit)
        if vertices is not None:
            vertices = np.vstack([start, vertices, goal])
        return self._result("place", vertices, started)

    def _connect(self, scene: Scene, start: np.ndarray, goal: np.ndarray,
                 time_limit: float | None) -> np.ndarray | None:
        """RRT-Connect from `start` to `goal`, simplified; the path's vertices, or None."""
        s = self.settings
        if not (scene.free(start, s.margin) and scene.free(goal, s.margin)):
            return None
        if np.allclose(start, goal):
            return np.array([start, goal])
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for axis in range(3):
            bounds.setLow(axis, float(self.low[axis]))
            bounds.setHigh(axis, float(self.high[axis]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        boxes = [tuple(row) for row in np.hstack(scene.forbidden(s.margin)).tolist()]
        setup.setStateValidityChecker(lambda q: _outside(boxes, q[0], q[1], q[2]))
        info = setup.getSpaceInformation()
        info.setStateValidityCheckingResolution(s.resolution / space.getMaximumExtent())
        setup.setStartAndGoalStates(self._state(space, start), self._state(space, goal))
        setup.setPlanner(og.RRTConnect(info))
        _seed_ompl(int(self.rng.integers(1, 2**31 - 1)))
        setup.solve(min(s.time_limit, time_limit) if time_limit is not None else s.time_limit)
        if not setup.haveExactSolutionPath():
            return None
        setup.simplifySolution()
        path = setup.getSolutionPath()
        return np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])

    def _vertical_free(self, scene: Scene, point: np.ndarray, up: np.ndarray) -> bool:
        """The straight move from `point` (exempt: the block rests on the table there) up by `up`."""
        steps = max(1, int(np.ceil(np.linalg.norm(up) / self.settings.resolution)))
        return all(scene.free(point + k / steps * up, 0.0) for k in range(1, steps + 1))

    def _result(self, kind: str, vertices: np.ndarray | None, started: float) -> MotionResult:
        path = None if vertices is None else timed_path(vertices, self.settings.waypoints)
        return MotionResult(kind, path, vertices, time.perf_counter() - started)

    @staticmethod
    def _state(space: ob.RealVectorStateSpace, point: np.ndarray) -> ob.State:
        state = space.allocState()
        for axis in range(3):
            state[axis] = float(point[axis])
        return state


def timed_path(vertices: np.ndarray, n: int) -> np.ndarray:
    """`n` points along the polyline `vertices`, equally spaced in time with a minimum-jerk profile of
    the arc length (the hand starts and stops at rest), the polyline's corners among them: the simulator
    interpolates linearly between points, so a corner between two samples would be cut."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(vertices, axis=0), axis=1))])
    if arc[-1] == 0:
        return np.repeat(vertices[:1], n, axis=0)
    corners = arc[1:-1]
    s = np.sort(np.concatenate([minimum_jerk_profile(max(2, n - len(corners))) * arc[-1], corners]))
    return np.column_stack([np.interp(s, arc, vertices[:, k]) for k in range(3)])


def _outside(boxes: list[tuple[float, ...]], x: float, y: float, z: float) -> bool:
    """The validity checker: (x, y, z) lies in none of the open boxes (x0, y0, z0, x1, y1, z1).  Plain
    Python on floats, 1.3 µs a call against 4 µs for the same test in numpy: OMPL calls it thousands of
    times a query."""
    for x0, y0, z0, x1, y1, z1 in boxes:
        if x0 < x < x1 and y0 < y < y1 and z0 < z < z1:
            return False
    return True


def _seed_ompl(seed: int) -> None:
    """Seed the generators OMPL creates from now on.  OMPL reports an error when reseeded after its first
    sample, but reseeding still makes the next planner's samples reproducible; keep that report quiet."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)

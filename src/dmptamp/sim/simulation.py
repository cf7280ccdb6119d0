"""The simulator: a MuJoCo scene of the grid, a hand (`sim.hand`), and pick-and-place execution.

An action (`Simulation.execute_pickplace`) runs five phases, all physics, no welds and no
teleporting — the cube is carried by friction alone:

    pick     the open hand follows the pick path to the source cell's grasp pose, then settles;
    close    the jaws close on the cube; jaws that closed on nothing or askew (the gap outside the
             grasp tolerance of L̂) end the action here: they open, and nothing has moved sideways;
    lift     the hand rises `lift` straight up and the grasp is checked before any lateral motion:
             a cube that stayed behind (sank more than the slip tolerance between the pads) ends
             the action there, so a bad grasp never drags a block, however short the move;
    place    the hand follows the place path (cube held), raised by the lift at its start and
             lowered onto it by its end (`lifted`: never below the path, so no less clear of the
             blocks), to the target's grasp pose, and settles;
    release  the jaws open; the hand stays there, open, around the released cube.

A path's waypoints are equally spaced in time over `SimSettings.motion_time` (a DMP rollout
is sampled that way; a pick that first rose straight up, with more waypoints, takes longer
alike), each with the hand's yaw (degrees, `world.grasps`; none: unchanged); between
waypoints the TCP target is interpolated linearly and the
segment's velocity is fed forward to the hand's controller.  The TCP the hand actually reaches
is recorded at every step (`Tracking`).  The next action's pick path starts where the hand
stands.  Throughout, `ContactWatch` records forbidden contacts; at the end `check_action` gives
the verdict.  Every hand of `sim.hand` (the floating gripper, the Panda) runs the same way.  The
stepping, the servo and the jaws are `sim.hand_world.HandWorld`'s, shared with the stacks' simulator.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from dmptamp.control.execution import PickPlace, Reactions
from dmptamp.errors import InputError
from dmptamp.motion.trajectory import pick_duration
from dmptamp.sim.following import ReactiveFollowing
from dmptamp.sim.hand_world import HandWorld, Recorder
from dmptamp.sim.monitor import ContactWatch
from dmptamp.sim.paths import checked_path, checked_point, checked_yaws, lifted, shifted, trapezoid_pickplace
from dmptamp.sim.scene import build_scene, cube_names
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.surroundings import Surroundings
from dmptamp.world.grasps import start_grasp
from dmptamp.world.grid import TABLE, Layout, State, check_state, table_extent
from dmptamp.world.hands import grasp_pose
from dmptamp.world.observation import (
    ActionReport,
    ActionVerdict,
    CubePose,
    Handling,
    Observation,
    SuccessCriteria,
    Tracking,
    check_action,
    observe,
)

__all__ = ["Recorder", "Simulation"]


class Simulation(HandWorld):
    """A MuJoCo world of one task, acted in by `execute_pickplace`.

    Built from a layout and a state (again by `reset`), with the open hand at `tcp` (as in `reset`); `settings`
    default to `SimSettings()`, `recorder` sees every step, `dynamic` is what moves during actions (None:
    nothing).  `model` and `data` are MuJoCo's, for reading.
    """

    _following: ReactiveFollowing | None = None   # the reactive controller of the current action (set and unset by it)
    _reacting = False                             # inside `ReactiveFollowing.follow`, which measures for itself

    def __init__(self, layout: Layout, state: State, *, settings: SimSettings | None = None,
                 recorder: Recorder | None = None, tcp: np.ndarray | None = None,
                 dynamic: Surroundings | None = None) -> None:
        self.settings = settings or SimSettings()
        self.recorder = recorder
        self.render_s = 0.0        # s of wall clock in the recorder (video, viewer): no action's, no run's time
        self.dynamic = dynamic     # what moves during actions (e.g. `sim.dynamic.Scenario`); None: nothing moves
        self.reset(layout, state, tcp)

    # -- world -----------------------------------------------------------------------------------

    def reset(self, layout: Layout, state: State, tcp: np.ndarray | None = None, yaw: float = 0.0) -> None:
        """Build the scene of `layout` with the cubes of `state` at rest on their cells and the open hand.

        Args:
            layout: the grid, its cells' centres and the cubes' size.
            state: which cube stands on which cell (every cell of the grid, None where free).
            tcp: where the open hand's TCP starts, (3,) m; None: `grasps.start_grasp`, above the first free
                cell whose neighbours leave the open hand clear, turned by that cell's yaw (`yaw` is then unused).
            yaw: the hand's yaw about the vertical at `tcp` (degrees; 0: jaws along Y).

        Raises:
            InputError: a state that does not match the grid, a layout the hand cannot work in, or a `tcp`
                that is not a finite 3-vector (exit code 2).
        """
        check_state(layout.grid, state)
        self.settings.hand.check_layout(layout, self.settings.grasp_height)
        if tcp is None:
            tcp, yaw = start_grasp(self.settings.hand, layout, state, self.settings.grasp_height)
        tcp = checked_point(tcp, "tcp")
        s = self.settings
        extra = self.dynamic.mjcf() if self.dynamic is not None else ""
        self.layout = layout
        self._load(build_scene(layout, state, s.hand, s.timestep, s.criteria.cell_width, extra), cube_names(state),
                   tcp, yaw)

    @property
    def criteria(self) -> SuccessCriteria:
        """The thresholds of the success check and the observation."""
        return self.settings.criteria

    def grasp_pose(self, cell: str) -> np.ndarray:
        """Where the TCP grasps a cube on `cell`.

        Args:
            cell: a cell of the grid.

        Returns:
            The grasp pose, (3,) m: the cell's centre at the settings' grasp height.
        """
        return grasp_pose(self.layout, cell, self.settings.grasp_height)

    def observe(self) -> Observation:
        """The symbolic state the simulator shows now (see `monitor.observe`)."""
        return observe(self.cube_poses(), self.layout, self.settings.criteria)

    # -- someone else acting on the world (fault injection, `sim.faults`) ----------------

    def set_cube_down(self, cube: str, xy: np.ndarray, *, clearance: float, settle: float,
                      yaw: float | None = None) -> bool:
        """Set `cube` down at rest, upright on the table with its centre over `xy`, then let the world settle.

        Args:
            cube: the cube to move.
            xy: where its centre goes, (x, y) m on the table.
            clearance: how close (m) it may come to anything but the table; closer is refused.
            settle: how long (s) the world is simulated afterwards.
            yaw: its yaw about the vertical (degrees); None: its orientation is kept.

        Returns:
            Whether it was set down; False: refused, nothing changed.

        Raises:
            InputError: an unknown cube (exit code 2).
        """
        model, data = self.model, self.data
        saved = data.qpos.copy(), data.qvel.copy()
        quat = None if yaw is None else np.array([np.cos(np.radians(yaw) / 2), 0.0, 0.0, np.sin(np.radians(yaw) / 2)])
        self._put(cube, np.array([xy[0], xy[1], self.layout.cube.H / 2]), quat)
        mujoco.mj_forward(model, data)
        own, table = model.body(cube).id, model.geom(TABLE).id
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == own or g == table or not (model.geom_contype[g] or model.geom_conaffinity[g]):
                continue
            if mujoco.mj_geomDistance(model, data, model.geom(cube).id, g, clearance, None) < clearance:
                data.qpos[:], data.qvel[:] = saved
                mujoco.mj_forward(model, data)
                return False
        self.hold(settle, "someone else")
        return True

    def take_off_table(self, cube: str, *, settle: float) -> None:
        """Take `cube` off the table (1 m beside it, 1 m below its top), then settle for `settle` s.

        Args:
            cube: the cube to take away.
            settle: how long (s) the world is simulated afterwards.

        Raises:
            InputError: an unknown cube (exit code 2).
        """
        centre, half = table_extent(self.layout)
        self._put(cube, np.array([centre[0] + half[0] + 1.0, centre[1], -1.0]))
        self.hold(settle, "someone else")

    def _move(self, path: np.ndarray, duration: float, phase: str, yaws: np.ndarray | None, *,
              target: str | None = None, carried: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`follow`, or with something moving (`dynamic`) the reactive controller's (`sim.following`).

        Also how far the path's goal moved after a target that moved (zero for `follow`).
        """
        if self._following is None:
            return (*self.follow(path, duration, phase, yaws), np.zeros(3))
        path = checked_path(path, "path")
        self._reacting = True
        try:
            turn = None if yaws is None else checked_yaws(yaws, len(path))
            return self._following.follow(path, duration, phase, turn, target=target, carried=carried)
        finally:
            self._reacting = False

    def _surroundings_move(self) -> np.ndarray | None:
        if self.dynamic is None:
            return None
        self.dynamic.step(self)   # the world moves on, whatever the robot does (holding, closing, moving)
        return None if self._reacting else self.tcp   # outside a path (settling, closing, opening): watched too

    def _surroundings_measure(self, tcp: np.ndarray | None) -> None:
        if self.dynamic is not None and tcp is not None:
            d = self.dynamic.separation(self, self._hand.geoms)
            self.dynamic.measure(self, d, None, float(np.linalg.norm(self.tcp - tcp)) / self.model.opt.timestep)

    # -- an action -------------------------------------------------------------------------------

    def execute_pickplace(self, move: PickPlace, *, pad_friction: float | None = None,
                          reactions: Reactions | None = None) -> ActionReport:
        """Carry out `move` (`pickplace source target cube` along its two paths) and judge it.

        The five phases of the module docstring: pick, close, lift, place, release.

        Args:
            move: the action and its two paths (m) and yaws (degrees); the pick path must start where the hand
                stands and the place path where the pick path ends (within the settings' path tolerance).
            pad_friction: the pads' friction for this grasp only (fault injection); None: the hand's own.
            reactions: with `dynamic`, what the controller may ask during the motion
                (`control.execution.Reactions`); a replan after the target was taken makes the report's
                `target` the new one.

        Returns:
            The report: the cube, its source and target, the verdict of the success check, the simulated and
            the wall-clock time (s, rendering left out) and the tracking of both paths.

        Raises:
            InputError: an unknown cube or cell, or a path that is malformed or starts away from the hand
                (exit code 2).
            ExecutionError: the simulation became unstable (exit code 1).
        """
        s = self.settings
        pick, place = self._checked(move)
        pick_yaws = None if move.pick_yaw is None else checked_yaws(move.pick_yaw, len(pick))
        place_yaws = None if move.place_yaw is None else checked_yaws(move.place_yaw, len(place))
        cube, source = move.cube, move.source
        wall0, sim0, render0 = time.perf_counter(), self.data.time, self.render_s
        label = move.label
        self.caption = f"{label + '  ' if label else ''}pickplace {source or 'off-cell'} {move.target} {cube}"
        before = self.cube_poses()
        self._watch = ContactWatch(self.model, self._hand.geoms, self.cubes, cube, self._supports(move))
        if pad_friction is not None:
            self._hand.set_pad_friction(self.model, pad_friction)
        if self.dynamic is not None:
            self.dynamic.begin(self, cube, move.target, pick, place)
            self._following = ReactiveFollowing(self, self.dynamic, move.target, reactions)
        try:
            duration = pick_duration(len(pick), len(place), s.motion_time)
            tracked_pick, pick_errors, moved = self._move(pick, duration, "pick", pick_yaws, target=cube)
            if moved.any():   # the target moved: the place path starts where the grasp ended up
                place = shifted(place, moved)
            self.hold(s.settle_time, "pick")
            self.close_jaws()
            grip_gap = self.jaw_gap
            tracked_place, place_errors, slip = self._carry((cube, move.target), place, place_yaws, grip_gap)
            self.open_jaws()
        finally:
            self._hand.set_pad_friction(self.model, s.hand.pad_friction)
            touches, self._watch = self._watch.touches, None
            following, self._following = self._following, None
            if self.dynamic is not None:   # the robot moving into what moves is a forbidden contact too
                touches = [*touches, *self.dynamic.end(self, touched=bool(touches))]
        # where the cube went: the target, or the one a replan during the motion gave
        target = move.target if following is None else following.target
        if self.dynamic is not None:   # a cube someone else set down moved by their hand, not by this action
            before.update(self.dynamic.displaced)
        verdict = self._judge(cube, target, (before, self.cube_poses()), Handling(touches, grip_gap, slip))
        tracking = Tracking(tracked_pick, tracked_place, np.concatenate([pick_errors, place_errors]))
        wall = time.perf_counter() - wall0 - (self.render_s - render0)   # rendering is not the action's
        return ActionReport(cube, source, target, verdict, self.data.time - sim0, wall, tracking)

    def _judge(self, cube: str, target: str, poses: tuple[dict[str, CubePose], dict[str, CubePose]],
               handling: Handling) -> ActionVerdict:
        """The verdict on a finished pick-and-place of `cube` onto `target` (`observation.check_action`)."""
        return check_action(self.layout, cube, target, *poses, handling, self.settings.criteria)

    def _supports(self, move: PickPlace) -> tuple[str, ...]:
        """The cubes the carried one may touch: none on a grid (it rests on the table)."""
        return ()

    def _width(self, cube: str) -> float:
        """The width of `cube` across the closed jaws (m)."""
        return self.layout.cube.L

    def _check_ends(self, move: PickPlace) -> None:
        """InputError for a source or target that is no cell of the grid."""
        for cell in (move.target,) if move.source is None else (move.source, move.target):
            self.layout.grid.index(cell)

    def _checked(self, move: PickPlace) -> tuple[np.ndarray, np.ndarray]:
        """The two paths as arrays, once the cube, the cells and where the paths start are checked."""
        if move.cube not in self._cube_body:
            raise InputError(f"unknown cube '{move.cube}'; the scene holds {', '.join(self.cubes)}")
        self._check_ends(move)
        pick, place = checked_path(move.pick, "pick path"), checked_path(move.place, "place path")
        for name, start, expected in (("pick", pick[0], self.tcp), ("place", place[0], pick[-1])):
            if np.linalg.norm(start - expected) > self.settings.path_tolerance:
                raise InputError(f"the {name} path starts at {np.round(start, 3).tolist()}, "
                                 f"{np.linalg.norm(start - expected) * 1000:.0f} mm away from the hand's "
                                 f"position {np.round(expected, 3).tolist()}")
        return pick, place

    def _carry(self, ends: tuple[str, str], place: np.ndarray, yaws: np.ndarray | None,
               grip_gap: float) -> tuple[np.ndarray, np.ndarray, float]:
        """After closing: check the jaws, lift and check the grasp, then follow the place path raised by the lift.

        See the module docstring.  Returns the measured TCP at the waypoints that were followed, the tracking
        errors, and the slip (m).  `ends`: the cube and its target.
        """
        s, cube = self.settings, ends[0]
        held = self._grip_offset(cube)
        if abs(grip_gap - self._width(cube)) > s.criteria.grasp_tolerance:   # on nothing, or askew: never carry
            return self.tcp[None], np.zeros(0), 0.0
        up = np.vstack([place[0], place[0] + [0.0, 0.0, s.lift]])
        lifted_at, errors, _ = self._move(up, s.lift_time, "lift", None if yaws is None else yaws[[0, 0]], carried=cube)
        tracked = lifted_at[-1:]
        if held[2] - self._grip_offset(cube)[2] <= s.criteria.slip_tolerance:   # it came along
            tracked, place_errors = self._set_down(ends, lifted(place, s.lift), yaws)
            errors = np.concatenate([errors, place_errors])
        return tracked, errors, float(np.linalg.norm(self._grip_offset(cube) - held))

    def _set_down(self, ends: tuple[str, str], path: np.ndarray,
                  yaws: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Follow the (lifted) place path to its end carrying the cube of `ends` (the cube, its target), settle.

        Returns the measured TCP at the path's waypoints and the tracking errors.
        """
        tracked, errors, _ = self._move(path, self.settings.motion_time, "place", yaws, carried=ends[0])
        self.hold(self.settings.settle_time, "place")
        return tracked, errors

    def execute_trapezoid(self, cube: str, source: str, target: str, *, clearance: float = 0.03,
                          pad_friction: float | None = None) -> ActionReport:
        """`execute_pickplace` along `paths.trapezoid_pickplace`: the reference motion needing no learning.

        Straight up, across and down, `clearance` above every block, the cube carried too.

        Args:
            cube: the cube to move.
            source: the cell it stands on.
            target: the cell it goes to.
            clearance: how far (m) the path passes above every block, the carried cube's bottom included.
            pad_friction: the pads' friction for this grasp only (fault injection); None: the hand's own.

        Returns:
            The report, as `execute_pickplace` gives it.

        Raises:
            InputError: an unknown cube or cell (exit code 2).
            ExecutionError: the simulation became unstable (exit code 1).
        """
        pick, place = trapezoid_pickplace(self.tcp, self.grasp_pose(source), self.grasp_pose(target),
                                          self.layout.cube.H, self.settings.grasp_height, clearance=clearance)
        return self.execute_pickplace(PickPlace(pick, place, cube, source, target), pad_friction=pad_friction)

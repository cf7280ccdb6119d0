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
the verdict.  Every hand of `sim.hand` (the floating gripper, the Panda) runs the same way.
"""

from __future__ import annotations

import time
from typing import Protocol

import mujoco
import numpy as np

from dmptamp.control.execution import PickPlace, Reactions
from dmptamp.errors import ExecutionError, InputError
from dmptamp.motion.trajectory import pick_duration
from dmptamp.sim.following import ReactiveFollowing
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

RESET_SETTLE_TIME = 0.1  # s simulated after a reset so that an action starts from rest
RESET_MOVE = 0.002       # m a block may shift sideways at a reset (a tower's blocks settle down); more: pushed


class Recorder(Protocol):
    """Anything that wants to see every simulation step (e.g. `render.VideoRecorder`)."""

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        """See the state after one physics step of `model` in `data`, captioned with the action and its phase."""


class Simulation:
    """A MuJoCo world of one task, acted in by `execute_pickplace`.

    Built from a layout and a state (again by `reset`), with the open hand at `tcp` (as in `reset`); `settings`
    default to `SimSettings()`, `recorder` sees every step, `dynamic` is what moves during actions (None:
    nothing).  `model` and `data` are MuJoCo's, for reading.
    """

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

    def _load(self, xml: str, cubes: list[str], tcp: np.ndarray, yaw: float) -> None:
        """Compile the scene `xml` holding `cubes`, put the open hand at `tcp` turned by `yaw`, let it settle."""
        s = self.settings
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.cubes = cubes
        self._cube_body = {c: self.model.body(c).id for c in self.cubes}
        self._hand = s.hand.controller(self.model, s.timestep)
        self._hand.place(self.data, tcp, yaw)
        self._watch: ContactWatch | None = None
        self._following: ReactiveFollowing | None = None   # the reactive controller of the current action
        self._reacting = False                      # inside `ReactiveFollowing.follow`, which measures for itself
        self.caption = ""
        placed = {c: self.model.body_pos[b] for c, b in self._cube_body.items()}   # where the scene put them
        self.hold(RESET_SETTLE_TIME, "reset")  # the cubes sink into their contacts (≈ 0.1 mm)
        moved = sorted(c for c, p in self.cube_positions().items() if np.linalg.norm((p - placed[c])[:2]) > RESET_MOVE)
        if moved:   # an arm too large for the grid, or standing too close: it sweeps the blocks away
            raise InputError(f"the robot's starting posture moves {', '.join(moved)}: use a smaller arm, or one "
                             "whose base stands farther from the grid")

    @property
    def tcp(self) -> np.ndarray:
        """Where the hand's tool-centre point is now."""
        return self._hand.tcp(self.data)

    @property
    def robot_geoms(self) -> np.ndarray:
        """Every geom of the robot that the contact watch watches (for the Panda, every link)."""
        geoms: np.ndarray = self._hand.geoms
        return geoms

    @property
    def hand_yaw(self) -> float:
        """The hand's yaw about the vertical now (degrees; 0: jaws along Y)."""
        return self._hand.yaw(self.data)

    @property
    def jaw_gap(self) -> float:
        """The gap between the jaws now (m)."""
        return self._hand.gap(self.data)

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

    def cube_poses(self) -> dict[str, CubePose]:
        """Every cube's current pose."""
        mujoco.mj_kinematics(self.model, self.data)
        return {c: CubePose(self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy())
                for c, b in self._cube_body.items()}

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

    def _put(self, cube: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Write the position of `cube`'s free joint (its orientation kept, or `quat`) and stop it."""
        if cube not in self._cube_body:
            raise InputError(f"unknown cube '{cube}'; the scene holds {', '.join(self.cubes)}")
        joint = self.model.joint(cube).id
        q, v = self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]
        self.data.qpos[q:q + 3] = pos
        if quat is not None:
            self.data.qpos[q + 3:q + 7] = quat
        self.data.qvel[v:v + 6] = 0.0

    # -- motion ----------------------------------------------------------------------------------

    def follow(self, path: np.ndarray, duration: float, phase: str = "move",
               yaws: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Servo the TCP along `path`, its waypoints equally spaced over `duration` s.

        Each step commands the target of the step's start time, where the hand should be now (the
        servo law τ(t) = k_p (r(t) − q(t)) + k_v (ṙ(t) − q̇(t)) of the controllers).

        Args:
            path: the TCP's waypoints, (n, 3) m with n ≥ 2.
            duration: the time the path takes (s).
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
            yaws: the hand's yaw at each waypoint (degrees, one per waypoint); None: as it is.

        Returns:
            The measured TCP at the waypoint times, shaped like `path` (m), and the distance between the
            measured and the commanded TCP at the end of every step (m).

        Raises:
            InputError: a path or yaws that are not finite or not of those shapes (exit code 2).
            ExecutionError: the simulation became unstable (exit code 1).
        """
        path = checked_path(path, "path")
        steps = max(1, round(duration / self.model.opt.timestep))
        u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)  # along the waypoints
        i = u.astype(int)
        period = duration / (len(path) - 1)
        targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])
        velocities = (path[i + 1] - path[i]) / period
        turn = None if yaws is None else checked_yaws(yaws, len(path))
        reached = np.empty((steps + 1, 3))
        reached[0] = self.tcp
        for k in range(steps):
            if turn is None:
                self._hand.command(self.data, targets[k], velocities[k])
            else:
                self._hand.command(self.data, targets[k], velocities[k], float(turn[i[k]] + (u[k] - i[k])
                                   * (turn[i[k] + 1] - turn[i[k]])), float((turn[i[k] + 1] - turn[i[k]]) / period))
            self.step(phase)
            reached[k + 1] = self.tcp
        self._hand.command(self.data, path[-1], np.zeros(3), None if turn is None else float(turn[-1]))
        at_waypoints = np.round(np.linspace(0, steps, len(path))).astype(int)
        return reached[at_waypoints], np.linalg.norm(reached[1:] - targets[1:], axis=1)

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

    def command(self, position: np.ndarray, velocity: np.ndarray, yaw: float | None = None,
                yaw_rate: float = 0.0) -> None:
        """Command the hand's TCP towards `position` moving at `velocity` (and its yaw, unless None).

        Args:
            position: the TCP's target, (3,) m.
            velocity: how fast the target moves, (3,) m/s (fed forward).
            yaw: the hand's target yaw (degrees); None: the yaw is not commanded.
            yaw_rate: how fast the target yaw turns (degrees/s).
        """
        self._hand.command(self.data, position, velocity, yaw, yaw_rate)

    def cube_positions(self) -> dict[str, np.ndarray]:
        """Every cube's centre as the last physics step left it (no kinematics recomputed): views, for reading."""
        return {c: self.data.xpos[b] for c, b in self._cube_body.items()}

    def hold(self, duration: float, phase: str = "hold") -> None:
        """Keep the current commands for `duration` s.

        Args:
            duration: how long (s), at least one physics step.
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        for _ in range(max(1, round(duration / self.model.opt.timestep))):
            self.step(phase)

    def close_jaws(self, phase: str = "close") -> None:
        """Close the jaws and hold for the settings' close time.

        Args:
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        self._hand.close(self.data)
        self.hold(self.settings.close_time, phase)

    def open_jaws(self, phase: str = "release") -> None:
        """Open the jaws and hold for the settings' open time.

        Args:
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        self._hand.open(self.data)
        self.hold(self.settings.open_time, phase)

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
            tracked_place, place_errors, slip = self._carry(cube, place, place_yaws, grip_gap)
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

    def _carry(self, cube: str, place: np.ndarray, yaws: np.ndarray | None,
               grip_gap: float) -> tuple[np.ndarray, np.ndarray, float]:
        """After closing: check the jaws, lift and check the grasp, then follow the place path raised by the lift.

        See the module docstring.  Returns the measured TCP at the waypoints that were followed, the tracking
        errors, and the slip (m).
        """
        s = self.settings
        held = self._grip_offset(cube)
        if abs(grip_gap - self._width(cube)) > s.criteria.grasp_tolerance:   # on nothing, or askew: never carry
            return self.tcp[None], np.zeros(0), 0.0
        up = np.vstack([place[0], place[0] + [0.0, 0.0, s.lift]])
        lifted_at, errors, _ = self._move(up, s.lift_time, "lift", None if yaws is None else yaws[[0, 0]], carried=cube)
        tracked = lifted_at[-1:]
        if held[2] - self._grip_offset(cube)[2] <= s.criteria.slip_tolerance:   # it came along
            tracked, place_errors, _ = self._move(lifted(place, s.lift), s.motion_time, "place", yaws, carried=cube)
            errors = np.concatenate([errors, place_errors])
            self.hold(s.settle_time, "place")
        return tracked, errors, float(np.linalg.norm(self._grip_offset(cube) - held))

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

    # -- internals -------------------------------------------------------------------------------

    def step(self, phase: str) -> None:
        """One physics step: the surroundings move on, the contacts are watched, the recorder sees it.

        Args:
            phase: the phase the step belongs to, for the contact watch and the recorder's caption.

        Raises:
            ExecutionError: the simulation became unstable (exit code 1).
        """
        if self.dynamic is not None:
            self.dynamic.step(self)   # the world moves on, whatever the robot does (holding, closing, moving)
            if not self._reacting:    # a step outside a path (settling, closing, opening): watched all the same
                before = self.tcp
        mujoco.mj_step(self.model, self.data)
        if self.dynamic is not None and not self._reacting:
            d = self.dynamic.separation(self, self._hand.geoms)
            self.dynamic.measure(self, d, None, float(np.linalg.norm(self.tcp - before)) / self.model.opt.timestep)
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise ExecutionError(f"the simulation became unstable at t = {self.data.time:.3f} s ({phase})")
        if self._watch is not None:
            self._watch.update(self.data, phase)
        if self.recorder is not None:
            started = time.perf_counter()
            self.recorder.capture(self.model, self.data, f"{self.caption}  ({phase})" if self.caption else phase)
            self.render_s += time.perf_counter() - started

    def _grip_offset(self, cube: str) -> np.ndarray:
        """Where `cube` sits relative to the TCP (m).

        A carried cube runs slightly ahead of the fingers while moving (about 0.2 mm, see `ActionVerdict.slip`),
        so the slip is measured with the hand at rest; the grasp check early in the place path reads it in
        motion, where that lead is far below its tolerance of a cube left behind.
        """
        offset: np.ndarray = self.cube_poses()[cube].pos - self.tcp
        return offset

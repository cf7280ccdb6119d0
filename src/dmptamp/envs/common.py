"""What both environments share: their keywords (robot, pitch, policy) and the render modes.

``render_mode="rgb_array"`` renders offscreen through EGL (`sim.viewer.FrameRenderer`, the camera
of the videos); ``render_mode="human"`` opens MuJoCo's interactive viewer (`sim.viewer.LiveViewer`),
which needs a display: without one the environment is refused at construction (`InputError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dmptamp.api import cached_policy, load_policy
from dmptamp.errors import InputError
from dmptamp.motion.policy import Policy
from dmptamp.sim.simulation import Recorder, Simulation
from dmptamp.sim.viewer import FrameRenderer, LiveViewer
from dmptamp.world.grid import GridSpec
from dmptamp.world.robots import robot as robot_of

RENDER_MODES = ["human", "rgb_array"]
RENDER_FPS = 30


def check_robot(robot: str) -> str:
    robot_of(robot)   # InputError for an unknown name
    return robot


def grid_spec(rows: int, cols: int, pitch: Sequence[float]) -> GridSpec:
    """The grid, its cell spacing `pitch` = (v_X, v_Y) in m (`--pitch` of the command line; Table 3.2)."""
    try:
        values = np.asarray(pitch, dtype=float)
    except (TypeError, ValueError):
        values = np.zeros(0)
    if values.shape != (2,) or not np.isfinite(values).all():
        raise InputError(f"pitch is the cell spacing (v_X, v_Y) in m, two finite numbers; got {pitch!r}")
    return GridSpec(rows=rows, cols=cols, v_x=float(values[0]), v_y=float(values[1]))


def resolve_policy(policy: Policy | str | Path | None) -> Policy:
    """A policy object as given, one read from a path, or (None) the cached one (`api.cached_policy`)."""
    if policy is None:
        return cached_policy()
    if isinstance(policy, Policy):
        return policy
    return load_policy(policy)


def index_pair(action: object, limits: tuple[int, int], shape: str, ranges: str) -> tuple[int, int] | str:
    """An action of two integer indices below `limits`, or why `action` is none ("an action is `shape`", or
    "`ranges`" for indices out of their range)."""
    try:
        values = np.asarray(action)
        ok = values.shape == (2,) and np.issubdtype(values.dtype, np.integer)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        return f"an action is {shape}, got {str(action)[:60]}"
    first, second = (int(v) for v in values)
    if not (0 <= first < limits[0] and 0 <= second < limits[1]):
        return f"{ranges}, got ({first}, {second})"
    return first, second


class Screened:
    """`render` and `close` of an environment that shows its simulation on a `Screen`, captioned with its step."""

    render_mode: str | None
    max_steps: int
    _screen: Screen
    _sim: Simulation | None
    _steps: int
    _caption: str

    def render(self) -> np.ndarray | None:
        """A frame (rgb_array), or the viewer updated (human); None without a render mode or before `reset`."""
        if self._sim is None or self.render_mode is None:
            return None
        return self._screen.render(self._sim, f"step {self._steps}/{self.max_steps}  {self._caption}")

    def close(self) -> None:
        self._screen.close()
        self._sim = None


class Screen:
    """Where an environment's `render` goes: nowhere (None), offscreen frames, or the live viewer."""

    def __init__(self, mode: str | None, robot: str, *, width: int, height: int) -> None:
        if mode is not None and mode not in RENDER_MODES:
            raise InputError(f"unknown render_mode {mode!r}; known: {', '.join(RENDER_MODES)} (or None)")
        self.mode = mode
        azimuth = robot_of(robot).camera_azimuth
        self.viewer = LiveViewer(speed=1.0, fps=RENDER_FPS, azimuth=azimuth) if mode == "human" else None
        self.frames = FrameRenderer(width=width, height=height, azimuth=azimuth) if mode == "rgb_array" else None

    @property
    def recorder(self) -> Recorder | None:
        """What watches the simulation step by step: the viewer in human mode."""
        return self.viewer

    def render(self, sim: Simulation, caption: str, path: tuple[np.ndarray, bool] | None = None) -> np.ndarray | None:
        """A frame of `sim` (rgb_array), or the viewer updated (human); `path`: positions, and whether they collide."""
        if self.frames is not None:
            return self.frames.render(sim.model, sim.data, caption, path)
        if self.viewer is not None:
            self.viewer.show(sim.model, sim.data, caption, path)
        return None

    def close(self) -> None:
        if self.frames is not None:
            self.frames.close()
        if self.viewer is not None:
            self.viewer.close()

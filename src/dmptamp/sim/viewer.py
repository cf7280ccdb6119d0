"""What a person sees of a simulation while it runs: MuJoCo's interactive viewer, and single frames.

`LiveViewer` is a `simulation.Recorder` around MuJoCo's passive viewer
(`mujoco.viewer.launch_passive`): hand it to `Simulation(recorder=...)` (or `dmptamp run --viewer`)
and it shows every `1 / fps` s of simulated time in a window, the current action written top left,
at `speed` × real time (0: as fast as the simulation computes).  A new model (the next run, an
environment's reset) is loaded into the open window; a window the user closed stays closed and the
run goes on unseen.  A process shows one window at a time: a viewer that opens a window closes
another's, which opens again when next shown (two passive viewers at once crash MuJoCo's simulate UI).
`FrameRenderer` renders the same view offscreen, one frame at a time (Gymnasium's ``rgb_array``).
Both can draw a hand path into the scene (`draw_path`).

Display.  The viewer's window needs an X display (GLFW on GLX); `check_display` says in one line why
none is usable (`InputError`, exit code 2), before anything long starts.  Offscreen rendering stays
on EGL (``MUJOCO_GL=egl``, set by `dmptamp.sim`) in the same process: ``MUJOCO_GL`` only chooses the
context of `mujoco.Renderer`, while the viewer makes its own GLFW context, and the two live side by
side (tried with Mesa under Xvfb: frames from both, in one process).  Headless, run it under Xvfb:
``Xvfb :99 & DISPLAY=:99 dmptamp run --viewer``.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import mujoco
import numpy as np
from PIL import ImageFont

from dmptamp.errors import InputError
from dmptamp.sim.render import aim_at_table, offscreen_renderer, write_caption
from dmptamp.sim.simulation import Recorder

PATH_RGBA = {True: (0.85, 0.15, 0.1, 1.0), False: (0.1, 0.45, 0.95, 1.0)}   # a path that collides: red; else blue
PATH_SEGMENTS = 60   # capsules drawn along a path
_WINDOW: list[LiveViewer] = []   # the viewer whose window is open: one at a time (two crash MuJoCo's simulate UI)


def check_display() -> None:
    """`InputError` unless a window with an OpenGL context can be opened on this display.

    GLFW stays initialised afterwards, for the viewer: its simulate loop keeps GLFW's monitors across
    windows, and terminating GLFW between two viewers leaves it holding a stale one."""
    import glfw  # the viewer's own binding; importing it opens nothing

    errors: list[str] = []

    def record(code: int, text: object) -> None:
        errors.append(text.decode(errors="replace") if isinstance(text, bytes) else str(text))

    previous = glfw.set_error_callback(record)
    window = None
    try:
        if glfw.init():
            glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
            window = glfw.create_window(16, 16, "dmptamp", None, None)
            if window:
                glfw.destroy_window(window)
    finally:
        glfw.set_error_callback(previous)  # type: ignore[arg-type]  # None: GLFW's default handler again
    if not window:
        why = errors[-1] if errors else "GLFW could not open a window"
        raise InputError(f"MuJoCo's viewer needs a display ({why}); without one, start a virtual display "
                         "first: Xvfb :99 & export DISPLAY=:99")


def draw_path(scene: mujoco.MjvScene, path: np.ndarray, *, collides: bool, width: float = 0.003) -> None:
    """Add `path` ((n, 3) TCP positions) to `scene` as a chain of capsules: red if it collides, else blue."""
    points = np.asarray(path, float)[np.linspace(0, len(path) - 1, PATH_SEGMENTS + 1).round().astype(int)]
    rgba = np.array(PATH_RGBA[collides], dtype=np.float32)
    for a, b in zip(points[:-1], points[1:], strict=True):
        if scene.ngeom >= scene.maxgeom or np.allclose(a, b):
            continue
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, a, b)
        scene.ngeom += 1


class FrameRenderer:
    """Offscreen frames (height, width, 3 uint8) of a simulation, with the camera of the videos (`render`)."""

    def __init__(self, *, width: int = 640, height: int = 480, azimuth: float = 60.0) -> None:
        if width < 16 or height < 16:
            raise InputError(f"frames need at least 16 × 16 pixels, got {width}×{height}")
        self.width, self.height, self.azimuth = width, height, azimuth
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None
        self._camera = mujoco.MjvCamera()
        self._options = mujoco.MjvOption()
        self._options.sitegroup[:] = 0   # no sites (the TCP markers)
        self._font = ImageFont.load_default(size=18)

    def render(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str = "",
               path: tuple[np.ndarray, bool] | None = None) -> np.ndarray:
        """The scene now, `caption` written top left, and `path` (positions, whether it collides) drawn in."""
        if model is not self._model:
            self.close()
            self._renderer = offscreen_renderer(model, self.height, self.width)
            self._model = model
            aim_at_table(self._camera, model, self.azimuth)
        assert self._renderer is not None   # made just above for this model
        self._renderer.update_scene(data, self._camera, self._options)
        if path is not None:
            draw_path(self._renderer.scene, path[0], collides=path[1])
        frame: np.ndarray = self._renderer.render()
        return write_caption(frame, caption, self._font)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer, self._model = None, None


class LiveViewer:
    """MuJoCo's passive viewer as a `simulation.Recorder` (see the module docstring).

    `speed` is simulated seconds per wall-clock second (1: real time; 0: no waiting), `fps` how often
    (in simulated time) the window is updated, `azimuth` the camera's heading as in the videos."""

    def __init__(self, *, speed: float = 1.0, fps: float = 30.0, azimuth: float = 60.0) -> None:
        if not (math.isfinite(speed) and speed >= 0 and math.isfinite(fps) and fps > 0):
            raise InputError(f"the viewer needs a speed ≥ 0 and fps > 0, got speed {speed}, fps {fps}")
        check_display()
        self.speed, self.fps, self.azimuth = speed, fps, azimuth
        self.closed_by_user = False
        self._handle: Any = None   # mujoco.viewer.Handle (the module loads GLFW, so it is imported on first use)
        self._threads: list[threading.Thread] = []
        self._model: mujoco.MjModel | None = None
        self._next_time = 0.0
        self._clock = (0.0, 0.0)   # (wall, simulated) time the pace is counted from
        self._caption: str | None = None   # what the window shows (setting it waits for a frame: ~40 ms)

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        """Show the state if simulated time has reached the next frame time, then wait to keep the pace."""
        if self.closed_by_user or (model is self._model and data.time + 1e-9 < self._next_time):
            return
        self._next_time = data.time + 1.0 / self.fps
        if self._show(model, data, caption, None):
            self._pace(data.time)

    def show(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str = "",
             path: tuple[np.ndarray, bool] | None = None) -> None:
        """Show the state now, with `path` (positions, whether it collides) drawn in (Gymnasium's human mode)."""
        if not self.closed_by_user:
            self._show(model, data, caption, path)

    def close(self) -> None:
        """Close the window and wait for its thread (an X error ends a process whose window outlives it)."""
        if self._handle is not None:
            self._handle.close()
        for thread in self._threads:
            thread.join(timeout=10.0)
        self._handle, self._threads, self._model = None, [], None
        if self in _WINDOW:
            _WINDOW.remove(self)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _show(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str,
              path: tuple[np.ndarray, bool] | None) -> bool:
        if self._handle is not None and not self._handle.is_running():
            self.closed_by_user = True   # and the run goes on unseen
            self.close()
            return False
        if model is not self._model:
            self._open(model, data)
        with self._handle.lock():
            scene = self._handle.user_scn
            scene.ngeom = 0
            if path is not None:
                draw_path(scene, path[0], collides=path[1])
        if caption != self._caption:
            self._handle.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, caption, ""))
            self._caption = caption
        self._handle.sync()
        return True

    def _open(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Show `model` in this viewer's window: the open one loads it (as the viewer's own reload does, 4× faster
        than a new window), or a new window opens, closing any other viewer's."""
        # the handle's simulate UI (private in mujoco 4.0's viewer.py; without it, a new window each time)
        simulate = getattr(self._handle, "_get_sim", lambda: None)() if self._handle is not None else None
        if simulate is not None:
            simulate.load(model, data, "")
        else:
            import mujoco.viewer

            for viewer in [*_WINDOW, self]:
                viewer.close()
            before = set(threading.enumerate())
            self._handle = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
            self._threads = [t for t in threading.enumerate() if t not in before]
            _WINDOW.append(self)
        with self._handle.lock():
            aim_at_table(self._handle.cam, model, self.azimuth)
            self._handle.opt.sitegroup[:] = 0   # no sites (the TCP markers), as in the videos
        self._model, self._caption = model, None
        self._clock = (time.perf_counter(), float(data.time))

    def _pace(self, sim_time: float) -> None:
        """Wait until wall-clock time has caught up with `sim_time` / speed; a lag (planning) is not made up."""
        if self.speed == 0:
            return
        wall0, sim0 = self._clock
        ahead = (sim_time - sim0) / self.speed - (time.perf_counter() - wall0)
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -0.25:
            self._clock = (time.perf_counter(), sim_time)


class _Tee:
    def __init__(self, recorders: list[Recorder]) -> None:
        self.recorders = recorders

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        for recorder in self.recorders:
            recorder.capture(model, data, caption)


def tee(*recorders: Recorder | None) -> Recorder | None:
    """One recorder that hands every step to each of `recorders` (None where there is none)."""
    present = [r for r in recorders if r is not None]
    if len(present) <= 1:
        return present[0] if present else None
    return _Tee(present)

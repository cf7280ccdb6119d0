"""Offscreen rendering of a simulation to an MP4 file, the current action written on the frames.

Rendering is headless through EGL: `dmptamp.sim` sets ``MUJOCO_GL=egl`` before MuJoCo is first
imported (import `dmptamp.sim` before `mujoco` for it to take effect).  On Debian, EGL with
Mesa's software renderer needs ``apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1``.
Shadows and reflections are off: with them a frame costs 5–15 times more on a CPU.

`VideoRecorder` is a `simulation.Recorder`: hand it to `Simulation(recorder=...)` and it keeps the
state (joint positions and the caption) whenever simulated time passes the next frame time; `close`
renders the kept states into the MP4, with a progress bar on stderr.  Keeping states costs nothing
during the simulation, and the bar knows how many frames are coming.  The camera looks at the
table and at whatever stands fixed beside it (the Panda's base).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont
from tqdm import tqdm

from dmptamp.errors import InputError

FPS = 30   # frames per simulated second of a video (`run --video`, the demo's clips): read when a recorder is made


@dataclass(frozen=True)
class _Snapshot:
    model: mujoco.MjModel
    qpos: np.ndarray
    caption: str


class VideoRecorder:
    """Writes frames of the simulation at `fps` (simulated time) into an MP4 at `path`.

    `fps` defaults to `FPS`; `azimuth` is the camera's heading in degrees (MuJoCo's convention: 90 looks
    along +Y)."""

    def __init__(self, path: str | Path, *, fps: int | None = None, width: int = 640, height: int = 480,
                 azimuth: float = 60.0, progress: bool = True) -> None:
        fps = FPS if fps is None else fps
        if fps <= 0 or width < 16 or height < 16 or width % 16 or height % 16:
            raise InputError(f"video needs fps > 0 and a size in multiples of 16 pixels, got {fps}, {width}×{height}")
        self.path = Path(path)
        self.fps, self.width, self.height, self.azimuth, self.progress = fps, width, height, azimuth, progress
        self.frames = 0
        self.render_seconds = 0.0   # wall time spent rendering, for benchmarks
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None
        self._data: mujoco.MjData | None = None
        self._camera = mujoco.MjvCamera()
        self._options = mujoco.MjvOption()
        self._options.sitegroup[:] = 0   # no sites (the TCP markers)
        self._next_time = 0.0
        self._snapshots: list[_Snapshot] = []
        self._font = ImageFont.load_default(size=18)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(self.path, fps=fps, codec="libx264", quality=7, macro_block_size=16)

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        """Keep the state if simulated time has reached the next frame time (a renderer is made for
        the first state of each model, so that a missing GL back end shows at once)."""
        if data.time + 1e-9 < self._next_time:
            return
        if model is not self._model:
            self._attach(model)
        self._next_time = data.time + 1.0 / self.fps
        self._snapshots.append(_Snapshot(model, data.qpos.copy(), caption))

    def close(self) -> None:
        """Render every kept state into the video and finish the file."""
        try:
            with tqdm(total=len(self._snapshots), desc="rendering the video", unit="frame", file=sys.stderr,
                      leave=False, disable=None if self.progress else True) as bar:
                for snapshot in self._snapshots:
                    self._writer.append_data(self.render(snapshot.model, snapshot.qpos, snapshot.caption))
                    self.frames += 1
                    bar.update()
        finally:
            self._snapshots.clear()
            self._writer.close()
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None

    def render(self, model: mujoco.MjModel, qpos: np.ndarray, caption: str) -> np.ndarray:
        """The scene at joint positions `qpos` as an (height, width, 3) uint8 image, `caption` written top left."""
        if model is not self._model:
            self._attach(model)
        assert self._renderer is not None and self._data is not None  # set by _attach
        start = time.perf_counter()
        self._data.qpos[:] = qpos
        mujoco.mj_forward(model, self._data)
        self._renderer.update_scene(self._data, self._camera, self._options)
        image: np.ndarray = self._renderer.render()
        self.render_seconds += time.perf_counter() - start
        return write_caption(image, caption, self._font)

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _attach(self, model: mujoco.MjModel) -> None:
        """A renderer for a (new) model, and a camera on its fixed geometry: the table and what stands beside it."""
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = offscreen_renderer(model, self.height, self.width)
        self._model, self._data = model, mujoco.MjData(model)
        aim_at_table(self._camera, model, self.azimuth)


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """An EGL renderer of `model` with shadows and reflections off; `InputError` when EGL is missing."""
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # the GL back end raises several types when EGL is missing
        raise InputError(f"offscreen rendering is unavailable ({type(exc).__name__}: {exc}). MuJoCo picks its "
                         "GL back end when first imported: import dmptamp.sim before mujoco (or set "
                         "MUJOCO_GL=egl), and install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1") from None
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer


def aim_at_table(camera: mujoco.MjvCamera, model: mujoco.MjModel, azimuth: float) -> None:
    """Point `camera` at the model's fixed geometry: the table and what stands beside it (the Panda's base)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    # the world's geoms and those of bodies welded to it (an arm's base link)
    fixed = [g for g in range(model.ngeom) if model.body_weldid[model.geom_bodyid[g]] == 0
             and model.body_mocapid[model.geom_bodyid[g]] < 0 and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
    reach = [model.geom_size[g, :2] if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and model.geom_bodyid[g] == 0
             else model.geom_size[g, [0, 0]] if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
             else model.geom_rbound[g, None].repeat(2)
             for g in fixed]   # half sizes in X and Y: a box's, a cylinder's radius, a bounding sphere's
    lo = np.min([data.geom_xpos[g, :2] - r for g, r in zip(fixed, reach, strict=True)], axis=0)
    hi = np.max([data.geom_xpos[g, :2] + r for g, r in zip(fixed, reach, strict=True)], axis=0)
    half = (hi - lo) / 2
    # a robot standing beside the table (the Panda's base) widens the view, and the arm rises above it
    beside = float(np.max(half - model.geom("table").size[:2]))
    camera.lookat[:] = [*(lo + hi) / 2, 0.05 + 1.1 * beside]
    camera.distance = 1.3 * float(np.hypot(*half)) + 0.3 + 2.7 * beside
    camera.azimuth = azimuth
    camera.elevation = -35.0 + 27 * beside


def write_caption(image: np.ndarray, caption: str, font: ImageFont.FreeTypeFont | ImageFont.ImageFont) -> np.ndarray:
    """`image` with `caption` in white on a black band along its top (unchanged when `caption` is empty)."""
    if not caption:
        return image
    canvas = Image.fromarray(image)
    draw = ImageDraw.Draw(canvas)
    draw.rectangle((0, 0, image.shape[1], 30), fill=(0, 0, 0))
    draw.text((10, 5), caption, fill=(255, 255, 255), font=font)
    return np.asarray(canvas)

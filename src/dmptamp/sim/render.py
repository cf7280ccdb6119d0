"""Offscreen rendering of a simulation to an MP4 file, the current action written on the frames.

Rendering is headless through EGL: `dmptamp.sim` sets ``MUJOCO_GL=egl`` before MuJoCo is first
imported (import `dmptamp.sim` before `mujoco` for it to take effect).  On Debian, EGL with
Mesa's software renderer needs ``apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1``.
Shadows and reflections are off: with them a frame costs 5–15 times more on a CPU.

`VideoRecorder` is a `simulation.Recorder`: hand it to `Simulation(recorder=...)` and it grabs a
frame whenever simulated time passes the next frame time.
"""

from __future__ import annotations

import time
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from dmptamp.errors import InputError


class VideoRecorder:
    """Writes frames of the simulation at `fps` (simulated time) into an MP4 at `path`."""

    def __init__(self, path: str | Path, fps: int = 30, width: int = 640, height: int = 480) -> None:
        if fps <= 0 or width < 16 or height < 16 or width % 16 or height % 16:
            raise InputError(f"video needs fps > 0 and a size in multiples of 16 pixels, got {fps}, {width}×{height}")
        self.path = Path(path)
        self.fps, self.width, self.height = fps, width, height
        self.frames = 0
        self.render_seconds = 0.0   # wall time spent rendering, for benchmarks
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None
        self._camera = mujoco.MjvCamera()
        self._next_time = 0.0
        self._font = ImageFont.load_default(size=18)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(self.path, fps=fps, codec="libx264", quality=7, macro_block_size=16)

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        """Add a frame if simulated time has reached the next frame time."""
        if model is not self._model:
            self._attach(model)
        if data.time + 1e-9 < self._next_time:
            return
        self._next_time = data.time + 1.0 / self.fps
        self._writer.append_data(self._frame(data, caption))
        self.frames += 1

    def _frame(self, data: mujoco.MjData, caption: str) -> np.ndarray:
        """The current view as an (height, width, 3) uint8 image, `caption` written top left."""
        start = time.perf_counter()
        renderer = self._renderer
        assert renderer is not None  # set by capture()
        renderer.update_scene(data, self._camera)
        image = renderer.render()
        self.render_seconds += time.perf_counter() - start
        if caption:
            canvas = Image.fromarray(image)
            draw = ImageDraw.Draw(canvas)
            draw.rectangle((0, 0, self.width, 30), fill=(0, 0, 0))
            draw.text((10, 5), caption, fill=(255, 255, 255), font=self._font)
            image = np.asarray(canvas)
        return image

    def close(self) -> None:
        self._writer.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _attach(self, model: mujoco.MjModel) -> None:
        """A renderer for a (new) model, and a camera looking at its table from the front."""
        if self._renderer is not None:
            self._renderer.close()
        try:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as exc:  # the GL back end raises several types when EGL is missing
            raise InputError(f"offscreen rendering is unavailable ({type(exc).__name__}: {exc}). MuJoCo picks its "
                             "GL back end when first imported: import dmptamp.sim before mujoco (or set "
                             "MUJOCO_GL=egl), and install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1") from None
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._model = model
        table = model.geom("table")
        half = table.size[:2]
        self._camera.lookat[:] = [table.pos[0], table.pos[1], 0.05]
        self._camera.distance = 1.3 * float(np.hypot(*half)) + 0.3
        self._camera.azimuth = 60.0
        self._camera.elevation = -35.0

"""Offscreen MP4 rendering (skipped where no EGL/OpenGL is available, failed under CI: `tests/needs.py`)."""

import subprocess

import imageio_ffmpeg
import numpy as np
import pytest

from dmptamp.control.execution import PickPlace
from dmptamp.errors import InputError
from dmptamp.sim import Simulation, trapezoid_pickplace
from dmptamp.sim.render import VideoRecorder
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.world.grid import Layout, random_task
from needs import missing


def decode(path, height, width):
    """All frames of a video as an (n, height, width, 3) array, decoded by the ffmpeg that wrote it."""
    raw = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(-1, height, width, 3)


def test_an_action_is_rendered_to_mp4_with_its_caption(tmp_path):
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(2))
    path = tmp_path / "run.mp4"
    recorder = VideoRecorder(path, fps=20, width=320, height=240)
    try:
        sim = Simulation(layout, state, recorder=recorder)
    except InputError as exc:
        recorder.close()
        missing("EGL (offscreen rendering)", str(exc))
    cube, source = next((c, cell) for cell, c in state.items() if c is not None)
    free = next(cell for cell, c in state.items() if c is None)
    pick, place = trapezoid_pickplace(sim.tcp, sim.grasp_pose(source), sim.grasp_pose(free), 0.04, 0.02)
    report = sim.execute_pickplace(PickPlace(pick, place, cube, source, free))
    recorder.close()
    assert report.success
    frames = decode(path, 240, 320)
    expected = round((report.sim_time + 0.1) * 20)     # the action plus the settling after reset
    assert abs(len(frames) - expected) <= 2 and recorder.frames == len(frames)
    assert frames.shape[1:] == (240, 320, 3)
    band, scene = frames[-1, :28].astype(float), frames[-1, 40:].astype(float)
    assert band.mean() < 40 and band.max() > 200    # white caption text on black
    assert scene.std() > 10                           # a scene, not a blank frame


def test_video_sizes_must_suit_the_encoder(tmp_path):
    with pytest.raises(InputError):
        VideoRecorder(tmp_path / "x.mp4", width=330, height=240)


def test_panda_frames_are_rendered_with_the_arm_in_view(tmp_path):
    layout = Layout()
    state, _ = random_task(layout.grid, 8, np.random.default_rng(2))
    path = tmp_path / "panda.mp4"
    recorder = VideoRecorder(path, fps=10, width=320, height=240, azimuth=125.0)
    try:
        sim = Simulation(layout, state, settings=sim_settings(hand_spec("panda"), layout.cube), recorder=recorder)
    except InputError as exc:
        recorder.close()
        missing("EGL (offscreen rendering)", str(exc))
    sim.hold(0.2, "waiting")
    recorder.close()
    frames = decode(path, 240, 320)
    assert len(frames) == recorder.frames == 3          # 0.1 s settling after reset + 0.2 s at 10 fps
    scene = frames[:, 40:].astype(float)
    assert scene.std(axis=(1, 2, 3)).min() > 10         # not blank
    light = (scene.min(axis=3) > 170).mean(axis=(1, 2))  # the arm's white links
    assert light.min() > 0.02

import os

import pytest

# Before any test module imports MuJoCo, which picks its GL back end on import (dmptamp.sim sets the
# same, but a test that imports mujoco first would get GLFW, which needs a display).
os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_configure(config):
    from dmptamp.threads import single_blas_thread

    single_blas_thread()  # as the CLI does: small matrices, and 2 shared cores


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path_factory, monkeypatch):
    """Every test gets its own policy cache, so no test sees a user's trained policy."""
    monkeypatch.setenv("DMPTAMP_CACHE", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture(scope="session")
def reduced_policy():
    """A policy trained on 2 instead of 10 optimizations per steepness (a few seconds), shared by the session."""
    import dataclasses

    from dmptamp.config import Config
    from dmptamp.experiments.training import train

    cfg = Config()
    return train(dataclasses.replace(cfg, shaping=dataclasses.replace(cfg.shaping, repeats=2)), seed=0,
                 precision_samples=50).policy


@pytest.fixture
def few_frames(monkeypatch):
    """Videos at 5 frames per simulated second instead of `render.FPS` (30): a clip's frames are most of a
    demo test's time, and what it checks (a clip written, embedded, of a run that completed) stays."""
    from dmptamp.sim import render

    monkeypatch.setattr(render, "FPS", 5)

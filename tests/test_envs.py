"""The Gymnasium environments (issue 15): registered by `import dmptamp` without MuJoCo; `check_env` on
both with both robots; Rearrange-v0's steps, refusals, plan and reward; Shape-v0's cost (eq. 2.7–2.11),
collision check and the thesis' policy as reference agent; frames offscreen; and MuJoCo's viewer in a
real window under Xvfb (`dmptamp run --viewer` and render_mode="human"), a screenshot of it not blank."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import time
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from PIL import Image

from dmptamp.config import Config
from dmptamp.envs.agents import PlannerAgent, RandomAgent, ThesisPolicyAgent, run_episode
from dmptamp.envs.rearrange import RearrangeEnv, quaternion
from dmptamp.envs.shape import ShapeEnv, collision_depth
from dmptamp.envs.stack import StackEnv
from dmptamp.errors import InputError
from dmptamp.motion.dmp import DMP, Z
from dmptamp.motion.shaping import ObservationPoints, Shaping, pair_for_steepness
from needs import missing

ROOT = Path(__file__).resolve().parents[1]
SWAP = ROOT / "examples" / "swap.toml"
ENVS = ("dmptamp/Rearrange-v0", "dmptamp/Shape-v0", "dmptamp/Stack-v0")


@pytest.fixture(scope="module")
def policy_path(tmp_path_factory, reduced_policy) -> Path:
    return reduced_policy.save(tmp_path_factory.mktemp("policy") / "policy.npz")


def python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    """`code` in a fresh interpreter, with the environment variables `env` added (an empty value removes one)."""
    variables = {**os.environ, **env}
    variables = {k: v for k, v in variables.items() if v}
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=variables, capture_output=True, text=True,
                          timeout=120)


# -- registration and Gymnasium's checker -----------------------------------------------------------


def test_import_dmptamp_registers_the_environments_and_loads_no_simulator():
    done = python("import sys, gymnasium, dmptamp\n"
                  "ids = ('dmptamp/Rearrange-v0', 'dmptamp/Shape-v0', 'dmptamp/Stack-v0')\n"
                  "specs = [gymnasium.spec(i) for i in ids]\n"
                  "assert all(isinstance(s.entry_point, str) for s in specs)\n"
                  "loaded = [m for m in sys.modules if m.split('.')[0] in ('mujoco', 'mink')\n"
                  "          or m.startswith(('dmptamp.sim', 'dmptamp.envs.'))]\n"
                  "import importlib; importlib.reload(dmptamp)   # a second registration changes nothing\n"
                  "print([s.entry_point for s in specs], loaded)")
    assert done.returncode == 0 and "Overriding" not in done.stderr, done.stderr
    assert done.stdout.strip() == ("['dmptamp.envs.rearrange:RearrangeEnv', 'dmptamp.envs.shape:ShapeEnv', "
                                   "'dmptamp.envs.stack:StackEnv'] []")


@pytest.mark.parametrize("robot", ["gripper", "panda"])
@pytest.mark.parametrize("env_id", ENVS)
def test_check_env_passes_without_a_warning(env_id, robot, reduced_policy):
    """Gymnasium's own checker (render modes apart: rgb_array below, human under Xvfb at the end)."""
    env = gymnasium.make(env_id, robot=robot, policy=reduced_policy)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ENVS)
def test_rgb_array_frames_show_the_scene(env_id, reduced_policy):
    env = gymnasium.make(env_id, policy=reduced_policy, render_mode="rgb_array", width=320, height=240)
    observation, info = env.reset(seed=2)
    try:
        first = env.render()
    except InputError as exc:
        missing("EGL (offscreen rendering)", str(exc))
    action = info["plan"][0] if "plan" in info else ThesisPolicyAgent(reduced_policy).act(observation, info)
    env.step(action)
    after = env.render()
    env.close()
    assert first.shape == after.shape == (240, 320, 3) and first.dtype == np.uint8
    assert after[40:].std() > 10 and not np.array_equal(first, after)   # a scene, and it changed
    assert after[:28].mean() < 60 and after[:28].max() > 200            # the caption, white on black


def test_the_keywords_of_the_command_line_options(reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", robot="panda", pitch=(0.12, 0.16), rows=2, cols=3, cubes=3,
                         policy=reduced_policy)
    grid = env.unwrapped.layout.grid
    assert (grid.v_x, grid.v_y, grid.n_cells, env.unwrapped.hand.name) == (0.12, 0.16, 6, "panda")
    assert env.observation_space["observation"].shape == (7 * 3 + 3,) and env.action_space.nvec.tolist() == [6, 6]
    for bad, match in [({"pitch": (0.1,)}, "pitch is the cell spacing"), ({"pitch": "wide"}, "pitch is"),
                       ({"robot": "ur5"}, "unknown robot 'ur5'"), ({"cubes": 9}, "holds 1 to 8 cubes"),
                       ({"render_mode": "ansi"}, "unknown render_mode"), ({"pitch": (0.03, 0.15)}, "do not fit"),
                       ({"planner": "bfs"}, "unknown planner 'bfs'")]:
        with pytest.raises(InputError, match=match):
            RearrangeEnv(policy=reduced_policy, **bad)
    with pytest.raises(InputError, match="'theta' .* or 'situation'"):
        gymnasium.make("dmptamp/Shape-v0", action="velocity")


# -- Rearrange-v0 ---------------------------------------------------------------------------------


def test_a_large_grid_is_refused_and_a_large_one_plans_fast_and_in_time(reduced_policy):
    """20×20 was accepted and Fast Downward ran for minutes, 6×6 did not return from reset in 40 s (issue 25):
    grids hold at most 100 cells, beyond 3×3 the default planner is satisficing, and every plan has a limit."""
    with pytest.raises(InputError, match="the planners handle at most 100"):
        RearrangeEnv(policy=reduced_policy, rows=20, cols=20)
    for limit in (0.0, 2e6):   # 2e6: past the planner's bound, every plan was refused and info["plan"] empty
        with pytest.raises(InputError, match="plan_time_limit"):
            RearrangeEnv(policy=reduced_policy, plan_time_limit=limit)
    with pytest.raises(InputError, match="plan_time_limit must be positive seconds up to 1,000,000"):
        StackEnv(plan_time_limit=2e6)
    assert RearrangeEnv(policy=reduced_policy).planner == "fd"
    env = RearrangeEnv(policy=reduced_policy, rows=6, cols=6, pitch=(0.10, 0.15))
    assert env.planner == "fd-lama"
    started = time.perf_counter()
    _, info = env.reset(seed=1)
    assert time.perf_counter() - started < 20 and len(info["plan"]) >= 30
    env.close()


def test_a_step_after_termination_earns_nothing(reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy)
    episode = run_episode(env, PlannerAgent(env.action_space), seed=3)
    assert episode.success
    observation, reward, terminated, truncated, info = env.step(np.array([0, 1]))
    assert (reward, terminated, truncated) == (0.0, True, False) and "call reset()" in info["failure"]
    assert info["is_success"] and info["steps"] == episode.steps   # nothing happened
    env.close()



def test_reset_with_a_seed_is_deterministic(reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy)
    (a, info_a), (b, _), (c, _) = env.reset(seed=7), env.reset(seed=7), env.reset(seed=8)
    assert all(np.array_equal(a[k], b[k]) for k in a) and not np.array_equal(a["desired_goal"], c["desired_goal"])
    assert sorted(a["achieved_goal"]) == sorted(a["desired_goal"]) == list(range(9))   # 8 cubes and air
    assert info_a["is_success"] is False and info_a["failure"] is None and info_a["steps"] == 0


def test_following_fast_downward_reaches_the_goal_in_the_simulator(reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy)
    _, info = env.reset(seed=3)
    planned = len(info["plan"])
    episode = run_episode(env, PlannerAgent(env.action_space), seed=3)
    assert episode.success and episode.info["plan"] == [] and episode.info["failure"] is None
    assert episode.steps == planned and episode.reward == -planned + 10.0    # every pickplace worked first time
    observation = env.unwrapped._observation(env.unwrapped._sim.observe())
    assert np.array_equal(observation["achieved_goal"], observation["desired_goal"])
    cubes = observation["observation"][:-3].reshape(-1, 7)
    assert np.allclose(cubes[:, 2], 0.02, atol=0.002) and np.allclose(np.abs(cubes[:, 3]), 1.0, atol=0.01)


@pytest.mark.parametrize("action, failure", [
    ((8, 0), "refused: cell19 holds no cube"),            # seed 3: cell19 is the free cell
    ((0, 1), "refused: cell12 is not free, cube4 is on it"),
    ((0, 0), "refused: cube2 is on cell11 already"),
    ((9, 0), "refused: cell indices lie in 0 … 8, got (9, 0)"),
    ((-1, 0), "refused: cell indices lie in 0 … 8"),
    ((0.5, 1.0), "refused: an action is two cell indices"),
    (np.array([[0, 1]]), "refused: an action is two cell indices"),
    ("cell11 cell19", "refused: an action is two cell indices"),
    (None, "refused: an action is two cell indices"),
])
def test_an_action_that_cannot_be_carried_out_is_refused_without_simulating(action, failure, reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy, max_steps=2).unwrapped
    before, info = env.reset(seed=3)
    assert env._sim.observe().state["cell19"] is None and env._sim.observe().state["cell11"] == "cube2"
    clock = env._sim.data.time
    after, reward, terminated, truncated, info = env.step(action)
    assert info["failure"].startswith(failure) and not info["executed"] and env._sim.data.time == clock
    assert reward == -1.0 and not terminated and not truncated and info["plan"]
    assert all(np.array_equal(before[k], after[k]) for k in before)
    *_, truncated, info = env.step(action)
    assert truncated and info["steps"] == 2                       # max_steps = 2


def test_compute_reward_gives_the_step_rewards_from_the_goals(reduced_policy):
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy, goal_bonus=5.0).unwrapped
    observation, _ = env.reset(seed=1)
    goals = np.stack([observation["achieved_goal"], observation["desired_goal"]])
    rewards = env.compute_reward(goals, np.stack([observation["desired_goal"]] * 2), {})
    assert rewards.tolist() == [-1.0, 4.0]


def test_a_cube_lying_on_no_cell_is_addressed_through_the_free_cell_nearest_to_it(reduced_policy):
    """Someone pushes a cube off its cell: the plan puts it back first, through the nearest free cell."""
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=reduced_policy, rows=2, cols=3, cubes=2).unwrapped
    env.reset(seed=4)
    sim, state = env._sim, env._sim.observe().state
    cube, cell = next((c, cell) for cell, c in state.items() if c is not None)
    free = [c for c in env.cells if state[c] is None and c != cell]
    target = min(free, key=lambda c: float(np.linalg.norm(env.layout.xy(c) - env.layout.xy(cell))))
    xy = env.layout.xy(target) + 0.035 * np.sign(env.layout.xy(cell) - env.layout.xy(target))
    assert sim.set_cube_down(cube, xy, clearance=0.002, settle=0.2)
    observation = sim.observe()
    assert observation.elsewhere == (cube,)
    *_, info = env.step((-5, 0))   # a refused step: the info of the world as it is
    nearest = min([c for c in env.cells if observation.state[c] is None],
                  key=lambda c: float(np.linalg.norm(env.layout.xy(c) - xy)))
    assert info["plan"][0].tolist() == [env.cells.index(nearest)] * 2
    *_, info = env.step(info["plan"][0])
    assert info["action"] == f"pickplace off-cell {nearest} {cube}" and info["failure"] is None
    assert env._sim.observe().elsewhere == () and env._sim.observe().state[nearest] == cube


def test_quaternions_of_the_cube_poses():
    half = np.sqrt(0.5)
    for rot, q in [(np.eye(3), [1, 0, 0, 0]), (np.diag([1.0, -1, -1]), [0, 1, 0, 0]),
                   (np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]), [half, 0, 0, half]),
                   (np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]), [half, 0, half, 0])]:
        assert np.allclose(quaternion(rot), q)


# -- Shape-v0 -------------------------------------------------------------------------------------


def test_the_thesis_policy_shapes_every_move_collision_free_and_beats_random_theta(reduced_policy):
    env = gymnasium.make("dmptamp/Shape-v0", policy=reduced_policy)
    thesis = [run_episode(env, ThesisPolicyAgent(reduced_policy), seed) for seed in range(60)]
    random = [run_episode(env, RandomAgent(env.action_space, seed=seed), seed) for seed in range(60)]
    assert all(e.steps == 1 and e.success and not e.info["collision"] for e in thesis)
    assert {e.info["kind"] for e in thesis} == {"pick", "place"}
    assert sum(e.info["collision"] for e in random) > 40 and not any(e.success for e in random)
    assert max(-e.reward for e in thesis) < min(-e.reward for e in random)


def test_the_reward_is_the_shaping_cost_of_eq_2_11_capped_at_the_asked_height(reduced_policy):
    env = ShapeEnv(policy=reduced_policy)
    observation, _ = env.reset(seed=5)
    move, cfg = env.move, Config()
    dmp = DMP(cfg.dmp)
    points = ObservationPoints.for_pair(pair_for_steepness(move.r_L, cfg.shaping.n_borders), cfg.shaping.n_borders,
                                        cfg.dmp.demo_length)
    shaping = Shaping(dmp, cfg.shaping, points.x[None], np.array([Z, Z]), np.ones((1, 2)))
    demo = dmp.theta_demo                                   # the straight demonstration: H ≈ 0, below the cap
    expected = float(shaping.cost(demo[None, None], np.array([0]))[0, 0])
    info = env.evaluate(demo)
    assert info["shaping_cost"] == pytest.approx(expected, abs=1e-12)
    high = env.evaluate(reduced_policy.theta(min(move.r_c + 0.4, 1.0), move.r_L))   # higher than asked: capped
    assert high["r_c"] > move.r_c and high["shaping_cost"] >= -move.r_c * cfg.dmp.demo_length - 1e-12
    assert env.step(demo)[1] == pytest.approx(-info["cost"])


def test_a_straight_path_through_a_block_collides_and_pays_the_penalty(reduced_policy):
    env = ShapeEnv(policy=reduced_policy, collision_penalty=2.5)
    seed = next(s for s in range(200) if env.reset(seed=s)[0]["situation"][0] > 0.3)
    info = env.evaluate(env.dmp.theta_demo)
    assert info["collision"] and info["depth"] > 0.01 and info["cost"] == pytest.approx(info["shaping_cost"] + 2.5)
    assert np.abs(env.reset(seed=seed)[0]["profile"]).max() > 0
    lifted = env.move.start + np.array([0.0, 0.0, 1.0])      # a metre above everything: free
    assert collision_depth(np.array([lifted, lifted]), env.move.parts, env.move.blocks) == 0.0


def test_the_situation_action_goes_through_the_policy(reduced_policy):
    by_theta, by_situation = ShapeEnv(policy=reduced_policy), ShapeEnv(policy=reduced_policy, action="situation")
    observation, _ = by_theta.reset(seed=11)
    by_situation.reset(seed=11)
    r_c, r_L = observation["situation"]
    theta = reduced_policy.theta(r_c, r_L)
    assert by_situation.step(np.array([r_c, r_L + 0.03]))[1] == by_theta.step(theta)[1]   # r_L to the nearest trained
    assert by_situation.action_space.shape == (2,) and by_theta.action_space.shape == (10, 3)
    assert by_theta.action_space.contains(theta)
    with pytest.raises(InputError, match="finite array of shape \\(2,\\), got 1 value\\(s\\) that are NaN"):
        by_situation.step(np.array([0.5, np.nan]))


# -- MuJoCo's viewer --------------------------------------------------------------------------------


def test_without_a_display_the_viewer_is_refused_in_one_line(policy_path):
    code = ("import sys, gymnasium, dmptamp\n"
            "from dmptamp.cli import main\n"
            f"codes = [main(['run', '--task', {str(SWAP)!r}, '--policy', {str(policy_path)!r}, '--viewer']),\n"
            "         main(['demo', '--viewer', '--out', '/nonexistent/demo'])]\n"
            "try:\n"
            "    gymnasium.make('dmptamp/Shape-v0', render_mode='human')\n"
            "except dmptamp.InputError as exc:\n"
            "    print(codes, exc)\n")
    done = python(code, DISPLAY="", WAYLAND_DISPLAY="")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("[2, 2] MuJoCo's viewer needs a display (X11: The DISPLAY environment variable is "
                                  "missing); without one, start a virtual display first: Xvfb :99 & export DISPLAY=:99")
    lines = done.stderr.splitlines()
    assert len(lines) == 2 and all(line.startswith("dmptamp: error: MuJoCo's viewer needs a display") for line in lines)


@pytest.fixture(scope="module")
def xvfb(tmp_path_factory):
    """A virtual X display (Debian's xvfb) whose screen Xvfb keeps in a file (-fbdir, XWD format)."""
    if shutil.which("Xvfb") is None:
        missing("Xvfb (Debian's xvfb)", "not on PATH")
    folder = tmp_path_factory.mktemp("xvfb")
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "800x600x24", "-fbdir", str(folder),
                               "-nolisten", "tcp"], pass_fds=(write,), stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        missing("a working Xvfb", "it did not report a display")
    yield f":{number}", folder / "Xvfb_screen0"
    server.terminate()
    server.wait(timeout=10)


def screenshot(screen: Path) -> np.ndarray:
    """The X screen as an (height, width, 3) RGB image, from the XWD file of Xvfb -fbdir (32-bit TrueColor)."""
    raw = screen.read_bytes()
    header = struct.unpack(">25I", raw[:100])
    size, width, height, bits, line, colours = header[0], header[4], header[5], header[11], header[12], header[19]
    assert bits == 32 and header[7] == 0, "Xvfb's screen is 32-bit LSB first (B, G, R, X)"
    pixels = np.frombuffer(raw, np.uint8, count=height * line, offset=size + 12 * colours).reshape(height, line)
    return pixels[:, :4 * width].reshape(height, width, 4)[..., 2::-1].copy()


def shot_while_running(screen: Path, proc: subprocess.Popen[str], timeout: float = 60.0) -> np.ndarray | None:
    """A screenshot taken 1 s after the screen first showed something, while `proc` runs (None: nothing shown)."""
    end, shown = time.monotonic() + timeout, None
    while time.monotonic() < end and proc.poll() is None:
        shot = screenshot(screen)
        if shown is not None and time.monotonic() > shown + 1.0:
            return shot
        if shown is None and shot.std() > 20:
            shown = time.monotonic()
        time.sleep(0.05)
    return None


@pytest.mark.slow
def test_dmptamp_run_viewer_shows_the_run_in_a_window(xvfb, policy_path, tmp_path):
    display, screen = xvfb
    assert screenshot(screen).std() == 0                         # the empty screen: black
    env = {**os.environ, "DISPLAY": display}
    proc = subprocess.Popen([sys.executable, "-m", "dmptamp.cli", "run", "--task", str(SWAP), "--policy",
                             str(policy_path), "--viewer", "4"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    shot = shot_while_running(screen, proc)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "tasks completed" in out, err
    assert shot is not None, "the viewer never showed a frame"
    Image.fromarray(shot).save(tmp_path / "viewer.png")
    colours = len(np.unique(shot.reshape(-1, 3), axis=0))   # 500 ± 20 measured: shading, the sky's gradient
    assert colours > 200 and shot[shot.shape[0] // 4: shot.shape[0] * 3 // 4].std() > 20   # a rendered scene
    assert screenshot(screen).std() == 0                         # and the window closed after the run


@pytest.mark.slow
def test_human_render_mode_passes_check_env_in_a_window(xvfb, policy_path):
    """The full `check_env`, which makes each environment in both render modes and renders it; then, with the
    viewer's window open (GLFW), an offscreen frame in the same process (EGL)."""
    display, screen = xvfb
    code = ("import warnings, gymnasium, dmptamp\n"
            "from gymnasium.utils.env_checker import check_env\n"
            "warnings.simplefilter('error')\n"
            f"policy = dmptamp.load_policy({str(policy_path)!r})\n"
            "for env_id in ('dmptamp/Rearrange-v0', 'dmptamp/Shape-v0'):\n"
            "    env = gymnasium.make(env_id, policy=policy, render_mode='human')\n"
            "    check_env(env.unwrapped)\n"
            "    env.close()\n"
            "human = gymnasium.make('dmptamp/Rearrange-v0', policy=policy, render_mode='human')\n"
            "human.reset(seed=1)\n"
            "frames = gymnasium.make('dmptamp/Shape-v0', policy=policy, render_mode='rgb_array')\n"
            "frames.reset(seed=1)\n"
            "frame = frames.render()\n"
            "print('checked', frame.shape, frame.std() > 10, human.unwrapped._screen.viewer._handle.is_running())\n"
            "human.close()\n")
    done = python(code, DISPLAY=display)
    assert done.returncode == 0 and done.stdout.strip() == "checked (480, 640, 3) True True", done.stderr


def test_tee_hands_each_step_to_every_recorder():
    from dmptamp.sim.viewer import tee

    class Keep:
        def __init__(self):
            self.seen = []

        def capture(self, model, data, caption):
            self.seen.append(caption)

    a, b = Keep(), Keep()
    assert tee(None, None) is None and tee(None, a) is a
    tee(a, None, b).capture(None, None, "step 1")
    assert a.seen == b.seen == ["step 1"]


# -- Stack-v0: towers ------------------------------------------------------------------------------------

TOWER = Path(__file__).resolve().parents[1] / "examples" / "tower.toml"


def test_following_fast_downward_builds_the_tower_in_the_simulator(reduced_policy):
    env = gymnasium.make("dmptamp/Stack-v0", task=str(TOWER), policy=reduced_policy)
    observation, info = env.reset(seed=0)
    assert len(info["plan"]) == 6 and list(observation["desired_goal"]).count(0) == 1   # f is free
    total, steps = 0.0, 0
    while True:
        observation, reward, terminated, truncated, info = env.step(info["plan"][0])
        total, steps = total + float(reward), steps + 1
        assert info["executed"] and info["failure"] is None and not info["collision"]
        if terminated or truncated:
            break
    assert info["is_success"] and steps == 6 and total == -6 + 10
    assert env.unwrapped.compute_reward(observation["achieved_goal"], observation["desired_goal"]) == 9.0
    _, reward, terminated, _, info = env.step(np.array([0, 0]))
    assert reward == 0.0 and terminated and "reset" in info["failure"]   # after the goal: nothing more


@pytest.mark.parametrize("action, failure", [
    (np.array([0, 1]), "a is not clear"), (np.array([5, 5 + 3]), "cannot go onto itself"),
    (np.array([5, 3 + 4]), "e is not clear"), (np.array([9, 0]), "indices lie in"), ("up", "an action is"),
])
def test_a_tower_move_that_cannot_be_made_is_refused_without_simulating(action, failure, reduced_policy):
    env = gymnasium.make("dmptamp/Stack-v0", task=str(TOWER), policy=reduced_policy)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(action)
    assert reward == -1.0 and not terminated and not info["executed"] and failure in info["failure"], info


def test_random_towers_come_from_the_seed_and_bad_keywords_are_one_line(reduced_policy):
    env = gymnasium.make("dmptamp/Stack-v0", places=3, blocks=4, policy=reduced_policy)
    first, _ = env.reset(seed=4)
    again, _ = env.reset(seed=4)
    assert np.array_equal(first["desired_goal"], again["desired_goal"])
    assert np.array_equal(first["achieved_goal"], again["achieved_goal"])
    for keywords, words in (({"planner": "pyperplan"}, "fd or fd-lama"), ({"places": 1}, "2 to 16 places"),
                            ({"task": str(TOWER.parent / "swap.toml")}, "grid task")):
        with pytest.raises(InputError, match=words):
            gymnasium.make("dmptamp/Stack-v0", policy=reduced_policy, **keywords)

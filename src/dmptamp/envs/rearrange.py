"""``dmptamp/Rearrange-v0``: the task level of the thesis (§3.4) as a Gymnasium environment.

An episode is one random task of §3.4 (`world.grid.random_task`: `cubes` cubes on a rows × cols
grid, initial and goal arrangements differing), drawn from the seed of `reset`.  One step is one
``pickplace`` (source cell, target cell): the cube on the source cell is grounded into pick and place
paths by the library (`grounding.Grounder`: obstacles → policy → DMP) and carried in MuJoCo by
friction (`sim.Simulation.execute_pickplace`), with the floating gripper or the Panda (`robot`).

Spaces (cells are numbered 0 … rows·cols − 1 row-major: index i is ``cell1{i+1}``; cube k is ``cubek``)::

    action         MultiDiscrete([cells, cells])  (source cell, target cell)
    observation    Dict, after gymnasium-robotics' goal environments:
      observation    Box (7·cubes + 3,) float64: each cube's centre (x, y, z, m) and orientation
                     (quaternion w, x, y, z with w ≥ 0) in cube order, then the hand's TCP (x, y, z)
      achieved_goal  MultiDiscrete([cubes + 1] · cells): each cell's content now, 0 air, k cubek
      desired_goal   the same for the goal arrangement

Reward −1 per step, plus `goal_bonus` (10) on the step that reaches the goal (`compute_reward`, as
in gymnasium-robotics, gives it from achieved and desired goal).  `terminated` when the goal is
reached, or can no longer be reached (a cube tipped over or off the table, or the simulation became
unstable); `truncated` after `max_steps` (50) steps.  An action that cannot be carried out is
refused without simulating and costs its −1 like any other step; one that fails in the simulator
(a slipped grasp, a collision) leaves the world as it is.  Neither raises.

`info`: ``is_success`` (every cube on its goal cell); ``failure`` (why the action was refused or
failed, None if it succeeded); ``action`` (the ``pickplace`` it was, in the thesis' notation, None
when it named no cube); ``executed`` (the simulator ran it); ``collision`` (the hand or the carried
cube touched what it must not); ``steps``; and ``plan``: what Fast Downward would do from the state
observed now, a list of actions of this action space, each ready for `step` (empty at the goal or
when no plan exists).  A cube lying on no cell (after a slipped grasp) is addressed through the free
cell nearest to it: ``(that cell, target)`` picks it from where it lies, and a plan starts by putting
it back there, as the online loop of `tamp` does.

Keywords of `gymnasium.make`: ``rows``, ``cols``, ``cubes`` (default: all cells but one), ``robot``
(as ``--robot``: "gripper", "panda" or a built-in arm), ``pitch`` (v_X, v_Y) in m (``--pitch``; Table 3.2's 0.10, 0.15),
``policy`` (a `Policy`, a path, or None for `api.cached_policy`), ``planner`` ("fd", "fd-lama",
"pyperplan", "closed-form"; default "fd", optimal, up to 9 cells, and "fd-lama", satisficing, beyond: a plan for
every task in well under a second, where "fd" takes the closed form's plan in milliseconds but A* with LM-cut,
seconds to minutes where cubes must swap, wherever the construction does not apply; "closed-form" is optimal and
takes milliseconds on any grid where its construction applies, else it is "fd"), ``plan_time_limit`` (s for the plan of
``info["plan"]``, default 10; none in time: an empty plan), ``max_steps``, ``goal_bonus``,
``render_mode`` and the frame's ``width`` and ``height``.  Grids hold at most 100 cells, as on the
command line.  `reset` takes no options.  A step after the episode terminated changes nothing and
earns nothing (reward 0, ``info["failure"]`` says to reset).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from dmptamp.envs.common import (
    RENDER_FPS,
    RENDER_MODES,
    Screen,
    Screened,
    check_robot,
    grid_spec,
    index_pair,
    resolve_policy,
)
from dmptamp.errors import DmptampError, InputError, OutOfRangeError
from dmptamp.grounding import Grounder
from dmptamp.motion.policy import Policy
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import OFF_CELL, goal_reached, unreachable
from dmptamp.task.planner import MAX_TIME_LIMIT, PLANNERS
from dmptamp.task.rearrangement import plan_task
from dmptamp.task.strips import Action
from dmptamp.world.grid import PITCH, CubeSize, Layout, State, check_grid_size, cube_name, random_task
from dmptamp.world.observation import Observation

POSITION_BOUND = 5.0   # m: positions are clipped to ±5 m (the table spans well under 2 m)
OPTIMAL_UP_TO = 9      # cells: the default planner is "fd" (optimal) up to the thesis' 3×3 grid, "fd-lama" beyond
PLAN_TIME_LIMIT = 10.0   # s a plan for `info["plan"]` may take; none in time: an empty plan
ObsDict = dict[str, Any]


def quaternion(rot: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix (Shepperd's method: the largest of
    w, x, y, z from the trace or a diagonal element, the others from sums and differences of the rest)."""
    m = np.asarray(rot, float)
    t = np.trace(m)
    candidates = [1 + t, 1 + 2 * m[0, 0] - t, 1 + 2 * m[1, 1] - t, 1 + 2 * m[2, 2] - t]   # 4 q_i²
    k = int(np.argmax(candidates))
    r = np.sqrt(candidates[k]) / 2   # |q_k|
    off = {0: (m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]),    # 4 w q_x, 4 w q_y, 4 w q_z
           1: (m[2, 1] - m[1, 2], m[0, 1] + m[1, 0], m[0, 2] + m[2, 0]),    # 4 x w, 4 x y, 4 x z
           2: (m[0, 2] - m[2, 0], m[0, 1] + m[1, 0], m[1, 2] + m[2, 1]),    # 4 y w, 4 y x, 4 y z
           3: (m[1, 0] - m[0, 1], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1])}[k]  # 4 z w, 4 z x, 4 z y
    others = np.array(off) / (4 * r)
    order = {0: [0, 1, 2, 3], 1: [1, 0, 2, 3], 2: [2, 0, 1, 3], 3: [3, 0, 1, 2]}[k]   # where r and the others go
    q = np.empty(4)
    q[order] = [r, *others]
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


@dataclass(frozen=True)
class _Outcome:
    """What one step did."""

    action: str | None = None       # the pickplace, in the thesis' notation
    failure: str | None = None
    executed: bool = False
    collision: bool = False
    broken: bool = False            # the simulation became unstable


class RearrangeEnv(Screened, gymnasium.Env[ObsDict, np.ndarray]):
    """Rearranging cubes on a grid, one pickplace a step (see the module docstring)."""

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}

    # Gymnasium passes each keyword of `gymnasium.make` to the constructor: these are the environment's options
    def __init__(self, render_mode: str | None = None, *, rows: int = 3, cols: int = 3, cubes: int | None = None,  # noqa: PLR0913
                 robot: str = "gripper", pitch: tuple[float, float] = PITCH,
                 policy: Policy | str | Path | None = None, planner: str | None = None, max_steps: int = 50,
                 goal_bonus: float = 10.0, plan_time_limit: float = PLAN_TIME_LIMIT, width: int = 640,
                 height: int = 480) -> None:
        check_grid_size(rows, cols)   # the command line's limit
        self.layout = Layout(grid=grid_spec(rows, cols, pitch), cube=CubeSize())
        cells = self.layout.grid.n_cells
        self.n_cubes = cells - 1 if cubes is None else cubes
        if not 1 <= self.n_cubes < cells:
            raise InputError(f"a {rows}×{cols} grid holds 1 to {cells - 1} cubes (one cell must stay free), "
                             f"got {self.n_cubes}")
        planner = planner or ("fd" if cells <= OPTIMAL_UP_TO else "fd-lama")
        if planner not in PLANNERS:
            raise InputError(f"unknown planner '{planner}'; choose one of {', '.join(PLANNERS)}")
        if not 0 < plan_time_limit <= MAX_TIME_LIMIT:   # the planner's own bound (NaN fails too)
            raise InputError(f"plan_time_limit is a positive number of seconds up to {MAX_TIME_LIMIT:,.0f}, got "
                             f"{plan_time_limit}")
        self.plan_time_limit = plan_time_limit
        if max_steps < 1 or not np.isfinite(goal_bonus):
            raise InputError(f"max_steps must be at least 1 and goal_bonus finite, got {max_steps}, {goal_bonus}")
        self.robot, self.planner, self.max_steps, self.goal_bonus = check_robot(robot), planner, max_steps, goal_bonus
        self.hand = hand_spec(robot)
        self.settings = sim_settings(self.hand, self.layout.cube)
        self.hand.check_layout(self.layout, self.settings.grasp_height)   # e.g. beyond the Panda's reach
        self.policy = resolve_policy(policy)
        self.cells, self.cubes = self.layout.grid.cells, [cube_name(i) for i in range(1, self.n_cubes + 1)]
        self.action_space = spaces.MultiDiscrete([cells, cells])
        bound = np.array([POSITION_BOUND] * 3 + [1.0] * 4)
        high = np.concatenate([np.tile(bound, self.n_cubes), [POSITION_BOUND] * 3])
        self._bounds = (-high, high)
        self.observation_space = spaces.Dict({
            "observation": spaces.Box(-high, high, dtype=np.float64),
            "achieved_goal": spaces.MultiDiscrete([self.n_cubes + 1] * cells),
            "desired_goal": spaces.MultiDiscrete([self.n_cubes + 1] * cells)})
        self.render_mode = render_mode
        self._screen = Screen(render_mode, robot, width=width, height=height)
        self._sim: Simulation | None = None
        self._grounder: Grounder | None = None
        self._goal: State = {}
        self._steps, self._caption, self._broken = 0, "", False
        self._ended: tuple[ObsDict, dict[str, Any]] | None = None   # the last step's, once terminated
        self._plans: dict[tuple[object, ...], list[tuple[int, int]]] = {}

    # -- Gymnasium's API ----------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[ObsDict, dict[str, Any]]:
        """A new random task (§3.4) from `seed`: its initial arrangement in a fresh simulation."""
        super().reset(seed=seed)
        initial, self._goal = random_task(self.layout.grid, self.n_cubes, self.np_random)
        rng = np.random.default_rng(int(self.np_random.integers(2**63 - 1)))   # r_L of free moves (§3.4.2)
        self._grounder = Grounder(self.policy, self.layout, hand=self.hand, grasp_height=self.settings.grasp_height,
                                  rng=rng)
        self._sim = Simulation(self.layout, initial, settings=self.settings, recorder=self._screen.recorder)
        self._steps, self._caption, self._broken, self._ended = 0, "reset", False, None
        observation = self._sim.observe()
        if self.render_mode == "human":
            self.render()
        return self._observation(observation), self._info(observation, _Outcome())

    def step(self, action: np.ndarray) -> tuple[ObsDict, SupportsFloat, bool, bool, dict[str, Any]]:
        """One pickplace (source cell, target cell); see the module docstring for what comes back."""
        if self._sim is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if self._ended is not None:   # after termination: no step, no reward (Gymnasium leaves it undefined)
            last, last_info = self._ended
            return last, 0.0, True, False, {**last_info, "failure": "the episode has ended; call reset()"}
        self._steps += 1
        outcome = self._act(action)
        self._broken = self._broken or outcome.broken
        observation = self._sim.observe()
        info = self._info(observation, outcome)
        terminated = info["is_success"] or self._broken or self._lost(observation) is not None
        reward = -1.0 + (self.goal_bonus if info["is_success"] else 0.0)
        truncated = not terminated and self._steps >= self.max_steps
        obs = self._observation(observation)
        self._ended = (obs, info) if terminated else None
        self._caption = f"{outcome.action or 'no action'}: {outcome.failure or 'succeeded'}"
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(terminated), truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: object = None) -> np.ndarray:
        """The step reward from the goals (gymnasium-robotics' convention; batched over leading axes)."""
        reached = np.all(np.asarray(achieved_goal) == np.asarray(desired_goal), axis=-1)
        reward: np.ndarray = -1.0 + self.goal_bonus * reached
        return reward

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: object = None) -> bool:
        return bool(np.all(np.asarray(achieved_goal) == np.asarray(desired_goal)))

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: object = None) -> bool:
        return False

    # -- acting -------------------------------------------------------------------------------------

    def _act(self, action: object) -> _Outcome:
        """Decode, check, ground and execute one action; anything that stops it is the outcome's failure."""
        assert self._sim is not None and self._grounder is not None   # reset() made them
        if self._broken:
            return _Outcome(failure="refused: the simulation became unstable; reset the environment")
        cells = self._decode(action)
        if isinstance(cells, str):
            return _Outcome(failure=f"refused: {cells}")
        observation = self._sim.observe()
        picked = self._addressed(observation, cells[0])
        target = self.cells[cells[1]]
        if isinstance(picked, str):
            return _Outcome(failure=f"refused: {picked}")
        cube, source = picked
        pickplace = Action("pickplace", (source or OFF_CELL, target, cube))
        if observation.state[target] is not None and target != source:
            return _Outcome(str(pickplace), f"refused: {target} is not free, {observation.state[target]} is on it")
        if target == source:
            return _Outcome(str(pickplace), f"refused: {cube} is on {target} already")
        poses = self._sim.cube_poses()
        blocks = {name: pose.pos[:2] for name, pose in poses.items()}
        try:
            grounded = self._grounder.ground(pickplace, blocks, self._sim.tcp, hand_yaw=self._sim.hand_yaw,
                                             block_yaws={name: pose.yaw_deg() for name, pose in poses.items()})
        except OutOfRangeError as exc:
            return _Outcome(str(pickplace), f"refused: {exc}")
        try:
            report = self._sim.execute_pickplace(grounded.pickplace(source, label=f"step {self._steps}"))
        except DmptampError as exc:   # ExecutionError: the simulation became unstable
            return _Outcome(str(pickplace), str(exc), executed=True, broken=True)
        return _Outcome(str(pickplace), report.failure, executed=True, collision=bool(report.verdict.touches))

    def _decode(self, action: object) -> tuple[int, int] | str:
        """(source, target) cell indices, or why `action` is none."""
        last = len(self.cells) - 1
        return index_pair(action, (last + 1, last + 1), f"two cell indices (source, target) in 0 … {last}",
                          f"cell indices lie in 0 … {last}")

    def _addressed(self, observation: Observation, index: int) -> tuple[str, str | None] | str:
        """The cube an action with source cell `index` picks, and its source (None: from where it lies)."""
        cell = self.cells[index]
        cube = observation.state[cell]
        if cube is not None:
            return cube, cell
        lying = [c for c, free in self._strays(observation).items() if free == cell]
        if lying:
            return lying[0], None
        return f"{cell} holds no cube"

    def _strays(self, observation: Observation) -> dict[str, str]:
        """Graspable cubes on no cell → the free cell nearest to each, the one that addresses it."""
        assert self._sim is not None
        poses = self._sim.cube_poses()
        free = [c for c, content in observation.state.items() if content is None]
        strays = {}
        for cube in observation.elsewhere:
            if free and unreachable(cube, poses[cube], self.layout, self.settings.criteria) is None:
                nearest = min(free, key=lambda c: float(np.linalg.norm(self.layout.xy(c) - poses[cube].pos[:2])))
                strays[cube] = nearest
        return strays

    def _lost(self, observation: Observation) -> str | None:
        """Why the goal can no longer be reached (a cube that cannot be grasped), or None."""
        assert self._sim is not None
        poses = self._sim.cube_poses()
        return next((why for c in observation.elsewhere
                     if (why := unreachable(c, poses[c], self.layout, self.settings.criteria)) is not None), None)

    # -- observing ----------------------------------------------------------------------------------

    def _observation(self, observation: Observation) -> ObsDict:
        assert self._sim is not None
        poses = self._sim.cube_poses()
        parts = [np.concatenate([poses[c].pos, quaternion(poses[c].rot)]) for c in self.cubes]
        vector = np.clip(np.concatenate([*parts, self._sim.tcp]), *self._bounds)
        return {"observation": vector.astype(np.float64), "achieved_goal": self._contents(observation.state),
                "desired_goal": self._contents(self._goal)}

    def _contents(self, state: State) -> np.ndarray:
        """Each cell's content: 0 for air, k for cubek."""
        return np.array([0 if state[c] is None else self.cubes.index(str(state[c])) + 1 for c in self.cells],
                        dtype=np.int64)

    def _info(self, observation: Observation, outcome: _Outcome) -> dict[str, Any]:
        success = not observation.elsewhere and goal_reached(observation.state, self._goal)
        failure = outcome.failure
        lost = self._lost(observation)
        if failure is None and lost is not None:
            failure = f"the goal can no longer be reached: {lost}"
        plan = [] if success or lost or self._broken else self._plan(observation)
        return {"is_success": success, "failure": failure, "action": outcome.action, "executed": outcome.executed,
                "collision": outcome.collision, "steps": self._steps,
                "plan": [np.array(a, dtype=np.int64) for a in plan]}

    def _plan(self, observation: Observation) -> list[tuple[int, int]]:
        """Fast Downward's plan from the observed state, cube put-backs first, as (source, target) indices."""
        strays = self._strays(observation)
        key = (tuple(observation.state.values()), tuple(sorted(strays.items())))
        if key not in self._plans:
            state, steps = dict(observation.state), []
            for cube, cell in strays.items():
                if state[cell] is None:
                    steps.append((self.cells.index(cell), self.cells.index(cell)))
                    state[cell] = cube
            try:
                actions = plan_task(self.layout.grid, state, self._goal, planner=self.planner,
                                    time_limit=self.plan_time_limit).actions
                steps += [(self.cells.index(a.source), self.cells.index(a.target)) for a in actions]
            except DmptampError:   # no plan (e.g. a stray cube that could not be put back), or none in time
                steps = []
            self._plans = {key: steps}   # the last state only: a step that changes nothing asks again
        return self._plans[key]

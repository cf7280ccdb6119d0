"""``dmptamp/Shape-v0``: the motion level of the thesis (§2.2–2.3, §3.1–3.3) as a Gymnasium environment.

An episode is one move among blocks, the situation of §3.1 drawn at random from the seed of
`reset` (`draw_move`): 1 … cells − 1 cubes (Table 3.2's 0.04 m) on a rows × cols grid, and either a
pick (the open hand, from the grasp pose over another cell to a cube) or a place (the hand with the
cube, from its cell to a free one), each with probability ½.  Its obstacle description is the
grounding's (`world.obstacles.describe`): the borders L̃, the steepness r_L (1 for a pick; drawn
from the trained values for a place with nothing in the way, §3.4.2) and the height ratio r_c;
situations beyond the trained r_c* are drawn again.  One step ends the episode.

Spaces (N basis functions, B borders: 10 and 20 in the thesis)::

    action       action="theta" (default): θ, Box (N, 3) float64, the DMP's forcing-term weights in its
                 canonical frame (from the origin to (l_D, 0, 0), Z up; eq. 2.1–2.2), within
                 ±THETA_BOUND · max|θ_D| (about ±15.4 for the thesis' DMP) and clipped to it;
                 action="situation": (r_c, r_L), Box [0, r_c*] × [0, 1], given to the policy for θ
                 (r_L taken to the nearest trained steepness)
    observation  Dict: situation (r_c, r_L) as the grounding would ask the policy, Box [0, r_c*] × [0, 1];
                 start and goal (x, y, z) of the TCP in m; loaded (0 open hand, 1 carrying the cube);
                 profile: Box (B + 1,), the height over the start plane that the hand must clear in
                 each of the B + 1 areas between the borders (eq. 3.1), over the move's length (as r_c)

Reward −(S + collision_penalty · collided), with the thesis' shaping cost (eq. 2.7–2.11) of the
canonical rollout Y = Aθ + b at the observation points of the situation's L̃ (W_p = 1)::

    S = −min(H, r_c · l_D) + c_1 S_prec + c_2 S_scope

The height term is capped at the situation's r_c: PI^BB stops once r_c* is reached (§2.3), and a
path higher than the move needs earns nothing more.  The rollout, rotated and dilated onto the move
(roto-dilatation, §2.2.1), collides when a box of the hand (`world.hands`) overlaps a block at any
of its T + 1 positions, or the hand dips more than 2 mm into the table — the blocks' true boxes,
without the grounding's safety margins.  `info`: ``cost`` (S + penalty), ``shaping_cost`` (S),
``r_c`` reached (H / l_D), ``precision`` (S_prec, m), ``scope`` (S_scope), ``collision``,
``depth`` (m), ``kind`` (pick or place), ``path`` (T + 1, 3) and ``is_success`` (no collision and
the path ends within 5 mm of the goal).  The thesis' policy is the reference agent
(`envs.agents.ThesisPolicyAgent`): θ = policy(r_c, r_L) of the observed situation.

Keywords of `gymnasium.make`: ``robot``, ``pitch``, ``rows``, ``cols``, ``action``, ``policy`` (needed
for action="situation", default `api.cached_policy`; with θ it only sets the DMP and shaping settings,
default the thesis'), ``collision_penalty`` (1), ``render_mode``, ``width`` and ``height``.  The
picture (either render mode) is the MuJoCo scene of the situation, the hand at the move's start and,
after the step, the path: blue, or red where it collides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from dmptamp.config import Config
from dmptamp.envs.common import RENDER_FPS, RENDER_MODES, Screen, check_robot, grid_spec, resolve_policy
from dmptamp.errors import InputError
from dmptamp.grounding import TABLE_TOLERANCE
from dmptamp.motion.dmp import DMP, Placement
from dmptamp.motion.policy import Policy
from dmptamp.motion.shaping import (
    ObservationPoints,
    library_pairs,
    pair_for_steepness,
    precision_cost,
    scope_cost,
    steepness,
    trajectory_height,
)
from dmptamp.sim.robots import hand_spec, sim_settings
from dmptamp.sim.simulation import Simulation
from dmptamp.world.grid import PITCH, CubeSize, Layout, State, random_task
from dmptamp.world.obstacles import Box, Obstacles, describe, sweeps
from dmptamp.world.robots import robot as robot_of

THETA_BOUND = 4.0           # θ's box, in units of the demonstration's largest weight max|θ_D|
SUCCESS_DISTANCE = 0.005    # m: a successful path ends this close to the goal
POSITION_BOUND = 5.0
ObsDict = dict[str, Any]


@dataclass(frozen=True)
class Move:
    """One situation of §3.1: the move, the hand's boxes, the blocks and their description."""

    kind: str                   # "pick" or "place"
    state: State                # the cubes on the grid (for the picture)
    start: np.ndarray           # TCP (x, y, z), m
    goal: np.ndarray
    parts: list[Box]            # the hand relative to the TCP (with the cube when placing)
    blocks: list[Box]           # what it must not touch
    obstacles: Obstacles
    r_c: float
    r_L: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.goal - self.start))


def block_box(xy: np.ndarray, cube: CubeSize) -> Box:
    return Box((float(xy[0]), float(xy[1])), (cube.L / 2, cube.L / 2), 0.0, cube.H)


def draw_move(layout: Layout, robot: str, cfg: Config, rc_star: float, r_L_values: tuple[float, ...],
              rng: np.random.Generator) -> Move:
    """A random situation (see the module docstring) whose r_c the policy covers (≤ `rc_star`)."""
    hand = robot_of(robot).geometry()
    height = hand.grasp_height(layout.cube)
    grid = layout.grid
    for _ in range(1000):
        state, _ = random_task(grid, int(rng.integers(1, grid.n_cells)), rng)
        occupied = [c for c in grid.cells if state[c] is not None]
        source = str(rng.choice(occupied))
        cube = state[source]
        if rng.random() < 0.5:
            kind, start_cell = "place", source
            goal_cell = str(rng.choice([c for c in grid.cells if state[c] is None]))
            blocks = [block_box(layout.xy(c), layout.cube) for c in occupied if c != source]
        else:
            kind, goal_cell = "pick", source
            start_cell = str(rng.choice([c for c in grid.cells if c != source]))
            blocks = [block_box(layout.xy(c), layout.cube) for c in occupied]
        start, goal = (np.array([*layout.xy(c), height]) for c in (start_cell, goal_cell))
        parts = hand.parts(layout.cube if kind == "place" else None, height)
        obstacles = describe(start, goal, sweeps(start, goal, parts, blocks), cfg.shaping.n_borders,
                             clearance=cfg.grounding.clearance, margin=cfg.grounding.margin)
        if kind == "pick":
            r_L = 1.0   # L̃ = (1, 20), §3.4
        else:
            r_L = obstacles.r_L if obstacles.r_L is not None else float(rng.choice(r_L_values))
        if obstacles.r_c <= rc_star and cube is not None:
            return Move(kind, state, start, goal, parts, blocks, obstacles, obstacles.r_c, r_L)
    raise InputError(f"no situation within the policy's r_c* = {rc_star:g} on this grid after 1000 draws")


def profile(move: Move, n_borders: int) -> np.ndarray:
    """The height (over the move's length) the hand must clear above the start plane in each of the B + 1 areas."""
    heights = np.zeros(n_borders + 1)
    step = move.length / (n_borders + 1)
    for sw in sweeps(move.start, move.goal, move.parts, move.blocks):
        need = sw.block.top - sw.part.bottom - float(move.start[2])
        lo, hi = max(sw.s_a, 0.0), min(sw.s_b, move.length)
        if need > 0 and lo < hi:
            first, last = int(lo // step), min(int(np.ceil(hi / step)), n_borders + 1)
            heights[first:last] = np.maximum(heights[first:last], need / move.length)
    return heights


def collision_depth(path: np.ndarray, parts: list[Box], blocks: list[Box]) -> float:
    """How far (m) the hand's boxes at the TCP positions `path` (n, 3) reach into a block or the table; 0: free."""
    depth = max(0.0, -TABLE_TOLERANCE - float(path[:, 2].min() + min(p.bottom for p in parts)))
    for part in parts:
        x, y, z = path[:, 0] + part.centre[0], path[:, 1] + part.centre[1], path[:, 2]
        for block in blocks:
            over = ((np.abs(x - block.centre[0]) < part.half[0] + block.half[0])
                    & (np.abs(y - block.centre[1]) < part.half[1] + block.half[1])
                    & (z + part.bottom < block.top) & (z + part.top > block.bottom))
            if over.any():
                depth = max(depth, float((block.top - (z[over] + part.bottom)).max()))
    return depth


class ShapeEnv(gymnasium.Env[ObsDict, np.ndarray]):
    """One obstacle-avoiding move per episode, shaped by θ (see the module docstring)."""

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}

    # Gymnasium passes each keyword of `gymnasium.make` to the constructor: these are the environment's options
    def __init__(self, render_mode: str | None = None, *, robot: str = "gripper",  # noqa: PLR0913
                 pitch: tuple[float, float] = PITCH, rows: int = 3, cols: int = 3, action: str = "theta",
                 policy: Policy | str | Path | None = None, collision_penalty: float = 1.0, width: int = 640,
                 height: int = 480) -> None:
        if action not in ("theta", "situation"):
            raise InputError(f"action is 'theta' (the DMP's weights) or 'situation' (r_c, r_L), got {action!r}")
        if not (np.isfinite(collision_penalty) and collision_penalty >= 0):
            raise InputError(f"collision_penalty must be a finite number ≥ 0, got {collision_penalty}")
        self.robot, self.action, self.collision_penalty = check_robot(robot), action, float(collision_penalty)
        self.layout = Layout(grid=grid_spec(rows, cols, pitch), cube=CubeSize())
        if rows * cols < 2:
            raise InputError("a move needs a grid of at least two cells")
        self.policy = resolve_policy(policy) if action == "situation" or policy is not None else None
        self.cfg = self.policy.trained if self.policy is not None else Config()
        self.dmp = DMP(self.cfg.dmp)
        self.rc_star = self.cfg.shaping.rc_star
        b = self.cfg.shaping.n_borders
        self.r_L_values = (self.policy.r_L_values if self.policy is not None
                           else tuple(steepness(pair, b) for pair in library_pairs(b)))
        bound = THETA_BOUND * float(np.abs(self.dmp.theta_demo).max())
        situation = spaces.Box(np.zeros(2), np.array([self.rc_star, 1.0]), dtype=np.float64)
        self.action_space: spaces.Box = (
            spaces.Box(-bound, bound, shape=(self.cfg.dmp.n_basis, 3), dtype=np.float64) if action == "theta"
            else situation)
        point = spaces.Box(-POSITION_BOUND, POSITION_BOUND, shape=(3,), dtype=np.float64)
        self.observation_space = spaces.Dict({
            "situation": situation, "start": point, "goal": point, "loaded": spaces.Discrete(2),
            "profile": spaces.Box(0.0, self.rc_star, shape=(b + 1,), dtype=np.float64)})
        self.render_mode = render_mode
        self._screen = Screen(render_mode, robot, width=width, height=height)
        self._move: Move | None = None
        self._sim: Simulation | None = None
        self._path: tuple[np.ndarray, bool] | None = None
        self._caption = ""

    @property
    def move(self) -> Move:
        """This episode's situation."""
        if self._move is None:
            raise gymnasium.error.ResetNeeded("call reset() first")
        return self._move

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[ObsDict, dict[str, Any]]:
        super().reset(seed=seed)
        self._move = draw_move(self.layout, self.robot, self.cfg, self.rc_star, self.r_L_values, self.np_random)
        self._sim, self._path = None, None
        self._caption = f"{self._move.kind}: r_c {self._move.r_c:.2f}, r_L {self._move.r_L:.2f}"
        if self.render_mode == "human":
            self.render()
        return self._observation(), {"kind": self._move.kind}

    def step(self, action: np.ndarray) -> tuple[ObsDict, SupportsFloat, bool, bool, dict[str, Any]]:
        """Roll θ out, score it (eq. 2.7–2.11) and check it for collisions; the episode ends."""
        move = self.move
        info = self.evaluate(self.theta(action))
        self._path = (info["path"], info["collision"])
        self._caption = (f"{move.kind}: r_c {move.r_c:.2f} asked, {info['r_c']:.2f} reached, cost {info['cost']:.3f}"
                         + ("  COLLISION" if info["collision"] else ""))
        if self.render_mode == "human":
            self.render()
        return self._observation(), -info["cost"], True, False, info

    def theta(self, action: np.ndarray) -> np.ndarray:
        """The θ (N, 3) an action stands for: itself (clipped to the box), or the policy's for (r_c, r_L)."""
        values = np.asarray(action, dtype=float)
        if values.shape != self.action_space.shape or not np.isfinite(values).all():
            got = f"shape {values.shape}" if values.shape != self.action_space.shape else \
                f"{int((~np.isfinite(values)).sum())} value(s) that are NaN or infinite"
            raise InputError(f"an action of Shape-v0 is a finite array of shape {self.action_space.shape}, got {got}")
        clipped: np.ndarray = np.clip(values, self.action_space.low, self.action_space.high)
        if self.policy is None or self.action == "theta":
            return clipped
        r_c, r_L = clipped
        if not self.policy.continuous:
            r_L = min(self.policy.r_L_values, key=lambda v: abs(v - r_L))
        r_L = float(np.clip(r_L, *self.policy.r_L_range))
        theta: np.ndarray = self.policy.theta(float(np.clip(r_c, *self.policy.rc_range)), r_L)
        return theta

    def evaluate(self, theta: np.ndarray) -> dict[str, Any]:
        """The cost and collision check of θ on this episode's move (the `info` of `step`)."""
        move, shaping, length = self.move, self.cfg.shaping, self.cfg.dmp.demo_length
        canonical = self.dmp.rollout(theta)
        points = ObservationPoints.for_pair(pair_for_steepness(move.r_L, shaping.n_borders), shaping.n_borders, length)
        height = float(trajectory_height(canonical, points))
        precision = float(precision_cost(canonical, self.dmp.demo_goal))
        scope = float(scope_cost(canonical, length, shaping.margin))
        cost = -min(height, move.r_c * length) + shaping.c_prec * precision + shaping.c_scope * scope
        path = Placement.between(move.start, move.goal, length).apply(canonical)
        depth = collision_depth(path, move.parts, move.blocks)
        miss = float(np.linalg.norm(path[-1] - move.goal))
        return {"cost": cost + self.collision_penalty * (depth > 0), "shaping_cost": cost, "r_c": height / length,
                "precision": precision, "scope": scope, "collision": depth > 0, "depth": depth, "kind": move.kind,
                "path": path, "is_success": depth == 0 and miss <= SUCCESS_DISTANCE}

    def render(self) -> np.ndarray | None:
        """The blocks, the hand at the start and, after `step`, the path (blue; red if it collides)."""
        if self._move is None or self.render_mode is None:
            return None
        if self._sim is None:
            settings = sim_settings(hand_spec(self.robot), self.layout.cube)
            self._sim = Simulation(self.layout, self._move.state, settings=settings, tcp=self._move.start)
        return self._screen.render(self._sim, self._caption, self._path)

    def close(self) -> None:
        self._screen.close()
        self._sim = None

    def _observation(self) -> ObsDict:
        move = self.move
        return {"situation": np.array([move.r_c, move.r_L]), "start": move.start.copy(), "goal": move.goal.copy(),
                "loaded": int(move.kind == "place"),
                "profile": np.clip(profile(move, self.cfg.shaping.n_borders), 0.0, self.rc_star)}

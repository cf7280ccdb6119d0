"""People and things that change the scene during an action (`dmptamp run --dynamic KIND …`).

Each action, with probability `DynamicSettings.rate`, gets one event of a kind drawn uniformly from
`kinds`, drawn from the run's own stream (`Scenario`); the robot knows nothing of it beforehand and
sees only what it can measure each control step:

    intruder       a kinematic forearm (a capsule, radius 0.05 m, length 0.35 m) enters over the table
                   along a random line across the hand's path, wrist first, at 0.2–1.0 m/s; it reaches
                   the crossing point 0–0.5 s before the hand would pass it open loop, lingers there
                   0–2 s, in the way, and leaves the way it came; it stops short (`KEEP_OFF`) of a robot
                   that stands still, as a person would, lingers there and leaves on time.  It passes through
                   nothing (no collision geometry); touching is measured as a separation of zero
    moved-target   while the hand approaches the cube it is to pick, the cube is set down 10–24 mm
                   away within its cell (at rest, keeping `fault`-style clearance from everything)
    occupied-target  while the hand carries its cube to the target cell, another cube is set down there
                   (taken from its own cell, 50 mm clear of the hand and its cube); the hand brakes to
                   rest, the loop replans (`tamp`) and the carried cube goes where the new plan says

An intruder that lingers in the way comes to rest there: once the hand has stopped for it and it has
been still for `detour_after_s` (`control.detour.RestWatch`, R.12), the rest of the move is
re-grounded around it (the tamp loop's detour; counted as the event's `detours`), with the separation
of an obstacle at rest, until it moves again.

Per event (`Event`): the least separation between the intruder and the robot (every geom the
contact watch watches, and the carried cube), whether it touched and whether the robot was moving
faster than `MOVING` then (`robot_caused`), the reaction latency (from the separation entering the
monitored band, `SeparationMonitoring.slowdown_m`, while the hand follows a path, to the first slowed
command: a hand standing still when the forearm enters is timed from when it moves again), the time the event
cost against the open-loop schedule, and the replans.

The intruder's height follows the hand's path at the crossing point (its axis 0.05 m above the TCP
there, and never lower than a block's top plus its radius and 5 mm, so it never sweeps the blocks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dmptamp.control.geometry import FOREARM_LENGTH, FOREARM_RADIUS, Capsule
from dmptamp.errors import InputError
from dmptamp.io import JSONObject
from dmptamp.sim.monitor import HAND
from dmptamp.sim.surroundings import Detoured, SimView
from dmptamp.world.observation import CubePose, Touch

DYNAMIC_KINDS = ("intruder", "moved-target", "occupied-target")
INTRUDER = "intruder"
PARKED = np.array([0.0, 0.0, -2.0])     # where the forearm waits, out of sight, between events
APPROACH = 0.6                          # m the wrist travels to the crossing point
SPEED = (0.2, 1.0)                      # m/s
LINGER = (0.0, 2.0)                     # s in the way
LEAD = (0.0, 0.5)                       # s the forearm is there before the hand would be (open loop)
ABOVE_TCP = 0.05                        # m: the forearm's axis above the hand's TCP at the crossing
MOVING = 0.005                          # m/s: a robot slower than this does not cause a contact
KEEP_OFF = 0.02                         # m: the forearm stops this close to a robot standing still
SHIFT = (0.010, 0.024)                  # m a moved target goes, within its cell (w_g/2 = 0.025)
MOVE_AT = (0.2, 0.6)                    # fraction of the pick's duration at which the target moves
CLEARANCE = 0.005                       # m a moved cube keeps from everything else
ENTRY_TRIES = 20                        # directions tried for a forearm that enters clear of the robot
OCCUPY_CLEARANCE = 0.05                 # m a cube set down on the target keeps from the hand and its cube


def intruder_mjcf() -> str:
    """The forearm: a mocap body with one capsule that collides with nothing (touching is measured)."""
    return f"""
    <body name="{INTRUDER}" mocap="true" pos="{PARKED[0]} {PARKED[1]} {PARKED[2]}">
      <geom name="{INTRUDER}" type="capsule" size="{FOREARM_RADIUS} {FOREARM_LENGTH / 2}" contype="0"
            conaffinity="0" rgba="0.85 0.66 0.55 1"/>
    </body>"""


@dataclass(frozen=True)
class DynamicSettings:
    """What moves (`kinds`) and how often (`rate`: the probability that an action gets an event).  How
    the robot reacts is its controller's business (`SimSettings.reaction`), not the scenario's."""

    kinds: tuple[str, ...]
    rate: float = 0.5

    def __post_init__(self) -> None:
        unknown = sorted(set(self.kinds) - set(DYNAMIC_KINDS))
        if unknown or not self.kinds:
            raise InputError(f"dynamic scenarios must be among {', '.join(DYNAMIC_KINDS)}, got "
                             f"{', '.join(unknown) or 'none'}")
        if not 0.0 <= self.rate <= 1.0:
            raise InputError(f"the dynamic rate is a probability in [0, 1], got {self.rate}")


@dataclass
class Event:
    """One event and what it did (see the module docstring); `action` is 1-based."""

    action: int
    kind: str
    t: float                              # s after the action began: the forearm set off, or the cube moved
    min_separation_m: float | None = None
    contact: bool = False
    robot_caused: bool = False
    reaction_s: float | None = None
    extra_s: float = 0.0
    replans: int = 0
    # (t s, d m, phase rate, the forearm's own speed m/s): each control step of the event
    trace: list[tuple[float, float, float, float]] = field(default_factory=list, repr=False)
    detoured: list[Detoured] = field(default_factory=list, repr=False)   # the moves re-grounded around it

    @property
    def detours(self) -> int:
        """How many moves were re-grounded around the intruder at rest."""
        return len(self.detoured)

    def to_json(self) -> JSONObject:
        return {"action": self.action, "kind": self.kind, "t": round(self.t, 4),
                "min_separation_m": None if self.min_separation_m is None else round(self.min_separation_m, 5),
                "contact": self.contact, "robot_caused": self.robot_caused,
                "reaction_s": None if self.reaction_s is None else round(self.reaction_s, 4),
                "extra_s": round(self.extra_s, 4), "replans": self.replans, "detours": self.detours}


@dataclass(frozen=True)
class Crossing:
    """The forearm's schedule: from `start` (s after the action began) the wrist moves from `origin` at
    `speed` along `direction` to `point`, stays `linger` s, and goes back."""

    origin: np.ndarray
    point: np.ndarray
    direction: np.ndarray
    start: float
    speed: float
    linger: float

    def wrist(self, t: float, cap: float = math.inf) -> np.ndarray | None:
        """Where the wrist is at time t (None: not over the table yet, or gone), never more than `cap` m
        along its line (where it stopped short of the robot)."""
        if not self.over_table(t):
            return None
        travel = APPROACH / self.speed
        s = t - self.start
        along = min(s, travel) if s <= travel + self.linger else 2 * travel + self.linger - s
        out: np.ndarray = self.origin + self.direction * min(along * self.speed, cap)
        return out

    def over_table(self, t: float) -> bool:
        """Whether the wrist is over the table at time t (where `wrist` is not None), without its position."""
        s = t - self.start
        return not (s < 0 or s > 2 * (APPROACH / self.speed) + self.linger)

    def along(self, t: float) -> float:
        """How far along its line (m) the wrist is scheduled to be at time t."""
        travel = APPROACH / self.speed
        s = min(max(t - self.start, 0.0), 2 * travel + self.linger)
        return (min(s, travel) if s <= travel + self.linger else 2 * travel + self.linger - s) * self.speed


class Scenario:
    """The events of one run, drawn from `rng` (its own stream), acted out each control step: the
    `sim.surroundings.Surroundings` of a simulation."""

    def __init__(self, settings: DynamicSettings, rng: np.random.Generator) -> None:
        self.settings, self.rng = settings, rng
        self.events: list[Event] = []
        self._actions = 0
        self._current: Event | None = None
        self._crossing: Crossing | None = None
        self._move: tuple[float, str, np.ndarray] | None = None    # (t, cube, new xy) of a moved target
        self._t0 = 0.0
        self._entered: float | None = None
        self.displaced: dict[str, CubePose] = {}    # the cubes this action's event set down, and where
        self._cap = math.inf      # m along its line where the forearm stopped short of a robot standing still
        self._last = (math.inf, 0.0)   # the last step's separation (m) and TCP speed (m/s)
        self._wrist: tuple[np.ndarray | None, float] = (None, 0.0)   # the forearm's wrist now (m), its speed (m/s)
        self._caused: float | None = None   # s, when the robot first moved into the forearm in this action

    # -- the action's course -----------------------------------------------------------------------

    def mjcf(self) -> str:
        """The forearm's body where intruders are among the kinds, else nothing."""
        return intruder_mjcf() if INTRUDER in self.settings.kinds else ""

    def begin(self, sim: SimView, cube: str, target: str, pick: np.ndarray, place: np.ndarray) -> None:
        """An action starts: draw whether it gets an event, and schedule it against the hand's open-loop
        course (pick over [0, T], place over [nominal − T − settle − open, …])."""
        nominal = sim.settings.nominal_action_s
        self._actions += 1
        self._current, self._crossing, self._move = None, None, None
        self._t0, self._entered = float(sim.data.time), None
        self.displaced = {}
        self._cap, self._last, self._wrist = math.inf, (math.inf, 0.0), (None, 0.0)
        self._caused = None
        if self.rng.random() >= self.settings.rate:
            return
        kind = self.settings.kinds[int(self.rng.integers(len(self.settings.kinds)))]
        if kind == "intruder":
            self._crossing = self._draw_crossing(sim, pick, place, nominal)
        elif kind == "moved-target":
            self._move = self._draw_move(sim, cube)
        else:
            self._move = self._draw_occupation(sim, cube, target, nominal)
        if self._crossing is not None or self._move is not None:
            t = self._crossing.start if self._crossing is not None else self._move[0] if self._move else 0.0
            self._current = Event(self._actions, kind, max(t, 0.0))
            self._nominal = nominal

    def _draw_crossing(self, sim: SimView, pick: np.ndarray, place: np.ndarray,
                       nominal: float) -> Crossing | None:
        s = sim.settings
        motion = s.motion_time
        place_start = nominal - motion - s.settle_time - s.open_time
        use_place = bool(self.rng.random() < 0.5)
        path, t_begin = (place, place_start) if use_place else (pick, 0.0)
        u = float(self.rng.uniform(0.25, 0.75))
        k = int(round(u * (len(path) - 1)))
        t_pass = t_begin + motion * k / (len(path) - 1)
        floor = sim.layout.cube.H + FOREARM_RADIUS + 0.005
        point = np.array([path[k, 0], path[k, 1], max(path[k, 2] + ABOVE_TCP, floor)])
        speed = float(self.rng.uniform(*SPEED))
        lead = float(self.rng.uniform(*LEAD))
        linger = float(self.rng.uniform(*LINGER))
        start = max(t_pass - lead - APPROACH / speed, 0.0)   # it enters during the action, not before
        for _ in range(ENTRY_TRIES):   # it comes from where nothing of the robot is: not through the arm
            phi = float(self.rng.uniform(0.0, 2 * math.pi))
            direction = np.array([math.cos(phi), math.sin(phi), 0.0])
            crossing = Crossing(point - direction * APPROACH, point, direction, start, speed, linger)
            if self._clear_entry(sim, crossing):
                return crossing
        return None

    def _clear_entry(self, sim: SimView, crossing: Crossing) -> bool:
        """Whether the forearm, where it enters, is farther than the slowdown separation from the robot."""
        model, data = sim.model, sim.data
        mocap = model.body_mocapid[model.body(INTRUDER).id]
        data.mocap_pos[mocap] = crossing.origin - crossing.direction * FOREARM_LENGTH / 2
        data.mocap_quat[mocap] = _z_to(crossing.direction)
        mujoco.mj_kinematics(model, data)
        g, reach = model.geom(INTRUDER).id, sim.settings.reaction.monitoring.slowdown_m + 0.05
        clear = all(mujoco.mj_geomDistance(model, data, g, int(h), reach, None) >= reach for h in sim.robot_geoms)
        data.mocap_pos[mocap] = PARKED
        mujoco.mj_kinematics(model, data)
        return clear

    def _draw_move(self, sim: SimView, cube: str) -> tuple[float, str, np.ndarray]:
        phi = float(self.rng.uniform(0.0, 2 * math.pi))
        shift = float(self.rng.uniform(*SHIFT))
        at = float(self.rng.uniform(*MOVE_AT)) * sim.settings.motion_time
        xy = sim.cube_poses()[cube].pos[:2] + shift * np.array([math.cos(phi), math.sin(phi)])
        return at, cube, xy

    def _draw_occupation(self, sim: SimView, carried: str, target: str,
                         nominal: float) -> tuple[float, str, np.ndarray] | None:
        s = sim.settings
        others = sorted(c for c in sim.observe().state.values() if c is not None and c != carried)
        if not others:
            return None
        cube = others[int(self.rng.integers(len(others)))]
        place_start = nominal - s.motion_time - s.settle_time - s.open_time
        at = place_start + float(self.rng.uniform(*MOVE_AT)) * s.motion_time
        return at, cube, np.asarray(sim.layout.xy(target), dtype=float)

    def replanned(self) -> None:
        """The loop replanned during this action's motion."""
        if self._current is not None:
            self._current.replans += 1

    def detoured(self, way: Detoured) -> None:
        """A move was re-grounded around the intruder at rest."""
        if self._current is not None:
            self._current.detoured.append(way)

    def obstacle_ends(self, sim: SimView) -> np.ndarray | None:
        """The ends (2, 3) m of the intruder's axis as the robot measures them now, or None where there is
        none: what a `RestWatch` follows each control step."""
        if self._crossing is None or self._current is None:
            return None
        if not self._crossing.over_table(float(sim.data.time) - self._t0):
            return None
        g = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, INTRUDER)
        centre, axis = sim.data.geom_xpos[g], sim.data.geom_xmat[g].reshape(3, 3)[:, 2]
        half = float(sim.model.geom_size[g][1])
        return np.array([centre - half * axis, centre + half * axis])

    def obstacle(self, sim: SimView) -> Capsule | None:
        """The intruder as the robot measures it now (its capsule), or None where there is none."""
        ends = self.obstacle_ends(sim)
        radius = float(sim.model.geom_size[sim.model.geom(INTRUDER).id][0])
        return None if ends is None else Capsule(ends[0], ends[1], radius)

    def step(self, sim: SimView) -> None:
        """Before each control step: move the forearm; set the moved target down at its time."""
        t = float(sim.data.time) - self._t0
        if self._crossing is not None:
            if self._last[0] < KEEP_OFF and self._last[1] <= MOVING and math.isinf(self._cap):
                self._cap = self._crossing.along(t)   # a person does not push a robot standing still
            wrist = self._crossing.wrist(t, self._cap)
            before = self._wrist[0]
            moved = 0.0 if wrist is None or before is None else float(np.linalg.norm(wrist - before))
            self._wrist = (wrist, moved / float(sim.model.opt.timestep))
            model, data = sim.model, sim.data
            mocap = model.body_mocapid[model.body(INTRUDER).id]
            if wrist is None:
                data.mocap_pos[mocap] = PARKED
            else:
                d = self._crossing.direction
                data.mocap_pos[mocap] = wrist - d * FOREARM_LENGTH / 2
                data.mocap_quat[mocap] = _z_to(d)
        if self._move is not None and t >= self._move[0]:
            at, cube, xy = self._move
            self._move = None
            near = OCCUPY_CLEARANCE if self._current is not None and self._current.kind == "occupied-target" \
                else CLEARANCE
            if not sim.set_cube_down(cube, xy, clearance=near, settle=0.0):
                self._current = None   # no room: no event
            else:
                self.displaced[cube] = sim.cube_poses()[cube]
                if self._current is not None:
                    self._current.t = t

    def measure(self, sim: SimView, separation: float, rate: float | None, speed: float) -> None:
        """After each control step: the separation (m), the phase rate (None: no path is being followed,
        the hand holds, closes or opens) and the TCP speed (m/s)."""
        self._last = (separation, speed)
        event = self._current
        if event is None or event.kind != "intruder" or not math.isfinite(separation):
            return
        t = float(sim.data.time) - self._t0
        event.trace.append((t, separation, 0.0 if rate is None else rate, self._wrist[1]))
        least = max(separation, 0.0)   # mj_geomDistance is negative in contact: the depth; a separation is ≥ 0
        event.min_separation_m = least if event.min_separation_m is None else min(event.min_separation_m, least)
        if separation <= 0.0:
            event.contact = True
            if speed > MOVING and self._caused is None:
                self._caused = float(sim.data.time)   # the first contact the robot caused (by moving into it)
            event.robot_caused = event.robot_caused or speed > MOVING
        if self._entered is None and separation <= sim.settings.reaction.monitoring.slowdown_m and rate is not None:
            # measured before this step's command, which is the first that can react; a hand that stands
            # (settling, closing, opening: no path, `rate` None) has nothing to react with until it moves
            self._entered = t
        if self._entered is not None and event.reaction_s is None and rate is not None and rate < 1.0:
            event.reaction_s = t - self._entered + float(sim.model.opt.timestep)

    def separation(self, sim: SimView, geoms: np.ndarray) -> float:
        """The least distance between the forearm and `geoms` (m; inf when it is not over the table)."""
        if self._crossing is None or self._current is None:
            return math.inf
        if not self._crossing.over_table(float(sim.data.time) - self._t0):
            return math.inf
        model, data = sim.model, sim.data
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, INTRUDER)
        reach = sim.settings.reaction.monitoring.slowdown_m + 0.05
        # a list of Python ints, not numpy's, and a list, not a generator: a third less per control step
        return float(min([mujoco.mj_geomDistance(model, data, g, h, reach, None) for h in geoms.tolist()]))

    def end(self, sim: SimView, touched: bool) -> tuple[Touch, ...]:
        """The action is over: close its event (`touched`: the contact watch saw the hand touch a cube).
        Returns the contact the robot caused with the forearm, if it did: forbidden like any other (the
        action fails and counts among the collisions)."""
        event, self._current = self._current, None
        if self._crossing is not None:
            sim.data.mocap_pos[sim.model.body_mocapid[sim.model.body(INTRUDER).id]] = PARKED
        self._crossing, self._move = None, None
        caused, self._caused = self._caused, None
        if event is None:
            return ()
        event.extra_s = max(0.0, float(sim.data.time) - self._t0 - self._nominal)
        if event.kind == "moved-target":
            event.contact = event.robot_caused = touched
        self.events.append(event)
        return () if caused is None else (Touch(caused, "moving", HAND, INTRUDER),)


def _z_to(direction: np.ndarray) -> np.ndarray:
    """The quaternion that turns the Z axis onto a horizontal `direction` (w, x, y, z)."""
    axis = np.cross([0.0, 0.0, 1.0], direction)
    n = float(np.linalg.norm(axis))
    if n < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    half = math.pi / 4    # the angle from Z to a horizontal direction is 90°
    return np.array([math.cos(half), *(math.sin(half) * axis / n)])

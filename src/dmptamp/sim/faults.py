"""Fault injection: someone else acts on the world while the robot works (`dmptamp run --faults`).

Each action, with probability `rate`, gets one fault of a kind drawn uniformly from `kinds`:

    slip    the grasp slips: the pads' friction drops to `SLIP_FRICTION` for this grasp, too little
            for the 15 N grip to lift any block of Table 3.4 (14–200 g); the cube stays behind
    nudge   after the action, the placed cube is pushed out of its cell: its centre ends up
            `NUDGE` beyond the w_g square (along the larger axis) in a random direction, upright
    move    after the action, another cube is lifted off its cell and set down on a free cell
    remove  after the action, a cube is taken off the table
    turn    after the action, the placed cube is turned in place by `TURN` degrees (either way), upright:
            on its cell but no longer square to it, so the loop must put it back square, grasping
            it at its own yaw (`grounding`)

Faults act through the physics only, by `Simulation` methods: the pads' friction for one grasp, or
a cube set down at rest elsewhere (`Simulation.set_cube_down`, `Simulation.take_off_table`) while
the hand stands open between two actions (then the world settles for `SETTLE_TIME`).
A pose closer than `CLEARANCE` to the hand or another cube is not used: another direction
(nudge, up to `TRIES` draws) or another cube and cell (move) is tried, and when none is clear the
fault is not injected.  The injector's log (`faults`) is never shown to the online loop, which
must find each fault in its own observations; `assess` compares the two afterwards.

The injector draws from its own generator, so the task draw and the runs without faults stay
exactly those of `--faults 0`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.simulation import Simulation
from dmptamp.tamp import Anomaly

FAULT_KINDS = ("slip", "nudge", "move", "remove", "turn")
RECOVERABLE = ("slip", "nudge", "move")   # the default: a removed cube makes the goal unreachable
SLIP_FRICTION = 0.001
NUDGE = (0.005, 0.020)      # m beyond the cell's w_g square: the range of the nudged centre's offset
CLEARANCE = 0.005           # m a displaced cube keeps from the hand and from every other cube
TRIES = 20
SETTLE_TIME = 0.1           # s of physics after a cube is set down
TURN = (15.0, 40.0)         # degrees a turned cube is turned by


@dataclass(frozen=True)
class Fault:
    """One injected fault: during (slip) or after the `action`-th action (1-based)."""

    action: int
    kind: str
    cube: str
    detail: str

    def to_json(self) -> dict[str, Any]:
        return {"action": self.action, "kind": self.kind, "cube": self.cube, "detail": self.detail}


@dataclass(frozen=True)
class Assessment:
    """A fault next to what the online loop saw of it."""

    fault: Fault
    detected: bool       # the loop noted an anomaly involving the fault's cube at the fault's action
    recovered: bool      # ... and got over it

    def to_json(self) -> dict[str, Any]:
        return {**self.fault.to_json(), "detected": self.detected, "recovered": self.recovered}


def assess(faults: Sequence[Fault], anomalies: Sequence[Anomaly]) -> list[Assessment]:
    """Match each fault with the loop's anomalies: a slip of action k is seen when action k's effects
    are checked, a fault after action k before action k + 1; both are noted at k."""
    out = []
    for fault in faults:
        seen = [a for a in anomalies if a.action == fault.action and fault.cube in a.cubes]
        out.append(Assessment(fault, bool(seen), any(a.recovered for a in seen)))
    return out


def parse_kinds(kinds: Sequence[str]) -> tuple[str, ...]:
    unknown = sorted(set(kinds) - set(FAULT_KINDS))
    if unknown or not kinds:
        raise InputError(f"fault kinds must be among {', '.join(FAULT_KINDS)}, got {', '.join(unknown) or 'none'}")
    return tuple(k for k in FAULT_KINDS if k in kinds)


class FaultDraw:
    """Each action's draw: a fault with probability `rate`, of a kind drawn uniformly from `kinds`; a slip
    lowers the pads' friction for the grasp, any other kind waits for the action's end (`_pending`)."""

    def __init__(self, rate: float, kinds: Sequence[str], rng: np.random.Generator) -> None:
        if not 0.0 <= rate <= 1.0:
            raise InputError(f"the fault rate is a probability in [0, 1], got {rate}")
        self.rate, self.kinds, self.rng = rate, parse_kinds(kinds), rng
        self.faults: list[Fault] = []
        self._actions = 0
        self._pending: str | None = None   # the fault to inject after the current action

    def grasp_friction(self, cube: str) -> float | None:
        """Draw this action's fault; a slip lowers the pads' friction for its grasp."""
        self._actions += 1
        self._pending = None
        if self.rng.random() >= self.rate:
            return None
        kind = self.kinds[int(self.rng.integers(len(self.kinds)))]
        if kind != "slip":
            self._pending = kind
            return None
        self.faults.append(Fault(self._actions, "slip", cube, f"pad friction {SLIP_FRICTION:g} for the grasp"))
        return SLIP_FRICTION


class FaultInjector(FaultDraw):
    """A `tamp.Disturbance` that injects the faults of the module docstring and logs them in `faults`."""

    def after_action(self, sim: Simulation, cube: str) -> None:
        kind, self._pending = self._pending, None
        if kind is None:
            return
        done = {"nudge": self._nudge, "move": self._move, "remove": self._remove, "turn": self._turn}[kind](sim, cube)
        if done is not None:
            self.faults.append(Fault(self._actions, kind, *done))

    # -- the faults ------------------------------------------------------------------------------

    def _nudge(self, sim: Simulation, placed: str) -> tuple[str, str] | None:
        observed = sim.observe().state
        cell = next((c for c, cube in observed.items() if cube == placed), None)
        if cell is None:
            return None
        half = sim.settings.criteria.cell_width / 2
        centres = np.array([sim.layout.xy(c) for c in sim.layout.grid.cells])
        for _ in range(TRIES):
            phi = self.rng.uniform(0.0, 2 * np.pi)
            direction = np.array([np.cos(phi), np.sin(phi)])
            offset = (half + self.rng.uniform(*NUDGE)) * direction / np.abs(direction).max()
            xy = sim.layout.xy(cell) + offset
            in_a_cell = (np.abs(centres - xy).max(axis=1) <= half).any()
            if not in_a_cell and sim.set_cube_down(placed, xy, clearance=CLEARANCE, settle=SETTLE_TIME):
                return placed, f"nudged {np.linalg.norm(offset) * 1000:.0f} mm off {cell}"
        return None

    def _move(self, sim: Simulation, placed: str) -> tuple[str, str] | None:
        observed = sim.observe().state
        cubes = sorted((cube, cell) for cell, cube in observed.items() if cube is not None and cube != placed)
        free = sorted(cell for cell, cube in observed.items() if cube is None)
        pairs = [(cube, cell, to) for cube, cell in cubes for to in free]
        for k in self.rng.permutation(len(pairs)):
            cube, cell, to = pairs[k]
            if sim.set_cube_down(cube, sim.layout.xy(to), clearance=CLEARANCE, settle=SETTLE_TIME):
                return cube, f"moved from {cell} to {to}"
        return None

    def _turn(self, sim: Simulation, placed: str) -> tuple[str, str] | None:
        pose = sim.cube_poses()[placed]
        angle = float(self.rng.uniform(*TURN) * self.rng.choice([-1.0, 1.0]))
        if sim.set_cube_down(placed, pose.pos[:2], clearance=CLEARANCE, settle=SETTLE_TIME,
                             yaw=pose.yaw_deg() + angle):
            return placed, f"turned {angle:.0f}° in place"
        return None

    def _remove(self, sim: Simulation, placed: str) -> tuple[str, str] | None:
        on_table = sorted(cube for cube, pose in sim.cube_poses().items() if pose.pos[2] > 0)
        if not on_table:
            return None
        cube = on_table[int(self.rng.integers(len(on_table)))]
        sim.take_off_table(cube, settle=SETTLE_TIME)
        return cube, "taken off the table"

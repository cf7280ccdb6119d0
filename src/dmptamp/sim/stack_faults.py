"""Fault injection between stacks: someone else acts on the towers while the robot works (`run --faults`).

The grid's injector (`sim.faults.FaultInjector`: one fault per action with probability `rate`, of a
kind drawn uniformly, from its own generator, its log never shown to the loop), with these kinds:

    slip    the grasp slips (the pads' friction `SLIP_FRICTION` for this grasp): the block stays on its
            support
    nudge   after the action, the placed block is pushed off its support: it is set down upright on the
            table beside its stack, `NUDGE` beyond the place's w_g square, on no place (a block that
            fell off a tower and landed upright)
    move    after the action, a clear block other than the placed one is lifted off its support and set
            down on another clear support (a place or a stack's top), centred and square

A pose closer than `CLEARANCE` to anything but what the block stands on is not used: another draw
(up to `TRIES`) is tried, and when none is clear the fault is not injected.
"""

from __future__ import annotations

import numpy as np

from dmptamp.errors import InputError
from dmptamp.sim.faults import CLEARANCE, NUDGE, SETTLE_TIME, TRIES, Fault, FaultDraw
from dmptamp.sim.stack_simulation import StackSimulation
from dmptamp.tamp.stack_world import StackWorld
from dmptamp.world.stack_geometry import top_height
from dmptamp.world.stacks import supports

STACK_FAULT_KINDS = ("slip", "nudge", "move")


class StackFaultInjector(FaultDraw):
    """A `tamp.stack_world.StackDisturbance` of a `StackSimulation`: the faults of the module docstring, logged in
    `faults`."""

    def __init__(self, rate: float, kinds: tuple[str, ...], rng: np.random.Generator) -> None:
        self.check_kinds(kinds)
        super().__init__(rate, kinds, rng)

    @staticmethod
    def check_kinds(kinds: tuple[str, ...]) -> None:
        """InputError unless every kind is one of `STACK_FAULT_KINDS`."""
        unknown = sorted(set(kinds) - set(STACK_FAULT_KINDS))
        if unknown:
            raise InputError(f"faults between stacks are {', '.join(STACK_FAULT_KINDS)}, got {', '.join(unknown)}")

    def after_action(self, sim: StackWorld, cube: str) -> None:
        assert isinstance(sim, StackSimulation)   # its physics: someone else's hand
        kind, self._pending = self._pending, None
        if kind is None:
            return
        done = self._nudge_off(sim, cube) if kind == "nudge" else self._move_top(sim, cube)
        if done is not None:
            self.faults.append(Fault(self._actions, kind, *done))

    def _nudge_off(self, sim: StackSimulation, placed: str) -> tuple[str, str] | None:
        seen = sim.observe_stacks()
        place = next((p for p, tower in seen.stacks.items() if placed in tower), None)
        if place is None:
            return None
        half, size = sim.settings.criteria.cell_width / 2, sim.scene.blocks[placed]
        centres = np.array([sim.scene.xy(p) for p in sim.scene.place_names])
        for _ in range(TRIES):
            phi = self.rng.uniform(0.0, 2 * np.pi)
            direction = np.array([np.cos(phi), np.sin(phi)])
            offset = (half + max(size.L, size.W) / 2 + self.rng.uniform(*NUDGE)) * direction / np.abs(direction).max()
            xy = sim.scene.xy(place) + offset
            on_a_place = (np.abs(centres - xy).max(axis=1) <= half + max(size.L, size.W) / 2).any()
            if not on_a_place and sim.put_block(placed, np.array([*xy, size.H / 2]), clearance=CLEARANCE,
                                                settle=SETTLE_TIME, yaw=sim.scene.yaw(place)):
                return placed, f"pushed off {place} onto the table, {np.linalg.norm(offset) * 1000:.0f} mm away"
        return None

    def _move_top(self, sim: StackSimulation, placed: str) -> tuple[str, str] | None:
        stacks = sim.observe_stacks().stacks
        below = supports(stacks)
        tops = sorted(tower[-1] for tower in stacks.values() if tower and tower[-1] != placed)
        free = sorted([*(p for p, tower in stacks.items() if not tower), *(t[-1] for t in stacks.values() if t)])
        pairs = [(block, to) for block in tops for to in free if to not in (block, below[block])]
        for k in self.rng.permutation(len(pairs))[:TRIES]:
            block, to = pairs[k]
            after = {p: tuple(b for b in tower if b != block) for p, tower in stacks.items()}
            place = to if sim.scene.is_place(to) else next(p for p, t in after.items() if to in t)
            centre = np.array([*sim.scene.xy(place), top_height(sim.scene, after, to) + sim.scene.blocks[block].H / 2])
            if to in sim.scene.blocks:
                centre[:2] = sim.cube_poses()[to].pos[:2]
            if sim.put_block(block, centre, clearance=CLEARANCE, settle=SETTLE_TIME, yaw=sim.scene.yaw(place)):
                return block, f"moved from {below[block]} onto {to}"
        return None


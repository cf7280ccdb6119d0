"""Watching an action in MuJoCo: the first contact of every forbidden pair of geoms.

The verdict on an action and the symbolic observation are pure geometry (`world.observation`); this
module holds the part that reads MuJoCo's contacts.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dmptamp.world.grid import TABLE
from dmptamp.world.observation import Touch

__all__ = ["HAND", "ContactWatch"]

HAND = "hand"


class ContactWatch:
    """Records, during one action, the first contact of every forbidden pair of geoms.

    Forbidden: hand–other cube, hand–table, carried cube–other cube.  Contacts of the hand
    with the carried cube, and of any cube with the table, are allowed; so are the carried cube's with
    the blocks it rests on before it is lifted and after it is released (`supports`, between stacks).
    """

    def __init__(self, model: mujoco.MjModel, hand_geoms: np.ndarray, cubes: list[str], carried: str,
                 supports: tuple[str, ...] = ()) -> None:
        labels = [""] * model.ngeom
        for g in hand_geoms:
            labels[g] = HAND
        for name in [*cubes, TABLE]:
            labels[model.geom(name).id] = name
        self._labels = labels
        others = [model.geom(c).id for c in cubes if c != carried]
        forbidden = np.zeros((model.ngeom, model.ngeom), dtype=bool)
        for actor in [*hand_geoms, model.geom(carried).id]:
            forbidden[actor, others] = True
        for support in supports:
            forbidden[model.geom(carried).id, model.geom(support).id] = False
        forbidden[hand_geoms, model.geom(TABLE).id] = True
        # (g1, g2) in either order: a set, as a step's few contacts are looked up one by one (about 3 µs a step
        # where numpy's fancy indexing took 10, of a 60 µs physics step)
        self._forbidden = {(int(a), int(b)) for a, b in zip(*np.nonzero(forbidden | forbidden.T), strict=True)}
        self._actors = set(int(g) for g in hand_geoms) | {model.geom(carried).id}
        self._seen: set[tuple[int, int]] = set()
        self.touches: list[Touch] = []

    def update(self, data: mujoco.MjData, phase: str) -> None:
        """Check the contacts of the last step."""
        if data.ncon == 0:
            return
        for g1, g2 in data.contact.geom.tolist():
            if (g1, g2) not in self._forbidden:
                continue
            actor, other = (g1, g2) if g1 in self._actors else (g2, g1)
            if (actor, other) not in self._seen:
                self._seen.add((actor, other))
                self.touches.append(Touch(float(data.time), phase, self._labels[actor], self._labels[other]))

"""A policy's canonical shapes, remembered: the DMP rollout of θ(r_c, r_L) for the situations met so far.

Grounding a move asks the policy for θ(r_c, r_L) and rolls the DMP out (about 30 µs of a move's 150), and on a
grid the same situations come back: a move with nothing in the way has r_c = the clearance and one of the r_L
values, and cells a pitch apart give the same H / l.  300 actions of 10-action 3 × 3 tasks meet 21 distinct
situations.  So each policy object keeps the canonical paths it has given, read-only: a remembered shape is the
very array `Policy.theta` and `DMP.rollout` gave, bit for bit.

The memo belongs to the policy object (a weak reference: it goes with the policy), not to a grounder, so that
every run of an experiment shares it.
"""

from __future__ import annotations

import threading
import weakref

from dmptamp.arrays import FloatArray
from dmptamp.motion.dmp import DMP
from dmptamp.motion.policy import Policy

__all__ = ["SHAPES_KEPT", "canonical"]

SHAPES_KEPT = 4096   # shapes remembered per policy (~5 kB each); past it the memo starts again


class _Shapes:
    """The memo of one policy: its DMP (`trained.dmp`, as a grounder builds it) and (r_c, r_L) → shape."""

    def __init__(self, policy: Policy) -> None:
        self.dmp = DMP(policy.trained.dmp)
        self.shapes: dict[tuple[float, float], FloatArray] = {}


_MEMOS: dict[int, tuple[weakref.ref[Policy], _Shapes]] = {}   # id(policy) → (the policy, its memo)
_LOCK = threading.Lock()


def _memo(policy: Policy) -> _Shapes:
    with _LOCK:
        found = _MEMOS.get(id(policy))
        if found is not None and found[0]() is policy:
            return found[1]
        key = id(policy)
        memo = _Shapes(policy)

        def forget(_: weakref.ref[Policy]) -> None:   # the policy is gone (before its id can be reused)
            _MEMOS.pop(key, None)

        _MEMOS[key] = (weakref.ref(policy, forget), memo)
        return memo


def canonical(policy: Policy, r_c: float, r_L: float) -> FloatArray:
    """``DMP(policy.trained.dmp).rollout(policy.theta(r_c, r_L))``, read-only, remembered per policy.

    Args:
        policy: the trained policy.
        r_c: the height ratio H / l (eq. 2.12), within the policy's range (`Policy.check`).
        r_L: the steepness (eq. 3.3).

    Returns:
        The canonical path (T+1, 3) from the origin to (l_D, 0, 0); not writeable (it is shared).

    Raises:
        OutOfRangeError: a situation outside the trained range (as `Policy.theta`); nothing is remembered.
    """
    memo = _memo(policy)
    key = (float(r_c), float(r_L))
    shape = memo.shapes.get(key)
    if shape is None:
        shape = memo.dmp.rollout(policy.theta(r_c, r_L))
        shape.flags.writeable = False
        if len(memo.shapes) >= SHAPES_KEPT:
            memo.shapes.clear()
        memo.shapes[key] = shape
    return shape

"""What the motion layer tells the task planner: moves it cannot ground, as constraints of the task
(thesis ch. 4, "limited connectivity"; IDTMP's state constraints, §3.4.1).

A refused ``pickplace s t b`` (no shape within r_c*, no collision-free correction; `grounding.stacks`)
was refused for geometry that a few facts fix: where b stands (the chain of supports under it, down
to its place), where t stands (the same for a block), and where each block in the way stands.  While
all of them hold, the move is the same move between the same boxes, so it is refused again; with
more blocks about it can only need more (r_c is a maximum over the blocks in the way, eq. 2.12).
The constraint says exactly that::

    Forbidden(b, s, t, kept):   pickplace s t b  is not applicable while every fact of `kept` holds
                                (`kept` empty: never)

Each chain is whole because a block's place is fixed only by every fact below it: (on x y) holds
while y stood elsewhere when x was put on it.

Encoding (the ``pickplace`` SAS operators of `task.stacking`).  The operator's precondition gains
¬(k₁ ∧ … ∧ k_n) = ∨ᵢ pos(xᵢ) ≠ yᵢ for kᵢ = (on xᵢ yᵢ).  SAS has neither disjunction nor ≠, so the
operator is written once per choice of i and of a value v ≠ yᵢ of pos(xᵢ), with the prevail
condition pos(xᵢ) = v; several constraints on one operator take one choice each (a product, whose
contradictory combinations are dropped; beyond `MAX_COPIES`, the operator's oldest constraints
are left out, which forbids less and so stays sound).  A `never` constraint drops the operator.  The copies keep
the operator's name, so a plan reads back as before; the split encoding forgets where a held block
came from, so a task with constraints is planned in the pickplace one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from dmptamp.io import JSONObject
from dmptamp.task.strips import Action
from dmptamp.world.stacks import On, Stacks, supports

MAX_COPIES = 4096   # copies of one operator at most: beyond, its oldest constraints are left out of the encoding


@dataclass(frozen=True)
class Forbidden:
    """``pickplace source target block`` may not be planned while every fact of `kept` holds (module
    docstring); `reason` is the refusal it came from, `origin` the action refused."""

    block: str
    source: str
    target: str
    kept: tuple[On, ...]
    reason: str
    origin: str

    @property
    def move(self) -> tuple[str, str, str]:
        return self.source, self.target, self.block

    def to_json(self) -> JSONObject:
        """The JSON of a run's ``constraints`` (a public interface)."""
        return {"kind": "forbidden-move" if self.kept else "never", "action": f"pickplace {' '.join(self.move)}",
                "while": [str(f) for f in self.kept], "reason": self.reason, "from": self.origin}

    def __str__(self) -> str:
        kept = f" while {' '.join(map(str, self.kept))}" if self.kept else ""
        return f"no pickplace {' '.join(self.move)}{kept}"


def chain(stacks: Stacks, block: str) -> tuple[On, ...]:
    """The facts that fix where `block` stands: it on its support, that on its own, down to the place."""
    below = supports(stacks)
    facts, x = [], block
    while x in below:
        facts.append(On(x, below[x]))
        x = below[x]
    return tuple(facts)


def forbid(action: Action, stacks: Stacks, in_way: Iterable[str], reason: str) -> Forbidden:
    """The constraint of a refused `action` in `stacks`: the chains of its block, its target and the blocks
    `in_way` (module docstring)."""
    source, target, block = action.args
    kept: dict[On, None] = {}
    for x in (block, target, *in_way):
        kept.update(dict.fromkeys(chain(stacks, x)))
    kept.pop(On(block, source), None)   # the move's own precondition
    return Forbidden(block, source, target, tuple(sorted(kept, key=str)), reason, str(action))


def holds_in(constraint: Forbidden, stacks: Stacks) -> bool:
    """Whether `constraint` forbids its move in `stacks` (its block on its source and every kept fact true)."""
    below = supports(stacks)
    return below.get(constraint.block) == constraint.source and all(below.get(f.block) == f.support
                                                                    for f in constraint.kept)


def encodable(constraints: Sequence[Forbidden], values: Mapping[str, Sequence[str]]) -> list[Forbidden]:
    """The constraints the SAS task carries: per operator, the newest ones whose copies stay within `MAX_COPIES`
    (the older give way: forbidding less stays sound; grounding ahead refuses such a move again)."""
    newest_first: dict[tuple[str, str, str], list[Forbidden]] = {}
    for c in reversed(constraints):
        on_move = newest_first.setdefault(c.move, [])
        copies = math.prod(sum(len(values[f.block]) - 1 for f in k.kept) for k in [*on_move, c])
        if not on_move or copies <= MAX_COPIES:
            on_move.append(c)
    kept = {id(c) for group in newest_first.values() for c in group}
    return [c for c in constraints if id(c) in kept]


def prevail_choices(constraints: Sequence[Forbidden], variable: Mapping[str, int],
                    values: Mapping[str, Sequence[str]]) -> list[tuple[tuple[int, int], ...]]:
    """The extra prevail conditions of each copy of an operator that `constraints` (all on it) restrict:
    (variable, value) pairs, sorted, one tuple per copy; no copy when one of them is a `never`.
    `variable[x]` is pos(x)'s SAS variable, `values[x]` its values in order (module docstring)."""
    options = [[(variable[f.block], k) for f in c.kept for k, v in enumerate(values[f.block]) if v != f.support]
               for c in constraints]
    copies = []
    for pick in itertools.product(*options):
        chosen = dict(pick)
        if len(chosen) == len(set(pick)):   # no variable given two values
            copies.append(tuple(sorted(set(pick))))
    return list(dict.fromkeys(copies))

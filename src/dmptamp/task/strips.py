"""STRIPS semantics: plan steps, grounding, successor states and plan validation.

A state s is the set of ground atoms that hold.  A ground action a with precondition pre(a),
add list add(a) and delete list del(a) is applicable in s when pre(a) ⊆ s, and leads to

    s' = (s − del(a)) ∪ add(a)

(delete before add, the convention of PDDL and Fast Downward).  A plan a1 … an is valid when each
a_i is applicable in s_{i−1}, starting from the initial state s_0, and the goal G ⊆ s_n.
"""

from __future__ import annotations

from dataclasses import dataclass

from dmptamp.errors import InvalidPlanError, PDDLError
from dmptamp.task.pddl import Atom, Domain, Problem


@dataclass(frozen=True)
class Action:
    """One plan step: an action name and its arguments, e.g. ``pickplace cell11 cell19 cube3``."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return " ".join((self.name, *self.args))

    @classmethod
    def parse(cls, text: str) -> Action:
        """``pickplace cell11 cell19 cube3`` or ``(pickplace cell11 cell19 cube3)``, any case."""
        words = text.strip().removeprefix("(").removesuffix(")").lower().split()
        if not words:
            raise PDDLError(f"empty plan step {text!r}")
        return cls(words[0], tuple(words[1:]))

    # pickplace ?from ?to ?cube (Table 3.1)
    @property
    def source(self) -> str:
        return self._pickplace_arg(0)

    @property
    def target(self) -> str:
        return self._pickplace_arg(1)

    @property
    def cube(self) -> str:
        return self._pickplace_arg(2)

    def _pickplace_arg(self, i: int) -> str:
        if self.name != "pickplace" or len(self.args) != 3:
            raise AttributeError(f"'{self}' is not a pickplace action")
        return self.args[i]


@dataclass(frozen=True)
class GroundAction:
    precondition: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]


def ground(domain: Domain, problem: Problem, action: Action) -> GroundAction:
    """Substitute the action's arguments into its schema; names and types must match the problem."""
    schema = domain.actions.get(action.name)
    if schema is None:
        raise PDDLError(f"unknown action '{action.name}' in '{action}' "
                        f"(the domain '{domain.name}' defines: {', '.join(sorted(domain.actions))})")
    if len(action.args) != len(schema.parameters):
        raise PDDLError(f"'{action}': {action.name} takes {len(schema.parameters)} argument(s), got {len(action.args)}")
    binding: dict[str, str] = {}
    for arg, (var, type_) in zip(action.args, schema.parameters):
        if arg not in problem.objects:
            raise PDDLError(f"'{action}': unknown object '{arg}' (not declared in {problem.path})")
        if not domain.is_subtype(problem.objects[arg], type_):
            raise PDDLError(f"'{action}': '{arg}' is a {problem.objects[arg]}, but {var} must be a {type_}")
        binding[var] = arg

    def substitute(atoms: tuple[Atom, ...]) -> frozenset[Atom]:
        return frozenset((atom[0], *(binding.get(t, t) for t in atom[1:])) for atom in atoms)

    return GroundAction(substitute(schema.precondition), substitute(schema.add), substitute(schema.delete))


def successor(state: frozenset[Atom], action: GroundAction) -> frozenset[Atom]:
    """s' = (s − del(a)) ∪ add(a), for an action applicable in s."""
    return (state - action.delete) | action.add


def validate_plan(domain: Domain, problem: Problem, plan: list[Action]) -> frozenset[Atom]:
    """Check `plan` from the problem's initial state; return the final state, or raise InvalidPlanError."""
    state = problem.init
    for step, action in enumerate(plan, start=1):
        grounded = ground(domain, problem, action)
        missing = sorted(grounded.precondition - state)
        if missing:
            raise InvalidPlanError(f"step {step} ({action}) is not applicable: "
                                   f"({' '.join(missing[0])}) does not hold")
        state = successor(state, grounded)
    unmet = [atom for atom in problem.goal if atom not in state]
    if unmet:
        raise InvalidPlanError(f"the plan ends after {len(plan)} step(s) without reaching the goal: "
                               f"({' '.join(unmet[0])}) does not hold")
    return state

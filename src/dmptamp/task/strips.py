"""STRIPS semantics: plan steps, instantiation, successor states and plan validation.

A state s is the set of atoms over objects that hold.  Instantiating an action schema substitutes
a plan step's arguments (objects) for its parameters.  (In this project "grounding" means something
else: turning an action into hand paths, see `dmptamp.grounding`.)  An instantiated action a with
positive precondition pre⁺(a), negative precondition pre⁻(a), add list add(a) and delete list
del(a) is applicable in s when

    pre⁺(a) ⊆ s,  pre⁻(a) ∩ s = ∅,  and each (= x y) of a has x = y and each (not (= x y)) has x ≠ y,

and leads to

    s' = (s − del(a)) ∪ add(a)

(delete before add, the convention of PDDL and Fast Downward).  A plan a1 … an is valid when each
a_i is applicable in s_{i−1}, starting from the initial state s_0, and the goal holds in s_n:
G⁺ ⊆ s_n, G⁻ ∩ s_n = ∅, and its (in)equalities between objects hold.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from dmptamp.errors import InvalidPlanError, PDDLError
from dmptamp.task.pddl import Domain, Problem
from dmptamp.task.pddl_syntax import EQUALITY, Atom, literal_text


@dataclass(frozen=True)
class Action:
    """One plan step: an action name and its arguments, e.g. ``pickplace cell11 cell19 cube3``."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return " ".join((self.name, *self.args))

    @classmethod
    def parse(cls, text: str) -> Action:
        """A plan step from its text: ``pickplace cell11 cell19 cube3`` or ``(pickplace cell11 cell19 cube3)``.

        Args:
            text: the step: the action's name and its arguments, separated by white space, in parentheses or
                not, in any case.

        Returns:
            The action, its name and arguments in lower case.

        Raises:
            PDDLError: the text names no action (an `InputError`, exit code 2).
        """
        words = text.strip().removeprefix("(").removesuffix(")").lower().split()
        if not words:
            raise PDDLError(f"empty plan step {text!r}")
        return cls(words[0], tuple(words[1:]))

    # pickplace ?from ?to ?cube (Table 3.1)
    @property
    def source(self) -> str:
        """The cell (or support) the cube leaves: `pickplace`'s first argument (Table 3.1)."""
        return self._pickplace_arg(0)

    @property
    def target(self) -> str:
        """The cell (or support) the cube goes to: `pickplace`'s second argument."""
        return self._pickplace_arg(1)

    @property
    def cube(self) -> str:
        """The cube (block) moved: `pickplace`'s third argument."""
        return self._pickplace_arg(2)

    def _pickplace_arg(self, i: int) -> str:
        if self.name != "pickplace" or len(self.args) != 3:
            raise AttributeError(f"'{self}' is not a pickplace action")
        return self.args[i]


@dataclass(frozen=True)
class InstantiatedAction:
    """An action schema with objects for its parameters: the sets of the module's semantics."""

    precondition: frozenset[Atom]  # pre⁺: must hold
    add: frozenset[Atom]
    delete: frozenset[Atom]
    negative_precondition: frozenset[Atom] = frozenset()  # pre⁻: must not hold
    equal: tuple[tuple[str, str], ...] = ()  # pairs of objects that must be the same
    distinct: tuple[tuple[str, str], ...] = ()  # pairs of objects that must differ

    def violated(self, state: frozenset[Atom]) -> str | None:
        """The first precondition literal that does not hold in `state`, as PDDL text; None when applicable."""
        return _violated(state, self.precondition, self.negative_precondition, self.equal, self.distinct)


def _violated(state: frozenset[Atom], positive: Iterable[Atom], negative: Iterable[Atom],
              equal: Iterable[tuple[str, str]], distinct: Iterable[tuple[str, str]]) -> str | None:
    """The first literal of a conjunction over objects that is false in `state`, as PDDL text; None: all hold.

    First an (in)equality (they depend on the objects alone), then a missing atom, then a present negated one,
    each in sorted order.
    """
    for x, y in equal:
        if x != y:
            return literal_text(True, (EQUALITY, x, y))
    for x, y in distinct:
        if x == y:
            return literal_text(False, (EQUALITY, x, y))
    missing = sorted(atom for atom in positive if atom not in state)
    if missing:
        return literal_text(True, missing[0])
    present = sorted(atom for atom in negative if atom in state)
    if present:
        return literal_text(False, present[0])
    return None


def instantiate(domain: Domain, problem: Problem, action: Action) -> InstantiatedAction:
    """Substitute the action's arguments into its schema; names and types must match the problem."""
    schema = domain.actions.get(action.name)
    if schema is None:
        raise PDDLError(f"unknown action '{action.name}' in '{action}' "
                        f"(the domain '{domain.name}' defines: {', '.join(sorted(domain.actions))})")
    if len(action.args) != len(schema.parameters):
        raise PDDLError(f"'{action}': {action.name} takes {len(schema.parameters)} argument(s), got {len(action.args)}")
    binding: dict[str, str] = {}
    for arg, (var, type_) in zip(action.args, schema.parameters, strict=True):
        if arg not in problem.objects:
            raise PDDLError(f"'{action}': unknown object '{arg}' (not declared in {problem.path})")
        if not domain.is_subtype(problem.objects[arg], type_):
            raise PDDLError(f"'{action}': '{arg}' is a {problem.objects[arg]}, but {var} must be a {type_}")
        binding[var] = arg

    def substitute(atoms: tuple[Atom, ...]) -> frozenset[Atom]:
        return frozenset((atom[0], *(binding.get(t, t) for t in atom[1:])) for atom in atoms)

    def pairs(terms: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
        return tuple((binding.get(x, x), binding.get(y, y)) for x, y in terms)

    return InstantiatedAction(substitute(schema.precondition), substitute(schema.add), substitute(schema.delete),
                              substitute(schema.negative_precondition), pairs(schema.equal), pairs(schema.distinct))



def successor(state: frozenset[Atom], action: InstantiatedAction) -> frozenset[Atom]:
    """The successor s' = (s − del(a)) ∪ add(a) of state s, for an action applicable in s."""
    return (state - action.delete) | action.add


def validate_plan(domain: Domain, problem: Problem, plan: list[Action]) -> frozenset[Atom]:
    """Check `plan` from the problem's initial state; return the final state, or raise InvalidPlanError."""
    state = problem.init
    for step, action in enumerate(plan, start=1):
        instantiated = instantiate(domain, problem, action)
        failing = instantiated.violated(state)
        if failing:
            raise InvalidPlanError(f"step {step} ({action}) is not applicable: {failing} does not hold")
        state = successor(state, instantiated)
    unmet = _violated(state, problem.goal, problem.goal_negative, problem.goal_equal, problem.goal_distinct)
    if unmet:
        raise InvalidPlanError(f"the plan ends after {len(plan)} step(s) without reaching the goal: "
                               f"{unmet} does not hold")
    return state

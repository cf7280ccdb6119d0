"""Reading PDDL: text → s-expressions → a checked STRIPS domain and problem (thesis §2.1, Tables 2.1, 2.2).

The fragment read is STRIPS with typing — what Tables 2.1, 2.2 and 3.1 use: typed objects and
constants, predicates, actions whose precondition is a conjunction of atoms and whose effect is a
conjunction of atoms and negated atoms, an initial state of atoms and a goal that is a conjunction
of atoms — plus two requirements of many competition (IPC) domains, each only where declared:

- ``:negative-preconditions``: ``(not atom)`` in a precondition or the goal (the atom must not hold);
- ``:equality``: ``(= t1 t2)`` and ``(not (= t1 t2))`` in a precondition or the goal, over parameters,
  constants and objects (``=`` is built in, not a declared predicate).

Anything outside it is refused with a message, not half-understood.

Every error names the file and the line: this reader is the gate in front of both planner
backends, so once a domain and problem pass it, Fast Downward and pyperplan see exactly the tokens
checked here (lower-cased, as PDDL is case-insensitive).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from dmptamp.errors import PDDLError
from dmptamp.io import read_bytes
from dmptamp.task.pddl_syntax import (
    EQUALITY,
    ROOT_TYPE,
    SUPPORTED_REQUIREMENTS,
    Atom,
    Reader,
    atoms_of,
    check_type,
    pairs_of,
)
from dmptamp.task.sexpr import SExpr, SList, Token, plain, read_sexpr


@dataclass(frozen=True)
class ActionSchema:
    """A STRIPS operator schema; s' = (s − delete) ∪ add.

    Applicable (once its parameters are bound) when every `precondition` atom holds, no
    `negative_precondition` atom holds, the two terms of each pair in `equal` are the same object
    and those of each pair in `distinct` are different objects.
    """

    name: str
    parameters: tuple[tuple[str, str], ...]  # (variable, type)
    precondition: tuple[Atom, ...]  # the positive atoms, over the parameters and the domain's constants
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]
    negative_precondition: tuple[Atom, ...] = ()  # (not atom): must not hold (:negative-preconditions)
    equal: tuple[tuple[str, str], ...] = ()  # (= t1 t2) (:equality)
    distinct: tuple[tuple[str, str], ...] = ()  # (not (= t1 t2)) (:equality)


@dataclass(frozen=True)
class Domain:
    name: str
    path: str
    text: str
    sexpr: SList
    types: dict[str, str]  # type → its parent type; the root type "object" has none
    constants: dict[str, str]  # name → type
    predicates: dict[str, tuple[str, ...]]  # name → types of its parameters
    actions: dict[str, ActionSchema]
    requirements: frozenset[str] = frozenset()  # as declared, e.g. {":strips", ":typing"}

    def is_subtype(self, type_: str, of: str) -> bool:
        while type_ != of:
            if type_ == ROOT_TYPE:
                return False
            type_ = self.types[type_]
        return True


@dataclass(frozen=True)
class Problem:
    """The goal holds in a state s when every `goal` atom is in s, no `goal_negative` atom is, and each
    pair of `goal_equal` names one object and each pair of `goal_distinct` two (true or false
    whatever the state: the goal's terms are objects)."""

    name: str
    path: str
    text: str
    sexpr: SList
    objects: dict[str, str]  # name → type; the domain's constants included
    init: frozenset[Atom]
    goal: tuple[Atom, ...]  # the positive atoms
    init_lines: dict[Atom, int]  # line of each atom, for messages
    goal_lines: dict[Atom, int]
    goal_negative: tuple[Atom, ...] = ()  # (not atom) (:negative-preconditions)
    goal_negative_lines: dict[Atom, int] = field(default_factory=dict)
    goal_equal: tuple[tuple[str, str], ...] = ()  # (= o1 o2) (:equality)
    goal_distinct: tuple[tuple[str, str], ...] = ()  # (not (= o1 o2)) (:equality)
    requirements: frozenset[str] = frozenset()  # those of the domain and of the problem


def read_text(path: str | Path) -> str:
    """A PDDL (or task) file's text: a regular file of at most `io.MAX_INPUT_BYTES`, UTF-8."""
    try:
        return read_bytes(path, "").decode("utf-8-sig")   # a byte order mark some editors write first left out
    except UnicodeDecodeError:
        raise PDDLError(f"{path}: not a text file (expected UTF-8 PDDL)") from None


def read_domain(path: str | Path) -> Domain:
    return parse_domain(read_text(path), str(path))


def read_problem(path: str | Path, domain: Domain) -> Problem:
    return parse_problem(read_text(path), domain, str(path))


class _DomainSections:
    """What the sections of a domain declare, as they are read (`parse_domain`)."""

    def __init__(self, reader: Reader) -> None:
        self.reader = reader
        self.types: dict[str, str] = {}
        self.constants: dict[str, str] = {}
        self.predicates: dict[str, tuple[str, ...]] = {}
        self.action_sections: list[SList] = []
        self.requirements: frozenset[str] = frozenset()

    def read(self, keyword: Token, section: SList) -> None:
        reader = self.reader
        if keyword == ":requirements":
            self.requirements = reader.requirements(section)
        elif keyword == ":types":
            for type_name, parent in reader.typed_list(section[1:], "type"):
                self.types[type_name] = parent
        elif keyword == ":constants":
            for const, type_ in reader.typed_list(section[1:], "constant"):
                if const in self.constants:
                    raise reader.fail(const, f"constant '{const}' is declared twice")
                self.constants[const] = type_
        elif keyword == ":predicates":
            self.predicate_list(section)
        elif keyword == ":action":
            self.action_sections.append(section)
        elif keyword in (":functions", ":derived", ":durative-action", ":axiom"):
            raise reader.fail(keyword, f"'{keyword}' is not supported; dmptamp reads STRIPS domains "
                                       f"with {', '.join(SUPPORTED_REQUIREMENTS[1:])}")
        else:
            raise reader.fail(keyword, f"unknown domain section '{keyword}'")

    def predicate_list(self, section: SList) -> None:
        reader = self.reader
        for pred in section[1:]:
            pred = reader.list_(pred, "a predicate like (on ?cell ?obj)", section)
            if not pred:
                raise reader.fail(pred, "empty predicate declaration")
            pname = reader.word(pred[0], "predicate name")
            if pname in self.predicates:
                raise reader.fail(pname, f"predicate '{pname}' is declared twice")
            self.predicates[pname] = tuple(t for _, t in reader.typed_list(pred[1:], "parameter", variables=True))

    def check_types(self) -> None:
        """Types may name parents declared later in the list: checked once all are known.  (The
        dictionaries hold Tokens, which are strings that remember their line.)"""
        reader, types = self.reader, self.types
        for declared, declared_parent in types.items():
            assert isinstance(declared, Token) and isinstance(declared_parent, Token)   # the reader stored Tokens
            check_type(reader, types, declared_parent)
            seen: set[str] = {declared}
            above: str = declared_parent
            while above != ROOT_TYPE:
                if above in seen:
                    raise reader.fail(declared, f"type '{declared}' is its own supertype")
                seen.add(above)
                above = types[above]
        for used in [*self.constants.values(), *(t for types_of in self.predicates.values() for t in types_of)]:
            assert isinstance(used, Token)   # the reader stored Tokens
            check_type(reader, types, used)

    def actions(self) -> dict[str, ActionSchema]:
        actions: dict[str, ActionSchema] = {}
        for section in self.action_sections:
            schema = _parse_action(self.reader, section, self, self.requirements)
            if schema.name in actions:
                raise self.reader.fail(section, f"action '{schema.name}' is defined twice")
            actions[schema.name] = schema
        return actions


def parse_domain(text: str, path: str = "<domain>") -> Domain:
    reader = Reader(path)
    top = read_sexpr(text, path)
    name = reader.header(top, "domain")
    sections = _DomainSections(reader)
    for keyword, section in reader.sections(top):
        sections.read(keyword, section)
    sections.check_types()
    actions = sections.actions()
    return Domain(str(name), path, text, top, sections.types, sections.constants, sections.predicates, actions,
                  sections.requirements)


def _parse_action(reader: Reader, section: SList, declared: _DomainSections,
                  requirements: frozenset[str]) -> ActionSchema:
    """`(:action NAME :parameters (…) :precondition F :effect F)`."""
    if len(section) < 2:
        raise reader.fail(section, "missing action name after ':action'")
    name = reader.word(section[1], "action name")
    fields: dict[str, SExpr] = {}
    rest = section[2:]
    for i in range(0, len(rest), 2):
        key = rest[i]
        if key not in (":parameters", ":precondition", ":effect"):
            raise reader.fail(key, f"unexpected '{plain(key)}' in action '{name}' "
                                   f"(expected :parameters, :precondition or :effect)")
        if i + 1 == len(rest):
            raise reader.fail(key, f"'{key}' of action '{name}' has no value")
        fields[str(key)] = rest[i + 1]
    params = reader.typed_list(reader.list_(fields.get(":parameters", SList(section.line)), "parameters", section),
                               "parameter", variables=True)
    for _, type_ in params:
        check_type(reader, declared.types, type_)
    terms = {str(v) for v, _ in params} | set(declared.constants)
    predicates = declared.predicates
    pre = reader.conjunction(fields.get(":precondition", SList(section.line)), predicates, terms, "precondition",
                             requirements)
    eff = reader.conjunction(fields.get(":effect", SList(section.line)), predicates, terms, "effect", requirements)
    return ActionSchema(
        name=str(name),
        parameters=tuple((str(v), t) for v, t in params),
        precondition=tuple(atoms_of(pre, True)),
        add=tuple(atoms_of(eff, True)),
        delete=tuple(atoms_of(eff, False)),
        negative_precondition=tuple(atoms_of(pre, False)),
        equal=pairs_of(pre, True),
        distinct=pairs_of(pre, False),
    )


def _init_atom(reader: Reader, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str]) -> Atom:
    """An atom of `(:init …)`: over a declared predicate, not `=`."""
    atom = reader.atom(expr, predicates, terms)
    if atom[0] == EQUALITY:
        raise reader.fail(expr, "(= …) cannot be part of :init; an object equals itself and nothing else")
    return atom


class _ProblemSections:
    """What the sections of a problem declare, as they are read (`parse_problem`)."""

    def __init__(self, reader: Reader, domain: Domain) -> None:
        self.reader, self.domain = reader, domain
        self.objects = dict(domain.constants)
        self.init_section: SList | None = None
        self.goal_expr: SExpr | None = None
        self.requirements = domain.requirements

    def read(self, keyword: Token, section: SList) -> None:
        reader, domain = self.reader, self.domain
        if keyword == ":domain":
            if len(section) != 2 or section[1] != domain.name:
                raise reader.fail(section, f"expected (:domain {domain.name}): "
                                           f"{domain.path} defines domain '{domain.name}', "
                                           f"not {' '.join(map(str, plain(section)[1:])) or 'nothing'}")
        elif keyword == ":requirements":
            self.requirements = self.requirements | reader.requirements(section)
        elif keyword == ":objects":
            self.object_list(section)
        elif keyword == ":init":
            self.init_section = section
        elif keyword == ":goal":
            if len(section) != 2:
                raise reader.fail(section, "(:goal …) takes exactly one formula; join atoms with (and …)")
            self.goal_expr = section[1]
        elif keyword == ":metric":
            raise reader.fail(keyword, "':metric' is not supported; every action costs 1")
        else:
            raise reader.fail(keyword, f"unknown problem section '{keyword}'")

    def object_list(self, section: SList) -> None:
        for obj, type_ in self.reader.typed_list(section[1:], "object"):
            if obj in self.objects:
                what = "a constant of the domain" if obj in self.domain.constants else "declared twice"
                raise self.reader.fail(obj, f"object '{obj}' is {what}")
            check_type(self.reader, self.domain.types, type_)
            self.objects[obj] = type_


def parse_problem(text: str, domain: Domain, path: str = "<problem>") -> Problem:
    reader = Reader(path)
    top = read_sexpr(text, path)
    name = reader.header(top, "problem")
    sections = _ProblemSections(reader, domain)
    for keyword, section in reader.sections(top):
        sections.read(keyword, section)
    if sections.init_section is None:
        raise reader.fail(top, "the problem has no (:init …) section")
    if sections.goal_expr is None:
        raise reader.fail(top, "the problem has no (:goal …) section")
    objects, terms = sections.objects, set(sections.objects)
    init = [(True, _init_atom(reader, a, domain.predicates, terms), a.line) for a in sections.init_section[1:]]
    goal = reader.conjunction(sections.goal_expr, domain.predicates, terms, "goal", sections.requirements)
    for _, atom, line in init + goal:
        for k, (arg, wanted) in enumerate(zip(atom[1:], domain.predicates.get(atom[0], ()), strict=False), start=1):
            if not domain.is_subtype(objects[arg], wanted):
                raise PDDLError(f"{path}:{line}: ({' '.join(atom)}): '{arg}' is a {objects[arg]}, "
                                f"but argument {k} of '{atom[0]}' must be a {wanted}")
    goal_lines, negative_lines = atoms_of(goal, True), atoms_of(goal, False)
    return Problem(str(name), path, text, top, objects, frozenset(a for _, a, _ in init), tuple(goal_lines),
                   {a: line for _, a, line in init}, goal_lines, tuple(negative_lines), negative_lines,
                   pairs_of(goal, True), pairs_of(goal, False), sections.requirements)

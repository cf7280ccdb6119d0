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

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeAlias

from dmptamp.errors import InputError, PDDLError

# An atom: the predicate's name followed by its arguments (objects, or variables in a schema),
# e.g. ("on", "cell11", "cube3").
Atom = tuple[str, ...]

ROOT_TYPE = "object"
SUPPORTED_REQUIREMENTS = (":strips", ":typing", ":equality", ":negative-preconditions")
EQUALITY = "="  # the built-in predicate of :equality; a literal (= t1 t2) is kept as the atom ("=", t1, t2)
_NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")
_VARIABLE = re.compile(r"\?[a-z][a-z0-9_-]*\Z")
_TOKEN = re.compile(r"[()]|[^\s()]+")
_UNSUPPORTED_FORMULAS = ("or", "imply", "exists", "forall", "when", "increase", "decrease", "assign")


class Token(str):
    """A lower-cased word of the input that remembers its line."""

    line: int

    def __new__(cls, text: str, line: int) -> Token:
        token = super().__new__(cls, text)
        token.line = line
        return token


class SList(list["SExpr"]):
    """A parenthesised list of the input (tokens and lists) that remembers the line of its '('."""

    def __init__(self, line: int) -> None:
        super().__init__()
        self.line = line


SExpr = Token | SList
Plain: TypeAlias = "str | list[Plain]"   # an expression as nested lists of plain strings


MAX_DEPTH = 200  # the readers below recurse; a deeper file is refused before they see it


def read_sexpr(text: str, path: str) -> SList:
    """Parse the one top-level parenthesised expression of a PDDL file; ';' starts a comment."""
    stack: list[SList] = []
    top: SList | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        for match in _TOKEN.finditer(line.split(";", 1)[0]):
            word = match.group()
            if top is not None:
                raise PDDLError(f"{path}:{lineno}: unexpected '{word}' after the end of the definition")
            if word == "(":
                if len(stack) >= MAX_DEPTH:
                    raise PDDLError(f"{path}:{lineno}: expressions nested more than {MAX_DEPTH} deep; "
                                    "no grid task needs that, check the parentheses")
                opened = SList(lineno)
                if stack:
                    stack[-1].append(opened)
                stack.append(opened)
            elif word == ")":
                if not stack:
                    raise PDDLError(f"{path}:{lineno}: unmatched ')'")
                closed = stack.pop()
                if not stack:
                    top = closed
            elif not stack:
                raise PDDLError(f"{path}:{lineno}: expected '(' to start the definition, got '{word}'")
            else:
                stack[-1].append(Token(word.lower(), lineno))
    if stack:
        unclosed = _missing_paren(stack[0]) or stack[-1]
        raise PDDLError(f"{path}:{unclosed.line}: '(' is never closed; add the missing ')'")
    if top is None:
        raise PDDLError(f"{path}: empty file, expected (define ...)")
    return top


_CONNECTIVES = ("define", "and", "not", *_UNSUPPORTED_FORMULAS)


def _missing_paren(expr: SList) -> SList | None:
    """Where a ')' is missing, when the file ends unbalanced.

    The '(' left open at the end is usually the outermost one, far from the mistake: a list
    missing its ')' swallows what follows it.  In PDDL two things cannot swallow anything: an atom
    or a parameter list (a list starting with a name or variable that is not a connective) holds
    no lists, and only `define` holds sections like `(:init …)`.  The first list breaking either
    rule is the one that is not closed.
    """
    for item in expr:
        if isinstance(item, SList):
            head = expr[0] if expr else None
            atom_like = isinstance(head, Token) and not head.startswith(":") and head not in _CONNECTIVES
            section = bool(item) and isinstance(item[0], Token) and item[0].startswith(":")
            if atom_like or (section and head != "define"):
                return expr
            inner = _missing_paren(item)
            if inner is not None:
                return inner
    return None


def literal_text(positive: bool, atom: Atom) -> str:
    """A literal as PDDL text: (on a b), (not (on a b)), (= a b) or (not (= a b))."""
    text = f"({' '.join(atom)})"
    return text if positive else f"(not {text})"


def plain(expr: SExpr) -> Plain:
    """The expression as plain nested lists of plain strings (what Fast Downward's parser takes)."""
    if isinstance(expr, SList):
        return [plain(item) for item in expr]
    return str(expr)


# A literal of a conjunction: (positive, atom, line); (= t1 t2) is the atom ("=", t1, t2).
Literal = tuple[bool, Atom, int]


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
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise PDDLError(f"{path}: not a text file (expected UTF-8 PDDL)") from None


def read_domain(path: str | Path) -> Domain:
    return parse_domain(read_text(path), str(path))


def read_problem(path: str | Path, domain: Domain) -> Problem:
    return parse_problem(read_text(path), domain, str(path))


class _Reader:
    """Shared checks of one file; every failure is a PDDLError pointing at a line of `path`."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: SExpr, message: str) -> PDDLError:
        return PDDLError(f"{self.path}:{where.line}: {message}")

    def word(self, expr: SExpr, what: str) -> Token:
        if not isinstance(expr, Token):
            raise self.fail(expr, f"expected {what}, got a list")
        if not _NAME.match(expr):
            raise self.fail(expr, f"'{expr}' is not a valid {what} "
                                  "(letters, digits, '-' and '_', starting with a letter)")
        return expr

    def list_(self, expr: SExpr | None, what: str, parent: SList) -> SList:
        if expr is None:
            raise self.fail(parent, f"missing {what}")
        if not isinstance(expr, SList):
            raise self.fail(expr, f"expected {what} in parentheses, got '{expr}'")
        return expr

    def header(self, top: SList, kind: str) -> Token:
        """`(define (KIND NAME) ...)`; returns NAME."""
        if not top or top[0] != "define":
            raise self.fail(top, f"expected (define ({kind} NAME) ...)")
        head = self.list_(top[1] if len(top) > 1 else None, f"({kind} NAME)", top)
        if len(head) != 2 or head[0] != kind:
            raise self.fail(head, f"expected ({kind} NAME)")
        return self.word(head[1], f"{kind} name")

    def sections(self, top: SList) -> list[tuple[Token, SList]]:
        """The `(:keyword ...)` sections after the header; only `:action` may come more than once."""
        result: list[tuple[Token, SList]] = []
        for item in top[2:]:
            section = self.list_(item, "a section like (:init ...)", top)
            if not section or not isinstance(section[0], Token) or not section[0].startswith(":"):
                raise self.fail(section, "expected a section starting with a keyword, like (:init ...)")
            if section[0] != ":action" and section[0] in (keyword for keyword, _ in result):
                raise self.fail(section, f"'{section[0]}' appears twice; merge the two sections")
            result.append((section[0], section))
        return result

    def requirements(self, section: SList) -> frozenset[str]:
        """The keywords of `(:requirements …)`, each one of SUPPORTED_REQUIREMENTS."""
        for item in section[1:]:
            if not isinstance(item, Token) or item not in SUPPORTED_REQUIREMENTS:
                *first, last = SUPPORTED_REQUIREMENTS
                raise self.fail(item, f"requirement '{plain(item)}' is not supported; dmptamp reads STRIPS domains "
                                      f"with {', '.join(first)} and {last}")
        return frozenset(map(str, section[1:]))

    def typed_list(self, items: list[SExpr], kind: str, variables: bool = False) -> list[tuple[Token, Token]]:
        """`a b - t c - u d` → [(a, t), (b, t), (c, u), (d, object)]; `kind` names one item ("object")."""
        what = f"{kind}s"
        result: list[tuple[Token, Token]] = []
        pending: list[Token] = []
        i = 0
        while i < len(items):
            item = items[i]
            if item == "-":
                if i + 1 == len(items):
                    raise self.fail(item, f"'-' must be followed by a type in the list of {what}")
                type_ = items[i + 1]
                if isinstance(type_, SList):
                    raise self.fail(type_, "'(either ...)' types are not supported; declare a common supertype")
                if not pending:
                    raise self.fail(item, f"'- {type_}' has no {what} before it")
                result += [(name, self.word(type_, "type name")) for name in pending]
                pending = []
                i += 2
                continue
            if not isinstance(item, Token):
                raise self.fail(item, f"expected a name in the list of {what}, got a list")
            if variables and not _VARIABLE.match(item):
                raise self.fail(item, f"expected a variable like ?x in the list of {what}, got '{item}'")
            if not variables:
                self.word(item, f"{kind} name")
            pending.append(item)
            i += 1
        return result + [(name, Token(ROOT_TYPE, name.line)) for name in pending]

    def atom(self, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str]) -> Atom:
        """`(pred t1 … tn)` with a declared predicate of arity n and every term in `terms`."""
        if not isinstance(expr, SList) or not expr:
            raise self.fail(expr, f"expected an atom like (on cell11 cube1), got '{plain(expr)}'")
        head = expr[0]
        if not isinstance(head, Token):
            raise self.fail(expr, "expected a predicate name after '('")
        if head in _UNSUPPORTED_FORMULAS:
            raise self.fail(head, f"'{head}' is not supported; dmptamp reads STRIPS: conjunctions of atoms")
        if head in ("and", "not"):
            raise self.fail(expr, f"expected an atom, got '({head} …)'; (not …) takes one atom, "
                                  "and (and …) only joins literals at the top")
        if head == EQUALITY:
            arity = 2
        elif head not in predicates:
            raise self.fail(head, f"unknown predicate '{head}' (declared: {', '.join(sorted(predicates)) or 'none'})")
        else:
            arity = len(predicates[head])
        args = expr[1:]
        if len(args) != arity:
            raise self.fail(expr, f"'{head}' takes {arity} argument(s), got {len(args)}")
        for arg in args:
            if not isinstance(arg, Token):
                raise self.fail(arg, f"expected a name as argument of '{head}', got a list")
            if arg not in terms:
                kind = "variable" if arg.startswith("?") else "object"
                hint = "declare it in :parameters" if kind == "variable" else "declare it in :objects or :constants"
                raise self.fail(arg, f"unknown {kind} '{arg}' in ({head} …); {hint}")
        return (str(head), *map(str, args))

    def conjunction(self, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str], where: str,
                    requirements: frozenset[str]) -> list[Literal]:
        """Flatten `()`, a literal or `(and …)` into (positive, atom, line) triples.

        `where` is "effect" (atoms and (not atom): the add and delete lists), "precondition" or
        "goal" (atoms; (not atom) with :negative-preconditions; (= t1 t2) and (not (= t1 t2)) with
        :equality, both among the `requirements` declared).
        """
        if isinstance(expr, SList) and not expr:
            return []
        if isinstance(expr, SList) and expr[0] == "and":
            return [lit for part in expr[1:] for lit in self.conjunction(part, predicates, terms, where, requirements)]
        inner, positive = expr, True
        if isinstance(expr, SList) and expr[0] == "not":
            if len(expr) != 2:
                raise self.fail(expr, "(not …) takes exactly one atom")
            inner, positive = expr[1], False
        atom = self.atom(inner, predicates, terms)
        self.check_literal(expr, atom, positive, where, requirements)
        return [(positive, atom, expr.line)]

    def check_literal(self, expr: SExpr, atom: Atom, positive: bool, where: str, requirements: frozenset[str]) -> None:
        """Refuse a literal that `where` does not allow, or that needs a requirement not declared."""
        declare = "the domain" if where == "precondition" else "the domain or the problem"
        if atom[0] == EQUALITY:
            if where == "effect":
                raise self.fail(expr, "(= …) cannot be an effect; equality is tested in a precondition or goal")
            if ":equality" not in requirements:
                raise self.fail(expr, f"equality (= …) needs (:requirements :equality); add it to {declare}")
        elif not positive and where != "effect" and ":negative-preconditions" not in requirements:
            raise self.fail(expr, f"negative {where}s need (:requirements :negative-preconditions); "
                                  f"add it to {declare}")


def _atoms(literals: list[Literal], positive: bool) -> dict[Atom, int]:
    """The atoms of the literals of one sign, equalities left out, each with its line (in their order)."""
    return {atom: line for sign, atom, line in literals if sign == positive and atom[0] != EQUALITY}


def _pairs(literals: list[Literal], positive: bool) -> tuple[tuple[str, str], ...]:
    """The two terms of each (= t1 t2) (positive) or (not (= t1 t2)) among the literals."""
    return tuple((atom[1], atom[2]) for sign, atom, _ in literals if sign == positive and atom[0] == EQUALITY)


def _check_type(reader: _Reader, types: dict[str, str], type_: Token) -> None:
    if type_ != ROOT_TYPE and type_ not in types:
        raise reader.fail(type_, f"unknown type '{type_}' (declared: {', '.join(sorted(types)) or 'none'})")


def parse_domain(text: str, path: str = "<domain>") -> Domain:
    reader = _Reader(path)
    top = read_sexpr(text, path)
    name = reader.header(top, "domain")
    types: dict[str, str] = {}
    constants: dict[str, str] = {}
    predicates: dict[str, tuple[str, ...]] = {}
    actions: dict[str, ActionSchema] = {}
    action_sections: list[SList] = []
    requirements: frozenset[str] = frozenset()
    for keyword, section in reader.sections(top):
        if keyword == ":requirements":
            requirements = reader.requirements(section)
        elif keyword == ":types":
            for type_name, parent in reader.typed_list(section[1:], "type"):
                types[type_name] = parent
        elif keyword == ":constants":
            for const, type_ in reader.typed_list(section[1:], "constant"):
                if const in constants:
                    raise reader.fail(const, f"constant '{const}' is declared twice")
                constants[const] = type_
        elif keyword == ":predicates":
            for pred in section[1:]:
                pred = reader.list_(pred, "a predicate like (on ?cell ?obj)", section)
                if not pred:
                    raise reader.fail(pred, "empty predicate declaration")
                pname = reader.word(pred[0], "predicate name")
                if pname in predicates:
                    raise reader.fail(pname, f"predicate '{pname}' is declared twice")
                predicates[pname] = tuple(t for _, t in reader.typed_list(pred[1:], "parameter", variables=True))
        elif keyword == ":action":
            action_sections.append(section)
        elif keyword in (":functions", ":derived", ":durative-action", ":axiom"):
            raise reader.fail(keyword, f"'{keyword}' is not supported; dmptamp reads STRIPS domains "
                                       f"with {', '.join(SUPPORTED_REQUIREMENTS[1:])}")
        else:
            raise reader.fail(keyword, f"unknown domain section '{keyword}'")
    # Types may name parents declared later in the list: check them once all are known.
    # (The dictionaries hold Tokens, which are strings that remember their line.)
    for declared, declared_parent in types.items():
        assert isinstance(declared, Token) and isinstance(declared_parent, Token)   # the reader stored Tokens
        _check_type(reader, types, declared_parent)
        seen: set[str] = {declared}
        above: str = declared_parent
        while above != ROOT_TYPE:
            if above in seen:
                raise reader.fail(declared, f"type '{declared}' is its own supertype")
            seen.add(above)
            above = types[above]
    for used in [*constants.values(), *(t for types_of in predicates.values() for t in types_of)]:
        assert isinstance(used, Token)   # the reader stored Tokens
        _check_type(reader, types, used)
    for section in action_sections:
        schema = _parse_action(reader, section, types, constants, predicates, requirements)
        if schema.name in actions:
            raise reader.fail(section, f"action '{schema.name}' is defined twice")
        actions[schema.name] = schema
    return Domain(str(name), path, text, top, types, constants, predicates, actions, requirements)


def _parse_action(reader: _Reader, section: SList, types: dict[str, str], constants: dict[str, str],
                  predicates: dict[str, tuple[str, ...]], requirements: frozenset[str]) -> ActionSchema:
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
        _check_type(reader, types, type_)
    terms = {str(v) for v, _ in params} | set(constants)
    pre = reader.conjunction(fields.get(":precondition", SList(section.line)), predicates, terms, "precondition",
                             requirements)
    eff = reader.conjunction(fields.get(":effect", SList(section.line)), predicates, terms, "effect", requirements)
    return ActionSchema(
        name=str(name),
        parameters=tuple((str(v), t) for v, t in params),
        precondition=tuple(_atoms(pre, True)),
        add=tuple(_atoms(eff, True)),
        delete=tuple(_atoms(eff, False)),
        negative_precondition=tuple(_atoms(pre, False)),
        equal=_pairs(pre, True),
        distinct=_pairs(pre, False),
    )


def _init_atom(reader: _Reader, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str]) -> Atom:
    """An atom of `(:init …)`: over a declared predicate, not `=`."""
    atom = reader.atom(expr, predicates, terms)
    if atom[0] == EQUALITY:
        raise reader.fail(expr, "(= …) cannot be part of :init; an object equals itself and nothing else")
    return atom


def parse_problem(text: str, domain: Domain, path: str = "<problem>") -> Problem:
    reader = _Reader(path)
    top = read_sexpr(text, path)
    name = reader.header(top, "problem")
    objects = dict(domain.constants)
    init_section: SList | None = None
    goal_expr: SExpr | None = None
    requirements = domain.requirements
    for keyword, section in reader.sections(top):
        if keyword == ":domain":
            if len(section) != 2 or section[1] != domain.name:
                raise reader.fail(section, f"expected (:domain {domain.name}): "
                                           f"{domain.path} defines domain '{domain.name}', "
                                           f"not {' '.join(map(str, plain(section)[1:])) or 'nothing'}")
        elif keyword == ":requirements":
            requirements = requirements | reader.requirements(section)
        elif keyword == ":objects":
            for obj, type_ in reader.typed_list(section[1:], "object"):
                if obj in objects:
                    what = "a constant of the domain" if obj in domain.constants else "declared twice"
                    raise reader.fail(obj, f"object '{obj}' is {what}")
                _check_type(reader, domain.types, type_)
                objects[obj] = type_
        elif keyword == ":init":
            init_section = section
        elif keyword == ":goal":
            if len(section) != 2:
                raise reader.fail(section, "(:goal …) takes exactly one formula; join atoms with (and …)")
            goal_expr = section[1]
        elif keyword == ":metric":
            raise reader.fail(keyword, "':metric' is not supported; every action costs 1")
        else:
            raise reader.fail(keyword, f"unknown problem section '{keyword}'")
    if init_section is None:
        raise reader.fail(top, "the problem has no (:init …) section")
    if goal_expr is None:
        raise reader.fail(top, "the problem has no (:goal …) section")
    terms = set(objects)
    init = [(True, _init_atom(reader, a, domain.predicates, terms), a.line) for a in init_section[1:]]
    goal = reader.conjunction(goal_expr, domain.predicates, terms, "goal", requirements)
    for _, atom, line in init + goal:
        for k, (arg, wanted) in enumerate(zip(atom[1:], domain.predicates.get(atom[0], ()), strict=False), start=1):
            if not domain.is_subtype(objects[arg], wanted):
                raise PDDLError(f"{path}:{line}: ({' '.join(atom)}): '{arg}' is a {objects[arg]}, "
                                f"but argument {k} of '{atom[0]}' must be a {wanted}")
    goal_lines, negative_lines = _atoms(goal, True), _atoms(goal, False)
    return Problem(str(name), path, text, top, objects, frozenset(a for _, a, _ in init), tuple(goal_lines),
                   {a: line for _, a, line in init}, goal_lines, tuple(negative_lines), negative_lines,
                   _pairs(goal, True), _pairs(goal, False), requirements)
